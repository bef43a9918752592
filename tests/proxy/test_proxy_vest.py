"""The semantic proxy (§6) on the library's high-visibility vest."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from bolt.io import read_garment
from bolt.model import BoltInputError
from bolt.proxy import make_proxy

VEST = Path(__file__).resolve().parents[2] / "src" / "bolt" / "data" / "demo-hi-vis-vest.bolt.json"


@pytest.fixture(scope="module")
def vest():
    return read_garment(VEST)


@pytest.fixture(scope="module")
def vest_proxy(vest):
    return make_proxy(vest)


def _closest_points(vertices, triangles, points):
    """Closest point of each point on a triangle mesh, brute force in numpy (a reference)."""
    import igl

    _, _, c = igl.point_mesh_squared_distance(points, vertices, triangles)
    return c


def test_proxy_has_no_decorative_panels_and_keeps_the_rest(vest, vest_proxy):
    px = vest_proxy
    assert any(p.is_decorative for p in vest.panels)
    assert not any(p.is_decorative for p in px.garment.panels)
    assert [p.name for p in px.garment.panels] == [p.name for p in vest.panels if not p.is_decorative]
    assert set(px.removed_panels) == {p.name for p in vest.panels if p.is_decorative}
    # vertices split exactly: kept + removed = all, removed ones are those of decorative panels
    assert len(px.kept) + len(px.removed) == vest.vertex_count
    deco = np.array([p.is_decorative for p in vest.panels])[vest.vertex_panel]
    assert np.array_equal(np.flatnonzero(deco), px.removed)
    np.testing.assert_array_equal(px.garment.vertices, vest.vertices[px.kept])
    np.testing.assert_array_equal(px.garment.pattern, vest.pattern[px.kept])
    # triangles of the proxy are the kept triangles, re-indexed
    kept_tris = vest.triangles[~np.array([p.is_decorative for p in vest.panels])[vest.triangle_panel]]
    np.testing.assert_array_equal(px.kept[px.garment.triangles], kept_tris)
    # seams: only those entirely inside the proxy survive, with the same vertex pairs
    inside = [s for s in vest.seams if not deco[s.side_a].any() and not deco[s.side_b].any()]
    assert len(px.garment.seams) == len(inside) and px.removed_seams == len(vest.seams) - len(inside)
    for a, b in zip(inside, px.garment.seams):
        np.testing.assert_array_equal(px.kept[b.side_a], a.side_a)


def test_offsets_are_to_the_closest_proxy_point(vest, vest_proxy):
    px = vest_proxy
    c = _closest_points(px.garment.vertices, px.garment.triangles, vest.vertices[px.removed])
    np.testing.assert_allclose(vest.vertices[px.removed] - px.offset, c, atol=1e-5)
    # the straps and pockets are sewn onto the vest: they sit within a few cm of its surface
    assert np.linalg.norm(px.offset, axis=1).max() < 0.03


def test_restore_is_exact_at_rest_and_under_translation(vest, vest_proxy):
    px = vest_proxy
    np.testing.assert_allclose(px.restore(px.garment.vertices), vest.vertices, atol=1e-6)
    shift = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(px.restore(px.garment.vertices + shift), vest.vertices + shift, atol=1e-6)


def test_restored_vertices_follow_a_deformed_proxy_at_their_offsets(vest, vest_proxy):
    """Stretch the proxy (a bigger body): each removed vertex lands at its bound point on the
    moved proxy plus the same world-space offset, so it keeps its distance to the surface."""
    px = vest_proxy
    centre = px.garment.vertices.mean(0)
    moved = centre + (px.garment.vertices - centre) * np.array([1.25, 1.05, 1.3])
    full = px.restore(moved)
    np.testing.assert_array_equal(full[px.kept], moved)
    t = px.garment.triangles[px.face]
    bound = np.einsum("rk,rkd->rd", px.bary, moved[t])
    np.testing.assert_allclose(full[px.removed], bound + px.offset, atol=1e-6)
    # the restored straps stay on the stretched vest: distance to its surface ≤ the offset
    c = _closest_points(moved, px.garment.triangles, full[px.removed])
    dist = np.linalg.norm(full[px.removed] - c, axis=1)
    assert np.all(dist <= np.linalg.norm(px.offset, axis=1) + 1e-6)
    # and a restored garment is a valid garment with the detailed topology
    g = px.restored(px.garment.with_vertices(moved))
    assert g.vertex_count == vest.vertex_count and len(g.panels) == len(vest.panels)


def test_garment_without_decorative_panels_is_its_own_proxy(tube):
    px = make_proxy(tube)
    assert px.is_identity and px.garment is tube
    np.testing.assert_array_equal(px.restore(tube.vertices + 1.0), tube.vertices + 1.0)


def test_all_decorative_garment_is_rejected(tube):
    straps = dataclasses.replace(tube, panels=tuple(dataclasses.replace(p, label="strap") for p in tube.panels))
    with pytest.raises(BoltInputError, match="every panel is decorative"):
        make_proxy(straps)


def test_decorative_piece_far_from_the_proxy_is_rejected(vest):
    """§6 assumes every removed vertex has a nearby part of the proxy: a strap 20 cm off is refused."""
    strap = next(i for i, p in enumerate(vest.panels) if p.label == "strap")
    v = vest.vertices.copy()
    v[vest.vertex_panel == strap] += np.array([0.0, 0.0, 0.2])
    with pytest.raises(BoltInputError, match="farther than"):
        make_proxy(vest.with_vertices(v))


def test_local_frame_offsets_turn_with_the_proxy(vest):
    """frame="local": a rigidly rotated proxy restores the decorative pieces rotated with it (world
    offsets would leave them beside or inside the turned panels); at rest both frames agree."""
    px = make_proxy(vest, frame="local")
    world = make_proxy(vest)
    np.testing.assert_allclose(px.restore(px.garment.vertices), vest.vertices, atol=1e-5)
    np.testing.assert_array_equal(px.face, world.face)
    # the frame is orthonormal: offsets keep their length
    np.testing.assert_allclose(np.linalg.norm(px.offset, axis=1), np.linalg.norm(world.offset, axis=1), atol=1e-6)
    a = np.pi / 2
    rot = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    moved = px.restore(px.garment.vertices @ rot.T + 0.1)
    np.testing.assert_allclose(moved, vest.vertices @ rot.T + 0.1, atol=1e-5)
    # the world-space proxy does not (the paper's assumption of small rotations)
    assert np.abs(world.restore(px.garment.vertices @ rot.T + 0.1) - (vest.vertices @ rot.T + 0.1)).max() > 1e-3


def test_unknown_proxy_frame_is_rejected(vest):
    with pytest.raises(BoltInputError, match="unknown proxy frame"):
        make_proxy(vest, frame="tangent")
