"""Cloth benchmark: Bolt's cloth engine beside Newton's SolverVBD with self-contact, same garment, body and criterion.

    PYTHONPATH=. .venv/bin/python benchmarks/drape.py [--sizes 8k,20k] [--repeat 3] [--device cpu] [--png DIR]

Input: a one-panel tube sewn along a vertical seam around the torso of the Anny ``female-average``
body, 1.2 cm off the skin, its pattern 3 % narrower than the mean girth so it grips, in Bolt's frame
(+Y up, metres): :func:`smooth_torso_tube`, the tests' ``torso_tube`` with a start shape close to its
pattern (``--fixture`` takes ``torso_tube`` itself, whose start is strained up to 3.5× at 8k vertices).
Sizes: ``8k`` = 160 × 50 grid, ``20k`` = 250 × 80, or ``NUxNV`` for any other grid (``60x16`` = 1k).

Both solvers get the same mesh, body, fabric and equilibrium criterion:

* Bolt: ``ClothSolver`` with its default ``ClothConfig`` (implicit Euler, dt = 1/30 s) against the
  body's winding-number field; the seam is one seam group.
* Newton 1.8 ``SolverVBD`` with ``particle_enable_self_contact=True``: the same garment with its seam
  welded (the two sides coincide in 3D), the body as a static triangle-mesh shape, gravity along −Y,
  60 fps, 10 substeps, 10 VBD iterations, body collision detected every substep.  The rest shape is
  the pattern (triangle rest frames, areas and masses from the 2D panel, flat rest angles), as in Bolt.
* Equilibrium (GarmentCode's): fewer than 1.5 % of the vertices move more than 3 mm — per Bolt step
  (1/30 s) for Bolt, per frame (1/60 s) for Newton — for 3 steps / frames in a row.  Newton stops at
  ``--newton-frames`` frames if it has not settled; Bolt at its own ``max_steps``.

Timed: set-up (solver construction) and the simulation to equilibrium, median of ``--repeat`` runs,
after one warm-up run per solver and size that compiles the kernels.  Quality after each: garment
vertices inside the body (``bolt.metrics.body_penetration``, count and depth), triangle-triangle
self-intersections (``bolt.metrics.self_intersections``, seam partners not counted), largest seam gap
(Bolt; Newton's seam is welded) and the stretch range.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SIZES = {"8k": (160, 50), "20k": (250, 80)}


# -- the test garment ---------------------------------------------------------------------------


def garment_for(body, size: str, fixture: bool = False):
    """The seamed torso tube of ``size`` ("8k", "20k" or "NUxNV") on ``body``: :func:`smooth_torso_tube`, or
    with ``fixture`` the tests' ``torso_tube`` (whose start state is strained up to 3.5× where the hull of
    consecutive cross-sections jumps: fine for small tests, not a drape anyone would start from)."""
    nu, nv = SIZES[size] if size in SIZES else (int(s) for s in size.lower().split("x"))
    if fixture:
        from tests.conftest import torso_tube

        return torso_tube(body, nu=nu, nv=nv, name=f"tube-{size}")
    return smooth_torso_tube(body, nu=nu, nv=nv, name=f"tube-{size}")


def smooth_torso_tube(body, nu: int, nv: int, offset: float = 0.012, squeeze: float = 0.97, name: str = "tube",
                      fabric: str = "cotton-jersey", above_hip: float = 0.02, below_chest: float = 0.06,
                      smoothing: float = 0.02):
    """A one-panel tube around the torso like ``tests.conftest.torso_tube`` (same heights, offset, squeeze and
    seam at the character's left side), but with a start shape close to its pattern: each row is the torso's
    convex cross-section pushed ``offset`` outwards, smoothed from row to row and resampled at equal arc
    length; the pattern is a rectangle ``squeeze`` × the mean girth wide whose row spacing is the mean 3D
    distance between the rows.  So the start strain is the girth's variation along the tube, not mesh noise.
    """
    from scipy.spatial import ConvexHull

    from bolt.bodies.measurements import cross_section
    from bolt.model import FABRICS, Garment, Panel, Seam

    lm = body.landmarks
    y0, y1 = lm["hip.L"][1] + above_hip, lm["chest"][1] - below_chest
    xlim = 2.0 * abs(lm["hip.L"][0] - lm["pelvis"][0])
    heights = np.linspace(y0, y1, nv)
    theta = np.linspace(0.0, 2 * np.pi, 721)
    d = np.stack([np.cos(theta), -np.sin(theta)], axis=1)  # outward-facing winding, as the fixture
    hulls, centres = [], []
    for y in heights:
        pts = cross_section(body.vertices, body.faces, y).reshape(-1, 2)
        pts = pts[np.abs(pts[:, 0] - lm["pelvis"][0]) < xlim]
        hulls.append(pts[ConvexHull(pts).vertices])
        centres.append(hulls[-1].mean(axis=0))
    centre = np.mean(centres, axis=0)  # one axis for the whole tube: rays at a fixed angle stay vertical
    radii = np.array([_hull_radii(h, centre, d) for h in hulls])
    # smooth the radius profile along the height (Gaussian, ``smoothing`` m), never inside the hull
    w = np.exp(-0.5 * ((heights[:, None] - heights[None, :]) / smoothing) ** 2)
    radii = np.maximum((w @ radii) / w.sum(axis=1, keepdims=True), radii) + offset
    rings = centre + d[None] * radii[:, :, None]  # [nv, rays, 2]
    # columns at the ray angles that split the mean girth evenly; pattern width = squeeze × mean girth
    arc = np.concatenate([np.zeros((nv, 1)), np.cumsum(np.linalg.norm(np.diff(rings, axis=1), axis=2), axis=1)], axis=1)
    girths = arc[:, -1]
    mean_frac = (arc / girths[:, None]).mean(axis=0)
    ang = np.interp(np.linspace(0.0, 1.0, nu), mean_frac, theta)
    xz = centre + np.stack([np.cos(ang), -np.sin(ang)], axis=1)[None] * np.stack(
        [np.interp(ang, theta, r) for r in radii])[:, :, None]
    rows = np.concatenate([xz[:, :, :1], np.broadcast_to(heights[:, None, None], (nv, nu, 1)), xz[:, :, 1:]], axis=2)
    verts = rows.reshape(-1, 3)
    spacing = np.linalg.norm(np.diff(rows, axis=0), axis=2).mean(axis=1)
    v = np.concatenate([[0.0], np.cumsum(spacing)])
    u = np.linspace(0.0, squeeze * float(girths.mean()), nu)
    uv = np.stack(np.meshgrid(u, v), axis=2).reshape(-1, 2)
    idx = lambda i, j: j * nu + i
    tris = []
    for j in range(nv - 1):
        for i in range(nu - 1):
            a, b, c, e = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            tris += [(a, b, c), (a, c, e)]
    seam = Seam(np.array([idx(0, j) for j in range(nv)]), np.array([idx(nu - 1, j) for j in range(nv)]), name="side")
    return Garment(name=name, vertices=verts, pattern=uv, triangles=np.array(tris),
                   triangle_panel=np.zeros(len(tris), int), panels=(Panel("body", "body", FABRICS[fabric]),),
                   seams=(seam,))


def _hull_radii(hull: np.ndarray, centre: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Distance from ``centre`` along each unit ray d [R,2] to the convex polygon ``hull`` [H,2]."""
    a, b = hull - centre, np.roll(hull, -1, axis=0) - centre
    r = np.full(len(d), np.inf)
    for k in range(len(a)):  # ray t·d against segment a + s (b − a)
        e = b[k] - a[k]
        det = -d[:, 0] * e[1] + d[:, 1] * e[0]
        ok = np.abs(det) > 1e-12
        safe = np.where(ok, det, 1.0)
        t = (-a[k, 0] * e[1] + a[k, 1] * e[0]) / safe
        s = (d[:, 0] * a[k, 1] - d[:, 1] * a[k, 0]) / safe
        hit = ok & (t > 0) & (s >= -1e-9) & (s <= 1 + 1e-9)
        r = np.where(hit, np.minimum(r, t), r)
    return r


def welded(garment):
    """The garment with each seam group merged into one vertex: (node_of [V], positions [N,3], faces [F,3])."""
    _, node_of = np.unique(garment.seam_group_of, return_inverse=True)
    n = int(node_of.max()) + 1
    count = np.bincount(node_of, minlength=n).astype(float)
    pos = np.stack([np.bincount(node_of, weights=garment.vertices[:, k], minlength=n) for k in range(3)], axis=1)
    return node_of, pos / count[:, None], node_of[garment.triangles]


# -- material mapping ----------------------------------------------------------------------------


@dataclass(frozen=True)
class NewtonMaterial:
    """Newton parameters derived from the garment's fabric and Bolt's contact settings."""

    tri_ke: float  # Lamé mu of the neo-Hookean membrane [N/m]
    tri_ka: float  # Lamé lambda [N/m]
    tri_kd: float  # membrane strain-rate damping [N·s/m]
    edge_ke: float  # dihedral bending stiffness per unit edge length [N/rad²]
    contact_ke: float  # body contact penalty per particle [N/m]
    contact_kd: float  # body contact damping per particle [N·s/m]
    friction: float
    radius: float  # particle collision radius against the body [m]
    self_margin: float  # cloth-cloth interaction distance [m]
    friction_epsilon: float  # slip speed below which friction is regularized [m/s]
    notes: list = field(default_factory=list)


def newton_material(garment, cloth_config, field_config, tri_kd: float) -> NewtonMaterial:
    """Map Bolt's fabric (Baraff–Witkin warp/weft/shear stiffness, eq. 7 bending) onto VBD's isotropic model.

    * Stretch: Bolt's ψ = A/2 (k_u (|f_u|−1)² + k_v (|f_v|−1)² + k_s (f_u·f_v)²) has, at small strain,
      ψ/A = k_u/2 ε_uu² + k_v/2 ε_vv² + 2 k_s ε_uv² and no Poisson coupling; VBD's neo-Hookean membrane has
      μ ε:ε + λ/2 tr(ε)².  λ = 0 and μ = (k_u + k_v)/4 match the mean warp/weft stretch stiffness; VBD's shear
      is then μ instead of k_s (isotropic: it cannot be matched at the same time).
    * Bending: VBD's ½ k ℓ θ² per edge equals a bending rigidity D (N·m) at curvature θ/h, h the distance
      between the wing centroids (= 2 (A₁ + A₂) / 3ℓ), for k = D / h; D = mean of warp and weft bending,
      h the median over the pattern's interior edges.
    * Contact: Bolt's penalty is 2.5e6 N/m³ × the vertex's area; Newton's is per particle, so the same value at
      the mean vertex area.  The standoff is Bolt's: half the thickness + contact offset + ε_sdf of the field.
    """
    fab = garment.panels[0].fabric
    mu = 0.25 * (fab.stretch_warp + fab.stretch_weft)
    dm_inv, area = garment.rest_frames
    edges, edge_faces, _ = garment.topology
    inner = edge_faces[:, 1] >= 0
    length = np.linalg.norm(garment.pattern[edges[inner, 0]] - garment.pattern[edges[inner, 1]], axis=1)
    h = 2.0 * (area[edge_faces[inner, 0]] + area[edge_faces[inner, 1]]) / (3.0 * length)
    D = 0.5 * (fab.bend_warp + fab.bend_weft)
    vertex_area = float(area.sum() / garment.vertex_count)
    c = cloth_config
    notes = [
        f"stretch: tri_ke = mu = (k_warp + k_weft)/4 = {mu:.0f} N/m, tri_ka = lambda = 0 (Bolt: k_warp"
        f" {fab.stretch_warp:g}, k_weft {fab.stretch_weft:g}, k_shear {fab.stretch_shear:g} N/m; Newton shear = mu)",
        f"bending: edge_ke = D/h = {D:.2g} N·m / {np.median(h) * 1e3:.2f} mm = {D / np.median(h):.3g}"
        " (flat rest angle)",
        f"contact: ke = {c.contact_stiffness:.2g} N/m³ × {vertex_area * 1e6:.1f} mm² ="
        f" {c.contact_stiffness * vertex_area:.1f} N/m, kd = {c.contact_damping * vertex_area:.2g},"
        f" mu = {fab.friction}, radius ="
        f" {1e3 * (0.5 * fab.thickness + c.contact_offset + field_config.eps_sdf):.1f} mm",
        f"friction: epsilon = Bolt's slip {c.friction_eps * 1e3:g} mm per {c.dt:.3f} s step ="
        f" {1e3 * c.friction_eps / c.dt:.1f} mm/s (Newton's default 10 mm/s lets the tube creep)",
        f"damping: tri_kd = {tri_kd:g} N·s/m (Newton's default); Bolt removes {100 * c.damping:.0f} % of the"
        " velocity per step",
    ]
    return NewtonMaterial(
        tri_ke=mu, tri_ka=0.0, tri_kd=tri_kd, edge_ke=D / float(np.median(h)),
        contact_ke=c.contact_stiffness * vertex_area, contact_kd=c.contact_damping * vertex_area,
        friction=fab.friction, radius=0.5 * fab.thickness + c.contact_offset + field_config.eps_sdf,
        self_margin=c.self_radius, friction_epsilon=c.friction_eps / c.dt, notes=notes,
    )


# -- the two runs --------------------------------------------------------------------------------


@dataclass
class Run:
    setup_s: float
    sim_s: float
    steps: int
    settled: bool
    positions: np.ndarray  # in the garment's vertex layout [V,3]
    final_moving: float
    solver: object = None
    criterion_step: int | None = None  # Bolt: first step at which the bare criterion held 3 steps in a row
    rejected: int = 0  # Bolt: Newton steps rejected by the line search (retried with a Levenberg–Marquardt term)


def run_bolt(garment, body, device, max_steps=None) -> Run:
    from bolt.drape import ClothConfig, ClothSolver, CollisionField

    t0 = time.perf_counter()
    collider = CollisionField([(body.vertices, body.faces)], device=device)
    solver = ClothSolver(garment, collider, ClothConfig(), device=device)
    setup = time.perf_counter() - t0
    res = solver.run(max_steps=max_steps)
    # Bolt's own rule also refuses calm steps taken while its Levenberg–Marquardt term is on; report when the
    # bare criterion alone was first met too
    calm = np.convolve(np.asarray(res.moving_fraction) < solver.config.settle_fraction, np.ones(3), "valid") == 3
    hit = np.flatnonzero(calm) + 3
    hit = hit[hit >= solver.config.min_steps]
    return Run(setup, res.seconds, res.steps, res.settled, res.positions, res.moving_fraction[-1], solver,
               int(hit[0]) if len(hit) else None, solver.rejected_steps)


class NewtonDrape:
    """The garment on the body in Newton: welded seam, pattern rest shape, SolverVBD with self-contact."""

    def __init__(self, garment, body, mat: NewtonMaterial, device, fps=60, substeps=10, iterations=10):
        import newton
        import warp as wp

        self.node_of, x, faces = welded(garment)
        builder = newton.ModelBuilder(up_axis=newton.Axis.Y)  # gravity: -9.81 along +Y
        cfg = newton.ModelBuilder.ShapeConfig(ke=mat.contact_ke, kd=mat.contact_kd, mu=mat.friction, margin=0.0)
        builder.add_shape_mesh(body=-1, mesh=newton.Mesh(body.vertices.astype(np.float32), body.faces.reshape(-1)),
                               cfg=cfg)
        builder.add_cloth_mesh(pos=wp.vec3(0.0, 0.0, 0.0), rot=wp.quat_identity(), scale=1.0,
                               vel=wp.vec3(0.0, 0.0, 0.0), vertices=x.tolist(), indices=faces.reshape(-1).tolist(),
                               density=1.0,
                               tri_ke=mat.tri_ke, tri_ka=mat.tri_ka, tri_kd=mat.tri_kd, edge_ke=mat.edge_ke,
                               particle_radius=mat.radius)
        F = len(garment.triangles)
        if len(builder.tri_indices) != F:
            raise RuntimeError("Newton dropped degenerate triangles of the garment")
        # rest shape from the pattern, as in Bolt: frames, areas and masses of the 2D panel, flat rest angles
        dm_inv, area = garment.rest_frames
        builder.tri_poses[:] = dm_inv.tolist()
        builder.tri_areas[:] = area.tolist()
        density = garment.panels[0].fabric.density
        mass = np.zeros(len(x))
        np.add.at(mass, faces.reshape(-1), np.repeat(density * area / 3.0, 3))
        builder.particle_mass[:] = mass.tolist()
        e = np.asarray(builder.edge_indices)
        builder.edge_rest_angle[:] = [0.0] * len(e)
        builder.edge_rest_length[:] = self._pattern_lengths(garment, e).tolist()
        builder.color(include_bending=True)
        self.model = builder.finalize(device=device)
        self.model.soft_contact_ke = mat.contact_ke
        self.model.soft_contact_kd = mat.contact_kd
        self.model.soft_contact_mu = mat.friction
        self.solver = newton.solvers.SolverVBD(self.model, iterations=iterations, friction_epsilon=mat.friction_epsilon,
                                               particle_enable_self_contact=True,
                                               particle_self_contact_margin=mat.self_margin,
                                               particle_self_contact_gap=mat.self_margin)
        self.state_0, self.state_1 = self.model.state(), self.model.state()
        self.control = self.model.control()
        self.pipeline = newton.CollisionPipeline(self.model)
        self.contacts = self.pipeline.contacts()
        self.dt = 1.0 / fps / substeps
        self.substeps = substeps
        self.graph = None
        if wp.get_device(device).is_cuda:
            with wp.ScopedCapture(device=device) as cap:
                self._frame()
            self.graph = cap.graph

    def _pattern_lengths(self, garment, e: np.ndarray) -> np.ndarray:
        """2D rest length of each Newton edge (x3, x4 = columns 2, 3), from a triangle of the garment holding it."""
        tri = garment.triangles
        a = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2]])
        b = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0]])
        na, nb = self.node_of[a], self.node_of[b]
        n = int(self.node_of.max()) + 1
        key = np.minimum(na, nb) * n + np.maximum(na, nb)
        length = np.linalg.norm(garment.pattern[a] - garment.pattern[b], axis=1)
        order = np.argsort(key)
        ek = np.minimum(e[:, 2], e[:, 3]) * n + np.maximum(e[:, 2], e[:, 3])
        return length[order][np.searchsorted(key[order], ek)]

    def _frame(self):
        for _ in range(self.substeps):
            self.state_0.clear_forces()
            self.pipeline.collide(self.state_0, self.contacts)
            self.solver.step(self.state_0, self.state_1, self.control, self.contacts, self.dt)
            self.state_0, self.state_1 = self.state_1, self.state_0

    def frame(self):
        import warp as wp

        if self.graph is not None:
            wp.capture_launch(self.graph)
        else:
            self._frame()

    def positions(self) -> np.ndarray:
        return self.state_0.particle_q.numpy().astype(np.float64)


