"""The panel-based cloth solver (§5.2): derivatives, physical facts, seams, contact."""

import dataclasses

import numpy as np
import pytest
import trimesh
import warp as wp
from tests.conftest import box_corner_garment, grid_panel, tube_garment

from bolt.drape import ClothConfig, ClothSolver, CollisionField, simulate
from bolt.drape.sewing import SewConfig, seam_pair_gaps, sew
from bolt.metrics import self_intersections
from bolt.model import FABRICS, BoltInputError, Fabric, Garment, Panel, Seam

FAST = ClothConfig(max_steps=120)


def sheet(width, height, nu, nv, y=0.0, fabric="cotton-jersey", grain=0.0, center=True) -> Garment:
    """A flat panel in the horizontal plane y (pattern u → +X, v → −Z so the normal is +Y)."""
    uv, tris, _ = grid_panel(width, height, nu, nv)
    x0 = width / 2 if center else 0.0
    z0 = height / 2 if center else 0.0
    verts = np.stack([uv[:, 0] - x0, np.full(len(uv), y), -(uv[:, 1] - z0)], axis=1)
    fab = FABRICS[fabric] if isinstance(fabric, str) else fabric
    return Garment(name="sheet", vertices=verts, pattern=uv, triangles=tris,
                   triangle_panel=np.zeros(len(tris), int), panels=(Panel("p", "body", fab, grain),))


def test_gradient_matches_the_energy():
    """The assembled gradient is the derivative of the energy (stretch, bending, seam bending)."""
    g = tube_garment(nu=9, nv=6)
    rng = np.random.default_rng(3)
    x = g.vertices * [1.05, 0.95, 1.02] + rng.normal(0, 0.004, g.vertices.shape)
    x[g.seam_pairs[:, 1]] = x[g.seam_pairs[:, 0]]  # seam groups coincide
    g = g.with_vertices(x)
    s = ClothSolver(g, None, ClothConfig(self_collision=False, seam_bend_scale=50.0))
    assert s.seam_hinge_count > 0
    grad_nodes = s.gradient(x)
    node_of = s._cl.node_of.numpy()
    for _trial in range(3):
        d = rng.normal(size=(s.node_count, 3))
        h = 2e-4
        e_plus = s.energy(x + h * d[node_of])
        e_minus = s.energy(x - h * d[node_of])
        numeric = (e_plus - e_minus) / (2 * h)
        analytic = float(np.sum(grad_nodes * d))
        assert numeric == pytest.approx(analytic, rel=2e-2, abs=1e-6)


def test_flat_pattern_at_rest_has_zero_elastic_force():
    g = sheet(0.3, 0.2, 7, 5)
    s = ClothSolver(g, None, ClothConfig(gravity=(0, 0, 0)))
    assert np.abs(s.gradient(g.vertices)).max() < 1e-4  # float32 round-off of stretches of ~1e-7
    r = s.run(max_steps=5)
    assert np.abs(r.positions - g.vertices).max() < 1e-6


def test_square_cloth_settles_on_a_sphere_with_no_vertex_inside():
    g = sheet(0.6, 0.6, 25, 25, y=0.32)
    ball = trimesh.creation.icosphere(4, radius=0.25)
    field = CollisionField([(ball.vertices, ball.faces)])
    r = simulate(g, field, FAST)
    assert r.settled and r.steps < FAST.max_steps
    assert np.isfinite(r.positions).all()
    d, _ = field.query(r.positions)
    assert d.min() > 0.0  # outside the sphere and its ε_sdf offset
    assert r.positions[:, 1].min() < 0.1  # it draped down, not stuck on top
    top = np.argmin(np.linalg.norm(g.vertices[:, [0, 2]], axis=1))
    assert 0.25 < r.positions[top, 1] < 0.26  # the centre rests on the pole
    assert len(self_intersections(r.positions, g.triangles)) == 0


