"""Garment validation and derived data."""

import dataclasses

import numpy as np
import pytest
from tests.conftest import box_corner_garment

from bolt.model import FABRICS, Fabric, Panel, PatternError, Seam, SeamError, UnitsError


def replace(g, **kw):
    return dataclasses.replace(g, **kw)


def test_tube_is_valid_and_its_seams_coincide(tube):
    assert tube.vertex_count == 2 * 13 * 9
    assert len(tube.seams) == 2
    pairs = tube.seam_pairs
    assert np.abs(tube.vertices[pairs[:, 0]] - tube.vertices[pairs[:, 1]]).max() < 1e-12
    assert np.abs(tube.seam_offsets).max() < 1e-12


def test_seam_groups_join_vertices_of_several_seams():
    g = box_corner_garment()
    sizes = sorted(len(s) for s in g.seam_groups)
    # the box corner vertex of each panel sits in two seams: one group of three
    assert sizes.count(3) == 1
    assert all(s == 2 for s in sizes if s != 3)
    corner = next(s for s in g.seam_groups if len(s) == 3)
    assert np.abs(g.vertices[corner]).max() < 1e-12


def test_boundary_loops_are_the_panel_outlines(tube):
    loops = tube.boundary_loops
    assert len(loops) == 2  # each panel is a rectangle: one closed loop each
    assert sorted(len(l) for l in loops) == [2 * (13 + 9) - 4] * 2


def test_edge_adjacency_pairs_interior_edges(tube):
    edges, faces = tube.edge_adjacency
    interior = faces[:, 1] >= 0
    # a 12 x 8 quad grid split in triangles: 12*9 + 13*8 + 96 = 308 edges, 40 on the outline
    assert len(edges) == 2 * 308
    assert interior.sum() == 2 * (308 - 40)
    assert len(edges) == len(np.unique(edges, axis=0))
    # Euler: V - E + F = 1 per disk-like panel
    assert tube.vertex_count - len(edges) + len(tube.triangles) == 2


def test_rest_frames_recover_the_identity_on_the_flat_pattern(tube):
    flat = np.column_stack([tube.pattern, np.zeros(tube.vertex_count)])
    dm_inv, area = tube.rest_frames
    t = tube.triangles
    ds = np.stack([flat[t[:, 1]] - flat[t[:, 0]], flat[t[:, 2]] - flat[t[:, 0]]], axis=2)
    f = ds @ dm_inv
    assert np.allclose(f, np.array([[1, 0], [0, 1], [0, 0]]), atol=1e-12)
    assert area.sum() == pytest.approx(2 * np.pi * 0.15 * 0.4)


def test_rest_frames_follow_the_grain_angle(tube):
    fab = FABRICS["cotton-jersey"]
    g = replace(tube, panels=(Panel("front", "front", fab, grain_angle=np.pi / 2), tube.panels[1]))
    dm_inv, _ = g.rest_frames
    flat = np.column_stack([g.pattern, np.zeros(g.vertex_count)])
    t = g.triangles[g.triangle_panel == 0]
    ds = np.stack([flat[t[:, 1]] - flat[t[:, 0]], flat[t[:, 2]] - flat[t[:, 0]]], axis=2)
    f = ds @ dm_inv[g.triangle_panel == 0]
    # warp along +v: the first column of F is the pattern's v axis
    assert np.allclose(f[:, :, 0], [0, 1, 0], atol=1e-12)
    assert np.allclose(f[:, :, 1], [-1, 0, 0], atol=1e-12)


def test_seam_offsets_of_a_panel_sewn_on_at_a_distance(tube):
    lifted = tube.vertices.copy()
    back = tube.vertex_panel == 1
    lifted[back] *= [1.0, 1.0, 1.0]
    lifted[back, 2] += 0.01  # move the back panel 1 cm forward
    g = tube.with_vertices(lifted)
    sewn = g.seam_pairs
    off = g.seam_offsets
    assert np.allclose(np.abs(off[sewn[:, 0], 2]), 0.005)


def test_garment_without_pattern_is_rejected(tube):
    with pytest.raises(PatternError, match="no pattern coordinates"):
        replace(tube, pattern=None)


def test_seam_on_an_interior_vertex_is_rejected(tube):
    s = tube.seams[0]
    interior = 13 * 4 + 6  # grid vertex (6, 4) is inside the panel
    a = s.side_a.copy()
    a[3] = interior
    with pytest.raises(SeamError, match="inside its panel"):
        replace(tube, seams=(Seam(a, s.side_b, name="bad"), tube.seams[1]))


