"""Refit patterns out: JSON, SVG, DXF-AAMA (read back and audited with ezdxf), PNG."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import ezdxf
import numpy as np
import pytest
from PIL import Image
from tests.refit.refit_garments import arched_tube_garment, bulge

from bolt.io.pattern_export import (
    loop_area,
    notches,
    panel_offsets,
    write_pattern_dxf,
    write_pattern_json,
    write_pattern_png,
    write_pattern_svg,
)
from bolt.transfer import refit_pattern

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def refit():
    g = arched_tube_garment()
    return g, refit_pattern(g, bulge(g.vertices)).garment


def test_json_holds_the_refit_and_source_outlines(refit, tmp_path):
    g, r = refit
    write_pattern_json(tmp_path / "p.json", r, g.pattern)
    d = json.loads((tmp_path / "p.json").read_text())
    assert d["format"] == "bolt-pattern" and d["units"] == "m"
    assert np.allclose(d["pattern"], r.pattern) and np.allclose(d["source_pattern"], g.pattern)
    assert [p["name"] for p in d["panels"]] == ["front", "back"]
    for p in d["panels"]:
        assert p["area"] == pytest.approx(abs(loop_area(np.array(p["outline"]))))
        assert len(p["outline"]) == len(p["source_outline"])
    assert len(d["notches"]) == 8  # 2 seams × 2 sides × 2 ends, each a different vertex


def test_svg_parses_and_overlays_source_and_refit(refit, tmp_path):
    g, r = refit
    write_pattern_svg(tmp_path / "p.svg", r, g.pattern)
    root = ET.parse(tmp_path / "p.svg").getroot()
    assert root.tag == f"{SVG}svg"
    paths = root.findall(f".//{SVG}path")
    assert sum(p.get("class") == "source" for p in paths) == 2
    assert sum(p.get("class") == "refit" for p in paths) == 2
    lines = root.findall(f".//{SVG}line")
    assert sum(x.get("class") == "grain" for x in lines) == 2
    assert sum(x.get("class") == "notch" for x in lines) == 8
    assert {t.text for t in root.findall(f".//{SVG}text")} == {"front", "back"}


def test_dxf_reads_back_and_audits_clean(refit, tmp_path):
    _, r = refit
    path = tmp_path / "p.dxf"
    write_pattern_dxf(path, r)
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    assert not auditor.has_errors, auditor.errors
    inserts = list(doc.modelspace().query("INSERT"))
    assert len(inserts) == 2
    off = panel_offsets(r, [r.pattern]) * 1000
    for ins, outline_panel in zip(inserts, (0, 1)):
        block = doc.blocks[ins.dxf.name]
        boundary = [e for e in block if e.dxftype() == "POLYLINE" and e.dxf.layer == "1"]
        assert len(boundary) == 1 and boundary[0].is_closed
        pts = np.array([(v.dxf.location.x, v.dxf.location.y) for v in boundary[0].vertices]) / 1000
        assert abs(loop_area(pts)) == pytest.approx(_panel_area(r, outline_panel), rel=1e-9)
        assert np.allclose((ins.dxf.insert.x, ins.dxf.insert.y), off[outline_panel])
        assert len([e for e in block if e.dxftype() == "LINE" and e.dxf.layer == "7"]) == 1
        assert len([e for e in block if e.dxftype() == "LINE" and e.dxf.layer == "4"]) == 4
        names = [e.dxf.text for e in block if e.dxftype() == "TEXT" and e.dxf.text.startswith("Piece Name:")]
        assert names == [f"Piece Name: {r.panels[outline_panel].name}"]


def _panel_area(garment, panel):
    t = garment.triangles[garment.triangle_panel == panel]
    a, b, c = (garment.pattern[t[:, k]] for k in range(3))
    return abs(0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]).sum())


def test_notches_sit_on_the_outline_and_point_inwards(refit):
    _, r = refit
    for panel, seg in notches(r, r.pattern):
        inside = seg[0] + 0.5 * (seg[1] - seg[0])
        pts = r.pattern[r.vertex_panel == panel]
        lo, hi = pts.min(0), pts.max(0)
        assert (inside > lo).all() and (inside < hi).all()


def test_png_before_after_is_written(refit, tmp_path):
    g, r = refit
    write_pattern_png(tmp_path / "p.png", r, g.pattern, width=600)
    im = Image.open(tmp_path / "p.png")
    assert im.size[0] == 600
    colours = np.asarray(im.convert("RGB")).reshape(-1, 3)
    assert (colours == (31, 78, 156)).all(1).any() and (colours == (150, 150, 150)).all(1).any()


def test_pocket_placement_line_is_exported_as_an_internal_line(tmp_path):
    from tests.refit.refit_garments import pocket_garment

    g = pocket_garment()
    write_pattern_dxf(tmp_path / "p.dxf", g)
    doc = ezdxf.readfile(tmp_path / "p.dxf")
    assert not doc.audit().has_errors
    front = doc.blocks["front"]
    internal = [e for e in front if e.dxftype() == "POLYLINE" and e.dxf.layer == "8"]
    assert len(internal) == 1 and not internal[0].is_closed
    assert len(list(internal[0].vertices)) == len(g.seams[0].side_b)
    write_pattern_svg(tmp_path / "p.svg", g)
    root = ET.parse(tmp_path / "p.svg").getroot()
    assert len([e for e in root.iter(f"{SVG}polyline") if e.get("class") == "internal"]) == 1


def test_panel_with_a_hole_exports_the_hole_as_an_internal_cut_out(tmp_path):
    from tests.conftest import grid_panel

    from bolt.model import FABRICS, Garment, Panel

    uv, tris, idx = grid_panel(0.3, 0.3, 7, 7)
    centre = {idx(i, j) for i in (3,) for j in (3,)}
    keep = np.array([not (set(t) & centre) for t in tris])  # drop the 6 triangles around (3, 3)
    tris = tris[keep]
    used = np.unique(tris)
    remap = np.full(len(uv), -1)
    remap[used] = np.arange(len(used))
    uv = uv[used]
    g = Garment(name="holed", vertices=np.column_stack([uv, np.zeros(len(uv))]), pattern=uv,
                triangles=remap[tris], triangle_panel=np.zeros(int(keep.sum()), int),
                panels=(Panel("yoke", "yoke", FABRICS["denim"]),))
    write_pattern_dxf(tmp_path / "h.dxf", g)
    doc = ezdxf.readfile(tmp_path / "h.dxf")
    assert not doc.audit().has_errors
    block = doc.blocks["yoke"]
    outer = [e for e in block if e.dxftype() == "POLYLINE" and e.dxf.layer == "1"]
    holes = [e for e in block if e.dxftype() == "POLYLINE" and e.dxf.layer == "11"]
    assert len(outer) == 1 and len(holes) == 1 and holes[0].is_closed
    hole = np.array([(v.dxf.location.x, v.dxf.location.y) for v in holes[0].vertices]) / 1000
    assert abs(loop_area(hole)) == pytest.approx(6 * 0.5 * 0.05 * 0.05)


def _library_garments():
    from importlib.resources import files

    from bolt.io import read_garment

    return [read_garment(files("bolt.data") / f"demo-{n}.bolt.json") for n in ("hi-vis-vest", "t-shirt", "trousers")]


def _segment_inside(seg, loops) -> bool:
    """Both ends and 50 points between inside the outer loop and outside every hole."""
    from bolt.patterns.pattern import point_in_polygon

    q = seg[0] + np.linspace(0.0, 1.0, 52)[:, None] * (seg[1] - seg[0])
    return bool(point_in_polygon(q, loops[0]).all()) and not any(point_in_polygon(q, h).any() for h in loops[1:])


def test_every_grain_line_lies_inside_its_piece():
    """On every piece of the demo garments, on a U-shaped piece whose centroid falls in its slot
    (the line moves to the triangle centre with the most room) and on one whose centroid is just
    below a shallower slot (a full-length line would run into it: it is shortened, as the child's
    refit vest front needed: its line left the piece for 5 mm)."""
    from tests.conftest import grid_panel

    from bolt.io.pattern_export import grain_line, panel_outlines
    from bolt.model import FABRICS, Garment, Panel

    def slotted(rows) -> Garment:
        """A 30 cm square with a slot down its middle from the top edge (every triangle touching
        the middle column's vertices in ``rows`` removed)."""
        uv, tris, idx = grid_panel(0.3, 0.3, 7, 7)
        keep = np.array([not any(idx(3, j) in t for j in rows) for t in tris])
        used = np.unique(tris[keep])
        remap = np.full(len(uv), -1)
        remap[used] = np.arange(len(used))
        p = uv[used]
        return Garment(name="u", vertices=np.column_stack([p, np.zeros(len(p))]), pattern=p,
                       triangles=remap[tris[keep]], triangle_panel=np.zeros(int(keep.sum()), int),
                       panels=(Panel("u", "body", FABRICS["denim"], grain_angle=np.pi / 2),))

    from bolt.patterns.pattern import point_in_polygon

    deep, shallow = slotted(range(2, 7)), slotted(range(4, 7))
    for g, centroid_inside in ((deep, False), (shallow, True)):
        (o,) = panel_outlines(g)
        assert point_in_polygon(g.pattern.mean(0, keepdims=True), g.pattern[o.loops[0]])[0] == centroid_inside
    for g in [*_library_garments(), deep, shallow]:
        for outline in panel_outlines(g):
            loops = [g.pattern[lp] for lp in outline.loops]
            seg = grain_line(g, g.pattern, outline.index)
            assert np.linalg.norm(seg[1] - seg[0]) > 0.01, (g.name, g.panels[outline.index].name)
            assert _segment_inside(seg, loops), (g.name, g.panels[outline.index].name, seg)


def test_dxf_aama_layers_header_and_names_read_back(tmp_path):
    """Read back with ezdxf, each layer checked against the pattern: boundary, turn and curve
    points on its vertices, grain line inside, piece names (dots kept) as block names, size and
    sample size texts, units and extents in the header."""
    from bolt.io.pattern_export import outline_points, panel_outlines

    vest = _library_garments()[0]
    path = tmp_path / "vest.dxf"
    write_pattern_dxf(path, vest, size="child", sample_size="female-average")
    doc = ezdxf.readfile(path)
    assert not doc.audit().has_errors
    assert doc.header["$INSUNITS"] == 4 and doc.header["$MEASUREMENT"] == 1
    lo, hi = np.array(doc.header["$EXTMIN"])[:2], np.array(doc.header["$EXTMAX"])[:2]
    assert (np.abs(lo) < 1e6).all() and (np.abs(hi) < 1e6).all() and (hi > lo).all()
    inserts = {ins.dxf.name: ins for ins in doc.modelspace().query("INSERT")}
    assert set(inserts) == {p.name for p in vest.panels}  # pocket.L keeps its dot
    off = panel_offsets(vest, [vest.pattern]) * 1000
    for outline in panel_outlines(vest):
        p = vest.panels[outline.index]
        block = doc.blocks[p.name]
        (boundary,) = [e for e in block if e.dxftype() == "POLYLINE" and e.dxf.layer == "1"]
        pts = np.array([(v.dxf.location.x, v.dxf.location.y) for v in boundary.vertices])
        assert np.allclose(pts / 1000, vest.pattern[outline.loops[0]])
        turns, curves = outline_points(vest.pattern[outline.loops[0]])
        for layer, idx in (("2", turns), ("3", curves)):
            got = np.array([(e.dxf.location.x, e.dxf.location.y) for e in block
                            if e.dxftype() == "POINT" and e.dxf.layer == layer]).reshape(-1, 2)
            assert len(got) == len(idx) and np.allclose(got, pts[idx])
        assert len(turns) >= 3  # a piece has corners
        (grain,) = [e for e in block if e.dxftype() == "LINE" and e.dxf.layer == "7"]
        seg = np.array([[grain.dxf.start.x, grain.dxf.start.y], [grain.dxf.end.x, grain.dxf.end.y]]) / 1000
        assert _segment_inside(seg, [vest.pattern[lp] for lp in outline.loops])
        texts = {e.dxf.text.split(":")[0]: e.dxf.text for e in block if e.dxftype() == "TEXT"}
        assert texts["Piece Name"] == f"Piece Name: {p.name}"
        assert texts["Size"] == "Size: child" and texts["Sample Size"] == "Sample Size: female-average"
        assert texts["Category"] == f"Category: {p.label}" and texts["Quantity"] == "Quantity: 1"
        placed = pts + off[outline.index]
        assert (placed >= lo - 1e-6).all() and (placed <= hi + 1e-6).all()
        ins = inserts[p.name]
        assert np.allclose((ins.dxf.insert.x, ins.dxf.insert.y), off[outline.index])


def test_a_rectangle_has_four_turn_points_and_no_curve_points():
    from bolt.io.pattern_export import outline_points

    square = np.array([[0, 0], [0.1, 0], [0.2, 0], [0.2, 0.1], [0.2, 0.2], [0, 0.2], [0, 0.1]], dtype=float)
    turns, curves = outline_points(square)
    assert sorted(turns.tolist()) == [0, 2, 4, 5] and len(curves) == 0
    circle = np.stack([np.cos(np.linspace(0, 2 * np.pi, 40, endpoint=False)),
                       np.sin(np.linspace(0, 2 * np.pi, 40, endpoint=False))], axis=1)
    turns, curves = outline_points(circle)
    assert len(turns) == 0 and len(curves) == 40
