"""Untangling by intersection contour minimization: intersections removed, seams kept, the body
respected, and the contour length (computed here independently) shrinking."""

import numpy as np
import pytest
import trimesh
from tests.conftest import grid_panel, tube_garment

from bolt.drape import CollisionField
from bolt.drape.untangle import UntangleConfig, untangle
from bolt.metrics import mesh_intersections, self_intersections
from bolt.model import FABRICS, BoltInputError, Garment, Panel


def _panel(width, n, lift):
    """A horizontal grid (normal +Y) centred on the Y axis, raised by ``lift(x, z)``."""
    uv, tris, _ = grid_panel(width, width, n, n)
    x, z = uv[:, 0] - width / 2, -(uv[:, 1] - width / 2)
    return np.stack([x, lift(x, z), z], axis=1), uv, tris


def tent_through_sheet(peak=0.02) -> Garment:
    """A flat sheet at y = 0 and, under it, a smaller panel with a bump whose top pokes ``peak``
    through the sheet: one closed intersection contour."""
    sv, suv, st = _panel(0.24, 13, lambda x, z: 0 * x)
    tv, tuv, tt = _panel(0.12, 11, lambda x, z: -0.01 + (0.01 + peak) * np.exp(-(x * x + z * z) / 0.03 ** 2))
    fab = FABRICS["cotton-jersey"]
    return Garment(name="tent", vertices=np.concatenate([sv, tv]), pattern=np.concatenate([suv, tuv]),
                   triangles=np.concatenate([st, tt + len(sv)]),
                   triangle_panel=np.repeat([0, 1], [len(st), len(tt)]),
                   panels=(Panel("sheet", "body", fab), Panel("tent", "pocket", fab)))


def contour_length(v, f, pairs, w=None, g=None) -> float:
    """Total length of the intersection segments of ``pairs`` (triangle of (v, f), triangle of
    (w, g)), from a plain plane–triangle clip written for this test."""
    w, g = (v, f) if w is None else (w, g)

    def clip(p, q):  # the part of triangle p's plane line with q's plane: interval along the line
        n = np.cross(q[1] - q[0], q[2] - q[0])
        d = (p - q[0]) @ n
        pts = [p[i] + (p[j] - p[i]) * d[i] / (d[i] - d[j]) for i, j in ((0, 1), (1, 2), (2, 0))
               if (d[i] > 0) != (d[j] > 0)]
        return pts

    total = 0.0
    for a, b in pairs:
        pa, pb = v[f[a]], w[g[b]]
        ca, cb = clip(pa, pb), clip(pb, pa)
        if len(ca) != 2 or len(cb) != 2:
            continue
        axis = ca[1] - ca[0]
        if np.linalg.norm(axis) == 0.0:
            continue
        axis /= np.linalg.norm(axis)
        ta = sorted((ca[0] @ axis, ca[1] @ axis))
        tb = sorted((cb[0] @ axis, cb[1] @ axis))
        total += max(0.0, min(ta[1], tb[1]) - max(ta[0], tb[0]))
    return total


def test_a_bump_through_a_sheet_is_pulled_back_and_its_contour_shrinks():
    g = tent_through_sheet()
    pairs = self_intersections(g.vertices, g.triangles)
    assert len(pairs) > 10
    lengths = [contour_length(g.vertices, g.triangles, pairs)]
    x = g.vertices
    for _ in range(6):  # two iterations at a time: the contour is shorter after each
        r = untangle(g, x, config=UntangleConfig(max_iterations=2))
        x = r.positions
        lengths.append(contour_length(x, g.triangles, self_intersections(x, g.triangles)))
    assert all(b < a for a, b in zip(lengths, lengths[1:])), lengths
    r = untangle(g)
    assert r.pairs_before == len(pairs) and r.pairs_after == 0
    assert len(self_intersections(r.positions, g.triangles)) == 0
    moved = np.linalg.norm(r.positions - g.vertices, axis=1)
    assert moved.max() < 0.03  # local: the bump is 2 cm through, nothing travels much farther
    far = np.linalg.norm(g.vertices[:, [0, 2]], axis=1) > 0.09
    assert moved[far].max() == 0.0  # cloth away from the tangle does not move


def crossed_strips() -> Garment:
    """Two strips through each other like an X: one tilted along x, the other along z."""
    uv, t, _ = grid_panel(0.16, 0.04, 9, 3)
    a = np.stack([uv[:, 0] - 0.08, 0.15 * (uv[:, 0] - 0.08), uv[:, 1] - 0.02], axis=1)
    b = np.stack([uv[:, 1] - 0.02, -0.15 * (uv[:, 0] - 0.08), uv[:, 0] - 0.08], axis=1)
    fab = FABRICS["cotton-jersey"]
    return Garment(name="x", vertices=np.concatenate([a, b]), pattern=np.concatenate([uv, uv]),
                   triangles=np.concatenate([t, t + len(a)]), triangle_panel=np.repeat([0, 1], len(t)),
                   panels=(Panel("a", "body", fab), Panel("b", "body", fab)))