def test_strip_sags_less_along_the_stiff_warp():
    """A cantilever strip whose length runs along the warp (10× stiffer in bending) sags less
    than the same strip cut along the weft."""
    fab = Fabric("aniso", 5000.0, 5000.0, 300.0, 1e-3, 1e-4, 5e-5, 0.2, 0.0005, 0.3)
    tips = {}
    for name, grain in (("warp", 0.0), ("weft", np.pi / 2)):
        g = sheet(0.1, 0.02, 21, 5, y=0.0, fabric=fab, grain=grain, center=False)
        clamp = np.flatnonzero(g.vertices[:, 0] < 0.008)
        r = simulate(g, None, ClothConfig(self_collision=False, max_steps=150, min_steps=80), pinned=clamp)
        assert r.settled
        tips[name] = -r.positions[g.vertices[:, 0] > 0.099, 1].mean()
    # q L³ / B = 2 along the warp (a moderate sag), 20 along the weft (it hangs)
    assert 0.003 < tips["warp"] < 0.5 * tips["weft"], tips


def test_tube_with_one_seam_closes_around_a_cylinder():
    """One panel wrapped round a horizontal bar with its seam open is sewn shut (gap ≤ 1 mm) and
    rests on the bar with no vertex inside."""
    g, field = _open_tube_round_a_cylinder(along="x", radius=0.07, length=0.2, n_u=30, ease=0.006, off=0.02,
                                           centre=0.5, label="sleeve")
    out = sew(g, field, SewConfig(cloth=FAST))
    assert out.gap_before_snap_m <= 1e-3, out.summary()
    x = out.garment.vertices
    assert seam_pair_gaps(g, x).max() <= 1e-3
    assert np.isfinite(x).all()
    assert field.query(x)[0].min() > 0.0
    assert out.settling.settled
    assert len(self_intersections(x, g.triangles, vertex_group=g.seam_group_of)) == 0


def test_cloth_folding_onto_itself_does_not_intersect():
    """A strip lying on the floor with its far half folded up over it (a U lying on its side)
    falls onto itself: cloth-cloth contacts happen and no triangle pair intersects at the end."""
    fab = FABRICS["cotton-jersey"]
    L, r = 0.5, 0.025
    uv, tris, _ = grid_panel(0.1, L + np.pi * r, 6, 40)
    s = uv[:, 1]
    half = L / 2
    x = np.where(s < half, s, np.where(s < half + np.pi * r, half + r * np.sin((s - half) / r), L + np.pi * r - s))
    y = np.where(s < half, 0.004, np.where(s < half + np.pi * r, 0.004 + r - r * np.cos((s - half) / r), 0.004 + 2 * r))
    verts = np.stack([x - half / 2, y, uv[:, 0] - 0.05], axis=1)
    g = Garment(name="strip", vertices=verts, pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                panels=(Panel("p", "body", fab),))
    assert len(self_intersections(verts, tris)) == 0
    floor = trimesh.creation.box(extents=[2, 0.2, 2])
    floor.apply_translation([0, -0.1, 0])
    field = CollisionField([(floor.vertices, floor.faces)])
    r_ = simulate(g, field, dataclasses.replace(FAST, max_steps=200))
    assert max(r_.self_contacts) > 0
    far = s > L + np.pi * r - 0.1
    assert r_.positions[far, 1].max() < 0.012  # the upper half came down onto the lower one
    assert len(self_intersections(r_.positions, g.triangles)) == 0
    assert field.query(r_.positions)[0].min() > 0.0


def test_seam_groups_move_as_one_and_keep_their_offsets():
    g = box_corner_garment()
    x = g.vertices.copy()
    # sew panel C on at a 5 mm offset along -Y from the others' shared edge
    s = ClothSolver(g, None, ClothConfig(self_collision=False, max_steps=10))
    r = s.run()
    after = g.with_vertices(r.positions)
    assert np.abs(after.seam_offsets - g.seam_offsets).max() < 1e-6
    assert not np.allclose(r.positions, x)  # it fell


