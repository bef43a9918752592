"""Bolt garments (refit patterns) written back as GarmentCode specifications: read back, the same
panels, labels, fabrics, layer and seams; outlines within the stated deviation; what GarmentCode
cannot hold refused by name."""

from __future__ import annotations

import json
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from bolt.io import read_garment
from bolt.io.garment_file import garment_metadata
from bolt.model import FileFormatError, PatternError, SeamError
from bolt.patterns import mesh_pattern, read_garmentcode
from bolt.patterns.garmentcode import signed_area
from bolt.patterns.garmentcode_export import EXTRAS, garment_to_garmentcode, write_garmentcode

CORPUS = Path(__file__).resolve().parent.parent / "data" / "garmentcode" / "corpus"


def _demo(name):
    return read_garment(files("bolt.data") / f"demo-{name}.bolt.json")


def _side_length(g, side):
    return float(np.linalg.norm(np.diff(g.pattern[side], axis=0), axis=1).sum())


def _centroid(points):
    x, y = points[:, 0], points[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    return np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]) / (3 * cross.sum())


def _outline_distance(a, b) -> float:
    """Largest distance of garment a's outline vertices from garment b's outline (as polylines),
    each panel's outlines put on their area centroids (meshing lays the panels out apart)."""
    from bolt.io.pattern_export import panel_outlines

    worst = 0.0
    for oa, ob in zip(panel_outlines(a), panel_outlines(b)):
        p = a.pattern[oa.loops[0]]
        q = b.pattern[np.append(ob.loops[0], ob.loops[0][0])]
        p, q = p - _centroid(p), q - _centroid(q[:-1])
        s, e = q[:-1], q[1:]
        d = e - s
        t = np.clip(np.einsum("pij,ij->pi", p[:, None] - s[None], d) / (d * d).sum(1), 0, 1)
        worst = max(worst, float(np.linalg.norm(p[:, None] - (s[None] + t[..., None] * d[None]), axis=2)
                                 .min(axis=1).max()))
    return worst


@pytest.mark.parametrize("name", ["trousers", "t-shirt"])
def test_bolt_garmentcode_bolt_keeps_panels_labels_fabrics_layer_and_seams(tmp_path, name):
    original = _demo(name)
    path = tmp_path / f"{name}_specification.json"
    export = write_garmentcode(path, original)
    spec = json.loads(path.read_text())
    # a GarmentCode spec: centimetres, counter-clockwise outlines, every stitch on a real edge
    assert spec["properties"]["units_in_meter"] == 100
    for panel in spec["pattern"]["panels"].values():
        verts = np.array(panel["vertices"])
        assert panel["label"] in ("body", "arm", "leg")
        assert [e["endpoints"] for e in panel["edges"]] == [[i, (i + 1) % len(verts)] for i in range(len(verts))]
    for side_a, side_b in spec["pattern"]["stitches"]:
        for side in (side_a, side_b):
            assert 0 <= side["edge"] < len(spec["pattern"]["panels"][side["panel"]]["edges"])
    assert len(spec["pattern"]["stitches"]) == len(original.seams)            # one stitch per seam
    assert export.deviation_m < 0.003

    imported = read_garmentcode(path, wrap=False)
    pattern = imported.pattern
    assert (pattern.name, pattern.layer) == (original.name, original.layer)
    for p, q in zip(pattern.panels, original.panels):
        assert (p.name, p.label, p.fabric, p.grain_angle) == (q.name, q.label, q.fabric, q.grain_angle)
        assert signed_area(p.edges) > 0                                          # not mirrored
    assert [s.name for s in pattern.seams] == [s.name for s in original.seams]
    meshed, _ = mesh_pattern(pattern, edge_length=0.02)
    # the same garment metadata (fabrics with their colours, panels, seam names) ...
    ours, theirs = garment_metadata(original), garment_metadata(meshed)
    assert {k: ours[k] for k in ("name", "layer", "fabrics", "panels")} == \
        {k: theirs[k] for k in ("name", "layer", "fabrics", "panels")}
    # ... each seam between the same panels, as long as it was (to 1 %), gathered alike
    for s0, s1 in zip(original.seams, meshed.seams):
        for a, b in ((s0.side_a, s1.side_a), (s0.side_b, s1.side_b)):
            assert original.vertex_panel[a[0]] == meshed.vertex_panel[b[0]], s0.name
            assert abs(_side_length(meshed, b) - _side_length(original, a)) <= 0.01 * _side_length(original, a)
        assert s1.gathering == pytest.approx(s0.gathering, rel=1e-9)
    # ... and the outlines where they were, within the export's deviation and the new mesh's chords
    assert _outline_distance(meshed, original) < export.deviation_m + 0.002
    assert _outline_distance(original, meshed) < export.deviation_m + 0.002


