"""Pattern representation: edge geometry in closed form, every validator fed its bad input, the
native pattern file round trip."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bolt.model import FileFormatError, PatternError, SeamError
from bolt.patterns import (
    Edge,
    Hold,
    Pattern,
    PatternPanel,
    PatternSeam,
    Placement,
    SeamSide,
    arc,
    cubic,
    line,
    pattern_from_dict,
    pattern_to_dict,
    quadratic,
    read_pattern,
    write_pattern,
)


def rect_edges(w=0.4, h=0.3, names=("bottom", "right", "top", "left")):
    p = [(0, 0), (w, 0), (w, h), (0, h)]
    return [line(n, p[i], p[(i + 1) % 4]) for i, n in enumerate(names)]


def rect(name="a", w=0.4, h=0.3, label="front"):
    return PatternPanel(name, label, rect_edges(w, h), placement=Placement("torso"))


# -- edge geometry -------------------------------------------------------------------------


def test_arc_length_and_points_match_the_circle():
    r = 0.2
    # a quarter circle from (r, 0) to (0, r) turning counter-clockwise around the origin:
    # it bulges to the right of its chord, bulge = tan(θ/4)
    e = arc("q", (r, 0), (0, r), np.tan(np.pi / 8))
    assert e.length == pytest.approx(np.pi * r / 2, rel=1e-12)
    pts = e.points_at_fractions(np.linspace(0, 1, 9))
    assert np.allclose(np.linalg.norm(pts, axis=1), r, atol=1e-12)
    assert np.allclose(pts[4], r * np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)]), atol=1e-12)


def test_bezier_arc_length_matches_a_dense_polyline_and_inverts():
    e = cubic("c", (0, 0), (0.1, 0.2), (0.3, -0.1), (0.4, 0.05))
    dense = e.point(np.linspace(0, 1, 200001))
    polyline = np.linalg.norm(np.diff(dense, axis=0), axis=1).sum()
    assert e.length == pytest.approx(polyline, rel=1e-8)
    s = np.linspace(0, e.length, 17)
    assert np.allclose(e.length_at(e.t_at_length(s)), s, atol=1e-13)
    q = quadratic("q", (0, 0), (0.2, 0.2), (0.4, 0))
    # the parabola y = h(1 - (x/a)²) over [-a, a], a = 0.2, h = 0.1, end slope k = 2h/a
    a, k = 0.2, 1.0
    exact = a * np.sqrt(1 + k**2) + a / k * np.arcsinh(k)
    assert q.length == pytest.approx(exact, rel=1e-10)


def test_edge_validators():
    with pytest.raises(PatternError, match="unknown edge kind"):
        Edge("e", (0, 0), (1, 0), "spline")
    with pytest.raises(PatternError, match="needs 2 control points"):
        Edge("e", (0, 0), (1, 0), "cubic", np.array([[0.5, 0.5]]))
    with pytest.raises(PatternError, match="same point"):
        line("e", (0, 0), (0, 0))
    with pytest.raises(PatternError, match="not finite"):
        line("e", (0, 0), (np.nan, 0))


# -- panel validators ------------------------------------------------------------------------


def test_open_outline_is_rejected():
    e = rect_edges()
    e[2] = line("top", (0.4, 0.3), (0.01, 0.3))
    with pytest.raises(PatternError, match="not closed"):
        PatternPanel("p", "front", e)


def test_self_intersecting_outline_is_rejected():
    bow = [line("a", (0, 0), (0.3, 0.3)), line("b", (0.3, 0.3), (0.3, 0)), line("c", (0.3, 0), (0, 0.3)),
           line("d", (0, 0.3), (0, 0))]
    with pytest.raises(PatternError, match="crosses itself"):
        PatternPanel("bow", "front", bow)


def test_empty_and_degenerate_panels_are_rejected():
    with pytest.raises(PatternError, match="no edges"):
        PatternPanel("p", "front", [])
    flat = [line("a", (0, 0), (0.3, 0)), line("b", (0.3, 0), (0.6, 0.00001)), line("c", (0.6, 0.00001), (0, 0))]
    with pytest.raises(PatternError, match="empty panel"):
        PatternPanel("p", "front", flat)
    with pytest.raises(PatternError, match="no panels"):
        Pattern("x", ())


def test_clockwise_outline_unknown_label_and_duplicates_are_rejected():
    cw = [line("a", (0, 0), (0, 0.3)), line("b", (0, 0.3), (0.3, 0.3)), line("c", (0.3, 0.3), (0, 0))]
    with pytest.raises(PatternError, match="clockwise"):
        PatternPanel("p", "front", cw)
    with pytest.raises(PatternError, match="semantic label"):
        PatternPanel("p", "hat", rect_edges())
    with pytest.raises(PatternError, match="used twice"):
        PatternPanel("p", "front", rect_edges(names=("a", "b", "a", "c")))
    with pytest.raises(PatternError, match="used twice"):
        Pattern("x", (rect("a"), rect("a")))


# -- seam validators -------------------------------------------------------------------------


def test_seam_lengths_must_match_unless_gathered():
    a, b = rect("a", h=0.30), rect("b", h=0.32)
    seam = PatternSeam(SeamSide("a", "right"), SeamSide("b", "left", reverse=True), name="side")
    with pytest.raises(SeamError, match="apart"):
        Pattern("x", (a, b), (seam,))
    gathered = PatternSeam(SeamSide("a", "right"), SeamSide("b", "left", reverse=True), gathering=0.30 / 0.32)
    Pattern("x", (a, b), (gathered,))
    close = rect("c", h=0.302)  # 0.7 % apart: within the 1 % tolerance
    Pattern("x", (a, close), (PatternSeam(SeamSide("a", "right"), SeamSide("c", "left")),))


def test_seam_references_are_checked():
    a, b = rect("a"), rect("b")
    with pytest.raises(SeamError, match="no panel named"):
        Pattern("x", (a, b), (PatternSeam(SeamSide("a", "right"), SeamSide("zz", "left")),))
    with pytest.raises(SeamError, match="has no edge"):
        Pattern("x", (a, b), (PatternSeam(SeamSide("a", "right"), SeamSide("b", "middle")),))
    twice = (PatternSeam(SeamSide("a", "right"), SeamSide("b", "left")),
             PatternSeam(SeamSide("a", "right"), SeamSide("b", "right")))
    with pytest.raises(SeamError, match="already sewn"):
        Pattern("x", (a, b), twice)
    with pytest.raises(SeamError, match="not both or neither"):
        SeamSide("a")


def test_attachment_paths_must_lie_inside_the_host_and_only_on_side_b():
    host, patch = rect("host", 0.5, 0.5), rect("patch", 0.1, 0.1, label="pocket")
    inside = np.array([(0.1, 0.1), (0.2, 0.1)])
    Pattern("x", (host, patch), (PatternSeam(SeamSide("patch", "bottom"), SeamSide("host", path=inside)),))
    outside = np.array([(0.45, 0.1), (0.55, 0.1)])
    with pytest.raises(SeamError, match="outside panel"):
        Pattern("x", (host, patch), (PatternSeam(SeamSide("patch", "bottom"), SeamSide("host", path=outside)),))
    with pytest.raises(SeamError, match="side a runs inside"):
        PatternSeam(SeamSide("host", path=inside), SeamSide("patch", "bottom"))
    with pytest.raises(PatternError, match="placement host"):
        Pattern("x", (host, PatternPanel("p", "pocket", rect_edges(0.1, 0.1),
                                         placement=Placement("on-panel", host="nobody"))))


# -- native file -------------------------------------------------------------------------------


def sample_pattern():
    host = rect("host", 0.5, 0.5)
    patch = PatternPanel("patch", "pocket", [cubic("sewn", (-0.05, 0.1), (-0.05, -0.03), (0.05, -0.03), (0.05, 0.1)),
                                             line("top", (0.05, 0.1), (-0.05, 0.1))],
                         placement=Placement("on-panel", host="host", host_offset=(0.25, 0.2, 0.0)))
    round_ = PatternPanel("round", "trim", [arc("arc", (0.2, 0.0), (-0.2, 0.0), 1.0),
                                            line("flat", (-0.2, 0.0), (0.2, 0.0))])
    path = patch.edge("sewn").points_at_fractions(np.linspace(0, 1, 33)) + (0.25, 0.2)
    seams = (PatternSeam(SeamSide("patch", "sewn"), SeamSide("host", path=path), name="pocket"),)
    return Pattern("sample", (host, patch, round_), seams, layer=2, description="a test")


def test_native_file_round_trips_exactly(tmp_path):
    p = sample_pattern()
    path = tmp_path / "p.pattern.json"
    write_pattern(path, p)
    back = read_pattern(path)
    assert pattern_to_dict(back) == pattern_to_dict(p)
    assert back.panel("round").edge("arc").length == pytest.approx(np.pi * 0.2)


def test_holds_are_checked_and_round_trip_through_the_native_file(tmp_path):
    import dataclasses

    p = dataclasses.replace(sample_pattern(), holds=(Hold("waist", "host", "top"), Hold("neck.L", "round", "flat")))
    path = tmp_path / "p.pattern.json"
    write_pattern(path, p)
    back = read_pattern(path)
    assert back.holds == p.holds
    assert "holds" not in pattern_to_dict(sample_pattern())  # a pattern that holds nothing writes none
    with pytest.raises(PatternError, match="hold kind 'hem' is not known"):
        Hold("hem", "host", "top")
    with pytest.raises(PatternError, match="names no panel") as err:
        dataclasses.replace(p, holds=(Hold("waist", "skirt", "top"),))
    assert "host" in err.value.fix
    with pytest.raises(SeamError, match="has no edge 'waistband'"):
        dataclasses.replace(p, holds=(Hold("waist", "host", "waistband"),))
    d = pattern_to_dict(p)
    d["holds"][0]["edge"] = "waistband"
    path.write_text(json.dumps(d))
    with pytest.raises(SeamError, match="has no edge 'waistband'") as err:
        read_pattern(path)
    assert str(path) in str(err.value)
    d["holds"] = [{"kind": "waist", "panel": "host"}]
    path.write_text(json.dumps(d))
    with pytest.raises(FileFormatError, match="missing field 'edge'"):
        read_pattern(path)


def test_native_file_errors_name_the_file(tmp_path):
    d = pattern_to_dict(sample_pattern())
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**d, "format": "other"}))
    with pytest.raises(FileFormatError, match="not a bolt-pattern"):
        read_pattern(bad)
    broken = dict(d)
    broken["panels"] = [dict(d["panels"][0], label="hat")]
    with pytest.raises(PatternError, match="bad.json"):
        pattern_from_dict(broken, file=str(bad))
    no_edges = dict(d)
    no_edges["panels"] = [{"name": "x", "label": "front"}]
    with pytest.raises(FileFormatError, match="missing field 'edges'"):
        pattern_from_dict(no_edges)
    bad.write_text("{not json")
    with pytest.raises(FileFormatError, match="not valid JSON"):
        read_pattern(bad)