def run_newton(garment, body, mat, device, max_frames, settle_move=0.003, settle_fraction=0.015, settle_frames=3,
               min_frames=5) -> Run:
    t0 = time.perf_counter()
    sim = NewtonDrape(garment, body, mat, device)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    x = sim.positions()
    calm, frames, settled, moving = 0, 0, False, 1.0
    for frames in range(1, max_frames + 1):
        sim.frame()
        x_new = sim.positions()
        moving = float((np.linalg.norm(x_new - x, axis=1) > settle_move).mean())
        x = x_new
        calm = calm + 1 if moving < settle_fraction else 0
        if frames >= min_frames and calm >= settle_frames:
            settled = True
            break
    sim_s = time.perf_counter() - t0
    return Run(setup, sim_s, frames, settled, x[sim.node_of], moving)


# -- quality ------------------------------------------------------------------------------------------


def quality(garment, body, positions, device) -> dict:
    from bolt.metrics import body_penetration, seam_gaps, self_intersections, triangle_strain

    finite = bool(np.isfinite(positions).all())
    if not finite:
        return {"finite": False}
    pen = body_penetration(body.vertices, body.faces, positions, device=device)
    si = self_intersections(positions, garment.triangles, vertex_group=garment.seam_group_of, device=device)
    st = triangle_strain(garment, positions)
    return {"finite": True, "inside": pen.count, "depth_mm": 1e3 * pen.max_depth, "self_x": len(si),
            "seam_mm": 1e3 * float(seam_gaps(garment, positions).max()),
            "stretch": (float(np.percentile(st["stretch_min"], 1)), float(np.percentile(st["stretch_max"], 99)))}


