"""Meshing: seam vertex pairs at matching arc-length positions, edge lengths near the target,
attachment paths as host vertices, darts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bolt.model import PatternError
from bolt.patterns import (
    Pattern,
    PatternPanel,
    PatternSeam,
    Placement,
    SeamSide,
    arc,
    cubic,
    line,
    mesh_pattern,
    quadratic,
)
from bolt.patterns.meshing import layout_offsets


def curved_pair():
    """Panel a's cubic side sewn to panel b's straight side of the same length and hem to hem;
    panel c's arc sewn to panel d's quadratic of the same length."""
    w, h = 0.3, 0.4
    a_edges = [line("hem", (0, 0), (w, 0)),
               cubic("curve", (w, 0), (w + 0.08, 0.1), (w - 0.06, 0.3), (w, h)),
               line("top", (w, h), (0, h)), line("side", (0, h), (0, 0))]
    a = PatternPanel("a", "front", a_edges, placement=Placement("torso"))
    length = a.edge("curve").length
    b_edges = [line("hem", (0, 0), (w, 0)), line("side", (w, 0), (w, length)), line("top", (w, length), (0, length)),
               line("straight", (0, length), (0, 0))]
    b = PatternPanel("b", "back", b_edges, placement=Placement("torso"))
    # c: a half disc whose arc is sewn to a quadratic of the same length on d
    r = 0.12
    c = PatternPanel("c", "hood", [arc("round", (r, 0), (-r, 0), 1.0), line("flat", (-r, 0), (r, 0))])
    target = c.edge("round").length
    # a symmetric quadratic bump with the arc's length, found by bisection on its height
    lo, hi = 0.0, 0.5
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        q = quadratic("bump", (0.1, 0.0), (0.0, mid), (-0.1, 0.0))
        lo, hi = (mid, hi) if q.length < target else (lo, mid)
    d = PatternPanel("d", "back", [line("base", (-0.1, -0.1), (0.1, -0.1)), line("r", (0.1, -0.1), (0.1, 0.0)),
                                   quadratic("bump", (0.1, 0.0), (0.0, 0.5 * (lo + hi)), (-0.1, 0.0)),
                                   line("l", (-0.1, 0.0), (-0.1, -0.1))])
    seams = (PatternSeam(SeamSide("a", "curve"), SeamSide("b", "straight", reverse=True), name="curve"),
             PatternSeam(SeamSide("a", "hem"), SeamSide("b", "hem", reverse=True), name="hem"),
             PatternSeam(SeamSide("c", "round"), SeamSide("d", "bump", reverse=False), name="round"))
    return Pattern("pair", (a, b, c, d), seams)


def curve_fraction(edge, points):
    """Arc-length fraction of each point [n, 2] on ``edge``: the nearest curve parameter (dense
    search, then Newton on the squared distance) measured by the edge's arc length."""
    ts = np.linspace(0, 1, 20001)
    dense = edge.point(ts)
    out = []
    for p in points:
        t = ts[np.argmin(np.linalg.norm(dense - p, axis=1))]
        for _ in range(30):
            h = 1e-6
            f = lambda x, p=p: float(((edge.point([x])[0] - p) ** 2).sum())
            d1 = (f(min(t + h, 1)) - f(max(t - h, 0))) / (2 * h)
            d2 = (f(min(t + h, 1)) - 2 * f(t) + f(max(t - h, 0))) / h**2
            if d2 <= 0:
                break
            t = float(np.clip(t - d1 / d2, 0, 1))
        assert np.linalg.norm(edge.point([t])[0] - p) < 1e-9, "a seam vertex is off its edge"
        out.append(edge.length_at([t])[0] / edge.length)
    return np.array(out)


def test_seam_sides_get_equal_counts_at_matching_arc_length_positions():
    pattern = curved_pair()
    garment, info = mesh_pattern(pattern, edge_length=0.02)
    assert len(garment.seams) == 3
    for k, (ps, gs) in enumerate(zip(pattern.seams, garment.seams, strict=True)):
        assert len(gs.side_a) == len(gs.side_b) >= 10
        fractions = []
        for side, ids in ((ps.a, gs.side_a), (ps.b, gs.side_b)):
            local = garment.pattern[ids] - info.panel_offset[side.panel]
            edge = pattern.panel(side.panel).edge(side.edge)
            f = curve_fraction(edge, local)
            fractions.append(1 - f if side.reverse else f)
        assert np.allclose(fractions[0], fractions[1], rtol=0, atol=1e-9), f"seam {k}"
        assert np.allclose(fractions[0], np.linspace(0, 1, len(gs.side_a)), atol=1e-9)


def test_straight_seams_pair_vertices_exactly_in_closed_form():
    pattern = curved_pair()
    garment, info = mesh_pattern(pattern, edge_length=0.015)
    seam = garment.seams[1]  # hem of a, (0, 0) → (w, 0), with the hem of b reversed
    a = garment.pattern[seam.side_a] - info.panel_offset["a"]
    b = garment.pattern[seam.side_b] - info.panel_offset["b"]
    fa = a[:, 0] / a[:, 0].max()
    fb = 1 - b[:, 0] / b[:, 0].max()
    assert np.abs(fa - fb).max() < 1e-12


def test_edge_lengths_follow_the_target():
    pattern = curved_pair()
    for target in (0.015, 0.03):
        garment, _ = mesh_pattern(pattern, edge_length=target)
        edges = garment.topology[0]
        lengths = np.linalg.norm(garment.pattern[edges[:, 0]] - garment.pattern[edges[:, 1]], axis=1)
        assert abs(np.median(lengths) / target - 1) < 0.15
        assert np.mean((lengths > 0.5 * target) & (lengths < 1.6 * target)) > 0.95
        # boundary segments are never longer than the target
        boundary = garment.topology[1][:, 1] < 0
        assert lengths[boundary].max() <= target * (1 + 1e-9)