def test_strips_through_each_other_come_apart_as_their_contour_shrinks():
    """The contour crosses both strips from border to border: its length falls at every iteration."""
    g = crossed_strips()
    x = g.vertices
    pairs = self_intersections(x, g.triangles)
    lengths = [contour_length(x, g.triangles, pairs)]
    assert len(pairs) > 20 and lengths[0] > 0.05
    while len(pairs) and len(lengths) < 40:
        x = untangle(g, x, config=UntangleConfig(max_iterations=1)).positions
        pairs = self_intersections(x, g.triangles)
        lengths.append(contour_length(x, g.triangles, pairs))
    assert len(pairs) == 0 and lengths[-1] == 0.0
    assert all(b < a for a, b in zip(lengths, lengths[1:])), lengths


def test_once_untangled_the_last_moves_go_on_to_part_the_sheets():
    """UntangleConfig.separation: the moves that took the bump out of the sheet go on (while they
    make no new pair), so that the settling starts from a gap its contact sees.  On the CPU the
    positions once aliased the kernel's output, which made those moves zero: the sheet and the
    bump's top stopped 0.5 mm apart whatever the separation (4.5 mm with it now)."""
    g = tent_through_sheet()
    centre = np.linalg.norm(g.vertices[:, [0, 2]], axis=1) < 1e-9
    sheet, top = (np.flatnonzero(centre & (g.vertex_panel == k))[0] for k in (0, 1))
    gap = {}
    for separation in (0.0, 0.002):
        r = untangle(g, config=UntangleConfig(separation=separation))
        assert r.pairs_after == 0 and len(self_intersections(r.positions, g.triangles)) == 0
        gap[separation] = r.positions[sheet, 1] - r.positions[top, 1]
    assert 0.0 < gap[0.0] < 0.002 and gap[0.002] > gap[0.0] + 0.002, gap


def test_untangled_cloth_is_not_moved():
    """Identity: nothing intersects, nothing moves."""
    g = tent_through_sheet(peak=-0.005)
    assert len(self_intersections(g.vertices, g.triangles)) == 0
    r = untangle(g)
    assert r.iterations == 0 and r.pairs_before == 0
    np.testing.assert_array_equal(r.positions, g.vertices)


def test_a_fixed_mesh_does_not_move_and_the_cloth_leaves_it():
    """Against a lower layer (fixed): only the cloth moves, until it no longer crosses it."""
    g = tent_through_sheet()
    sheet = g.triangle_panel == 0
    fixed_v, fixed_f = g.vertices, g.triangles[sheet]
    first = g.triangles[~sheet].min()
    tent = Garment(name="tent", vertices=g.vertices[first:], pattern=g.pattern[first:],
                   triangles=g.triangles[~sheet] - first, triangle_panel=np.zeros((~sheet).sum(), int),
                   panels=(g.panels[1],))
    assert len(mesh_intersections(tent.vertices, tent.triangles, fixed_v, fixed_f)) > 10
    r = untangle(tent, fixed=[(fixed_v, fixed_f)])
    assert r.pairs_after == 0
    assert len(mesh_intersections(r.positions, tent.triangles, fixed_v, fixed_f)) == 0
    # the tent went back under the sheet: its top is below y = 0
    assert r.positions[np.unique(tent.triangles), 1].max() < 0.0


def test_seam_groups_move_as_one():
    """The strip of a tube along one seam pushed through the opposite wall (seam vertices of both
    panels in it): it comes back as one piece and the seam stays shut."""
    g = tube_garment(nu=17, nv=11)
    x = g.vertices.copy()
    dent = (x[:, 0] > 0.14) & (np.abs(x[:, 1] - 1.1) < 0.06)
    assert np.isin(np.flatnonzero(dent), g.seam_pairs).sum() >= 4
    x[dent, 0] = -0.165  # 1.5 cm through the far wall
    x[g.seam_pairs[:, 1]] = x[g.seam_pairs[:, 0]]
    assert len(self_intersections(x, g.triangles, vertex_group=g.seam_group_of)) > 20
    r = untangle(g, x)
    assert r.pairs_after == 0
    y = r.positions
    assert len(self_intersections(y, g.triangles, vertex_group=g.seam_group_of)) == 0
    np.testing.assert_array_equal(y[g.seam_pairs[:, 0]], y[g.seam_pairs[:, 1]])
    assert (y[dent, 0] > -0.165).all()  # the strip came back towards its side
    sides = np.abs(g.vertices[:, 0]) < 0.1
    np.testing.assert_array_equal(y[sides], x[sides])  # the tube's sides, away from both pockets, stay


def test_the_collider_is_respected():
    """A box just under the bump: the untangling may not push the bump into it, so the sheet gives
    way instead, and every moved vertex stays its clearance off the box."""
    g = tent_through_sheet()
    box = trimesh.creation.box(extents=(0.4, 0.2, 0.4))
    box.apply_translation((0, -0.1 - 0.011, 0))  # top face 1 mm under the tent's flat part
    field = CollisionField([(box.vertices, box.faces)])
    clearance = 0.0005
    r = untangle(g, collider=field, clearance=clearance)
    assert r.pairs_after == 0
    moved = np.linalg.norm(r.positions - g.vertices, axis=1) > 0
    d, _ = field.query(r.positions[moved])
    assert d.min() >= clearance - 1e-6