def test_bad_config_is_refused():
    with pytest.raises(BoltInputError, match="damping"):
        ClothConfig(damping=1.0)
    with pytest.raises(BoltInputError, match="linear_solver"):
        ClothConfig(linear_solver="magic")
    with pytest.raises(BoltInputError, match="rest_curvature"):
        ClothConfig(rest_curvature="wavy")
    with pytest.raises(BoltInputError, match="cg_parts"):
        ClothConfig(cg_parts=-1)
    with pytest.raises(BoltInputError, match="cg_check_every"):
        ClothConfig(cg_check_every=2.5)
    with pytest.raises(BoltInputError, match="rest_steps"):
        ClothConfig(rest_steps=-1)


@pytest.mark.parametrize("parts, check", [(0, 0), (7, 5)])
def test_cg_agrees_with_the_direct_solve(parts, check):
    g = sheet(0.3, 0.3, 11, 11, y=0.3)
    a = ClothSolver(g, None, ClothConfig(linear_solver="cg", cg_tolerance=1e-6, self_collision=False,
                                         cg_parts=parts, cg_check_every=check))
    b = ClothSolver(g, None, ClothConfig(linear_solver="lu", self_collision=False))
    for _ in range(3):
        a.step()
        b.step()
    assert np.abs(a.positions() - b.positions()).max() < 1e-5


DEVICES = ["cpu"] + (["cuda:0"] if wp.get_cuda_device_count() else [])


@pytest.mark.parametrize("device", DEVICES)
def test_repeat_runs_give_the_same_bits_however_often_cg_checks_convergence(device):
    """The CG sums every dot product in a fixed order and keeps its scalars on the device: two
    drapes with equal settings are byte-identical, and reading the "converged" flag every
    iteration or every 5th changes nothing (the iterations past convergence are no-ops)."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.12)
    field = CollisionField([(np.asarray(sphere.vertices), np.asarray(sphere.faces))], device=device)
    g = sheet(0.4, 0.4, 13, 13, y=0.16)
    runs = []
    for check in (1, 1, 5):
        cfg = ClothConfig(max_steps=25, cg_parts=7, cg_check_every=check)
        runs.append(ClothSolver(g, field, cfg, device=device).run().positions)
    assert runs[0].tobytes() == runs[1].tobytes() == runs[2].tobytes()
    assert np.abs(runs[0] - g.vertices).max() > 0.01  # it did drape


def test_attachment_offsets_follow_the_host_as_it_turns():
    """A piece sewn 4 mm above a host sheet: when the sheet turns by 90°, the offsets turn with its
    normal (a fixed world offset would now lie in the host's plane, beside it)."""
    from bolt.drape.sewing import HostFrameOffsets

    host = sheet(0.2, 0.2, 6, 6)
    pairs = np.array([[0, 14], [1, 15]])  # stand-ins: any (a, b) with b inside the host
    g = dataclasses.replace(host, seams=(Seam(pairs[:, 0], pairs[:, 1]),))
    off = np.zeros((2, 3))
    off[:] = [0.0, 0.004, 0.0]  # along the host's +Y normal
    follow = HostFrameOffsets(g, g.vertices, off)
    np.testing.assert_allclose(follow(g.vertices), off, atol=1e-9)
    a = np.pi / 2
    rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    turned = follow(g.vertices @ rot.T)
    np.testing.assert_allclose(turned, off @ rot.T, atol=1e-9)
    # plain seams (zero offset) stay zero
    zero = HostFrameOffsets(g, g.vertices, np.zeros((2, 3)))
    assert not zero(g.vertices @ rot.T).any()


def _crossed_strips(drop: float = 0.012):
    """Two one-quad strips (two triangles each) in one garment, crossing like an X: the lower along
    X, pinned; the upper along Z, ``drop`` above it.  No vertex of either lies over the other's
    faces, so only their edges can meet."""
    w, half = 0.02, 0.06
    lower = np.array([[-half, 0.0, 0.0], [half, 0.0, 0.0], [half, 0.0, w], [-half, 0.0, w]])
    lower[:, 2] -= w / 2
    upper = np.array([[0.0, drop, -half], [0.0, drop, half], [w, drop, half], [w, drop, -half]])
    upper[:, 0] -= w / 2
    verts = np.concatenate([lower, upper])
    uv = np.array([[0, 0], [2 * half, 0], [2 * half, w], [0, w]], float)
    pattern = np.concatenate([uv, uv + [0.0, 0.1]])
    tris = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]])
    fab = FABRICS["denim"]
    return Garment(name="strips", vertices=verts, pattern=pattern, triangles=tris,
                   triangle_panel=np.array([0, 0, 1, 1]),
                   panels=(Panel("lower", "body", fab), Panel("upper", "body", fab)))