def test_a_pocket_sewn_onto_a_face_puts_host_vertices_on_its_path():
    host = PatternPanel("front", "front", [line("b", (0, 0), (0.5, 0)), line("r", (0.5, 0), (0.5, 0.5)),
                                           line("t", (0.5, 0.5), (0, 0.5)), line("l", (0, 0.5), (0, 0))])
    sewn = cubic("sewn", (-0.06, 0.12), (-0.06, -0.04), (0.06, -0.04), (0.06, 0.12))
    pocket = PatternPanel("pocket", "pocket", [sewn, line("top", (0.06, 0.12), (-0.06, 0.12))])
    path = sewn.points_at_fractions(np.linspace(0, 1, 65)) + (0.25, 0.2)
    pattern = Pattern("p", (host, pocket), (PatternSeam(SeamSide("pocket", "sewn"), SeamSide("front", path=path)),))
    garment, info = mesh_pattern(pattern, edge_length=0.015)
    seam = garment.seams[0]
    boundary = np.zeros(garment.vertex_count, bool)
    edges, faces, _ = garment.topology
    boundary[edges[faces[:, 1] < 0].reshape(-1)] = True
    assert boundary[seam.side_a].all() and not boundary[seam.side_b].any()
    assert set(garment.vertex_panel[seam.side_b]) == {0}
    # the host's path vertices sit where the pocket's edge vertices map into the host frame
    a = garment.pattern[seam.side_a] - info.panel_offset["pocket"] + (0.25, 0.2)
    b = garment.pattern[seam.side_b] - info.panel_offset["front"]
    assert np.abs(a - b).max() < 2e-4  # the path is a 64-segment polyline of the curve
    # the path is a constrained segment chain: consecutive path vertices share a triangle edge
    pairs = {tuple(sorted(e)) for e in edges.tolist()}
    assert all(tuple(sorted((int(u), int(v)))) in pairs for u, v in zip(seam.side_b[:-1], seam.side_b[1:], strict=True))


def test_a_dart_does_not_sew_its_apex_to_itself():
    # a skirt panel with a V dart cut into its top: edges d1 (down to the apex) and d2 (back up)
    pts = [(0, 0), (0.4, 0), (0.4, 0.3), (0.22, 0.3), (0.2, 0.18), (0.18, 0.3), (0, 0.3)]
    names = ["hem", "r", "t1", "d1", "d2", "t2", "l"]
    p = PatternPanel("s", "skirt", [line(n, pts[i], pts[(i + 1) % len(pts)]) for i, n in enumerate(names)])
    seam = PatternSeam(SeamSide("s", "d1"), SeamSide("s", "d2", reverse=True), name="dart")
    garment, info = mesh_pattern(Pattern("dart", (p,), (seam,)), edge_length=0.02)
    s = garment.seams[0]
    apex = info.edge_vertices[("s", "d1")][-1]
    assert apex not in s.side_a and apex not in s.side_b
    assert len(s.side_a) == len(info.edge_vertices[("s", "d1")]) - 1
    assert info.seam_fractions[0][0] == 0.0 and info.seam_fractions[0][-1] < 1.0


def test_bad_edge_length_is_rejected():
    with pytest.raises(PatternError, match="edge length"):
        mesh_pattern(curved_pair(), edge_length=0.0)


def _strip(name, w, h):
    return PatternPanel(name, "skirt", [line("b", (0, 0), (w, 0)), line("r", (w, 0), (w, h)),
                                        line("t", (w, h), (0, h)), line("l", (0, h), (0, 0))])


def test_the_flat_layout_packs_panels_into_a_square_sheet_without_overlaps():
    # twelve 1.6 m ruffle strips and two bodice pieces: 20 m side by side, over the garment check's
    # 6 m (it raised "in centimetres?"); packed, a sheet about as long as it is wide
    panels = tuple(_strip(f"ruffle{i}", 1.6, 0.12) for i in range(12)) + (_strip("front", 0.5, 0.7),
                                                                          _strip("back", 0.5, 0.7))
    seams = (PatternSeam(SeamSide("front", "r"), SeamSide("back", "l", reverse=True)),)
    garment, info = mesh_pattern(Pattern("ruffles", panels, seams), edge_length=0.05)
    extent = np.ptp(garment.pattern, axis=0)
    assert np.hypot(*extent) < 3.5 and extent.max() < 2.0 * extent.min()
    boxes = []
    for p in panels:
        uv = garment.pattern[info.panel_vertices[p.name]]
        # the offset is a pure translation of the panel's own frame
        assert np.allclose(uv - info.panel_offset[p.name], info.local_pattern(garment, p.name))
        assert np.allclose(np.ptp(info.local_pattern(garment, p.name), axis=0), np.ptp(p.outline, axis=0))
        boxes.append((uv.min(0), uv.max(0)))
    for (i, (lo_a, hi_a)), (j, (lo_b, hi_b)) in itertools.combinations(enumerate(boxes), 2):
        # at least the layout gap between any two boxes, along u or along v
        assert (np.maximum(lo_b - hi_a, lo_a - hi_b) >= 0.05 - 1e-9).any(), (panels[i].name, panels[j].name)


def test_layout_offsets_of_one_panel_put_it_at_the_origin():
    assert np.allclose(layout_offsets([((-0.2, 0.1), (0.3, 0.5))])[0], (0.2, -0.1))
    assert layout_offsets([]) == []