def test_bad_input_is_refused():
    g = tent_through_sheet()
    with pytest.raises(BoltInputError, match="step"):
        UntangleConfig(step=0.0)
    with pytest.raises(BoltInputError, match="rounds"):
        UntangleConfig(rounds=-1)
    with pytest.raises(BoltInputError, match="shape"):
        untangle(g, g.vertices[:-1])
    x = g.vertices.copy()
    x[3, 1] = np.nan
    with pytest.raises(BoltInputError, match="finite"):
        untangle(g, x)


def test_rounds_that_gain_nothing_stop_the_untangling():
    """The untangling's time bound: a sheet on the floor, cut right across by a fixed wall far
    larger than it, keeps its pairs through a round too short to carry a half of it off the
    wall; the next round would start where this one did, so the rounds stop after it (one round
    and the last untangling without settling) instead of running all of them."""
    from bolt.drape import ClothConfig, ClothSolver
    from bolt.drape.field import floor_slab
    from bolt.drape.untangle import untangle_and_settle

    v, uv, tris = _panel(0.2, 11, lambda x, z: 0 * x + 0.004)
    fab = FABRICS["cotton-jersey"]
    g = Garment(name="sheet", vertices=v + [0.003, 0.0, 0.0], pattern=uv, triangles=tris,
                triangle_panel=np.zeros(len(tris), int), panels=(Panel("p", "body", fab),))
    wall = (np.array([[0.0, -0.5, -0.5], [0.0, 0.5, -0.5], [0.0, 0.5, 0.5], [0.0, -0.5, 0.5]]),
            np.array([[0, 1, 2], [0, 2, 3]]))
    floor = CollisionField([floor_slab(np.array([[0.0, 0.0, 0.0], [0.1, 1.0, 0.1]]))])
    cloth = ClothConfig(max_steps=20)
    settled = ClothSolver(g, floor, cloth).run()
    config = UntangleConfig(max_iterations=10, rounds=3)
    _, rounds, x = untangle_and_settle(g, settled, floor, cloth, config, fixed=[wall])
    assert len(rounds) == 2 and rounds[-1]["settled"] is False, rounds
    assert rounds[0]["pairs_after_settling"] >= rounds[0]["pairs_before"] > 0
    assert len(mesh_intersections(x, g.triangles, *wall)) > 0  # honestly left, not hidden


@pytest.mark.parametrize("seed", [0, 2, 3])
def test_a_crumpled_sheet_comes_out_clean_by_libigl_corner_folds_included(seed):
    """Folds between triangles that share one corner are intersections too (libigl's count):
    untangling sees them and clears them, with libigl's exact predicates as the judge."""
    import igl.predicates

    uv, tris, _ = grid_panel(0.3, 0.3, 13, 13)
    v = np.stack([uv[:, 0], 0 * uv[:, 0], uv[:, 1]], 1) + np.random.default_rng(seed).normal(0, 0.02, (len(uv), 3))
    g = Garment(name="crumpled", vertices=v, pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                panels=(Panel("sheet", "body", FABRICS["cotton-jersey"]),))
    pairs = self_intersections(v, tris)
    corner = sum(len(set(tris[a]) & set(tris[b])) == 1 for a, b in pairs)
    assert corner > 30 and len(pairs) > 150
    r = untangle(g)
    assert r.pairs_before == len(pairs) and r.pairs_after == 0
    _, left, _ = igl.predicates.find_self_intersections(r.positions, tris.astype(np.int64))
    assert len(left) == 0


def test_a_rest_phase_that_would_tangle_the_cloth_is_not_kept(monkeypatch):
    """The rest phase ends a settling only where it leaves no more intersecting pairs than it
    found: a rest phase that (here, by stand-in) pokes the pocket's bump through the sheet is
    dropped, the settled positions are returned as they were, and the run says it is not at
    rest instead of claiming it."""
    import bolt.drape.untangle as untangle_module
    from bolt.drape import ClothConfig, SimulationResult
    from bolt.drape.field import floor_slab
    from bolt.drape.untangle import untangle_and_settle

    clear = tent_through_sheet(peak=-0.004)  # the bump's top 4 mm under the sheet
    crossed = tent_through_sheet(peak=0.02).vertices
    assert len(self_intersections(clear.vertices, clear.triangles)) == 0
    assert len(self_intersections(crossed, clear.triangles)) > 0
    floor = CollisionField([floor_slab(np.array([[0.0, -0.1, 0.0], [0.1, 1.0, 0.1]]))])
    settled = SimulationResult(positions=clear.vertices.copy(), steps=5, settled=True, seconds=0.0)
    monkeypatch.setattr(untangle_module, "come_to_rest", lambda *a, **k: SimulationResult(
        positions=crossed, steps=4, settled=True, seconds=0.0))
    run, rounds, x = untangle_and_settle(clear, settled, floor, ClothConfig(), UntangleConfig())
    assert rounds == [] and np.array_equal(x, clear.vertices)
    assert run.at_rest is False and run.rest_steps == 0 and run.steps == 5
