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