@pytest.mark.parametrize("mode", ["boundary", "all"])
def test_edges_crossing_without_a_vertex_over_a_face_stay_apart(mode):
    """Edge–edge contact: the upper strip falls onto the lower one and rests on it, its edges on
    the lower's edges; with point–triangle contact alone it falls through (the test can fail)."""
    g = _crossed_strips()
    cfg = ClothConfig(max_steps=40, min_steps=40, edge_contact=mode)
    s = ClothSolver(g, None, cfg, pinned=np.arange(4))
    s.run()
    x = s.positions()
    assert len(self_intersections(x, g.triangles)) == 0
    assert x[4:, 1].mean() > 0.0 and s.edge_contacts > 0
    off = ClothSolver(g, None, dataclasses.replace(cfg, edge_contact="off"), pinned=np.arange(4))
    off.run()
    assert off.positions()[4:, 1].mean() < -0.01  # fell through


def test_unknown_edge_contact_mode_is_rejected():
    with pytest.raises(BoltInputError, match="edge_contact"):
        ClothConfig(edge_contact="some")


def test_panel_scope_leaves_contact_between_panels_out():
    """self_collision_scope="panel" (sewing): the two strips are two panels, so the upper one
    falls through the lower one; with "all" it rests on it."""
    g = _crossed_strips()
    cfg = ClothConfig(max_steps=40, min_steps=40, self_collision_scope="panel")
    s = ClothSolver(g, None, cfg, pinned=np.arange(4))
    s.run()
    assert s.positions()[4:, 1].mean() < -0.01
    with pytest.raises(BoltInputError, match="self_collision_scope"):
        ClothConfig(self_collision_scope="garment")
    with pytest.raises(BoltInputError, match="sew_self_collision"):
        SewConfig(sew_self_collision=True)


def test_obstacle_edges_keep_a_ridge_from_cutting_the_cloth():
    """A fixed ridge (an obstacle: two points and the edge between them, like a body's shoulder
    crest) under a falling one-quad strip whose faces span it: the points alone are not under any
    face, so the strip falls through; with the edge it rests on the ridge."""
    strip = _crossed_strips()
    upper = np.arange(4, 8)
    g = Garment(name="strip", vertices=strip.vertices[upper], pattern=strip.pattern[upper] - [0.0, 0.1],
                triangles=strip.triangles[2:] - 4, triangle_panel=np.zeros(2, int), panels=(strip.panels[1],))
    ridge = np.array([[-0.06, 0.0, 0.0], [0.06, 0.0, 0.0]])
    up = np.tile([0.0, 1.0, 0.0], (2, 1))
    floor = trimesh.creation.box(extents=(2.0, 0.1, 2.0))
    floor.apply_translation([0.0, -1.0, 0.0])  # far below: its field only orients the contacts (+Y)
    field = CollisionField([(floor.vertices, floor.faces)])
    cfg = ClothConfig(max_steps=30, min_steps=30)
    s = ClothSolver(g, field, cfg, obstacles=(ridge, up, np.array([[0, 1]])))
    s.run()
    assert s.positions()[:, 1].min() > 0.0 and s.edge_contacts > 0
    fell = ClothSolver(g, field, cfg, obstacles=(ridge, up))
    fell.run()
    assert fell.positions()[:, 1].max() < -0.01
    with pytest.raises(BoltInputError, match="obstacle edge"):
        ClothSolver(g, field, cfg, obstacles=(ridge, up, np.array([[0, 2]])))