def render_pair(path: Path, body, garment, bolt_x, newton_x) -> None:
    from bolt.render import BODY_COLOR, GARMENT_COLOR, render, save_png

    newton_color = (0.80, 0.45, 0.20)
    tiles = []
    for x, color in ((bolt_x, GARMENT_COLOR), (newton_x, newton_color)):
        for view in ("front", "side"):
            tiles.append(render([(body.vertices, body.faces, BODY_COLOR), (x, garment.triangles, color)],
                                view=view, height=560))
    h = max(t.shape[0] for t in tiles)
    save_png(path, np.concatenate([np.pad(t, ((0, h - t.shape[0]), (0, 10), (0, 0)), constant_values=255)
                                   for t in tiles], axis=1))


# -- main -----------------------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="8k,20k", help="comma-separated: 8k, 20k or NUxNV grids")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per solver and size (median)")
    ap.add_argument("--device", default="cpu", help="cpu or cuda")
    ap.add_argument("--newton-frames", default="200",
                    help="Newton's frame cap: one number, or one per size (comma-separated); 0 leaves Newton out")
    ap.add_argument("--newton-repeat", type=int, default=None,
                    help="timed Newton runs per size (default: --repeat); Newton costs seconds per frame on CPU")
    ap.add_argument("--newton-tri-kd", type=float, default=10.0, help="Newton membrane damping [N·s/m]")
    ap.add_argument("--png", type=Path, default=None, help="folder for front/side renders of both results")
    ap.add_argument("--body", default="female-average")
    ap.add_argument("--fixture", action="store_true",
                    help="use tests.conftest.torso_tube as it is (its start state is strained up to 3.5x)")
    ap.add_argument("--drift-steps", type=int, default=30,
                    help="Bolt steps run on after its equilibrium to check that it is one (not timed)")
    args = ap.parse_args()

    import newton
    import warp as wp

    from bolt.bodies import make_preset
    from bolt.drape import ClothConfig, FieldConfig

    wp.config.log_level = 30
    wp.init()
    device = wp.get_device(args.device)
    body = make_preset(args.body)
    sizes = args.sizes.split(",")
    caps = [int(c) for c in args.newton_frames.split(",")]
    caps = caps * len(sizes) if len(caps) == 1 else caps
    if len(caps) != len(sizes):
        ap.error("--newton-frames takes one cap or one per size")
    newton_repeat = args.repeat if args.newton_repeat is None else args.newton_repeat
    rows = []
    for size, cap in zip(sizes, caps):
        g = garment_for(body, size, fixture=args.fixture)
        mat = newton_material(g, ClothConfig(), FieldConfig(), args.newton_tri_kd)
        print(f"\n== {size}: {g.vertex_count} vertices ({g.vertex_count - len(g.seam_pairs)} welded for Newton), "
              f"{len(g.triangles)} triangles, fabric {g.panels[0].fabric.name}, body {args.body}, device {device}")
        for line in mat.notes:
            print("   newton " + line)
        start = quality(g, body, g.vertices, device)
        print(f"   start: inside {start['inside']}, self-intersections {start['self_x']}, "
              f"stretch p1-p99 {start['stretch'][0]:.3f}-{start['stretch'][1]:.3f}")
        with wp.ScopedDevice(device):
            run_bolt(g, body, device, max_steps=2)  # warm-up: compile / load kernels
            bolt_runs = [run_bolt(g, body, device) for _ in range(args.repeat)]
            for r in bolt_runs:
                print(f"   bolt   run: setup {r.setup_s:6.2f} s, {r.steps:4d} steps in {r.sim_s:7.2f} s,"
                      f" settled {r.settled}; bare criterion first met at step {r.criterion_step},"
                      f" {r.rejected} rejected Newton steps")
            if args.drift_steps:
                last = bolt_runs[-1]
                more = last.solver.run(max_steps=args.drift_steps, until=lambda _: False)
                move = np.linalg.norm(more.positions - last.positions, axis=1)
                span = args.drift_steps * last.solver.config.dt
                print(f"   bolt   drift check: {args.drift_steps} more steps ({span:.1f} s) move the vertices by"
                      f" median {1e3 * np.median(move):.2f} / p99 {1e3 * np.percentile(move, 99):.2f} / "
                      f"max {1e3 * move.max():.2f} mm")
            newton_runs = []
            if cap > 0:  # a cap of 0 frames leaves Newton out (Bolt alone)
                run_newton(g, body, mat, device, max_frames=1)  # warm-up: every kernel of a frame
                newton_runs = [run_newton(g, body, mat, device, cap) for _ in range(newton_repeat)]
            for r in newton_runs:
                print(f"   newton run: setup {r.setup_s:6.2f} s, {r.steps:4d} frames in {r.sim_s:7.2f} s,"
                      f" settled {r.settled} (moving {100 * r.final_moving:.1f} % in the last frame)")
        for name, runs in (("bolt", bolt_runs), ("newton", newton_runs)):
            if not runs:
                continue
            q = quality(g, body, runs[-1].positions, device)
            rows.append((size, g.vertex_count, len(g.triangles), name, statistics.median(r.setup_s for r in runs),
                         statistics.median(r.sim_s for r in runs), runs[-1], q))
        if args.png is not None:
            args.png.mkdir(parents=True, exist_ok=True)
            path = args.png / f"drape-{size}.png"
            render_pair(path, body, g, bolt_runs[-1].positions,
                        newton_runs[-1].positions if newton_runs else bolt_runs[-1].positions)
            print(f"   wrote {path} (left: Bolt front/side, right: Newton front/side)")

    print(f"\nnewton {newton.__version__}, warp {wp.__version__}, device {device}, median of {args.repeat} Bolt and "
          f"{newton_repeat} Newton runs (Newton frame caps {dict(zip(sizes, caps))}); "
          "equilibrium: < 1.5 % of vertices moving > 3 mm per Bolt step (1/30 s) / Newton frame (1/60 s), 3 in a row")
    head = (f"{'size':>5} {'verts':>6} {'tris':>6} {'solver':>7} {'setup s':>8} {'to eq. s':>9} {'steps':>11} "
            f"{'s/step':>6} "
            f"{'settled':>7} {'inside':>6} {'depth mm':>8} {'self-x':>6} {'seam mm':>7} {'stretch p1-p99':>15}")
    print(head)
    for size, nv, nt, name, setup, sim, run, q in rows:
        unit = "steps" if name == "bolt" else "frames"
        if not q["finite"]:
            print(f"{size:>5} {nv:6d} {nt:6d} {name:>7} {setup:8.2f} {sim:9.2f} {run.steps:4d} {unit:<6} non-finite")
            continue
        seam = f"{q['seam_mm']:7.2f}" if name == "bolt" else f"{'welded':>7}"
        print(f"{size:>5} {nv:6d} {nt:6d} {name:>7} {setup:8.2f} {sim:9.2f} {run.steps:4d} {unit:<6} "
              f"{sim / run.steps:6.2f} {str(run.settled):>7} {q['inside']:6d} {q['depth_mm']:8.2f} {q['self_x']:6d} "
              f"{seam} {q['stretch'][0]:7.3f}-{q['stretch'][1]:.3f}")
    for size in dict.fromkeys(r[0] for r in rows):
        pair = [r for r in rows if r[0] == size]
        if len(pair) < 2:
            continue
        b, n = pair
        note = "" if n[6].settled else f" (Newton not settled at its {n[6].steps}-frame cap: a lower bound)"
        print(f"{size}: Newton / Bolt time to equilibrium = {n[5] / b[5]:.2f}×, with set-up "
              f"{(n[4] + n[5]) / (b[4] + b[5]):.2f}×{note}")


if __name__ == "__main__":
    main()
