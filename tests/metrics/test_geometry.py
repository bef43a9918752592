"""Penetration and intersections on Warp, checked against libigl's exact predicates."""

import igl
import igl.predicates
import numpy as np
import pytest
import trimesh
from tests.conftest import tube_garment

from bolt.metrics import body_penetration, mesh_intersections, self_intersections


def igl_pairs(found, *, coplanar_ok=False):
    """libigl's intersecting pairs, sorted; coplanar pairs (which Bolt does not report) dropped."""
    _, pairs, coplanar = found
    assert coplanar_ok or not coplanar.any()
    pairs = np.asarray(pairs).reshape(-1, 2)[~np.asarray(coplanar, bool).reshape(-1)]
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def soup(rng, n, size):
    v = rng.random((3 * n, 3)) * size + np.repeat(rng.random((n, 3)), 3, axis=0)
    return v, np.arange(3 * n).reshape(-1, 3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_self_intersections_match_libigl_on_random_triangles(seed):
    rng = np.random.default_rng(seed)
    v, f = soup(rng, 250, 0.5)
    ours = self_intersections(v, f)
    ref = np.sort(igl_pairs(igl.predicates.find_self_intersections(v, f)), axis=1)
    ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
    assert len(ours) > 50
    assert np.array_equal(ours, ref)


@pytest.mark.parametrize("seed", [3, 4])
def test_mesh_intersections_match_libigl_on_random_triangles(seed):
    rng = np.random.default_rng(seed)
    va, fa = soup(rng, 200, 0.4)
    vb, fb = soup(rng, 150, 0.4)
    ours = mesh_intersections(va, fa, vb, fb)
    ref = igl_pairs(igl.predicates.find_intersections(va, fa, vb, fb))
    assert len(ours) > 20
    assert np.array_equal(ours, ref)


def test_constructed_crossing_touching_and_separate_pairs():
    a = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    crossing = np.array([[0.2, 0.2, -0.5], [0.2, 0.2, 0.5], [0.6, 0.6, 0.5]])
    above = a + [0, 0, 0.01]
    f = np.array([[0, 1, 2]])
    assert len(mesh_intersections(a, f, crossing, f)) == 1
    assert len(mesh_intersections(a, f, above, f)) == 0
    # within one mesh, two triangles that share a vertex touch there: that is no intersection ...
    fan = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 1.0], [0.3, 0.3, 0.5]])
    assert len(self_intersections(fan, np.array([[0, 1, 2], [0, 3, 4]]))) == 0
    # ... but the edge opposite it passing through the other triangle is
    fan[4, 2] = -1.0
    assert self_intersections(fan, np.array([[0, 1, 2], [0, 3, 4]])).tolist() == [[0, 1]]
    # and triangles sharing an edge do not intersect (unless coplanar, which is not reported)
    assert len(self_intersections(fan, np.array([[0, 1, 3], [0, 1, 4]]))) == 0
    # ... but two disjoint-index triangles that pierce each other are
    v = np.vstack([a, crossing])
    assert self_intersections(v, np.array([[0, 1, 2], [3, 4, 5]])).tolist() == [[0, 1]]


def grid_sheet(n):
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    a = (np.arange(n - 1)[None, :] + n * np.arange(n - 1)[:, None]).ravel()
    faces = np.concatenate([np.stack([a, a + 1, a + n + 1], 1), np.stack([a, a + n + 1, a + n], 1)])
    return np.stack([u.ravel(), v.ravel(), np.zeros(n * n)], 1), faces


@pytest.mark.parametrize("seed", [0, 1])
def test_self_intersections_of_a_crumpled_sheet_match_libigl(seed):
    """Neighbouring triangles (a shared vertex or edge) are tested the way libigl tests them."""
    v, f = grid_sheet(12)
    v = v + np.random.default_rng(seed).normal(0, 0.06, v.shape)
    ours = self_intersections(v, f)
    ref = np.sort(igl_pairs(igl.predicates.find_self_intersections(v, f)), axis=1)
    assert len(ours) > 50
    assert np.array_equal(ours, ref[np.lexsort((ref[:, 1], ref[:, 0]))])


@pytest.mark.parametrize("seed", [5, 6])
def test_an_incremental_query_finds_what_a_whole_one_finds(seed):
    """A crumpled sheet whose vertices move a few at a time (as the untangling moves them): the
    refit BVH queried for the moved triangles only, the pairs of the others kept, gives exactly
    the pairs of a whole query from a new tree, against libigl too, with itself and with a fixed
    mesh; a whole move of every vertex as well."""
    from bolt.metrics.geometry import StaticMesh

    rng = np.random.default_rng(seed)
    v, f = grid_sheet(12)
    v = v + rng.normal(0, 0.06, v.shape)
    other, of = grid_sheet(8)
    fixed = StaticMesh(other + rng.normal(0, 0.05, other.shape) + [0.0, 0.0, 0.1], of)
    mine = StaticMesh(v, f)
    own, cross = mine.self_intersections(), fixed.intersections(v, f)
    for k in (3, 12, 40, len(v)):
        moved = np.zeros(len(v), bool)
        moved[rng.choice(len(v), k, replace=False)] = True
        v = v.copy()
        v[moved] += rng.normal(0, 0.03, (k, 3))
        own = mine.refit(v).self_intersections(previous=own, moved=moved)
        cross = fixed.intersections(v, f, previous=cross, moved=moved)
        assert np.array_equal(own, self_intersections(v, f))
        assert np.array_equal(cross, mesh_intersections(v, f, fixed.vertices, fixed.faces))
        ref = np.sort(igl_pairs(igl.predicates.find_self_intersections(v, f)), axis=1)
        assert np.array_equal(own, ref[np.lexsort((ref[:, 1], ref[:, 0]))])
    assert len(own) > 50 and len(cross) > 5