def test_body_points_beside_the_cloth_do_not_push_it():
    """With ``obstacle_cone`` (the rest phase's model) an obstacle pair of the body's surface acts
    along the collision field's normal, so only a point beneath a face (or within 2 mm of it) is
    one.  A sheet resting on a floor, with body points level with it
    4-8 mm beyond its edge (a torso's vertices beside a sleeve), rests exactly where it rests
    without them; paired as if beneath the sheet, they read 1 mm deep and lift its edge.  A point
    just under the sheet is still paired and holds it up."""
    uv, tris, _ = grid_panel(0.1, 0.1, 6, 6)
    sheet = Garment(name="sheet", vertices=np.stack([uv[:, 0], np.full(len(uv), 0.004), uv[:, 1]], 1), pattern=uv,
                    triangles=tris, triangle_panel=np.zeros(len(tris), int),
                    panels=(Panel("p", "body", FABRICS["denim"]),))
    floor = trimesh.creation.box(extents=(2.0, 0.1, 2.0))
    floor.apply_translation([0.0, -0.05, 0.0])  # its top face at y = 0
    field = CollisionField([(floor.vertices, floor.faces)])
    cfg = ClothConfig(max_steps=40, min_steps=40, self_collision=True)
    alone = ClothSolver(sheet, field, cfg)
    alone.run()
    rest = alone.positions()
    z = np.linspace(0.0, 0.1, 6)
    beside = np.concatenate([np.stack([np.full(6, 0.1 + gap), np.full(6, rest[:, 1].mean()), z], 1)
                             for gap in (0.004, 0.008)])
    up = np.tile([0.0, 1.0, 0.0], (12, 1))
    ridges = np.array([[r * 6 + k, r * 6 + k + 1] for r in range(2) for k in range(5)])  # the body's surface
    cone = dataclasses.replace(cfg, obstacle_cone=True)
    s = ClothSolver(sheet.with_vertices(rest), field, cone, obstacles=(beside, up, ridges))
    s.run()
    assert np.abs(s.positions() - rest).max() < 1e-4, np.abs(s.positions() - rest).max()
    for obstacles in ((beside, up, ridges), (beside, up)):
        # without the rule, and for lone points (a lower layer's vertices, which keep every pair),
        # they lift its edge
        pushed = ClothSolver(sheet.with_vertices(rest), field, cfg if len(obstacles) == 3 else cone,
                             obstacles=obstacles)
        pushed.run()
        assert np.abs(pushed.positions() - rest).max() > 2e-4
    # a ridge point 1 mm under the middle of the sheet's rest height: a real obstacle
    under = np.array([[0.05, rest[:, 1].mean() - 0.0005, 0.05]])
    held = ClothSolver(sheet.with_vertices(rest), field, cone, obstacles=(under, np.array([[0.0, 1.0, 0.0]])))
    held.step()
    assert held.self_contacts > 0


def _open_tube_round_a_cylinder(*, along, radius, length, n_u, ease, off, centre, label, n_v=9):
    """A panel ``ease`` wider than the cylinder's girth wrapped 85 % round it, ``off`` from its
    surface, its one seam open; the cylinder (axis X at height ``centre``: a bar, or axis Y: a
    pole) as the collider."""
    circumference = 2 * np.pi * (radius + ease)
    uv, tris, idx = grid_panel(circumference, length, n_u, n_v)
    theta = uv[:, 0] / circumference * 2 * np.pi * 0.85 + 0.3  # an 85 % wrap: the seam is open
    rad = radius + off
    if along == "x":
        verts = np.stack([uv[:, 1] - length / 2, centre + rad * np.cos(theta), rad * np.sin(theta)], axis=1)
    else:
        verts = np.stack([rad * np.cos(theta), centre + uv[:, 1] - length / 2, rad * np.sin(theta)], axis=1)
    seam = Seam(np.array([idx(0, j) for j in range(n_v)]), np.array([idx(n_u - 1, j) for j in range(n_v)]))
    g = Garment(name=label, vertices=verts, pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                panels=(Panel("p", label, FABRICS["cotton-jersey"]),), seams=(seam,))
    cylinder = trimesh.creation.cylinder(radius=radius, height=0.6 if along == "x" else 1.2, sections=48)
    turn = [0, 1, 0] if along == "x" else [1, 0, 0]  # trimesh's cylinder runs along Z
    cylinder.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, turn))
    cylinder.apply_translation([0, 0.5 if along == "x" else 0.6, 0])
    return g, CollisionField([(cylinder.vertices, cylinder.faces)])


