"""A pattern too small for the body is refused before any simulation, naming where and by how much."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bolt.patterns import mesh_pattern, read_garmentcode
from bolt.patterns.wearable import WEARABLE_STRETCH, UnwearableError, check_wearable, cloth_girth, girth_checks

CORPUS = Path(__file__).resolve().parent.parent / "data" / "garmentcode" / "corpus"


def _narrowed(tmp_path: Path, design: str, factor: float) -> Path:
    """The design with every panel ``factor`` as wide (x of its vertices and translations)."""
    spec = json.loads((CORPUS / design / f"{design}_specification.json").read_text())
    for panel in spec["pattern"]["panels"].values():
        panel["vertices"] = [[x * factor, y] for x, y in panel["vertices"]]
        panel["translation"][0] *= factor
    path = tmp_path / f"{design}_narrow_specification.json"
    path.write_text(json.dumps(spec))
    return path


def test_a_skirt_that_fits_is_measured_round_the_waist_and_passes(female_body):
    pattern = read_garmentcode(CORPUS / "rand_s01059" / "rand_s01059_specification.json", body=female_body).pattern
    garment, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)
    waist = {c.landmark: c for c in check_wearable(garment, female_body)}["waist"]
    # four skirt panels and their waistband close round the waist: 84 cm of cloth on a 73 cm waist
    assert waist.closed and waist.cloth_m == pytest.approx(0.84, abs=0.02)
    assert waist.body_m == pytest.approx(female_body.measurements["waist"], abs=0.01)
    assert waist.stretch_needed < 1.0


def test_a_cut_through_an_armhole_is_no_band_and_is_not_judged(female_body):
    """The crop top's V neck opens its front 1 cm above the hem and its side seams end below the
    bust: at the bust the cut runs through the V and the armholes, and the top does not have to
    go round there.  Just above the hem its four panels close round the body: a band."""
    pattern = read_garmentcode(CORPUS / "rand_s01184" / "rand_s01184_specification.json", body=female_body).pattern
    garment, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)
    bust = female_body.landmarks["bust"]
    length, closed, _ = cloth_girth(garment, float(bust[1]), np.asarray(bust)[[0, 2]])
    assert not closed and length == 0.0
    hem = float(garment.vertices[:, 1].min()) + 0.005
    length, closed, panels = cloth_girth(garment, hem, np.asarray(bust)[[0, 2]])
    assert closed and len(panels) == 4 and length == pytest.approx(0.85, abs=0.03)


def test_a_design_made_too_small_is_refused_before_simulation(tmp_path, female_body, monkeypatch):
    """The skirt at 60 % of its width: its waistband, 51 cm round a 73 cm waist, would stretch 44 %.
    ``bolt sew`` refuses it with exit 3, naming the file, the landmark, the panels and the
    shortfall, and never starts the simulation."""
    from click.testing import CliRunner

    import bolt.drape.sewing
    from bolt.cli import main

    spec = _narrowed(tmp_path, "rand_s01059", 0.6)
    garment, _ = mesh_pattern(read_garmentcode(spec, body=female_body).pattern, edge_length=0.03, body=female_body)
    with pytest.raises(UnwearableError) as caught:
        check_wearable(garment, female_body)
    message = str(caught.value)
    assert "waist" in message and "'wb_front'" in message and "cm short" in message
    waist = {c.landmark: c for c in girth_checks(garment, female_body)}["waist"]
    assert waist.stretch_needed > WEARABLE_STRETCH
    short = waist.body_m / WEARABLE_STRETCH - waist.cloth_m
    assert f"{short * 100:.1f} cm short" in message

    def no_simulation(*args, **kwargs):
        raise AssertionError("the simulation ran for a pattern the body cannot wear")

    monkeypatch.setattr(bolt.drape.sewing, "sew", no_simulation)
    out = tmp_path / "skirt.bolt.json"
    result = CliRunner().invoke(main, ["sew", str(spec), "--body", "female-average", "--edge-length", "0.03",
                                       "--out", str(out)])
    assert result.exit_code == 3, result.output
    assert str(spec) in result.output and "cm short" in result.output
    assert not out.exists() and not list(tmp_path.glob("*.failed*"))


def test_a_seam_crossed_once_on_each_side_joins_the_band_where_its_sides_are_cut_at_different_edges(female_body):
    """The pants at the hips: the plane cuts the two sides of some of their seams at different
    edges (sampled to the same fractions, the sides are placed at slightly different heights),
    which sewn-vertex keys alone left as loose ends, no band; joined, the four pant panels go
    round the hips with 110 cm of cloth (the body: 102 cm)."""
    pattern = read_garmentcode(CORPUS / "rand_s01025" / "rand_s01025_specification.json", body=female_body).pattern
    garment, _ = mesh_pattern(pattern, edge_length=0.03, body=female_body)
    hips = {c.landmark: c for c in girth_checks(garment, female_body)}["hips"]
    assert hips.closed and hips.cloth_m == pytest.approx(1.10, abs=0.02)
    assert {"pant_f_l", "pant_f_r", "pant_b_l", "pant_b_r"} <= set(hips.panels)