@pytest.mark.parametrize("design", ["rand_s01007", "rand_s01083"])
def test_a_garmentcode_design_round_trips_through_bolt(tmp_path, design):
    """GarmentCode -> Bolt garment -> GarmentCode -> Bolt: the same panels and seams."""
    first = read_garmentcode(CORPUS / design / f"{design}_specification.json", wrap=False).pattern
    garment, _ = mesh_pattern(first, edge_length=0.02)
    write_garmentcode(tmp_path / "again_specification.json", garment)
    second = read_garmentcode(tmp_path / "again_specification.json", wrap=False).pattern
    assert [(p.name, p.label) for p in second.panels] == [(p.name, p.label) for p in first.panels]
    assert [s.name for s in second.seams] == [s.name for s in garment.seams]
    again, _ = mesh_pattern(second, edge_length=0.02)
    assert len(again.seams) == len(garment.seams)
    for s0, s1 in zip(garment.seams, again.seams):
        assert abs(_side_length(again, s1.side_a) - _side_length(garment, s0.side_a)) <= 0.01 * _side_length(
            garment, s0.side_a)


def test_plain_garmentcode_readers_see_a_plain_spec(tmp_path):
    """Without Bolt's extras the spec still imports, as GarmentCode's own: labels by name and
    GarmentCode label, seams from the stitches."""
    spec = garment_to_garmentcode(_demo("trousers")).spec
    del spec[EXTRAS]
    (tmp_path / "t_specification.json").write_text(json.dumps(spec))
    pattern = read_garmentcode(tmp_path / "t_specification.json", wrap=False).pattern
    assert len(pattern.seams) == 13 and pattern.layer == 0
    assert {p.label for p in pattern.panels} == {"front", "back", "waistband"}


def test_what_garmentcode_cannot_hold_is_refused_by_name(tmp_path):
    from tests.conftest import grid_panel

    from bolt.model import FABRICS, Garment, Panel

    with pytest.raises(SeamError, match="sewn inside panel 'front'") as err:
        garment_to_garmentcode(_demo("hi-vis-vest"))                # the pockets sit on the front
    assert "pocket" in err.value.element or "strap" in err.value.element
    uv, tris, idx = grid_panel(0.3, 0.3, 4, 4)
    centre = {idx(1, 1), idx(2, 1), idx(2, 2), idx(1, 2)}
    keep = np.array([t for t in tris if not set(t) <= centre])
    used = np.unique(keep)
    remap = np.full(len(uv), -1)
    remap[used] = np.arange(len(used))
    ring = Garment(name="ring", vertices=np.column_stack([uv[used], np.zeros(len(used))]), pattern=uv[used],
                   triangles=remap[keep], triangle_panel=np.zeros(len(keep), int),
                   panels=(Panel("yoke", "yoke", FABRICS["cotton-jersey"]),), seams=())
    with pytest.raises(PatternError, match="1 hole"):
        garment_to_garmentcode(ring)


def test_broken_bolt_extras_are_refused(tmp_path):
    spec = garment_to_garmentcode(_demo("trousers")).spec
    path = tmp_path / "t_specification.json"
    for mangle, problem in [(lambda e: e.update(format="x"), "not a bolt-garmentcode-extras"),
                            (lambda e: e.update(version=9), "version 9"),
                            (lambda e: e["seams"].pop(), "12 seams for 13 stitches"),
                            (lambda e: e["panels"].pop("waistband"), "lacks or mangles")]:
        broken = json.loads(json.dumps(spec))
        mangle(broken[EXTRAS])
        path.write_text(json.dumps(broken))
        with pytest.raises(FileFormatError, match=problem) as err:
            read_garmentcode(path, wrap=False)
        assert "remove 'bolt'" in err.value.fix