def _skirt_on_a_pole():
    """A skirt placed round the hips of a vertical pole, its back seam open, 1.5 cm off it."""
    return _open_tube_round_a_cylinder(along="y", radius=0.08, length=0.2, n_u=32, ease=0.004, off=0.015,
                                       centre=0.6, label="skirt")


def test_seams_close_without_gravity_so_the_garment_stays_where_it_was_placed():
    """Friction is off while the seams close (so they can pull the cloth round the body): under
    gravity the open skirt falls down the pole meanwhile; closing without it, it stays where it
    was placed and the seam still shuts."""
    g, field = _skirt_on_a_pole()
    cfg = SewConfig(cloth=dataclasses.replace(FAST, self_collision=False))
    held = sew(g, field, dataclasses.replace(cfg, closing_gravity=0.0))
    default = sew(g, field, cfg)  # a little gravity, so that the cloth hangs (SewConfig)
    falling = sew(g, field, dataclasses.replace(cfg, closing_gravity=1.0))
    drop = lambda r: float(g.vertices[:, 1].mean() - r.closing.positions[:, 1].mean())
    assert held.gap_before_snap_m <= 1e-3 and default.gap_before_snap_m <= 1e-3
    assert abs(drop(held)) < 0.003
    assert drop(falling) > 4 * max(abs(drop(held)), 0.003), (drop(held), drop(falling))
    assert drop(held) < drop(default) < drop(falling)


def test_a_held_waist_stays_at_its_height_while_the_seams_close_then_is_let_go():
    """Closing under full gravity, the skirt's top edge held above the plane of its placed
    height stays there (within 3 mm) while the unheld skirt falls down the pole; the held
    vertices are free within the plane (the seam still shuts round the pole), and the sewn
    garment is settled again after the hold lets go."""
    from bolt.drape.solver import PlaneHolds

    g, field = _skirt_on_a_pole()
    cfg = SewConfig(cloth=dataclasses.replace(FAST, self_collision=False), closing_gravity=1.0)
    top = np.flatnonzero(g.pattern[:, 1] > g.pattern[:, 1].max() - 1e-9)
    height = float(g.vertices[top, 1].mean())
    holds = PlaneHolds(top, np.tile([0.0, 1.0, 0.0], (len(top), 1)), np.full(len(top), height),
                       np.full(len(top), 300.0))
    held = sew(g, field, cfg, holds=holds)
    free = sew(g, field, cfg)
    assert held.gap_before_snap_m <= 1e-3
    assert holds.distances(held.closing.positions).min() > -0.003
    fell = height - float(free.closing.positions[top, 1].mean())
    assert fell > 0.01, fell
    assert any("let go" in n for n in held.notes) and not any("let go" in n for n in free.notes)
    assert held.settling.settled
    # held from both sides, 1 cm above where it was placed: pulled up into the plane
    up = PlaneHolds(top, holds.normals, holds.offsets + 0.01, holds.stiffness, two_sided=np.ones(len(top), bool))
    lifted = sew(g, field, cfg, holds=up)
    assert np.abs(up.distances(lifted.closing.positions)).max() < 0.003