def test_seam_sides_with_different_vertex_counts_are_rejected(tube):
    s = tube.seams[0]
    with pytest.raises(SeamError, match="side a has 9 vertices and side b 8"):
        Seam(s.side_a, s.side_b[:-1])


def test_seam_sides_of_different_lengths_are_rejected_unless_gathered(tube):
    pattern = tube.pattern.copy()
    back = tube.vertex_panel == 1
    pattern[back, 1] *= 1.2  # the back panel is 20 % taller
    with pytest.raises(SeamError, match="gathering"):
        replace(tube, pattern=pattern)
    # side-1 sews front (a) to back (b); side-2 sews back (a) to front (b)
    ratios = (1 / 1.2, 1.2)
    gathered = tuple(Seam(s.side_a, s.side_b, gathering=r) for s, r in zip(tube.seams, ratios))
    replace(tube, pattern=pattern, seams=gathered)  # accepted


def test_seam_over_two_panels_is_rejected(tube):
    s = tube.seams[0]
    a = s.side_a.copy()
    a[0] = s.side_b[0]
    with pytest.raises(SeamError):
        replace(tube, seams=(Seam(a, s.side_b),))


def test_vertex_shared_by_two_panels_is_rejected(tube):
    t = tube.triangles.copy()
    t[-1, 0] = 0  # a back triangle uses a front vertex
    with pytest.raises(PatternError, match="used by panels"):
        replace(tube, triangles=t)


def test_unused_vertex_is_rejected(tube):
    v = np.vstack([tube.vertices, [[0, 1, 0]]])
    uv = np.vstack([tube.pattern, [[0, 0]]])
    with pytest.raises(PatternError, match="not used by any triangle"):
        replace(tube, vertices=v, pattern=uv)


def test_garment_in_centimetres_is_rejected(tube):
    with pytest.raises(UnitsError, match="centimetres"):
        replace(tube, vertices=tube.vertices * 100, pattern=tube.pattern * 100)


def test_empty_panel_and_unknown_label_are_rejected(tube):
    fab = FABRICS["denim"]
    with pytest.raises(PatternError, match="no triangles"):
        replace(tube, panels=tube.panels + (Panel("extra", "pocket", fab),))
    with pytest.raises(PatternError, match="unknown semantic label"):
        Panel("x", "torso-thing", fab)


def test_fabric_with_negative_stiffness_is_rejected():
    with pytest.raises(ValueError, match="stretch_warp"):
        Fabric("bad", -1.0, 1, 1, 1, 1, 1, 0.1, 0.001)


def test_with_vertices_keeps_topology_and_revalidates(tube):
    moved = tube.with_vertices(tube.vertices + 1.0)
    assert np.array_equal(moved.triangles, tube.triangles)
    bad = tube.vertices.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError):
        tube.with_vertices(bad)


def test_a_piece_may_be_sewn_onto_the_inside_of_a_panel(tube):
    """Side b of a seam may run through a panel's interior (a pocket sewn on a front)."""
    s = tube.seams[0]
    n = 13 * 9
    column = n + 13 * np.arange(9) + 6  # the back panel's middle column, same length as side a
    g = replace(tube, seams=(Seam(s.side_a, column, name="sewn-on"), tube.seams[1]))
    assert (g.seam_group_of[column] == np.minimum(column, s.side_a)).all()
    with pytest.raises(SeamError, match="inside its panel"):  # but side a is an outline
        replace(tube, seams=(Seam(column, s.side_a, name="reversed"),))


def test_a_folded_panel_is_refused_and_a_mirrored_one_is_not(tube):
    from bolt.model import FoldedPatternError

    uv = tube.pattern.copy()
    du, dv = uv[1, 0] - uv[0, 0], uv[13, 1] - uv[0, 1]
    uv[13 * 4 + 6] += (1.5 * du, 0.3 * dv)  # an interior vertex pushed over its neighbours
    with pytest.raises(FoldedPatternError, match="2 of 192 triangles") as err:
        tube.with_pattern(uv)
    assert err.value.element == "panel 'front' triangle 85 [45, 59, 58]"
    mirrored = tube.pattern.copy()
    mirrored[: 13 * 9, 0] *= -1.0  # the whole front panel turns clockwise: a mirrored panel
    assert tube.with_pattern(mirrored).panels == tube.panels