def test_triangles_joined_by_a_seam_count_as_the_welded_mesh():
    tube = tube_garment()
    group = tube.seam_group_of
    assert len(self_intersections(tube.vertices, tube.triangles, vertex_group=group)) == 0
    # fold the back panel forward and shift it sideways so that it cuts through the front one,
    # the sewn vertices kept together
    squashed = tube.vertices.copy()
    back = tube.vertex_panel == 1
    squashed[back, 2] *= -0.7
    squashed[back, 0] += 0.06
    _, node = np.unique(group, return_inverse=True)
    welded = np.zeros((node.max() + 1, 3))
    np.add.at(welded, node, squashed)
    welded /= np.bincount(node)[:, None]
    hits = self_intersections(welded[node], tube.triangles, vertex_group=group)
    assert len(hits) > 0
    # libigl does not know the seams: it gets the mesh with every seam group welded to one vertex
    ref = np.sort(igl_pairs(igl.predicates.find_self_intersections(welded, node[tube.triangles])), axis=1)
    assert np.array_equal(hits, ref[np.lexsort((ref[:, 1], ref[:, 0]))])


def test_penetration_matches_the_winding_number_oracle():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.7, 0.7, (3000, 3))
    pen = body_penetration(sphere.vertices, sphere.faces, pts)
    w = igl.winding_number(np.asarray(sphere.vertices, float), np.asarray(sphere.faces), pts)
    assert np.array_equal(pen.inside, w > 0.5)
    assert pen.count == int((w > 0.5).sum())
    assert pen.percent == pytest.approx(100 * pen.count / 3000)
    distance = np.abs(igl.signed_distance(pts, np.asarray(sphere.vertices, float), np.asarray(sphere.faces))[0])
    assert pen.max_depth == pytest.approx(distance[pen.inside].max(), rel=1e-5)
    assert np.allclose(pen.depth[pen.inside], distance[pen.inside], atol=1e-6)


def test_no_penetration_for_a_shell_outside_the_torso_and_limbs(female_body):
    b = female_body
    # Anny's head holds eyes and a mouth inside its surface and the toes touch, so offset
    # shells of those parts are legitimately inside: test on the torso, arms and legs.
    dominant = b.skin_joints[np.arange(b.vertex_count), np.argmax(b.skin_weights, axis=1)]
    names = np.array(b.skeleton.joint_names)[dominant]
    keep = np.array([n.startswith(("spine", "pelvis", "upperleg", "lowerleg", "upperarm", "lowerarm", "clavicle",
                                   "shoulder", "root")) for n in names])
    assert keep.sum() > 3000
    shell = (b.vertices + 0.01 * b.vertex_normals)[keep]
    pen = body_penetration(b.vertices, b.faces, shell)
    # a few shell points of the armpit fold enter the torso: the oracle must agree on which
    oracle = igl.winding_number(b.vertices, b.faces, shell) > 0.5
    assert np.array_equal(pen.inside, oracle)
    assert pen.percent < 0.1 and pen.max_depth < 0.001
    inner = (b.vertices - 0.003 * b.vertex_normals)[keep]
    pen = body_penetration(b.vertices, b.faces, inner)
    assert pen.percent > 99
    assert 0.002 < pen.max_depth < 0.0031


def test_a_wavy_shell_crossing_the_body_matches_libigl_pair_for_pair(obese_body):
    """Near-coplanar configurations (a shell vertex right over its body vertex) included."""
    b = obese_body
    rng = np.random.default_rng(0)
    offset = 0.003 + 0.006 * np.sin(b.vertices[:, 1] * 40.0)[:, None] + rng.normal(0, 0.0005, b.vertices.shape)
    shell = b.vertices + offset * b.vertex_normals
    ours = mesh_intersections(shell, b.faces, b.vertices, b.faces)
    ref = igl_pairs(igl.predicates.find_intersections(shell, b.faces, b.vertices, b.faces))
    assert len(ours) > 1000
    assert np.array_equal(ours, ref)
    # within the body, folds between triangles that share a vertex count too, as in libigl
    mine = set(map(tuple, self_intersections(b.vertices, b.faces)))
    _, pairs, coplanar = igl.predicates.find_self_intersections(b.vertices, b.faces)
    theirs = {tuple(sorted(p)) for p, c in zip(pairs, coplanar.ravel()) if not c}
    assert mine == theirs


def test_a_garment_with_open_seams_skips_every_pair_that_shares_a_seam_group():
    """Placed but not sewn, a seam group's vertices are apart: a pair meeting there is two ends
    the sewing will join, so ``sewn=False`` leaves it out, and only it."""
    v, f = grid_sheet(12)
    v = v + np.random.default_rng(0).normal(0, 0.06, v.shape)
    welded = self_intersections(v, f)
    open_ = self_intersections(v, f, sewn=False)
    assert len(open_) > 50
    assert sorted(map(tuple, open_)) == [tuple(p) for p in welded if not set(f[p[0]]) & set(f[p[1]])]
    assert len(open_) < len(welded)