def test_plane_holds_are_checked_and_renumbered():
    from bolt.drape.solver import PlaneHolds

    with pytest.raises(BoltInputError, match="one finite normal"):
        PlaneHolds(np.array([0, 1]), np.zeros((1, 3)), np.zeros(2), np.ones(2))
    with pytest.raises(BoltInputError, match="two_sided flag"):
        PlaneHolds(np.array([0]), np.array([[0.0, 1.0, 0.0]]), np.zeros(1), np.ones(1), two_sided=np.ones(2, bool))
    with pytest.raises(BoltInputError, match="non-negative"):
        PlaneHolds(np.array([0]), np.array([[0.0, 1.0, 0.0]]), np.array([np.nan]), np.ones(1))
    h = PlaneHolds(np.array([2, 5]), np.array([[0.0, 1.0, 0.0]] * 2), np.array([1.0, 2.0]), np.array([3.0, 4.0]))
    sub = h.select(np.array([5, 0, 1]))  # new vertex 0 is old 5; old 2 is not kept
    assert sub.vertices.tolist() == [0] and sub.offsets.tolist() == [2.0] and sub.stiffness.tolist() == [4.0]
    g = tube_garment()
    with pytest.raises(BoltInputError, match="not one of the garment"):
        ClothSolver(g, None, FAST, holds=PlaneHolds(np.array([g.vertex_count]), np.array([[0.0, 1.0, 0.0]]),
                                                    np.zeros(1), np.ones(1)))


def test_closing_keeps_a_thin_limb_from_cutting_between_the_cloth_vertices():
    """A coarse sleeve (7 vertices round) closing on a 2 cm bar: the collision field keeps the
    cloth's vertices out of the bar, but the seam springs pull its faces across it (the bar cuts
    cloth triangles between vertices, as an arm or a finger does a 3 cm garment); with the bar's
    vertices as obstacles while the seams close, none is cut and the seam still shuts."""
    from bolt.drape.sewing import _close, attachment_offsets
    from bolt.metrics import mesh_intersections
    from bolt.model.mesh import vertex_normals

    g, field = _open_tube_round_a_cylinder(along="x", radius=0.02, length=0.3, n_u=7, ease=0.01, off=0.01,
                                           centre=0.5, label="sleeve")
    bar = trimesh.creation.cylinder(radius=0.02, height=0.6, sections=48)
    bar.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    bar.apply_translation([0, 0.5, 0])
    bar = bar.subdivide().subdivide().subdivide()  # vertices along the bar, not only at its ends
    obstacles = (bar.vertices, vertex_normals(bar.vertices, bar.faces), np.array(bar.edges_unique))
    cut = {}
    for guarded in (False, True):
        cfg = SewConfig(cloth=dataclasses.replace(FAST, self_collision=False), closing_obstacles=guarded)
        closing, x, _, gap, released = _close(g, field, cfg, attachment_offsets(g), obstacles, None)
        assert gap < cfg.gap_tolerance and released is None
        cut[guarded] = len(mesh_intersections(x, g.triangles, bar.vertices, bar.faces))
    assert cut[False] > 0 and cut[True] == 0, cut


def test_cloth_the_closing_pulled_through_the_body_is_moved_back_out():
    """The same sleeve sewn with no obstacles (nothing keeps the bar's vertices off its faces, as
    when the body holds a seam open and is let go): the bar cuts cloth triangles, and settling
    keeps them cut. Sewn with the bar as a ``fixed`` mesh, the untangling moves the cloth out round
    it: no triangle crossed, the seam shut, nothing inside."""
    from bolt.metrics import mesh_intersections

    g, field = _open_tube_round_a_cylinder(along="x", radius=0.02, length=0.3, n_u=7, ease=0.01, off=0.01,
                                           centre=0.5, label="sleeve")
    bar = trimesh.creation.cylinder(radius=0.02, height=0.6, sections=48)
    bar.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    bar.apply_translation([0, 0.5, 0])
    bar = bar.subdivide().subdivide().subdivide()
    cut = {}
    for name, fixed in (("held", []), ("untangled", [(bar.vertices, bar.faces)])):
        result = sew(g, field, SewConfig(cloth=FAST), fixed=fixed)
        x = result.garment.vertices
        cut[name] = len(mesh_intersections(x, g.triangles, bar.vertices, bar.faces))
        assert float(seam_pair_gaps(g, x).max()) < 1e-3
        assert (field.query(x)[0] > 0).all()
    assert cut["held"] > 0 and cut["untangled"] == 0, cut
