"""Resolution presets (bolt.quality): what they mesh to, and where fits and sewing take them."""

from pathlib import Path

import numpy as np
import pytest

from bolt.model import BoltInputError
from bolt.quality import QUALITIES, coarser_garments, median_edge_length, quality

GARMENTCODE = Path(__file__).parent / "data" / "garmentcode"


@pytest.mark.parametrize("name", ["t-shirt", "trousers", "garmentcode:shirt_mean"])
def test_the_presets_mesh_to_their_edge_lengths(name, female_body):
    """Each preset's cloth has its median edge within 10 % of the preset's edge length, and the
    three are ordered (a finer preset, more vertices)."""
    from bolt.patterns import build_pattern, read_garmentcode
    from bolt.patterns.meshing import mesh_pattern

    if name.startswith("garmentcode:"):
        spec = GARMENTCODE / f"{name.split(':')[1]}_specification.json"
        pattern = read_garmentcode(spec, body=female_body).pattern
    else:
        pattern = build_pattern(name, female_body)
    counts = []
    for preset in QUALITIES.values():
        garment, _ = mesh_pattern(pattern, edge_length=preset.edge_length)
        edge = median_edge_length(garment)
        assert abs(edge / preset.edge_length - 1.0) < 0.10, (preset.name, edge)
        counts.append(garment.vertex_count)
    assert counts == sorted(counts) and len(set(counts)) == 3


def test_an_unknown_quality_is_refused_with_the_choices():
    with pytest.raises(BoltInputError, match="'ultra' is not known.*draft, standard, high"):
        quality("ultra")
    from bolt.pipeline.fit import FitConfig

    with pytest.raises(BoltInputError, match="'ultra'"):
        FitConfig(quality="ultra")


def test_a_fit_takes_the_presets_cell_unless_a_cell_is_given():
    from bolt.pipeline.fit import FitConfig, with_overrides

    assert FitConfig().quality == "standard" and FitConfig().transfer.cell_size == quality("standard").cell_size
    high = with_overrides(FitConfig(), quality="high")
    assert high.quality == "high" and high.transfer.cell_size == QUALITIES["high"].cell_size
    given = with_overrides(FitConfig(), quality="high", cell_size=0.05)
    assert given.quality == "high" and given.transfer.cell_size == 0.05


def test_a_garment_meshed_coarser_than_the_preset_is_named(female_body):
    from bolt.patterns import build_pattern
    from bolt.patterns.meshing import mesh_pattern

    draft, _ = mesh_pattern(build_pattern("t-shirt", female_body), edge_length=QUALITIES["draft"].edge_length)
    assert coarser_garments([draft], QUALITIES["draft"]) == {}
    for finer in ("standard", "high"):  # 2.5 cm edges over 1.25 × 1.5 cm and 1.25 × 1.0 cm
        named = coarser_garments([draft], QUALITIES[finer])
        assert list(named) == [draft.name] and np.isclose(named[draft.name], 0.025, rtol=0.1)
    standard, _ = mesh_pattern(build_pattern("t-shirt", female_body), edge_length=QUALITIES["standard"].edge_length)
    assert coarser_garments([standard], QUALITIES["standard"]) == {}
