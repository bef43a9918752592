"""Panel-based cloth solver (paper §5.2).

The rest shape is the 2D pattern: per triangle, the inverse of its edge matrix in the grain's
warp/weft frame (``Garment.rest_frames``).  Energies:

* stretch: Baraff–Witkin written as an FEM energy (Kim 2020) with separate warp, weft and shear
  stiffness;
* bending: eq. (7), the per-triangle shape operator expressed in the warp/weft frame,
  S = Σ_edges θ_e ℓ_e / (2A) t_e t_eᵀ with rest curvature, weighted per panel by k_warp, k_weft,
  k_shear; it is a quadratic form in the triangle's three dihedral angles;
* seam bending: angle springs across each sewn edge pair;
* seam groups: the vertices of a seam group are one degree of freedom, so they move as one and
  keep their seam offsets (a pocket sewn at an offset stays at it); group position and velocity
  are the group's average by construction;
* collisions against the union field of the body and the frozen lower layers (§5.1): penalty
  with the paper's Table 1 stiffness and damping, and Coulomb friction;
* self-collision: point–triangle pairs within a radius, found with the garment's BVH, skipping
  triangles that hold the point or a vertex sewn to it, with the response distributed to the
  triangle's vertices by barycentric weights (Bridson 2002);
* gravity, and the paper's 90 % global velocity damping per step.

Integrator: implicit Euler, each step one (or a few) Newton iterations on the incremental
potential with a backtracking line search, over nodes (a seam group or a single vertex each).
The Hessian is assembled by Warp kernels into a block-sparse node matrix whose pattern is fixed
at set-up (self-contact adds diagonal blocks only) and solved, inexactly, by block-Jacobi
preconditioned conjugate gradients, also in Warp kernels (measured on a 24k-DOF sheet: 72
iterations to 1e-4, while sparse LU with a symmetric ordering takes 1.4 s).  A global solve is what makes a
large step stable at real fabric stiffness: local (Gauss–Seidel / vertex block descent) sweeps
move a stiff sheet only by the ratio of inertia to stiffness per sweep (measured: 1.5 mm per
step of free fall instead of 12 mm).  With the strong damping each step is close to a proximal
step on the potential, so the cloth reaches its static equilibrium in few steps.  The
equilibrium test is GarmentCode's: fewer than 1.5 % of vertices moving more than 3 mm in a step.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from ..model import BoltInputError, Garment
from . import cg_kernels, contact_kernels, kernels
from .field import CollisionField


@dataclass(frozen=True)
class ClothConfig:
    """Cloth solver settings (SI units).

    Attributes:
        dt: time step [s].
        max_steps: step budget [-]; a drape that has not settled by then is reported as such.
        min_steps: steps always taken [-].
        damping: fraction of the velocity removed after each step [-] (paper: 0.9).
        gravity: [m/s²], +Y up.
        contact_stiffness: penalty against the collision field [N/m³], times the vertex's area
            gives N/m (paper Table 1: 2.5e6).
        contact_damping: normal damping of contacts [N·s/m³] (paper Table 1: 25).
        friction_eps: slip [m] below which friction is regularized (static friction as a stiff
            spring); the Coulomb coefficient is the fabric's.
        friction_scale: multiplies the fabrics' friction coefficients [-] (0 while sewing, so
            that the seams can pull the cloth round the body).
        contact_offset: extra clearance from the collider [m], added to half the thickness.
        self_collision: detect and resolve cloth–cloth contact.
        self_radius: cloth–cloth clearance [m]; at most 0.4 × the median rest edge length, so
            that on a fine mesh neighbouring rows are not held apart.
        obstacle_radius: clearance [m] of the cloth's faces from obstacle points (the body's and
            the lower layers' vertices); below the collision field's offset, so that cloth
            resting on the field is not also pushed by its obstacles.
        obstacle_cone: pair an obstacle of the body's surface (a vertex that an obstacle edge
            joins and a cloth face, an obstacle edge and a cloth edge) only where the two lie along
            the collision field's normal, within 45°, or closer than 2 mm
            (``contact_kernels.POKE_DISTANCE``).  A pair's depth is measured along that normal, so
            a body point level with a face's edge, beside it, reads as touching or 1-10 mm deep
            and throws the cloth: chatter that never comes to rest (rand_s01007: 84 such pairs
            found in one step, holding 151 mJ).  Not the lone points (a lower layer's vertices):
            with them too, the demo's vest came to rest through the t-shirt under it (6 pairs).
            On in the rest phase and the drift check (:func:`rest_model`), where it lets garments
            come to rest; off before, by measurement: on throughout, 2 of the 40 corpus designs
            that pass without it failed (docs/quality.md, *Chatter*).
        self_stiffness: cloth–cloth penalty [N/m³].
        self_collision_scope: ``"all"`` cloth–cloth pairs, or ``"panel"``: only pairs within one
            panel (sewing, where panels must slide past each other to their seams but a
            panel's own folds must not pass through themselves).
        edge_contact: which cloth edges also repel other edges: ``"boundary"`` (open panel
            borders, which cross cloth without a vertex passing through a face when a corner
            curls), ``"all"`` or ``"off"`` (point–triangle pairs only).
        self_capacity: initial room for contact pairs, per vertex [-]; the arrays grow when full.
        seam_bend_scale: seam bending stiffness relative to the fabric's bending [-].
        sew_stiffness: spring stiffness pulling the two sides of open seams together [N/m].
        max_step_move: largest node move per step [m]; bounds what contact detection at the start
            of a step has to look ahead for.
        newton_iterations: Newton iterations per step [-].
        contact_slack: depth [m] into the collider's offset surface a Newton move may reach
            before it is cut back (the next iteration's Hessian holds the new contact).
        filter_passes: passes of the contact filters over a Newton move [-].
        touch_passes: times a Newton move is solved again with the collider contacts it would
            make linearized into it (an active-set iteration; 0 leaves them to the filter) [-].
        rest_noise_factor: a rejected Newton move whose predicted energy decrease is below this
            many round-offs of the energy counts as rest, not as a reason to damp the next
            step [-].
        contact_margin: contacts closer than this [m] add their stiffness to the step's matrix
            before they touch, so that the Newton move itself stops short of them.
        line_search_steps: step lengths tried (1, ½, ¼, …) before a Newton step is rejected [-].
        max_retries: rejected steps retried with a stronger Levenberg–Marquardt term [-].
        linear_solver: ``"cg"`` (block-Jacobi preconditioned conjugate gradients in Warp, CPU
            and CUDA alike) or ``"lu"`` (SciPy's sparse LU, exact; a reference for the tests).
        cg_tolerance, cg_iterations: CG stopping rule (relative residual, cap).
        cg_check_every: CG iterations launched between two reads of its "converged" flag from the
            device [-]; 0: every iteration on the CPU (a read costs nothing there), every 8th on a
            GPU (where each read waits for the device).  The result does not depend on it: the
            iterations past convergence do nothing.
        cg_parts: chunks each CG dot product is summed in, in a fixed order [-]; 0: one on the CPU
            (a plain sequential sum), 1024 on a GPU.  With equal settings the CG's sums round the
            same way run after run (another number of parts rounds differently).  On a GPU the
            energy, gradient and matrix are still summed with atomics in thread order: the
            garment is byte-identical run to run on the CPU only, until those sums are too.
        rest_curvature: ``"flat"`` (panels are flat in the pattern) or ``"initial"`` (the initial
            3D shape is the rest curvature).
        settle_move: a vertex moving more than this in a step is still moving [m] (3 mm).
        settle_fraction: the drape has settled when fewer than this fraction moves [-] (1.5 %)
            for ``settle_steps`` steps in a row.
        rest_move, rest_fraction, rest_steps: the rest phase (:func:`come_to_rest`) that ends a
            sewing or a layer's drape: it steps on until fewer than ``rest_fraction`` of the
            vertices move more than ``rest_move`` [m] a step, ``settle_steps`` steps in a row, at
            most ``rest_steps`` steps (0: no rest phase).  "Settled" stops at a few mm a step,
            which is not equilibrium: on the GarmentCode corpus at 1.5 cm a settled garment went
            on to move p99 2-46 mm in 30 more steps (rand_s01171: 46 mm); from the rest phase's
            end, 0.00-0.07 mm, after 6-68 steps (1-11 s) on 5 of 5 dresses and skirts measured.
            Kept for the end only, by measurement: the same thresholds on every settling run
            (the untangling's too) doubled the corpus's median sewing time.
    """

    dt: float = 1.0 / 30.0
    max_steps: int = 300
    min_steps: int = 5
    damping: float = 0.9
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)
    contact_stiffness: float = 2.5e6
    contact_damping: float = 25.0
    friction_eps: float = 1.0e-4
    friction_scale: float = 1.0
    contact_offset: float = 0.0
    self_collision: bool = True
    self_radius: float = 0.003
    obstacle_radius: float = 0.001
    obstacle_cone: bool = False
    self_stiffness: float = 2.5e6
    edge_contact: str = "boundary"
    self_collision_scope: str = "all"
    self_capacity: int = 24
    seam_bend_scale: float = 1.0
    sew_stiffness: float = 20.0
    max_step_move: float = 0.01
    newton_iterations: int = 1
    contact_slack: float = 0.0001
    contact_margin: float = 0.0005
    filter_passes: int = 3
    touch_passes: int = 1
    rest_noise_factor: float = 100.0
    line_search_steps: int = 6
    max_retries: int = 6
    linear_solver: str = "cg"
    cg_tolerance: float = 1.0e-2
    cg_iterations: int = 300
    cg_check_every: int = 0
    cg_parts: int = 0
    rest_curvature: str = "flat"
    settle_move: float = 0.003
    settle_fraction: float = 0.015
    settle_steps: int = 3
    rest_move: float = 3.0e-5
    rest_fraction: float = 0.01
    rest_steps: int = 120

    def __post_init__(self) -> None:
        if self.rest_curvature not in ("flat", "initial"):
            raise BoltInputError(f"rest_curvature {self.rest_curvature!r} is not known",
                                 element="ClothConfig", fix='use "flat" or "initial"')
        if self.linear_solver not in ("cg", "lu"):
            raise BoltInputError(f"linear_solver {self.linear_solver!r} is not known",
                                 element="ClothConfig", fix='use "cg" or "lu"')
        if self.self_collision_scope not in ("all", "panel"):
            raise BoltInputError(f"self_collision_scope {self.self_collision_scope!r} is not known",
                                 element="ClothConfig", fix='use "all" or "panel"')
        if self.edge_contact not in ("boundary", "all", "off"):
            raise BoltInputError(f"edge_contact {self.edge_contact!r} is not known",
                                 element="ClothConfig", fix='use "boundary", "all" or "off"')
        for name in ("dt", "newton_iterations", "max_steps", "max_step_move"):
            if not getattr(self, name) > 0:
                raise BoltInputError(f"{name} must be positive", element="ClothConfig",
                                     fix=f"give a positive {name}")
        if not (isinstance(self.rest_steps, int) and self.rest_steps >= 0):
            raise BoltInputError(f"rest_steps {self.rest_steps!r} is not a whole number >= 0", element="ClothConfig",
                                 fix="give 0 (no rest phase) or a step budget such as 120")
        if not 0.0 <= self.damping < 1.0:
            raise BoltInputError("damping must be in [0, 1)", element="ClothConfig",
                                 fix="0.9 removes 90 % of the velocity per step (the paper's value)")
        for name in ("cg_check_every", "cg_parts"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 0):
                raise BoltInputError(f"{name} {value!r} is not a whole number >= 0", element="ClothConfig",
                                     fix="give 0 (the device's default) or e.g. 8")


@dataclass(frozen=True)
class PlaneHolds:
    """Vertices held to planes by springs: vertex ``vertices[i]`` is pulled back to the plane
    n·x = d (``normals[i]``, ``offsets[i]``) with stiffness ``stiffness[i]`` [N/m] where it is
    behind it (n·x < d), and, where ``two_sided[i]``, where it is in front of it too; it is free
    within the plane (a waistband held at the waist's height still closes round the body).

    Attributes:
        vertices: held vertex indices [n].
        normals: unit plane normals [n, 3].
        offsets: plane offsets d [m], [n].
        stiffness: spring stiffness per vertex [N/m], [n].
        two_sided: per vertex, held in the plane from both sides (n·x = d) rather than kept on
            its side n·x ≥ d [n] (default: one-sided).
    """

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    stiffness: np.ndarray
    two_sided: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.vertices)
        if self.two_sided is None:
            object.__setattr__(self, "two_sided", np.zeros(n, bool))
        object.__setattr__(self, "two_sided", np.asarray(self.two_sided, bool))
        if self.two_sided.shape != (n,):
            raise BoltInputError("plane holds need one two_sided flag per vertex", element="PlaneHolds",
                                 fix="give a boolean array of shape [n]")
        shapes = (np.shape(self.normals) == (n, 3) and np.shape(self.offsets) == (n,)
                  and np.shape(self.stiffness) == (n,))
        finite = all(np.isfinite(np.asarray(a, dtype=np.float64)).all()
                     for a in (self.normals, self.offsets, self.stiffness))
        if not shapes or not finite or (np.asarray(self.stiffness) < 0).any():
            raise BoltInputError("plane holds need one finite normal, offset and non-negative stiffness per vertex",
                                 element="PlaneHolds", fix="give arrays of shapes [n, 3], [n] and [n]")

    def select(self, kept: np.ndarray) -> "PlaneHolds":
        """The holds on a garment made of vertices ``kept`` (new vertex i = old ``kept[i]``),
        renumbered; holds on vertices not kept are left out."""
        new = -np.ones(int(max(np.max(kept, initial=-1), np.max(self.vertices, initial=-1))) + 1, np.int64)
        new[np.asarray(kept, np.int64)] = np.arange(len(kept))
        to = new[np.asarray(self.vertices, np.int64)]
        on = to >= 0
        return PlaneHolds(to[on], np.asarray(self.normals)[on], np.asarray(self.offsets)[on],
                          np.asarray(self.stiffness)[on], self.two_sided[on])

    def distances(self, positions: np.ndarray) -> np.ndarray:
        """Signed distance [m] of each held vertex from its plane (negative: behind it)."""
        x = np.asarray(positions, np.float64)[np.asarray(self.vertices, np.int64)]
        return np.einsum("ij,ij->i", x, np.asarray(self.normals, np.float64)) - np.asarray(self.offsets)


@dataclass
class SimulationResult:
    """What a simulation did.

    Attributes:
        positions: final vertex positions [V,3] [m].
        steps: steps taken.
        settled: the equilibrium criterion was met within the budget.
        seconds: wall time of the steps [s].
        moving_fraction: per step, fraction of vertices that moved more than ``settle_move``.
        max_move: per step, the largest vertex displacement [m].
        self_contacts: per step, cloth–cloth contact pairs found.
        contact_growths: times the contact arrays were enlarged (no contact is ever dropped).
        at_rest: whether the rest phase (:func:`come_to_rest`) that ended it came to rest; None
            when none ran.
        rest_steps: the rest phase's steps (included in ``steps``).
    """

    positions: np.ndarray
    steps: int
    settled: bool
    seconds: float
    moving_fraction: list[float] = field(default_factory=list)
    max_move: list[float] = field(default_factory=list)
    self_contacts: list[int] = field(default_factory=list)
    contact_growths: int = 0
    at_rest: bool | None = None
    rest_steps: int = 0

    def append(self, more: "SimulationResult", rest: bool = False) -> None:
        """Take ``more``, a run that went on from this one's end, into this one: its steps,
        time, per-step series, final positions and whether it settled (``rest``: ``more`` is
        the rest phase, whose criterion says whether it is at rest; settled stays as it was)."""
        self.positions = more.positions
        self.steps += more.steps
        if rest:
            self.at_rest, self.rest_steps = more.settled, self.rest_steps + more.steps
        else:
            self.settled = more.settled
        self.seconds += more.seconds
        self.moving_fraction.extend(more.moving_fraction)
        self.max_move.extend(more.max_move)
        self.self_contacts.extend(more.self_contacts)
        self.contact_growths += more.contact_growths

    def summary(self) -> dict:
        return {
            "steps": self.steps,
            "settled": self.settled,
            "at_rest": self.at_rest,
            "rest_steps": self.rest_steps,
            "seconds": round(self.seconds, 3),
            "final_moving_fraction": self.moving_fraction[-1] if self.moving_fraction else None,
            "final_max_move_m": self.max_move[-1] if self.max_move else None,
            "self_contacts_last_step": self.self_contacts[-1] if self.self_contacts else 0,
            "contact_growths": self.contact_growths,
        }


# -- set-up helpers (numpy) ---------------------------------------------------------------------


def _csr(keys: np.ndarray, values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    order = np.lexsort((values, keys))
    start = np.zeros(n + 1, dtype=np.int32)
    np.add.at(start, keys + 1, 1)
    return np.cumsum(start).astype(np.int32), values[order].astype(np.int32)


def hinge_angles_np(x: np.ndarray, hinges: np.ndarray) -> np.ndarray:
    """Dihedral angles of hinges [H,4] (edge x1→x2, wings x3, x4) at positions x, as the kernels."""
    x1, x2, x3, x4 = (x[hinges[:, k]] for k in range(4))
    e = x2 - x1
    na = np.cross(e, x3 - x1)
    nb = np.cross(x4 - x1, e)
    na /= np.linalg.norm(na, axis=1, keepdims=True)
    nb /= np.linalg.norm(nb, axis=1, keepdims=True)
    sin = np.einsum("ij,ij->i", np.cross(na, nb), e) / np.linalg.norm(e, axis=1)
    return np.arctan2(sin, np.einsum("ij,ij->i", na, nb))


def interior_hinges(triangles: np.ndarray, edges: np.ndarray, edge_faces: np.ndarray) -> np.ndarray:
    """Per edge [E,4]: x1, x2 in the order of the first face, its wing x3, the other wing x4
    (-1 everywhere on boundary edges)."""
    out = np.full((len(edges), 4), -1, dtype=np.int64)
    inner = np.flatnonzero(edge_faces[:, 1] >= 0)
    f0 = triangles[edge_faces[inner, 0]]
    f1 = triangles[edge_faces[inner, 1]]
    a, b = edges[inner, 0], edges[inner, 1]
    for r in range(3):
        fwd = (f0[:, r] == a) & (f0[:, (r + 1) % 3] == b)
        bwd = (f0[:, r] == b) & (f0[:, (r + 1) % 3] == a)
        for sel in (fwd, bwd):
            out[inner[sel], 0] = f0[sel, r]
            out[inner[sel], 1] = f0[sel, (r + 1) % 3]
            out[inner[sel], 2] = f0[sel, (r + 2) % 3]
    wing = f1[:, 0] + f1[:, 1] + f1[:, 2] - a - b
    out[inner, 3] = wing
    return out


def bending_matrices(dm_inv: np.ndarray, area: np.ndarray, k: np.ndarray) -> np.ndarray:
    """K_t [F,3,3] with ψ_t = ½ δθᵀ K_t δθ for eq. (7): δθ_i is the change of the dihedral angle of
    the edge opposite vertex i, k [F,3] = (k_warp, k_weft, k_shear)."""
    dm = np.linalg.inv(dm_inv)
    e1, e2 = dm[:, :, 0], dm[:, :, 1]  # rest edges in (warp, weft)
    edges = np.stack([e2 - e1, -e2, e1], axis=1)  # opposite vertex 0, 1, 2
    length = np.linalg.norm(edges, axis=2)
    t = np.stack([-edges[..., 1], edges[..., 0]], axis=2) / length[..., None]
    coef = length / (2 * area[:, None])
    m00 = coef * t[..., 0] * t[..., 0]
    m11 = coef * t[..., 1] * t[..., 1]
    m10 = coef * t[..., 1] * t[..., 0]
    K = (
        k[:, 0, None, None] * m00[:, :, None] * m00[:, None, :]
        + k[:, 1, None, None] * m11[:, :, None] * m11[:, None, :]
        + k[:, 2, None, None] * m10[:, :, None] * m10[:, None, :]
    )
    return K * area[:, None, None]


# -- the solver -----------------------------------------------------------------------------------


class ClothSolver:
    """Simulates one garment against a static collider.

    Args:
        garment: the garment; its ``vertices`` are the start state, its pattern the rest shape.
        collider: the union field of the body and lower layers (None = free cloth).
        config: :class:`ClothConfig`.
        sew: open-seam mode: every vertex moves alone and springs pull seam pairs to
            ``sew_offsets``; otherwise each seam group moves as one (its current offsets kept).
        sew_offsets: target x_a − x_b per seam pair [n,3] (default zeros) in sewing mode.
        pinned: vertex indices held in place.
        holds: :class:`PlaneHolds`, vertices held to planes (a waistband at the waist's height).
        obstacles: (points [M,3], outward normals [M,3][, edges [K,2]]) the cloth's faces must
            not pass through: the body's and the lower layers' vertices; with edges (index pairs
            into the points, e.g. the body's mesh edges) also those edges must not cut the
            cloth's edges.  A point counts only where its surface faces the way the cloth rests
            (an arm beside a torso garment does not).
        device: Warp device (None = default).
    """

    def __init__(
        self,
        garment: Garment,
        collider: CollisionField | None = None,
        config: ClothConfig = ClothConfig(),
        *,
        sew: bool = False,
        sew_offsets: np.ndarray | None = None,
        pinned: np.ndarray | None = None,
        holds: PlaneHolds | None = None,
        obstacles: np.ndarray | None = None,
        device=None,
    ) -> None:
        self.garment = garment
        self.collider = collider
        self.config = config
        self.device = wp.get_device(device)
        self.sew = sew
        g, c = garment, config
        V, F = g.vertex_count, len(g.triangles)
        tri = g.triangles.astype(np.int64)
        edges, edge_faces, face_edges = g.topology
        dm_inv, rest_area = g.rest_frames
        fabrics = [p.fabric for p in g.panels]
        tp = g.triangle_panel
        k_stretch = np.array([[f.stretch_warp, f.stretch_weft, f.stretch_shear] for f in fabrics])[tp]
        k_bend = np.array([[f.bend_warp, f.bend_weft, f.bend_shear] for f in fabrics])[tp]
        per_vertex = lambda values, reduce: _per_vertex(tri, np.array(values)[tp], V, reduce)
        vertex_area = _per_vertex(tri, rest_area / 3, V, np.add)
        mass = _per_vertex(tri, rest_area * np.array([f.density for f in fabrics])[tp] / 3, V, np.add)
        friction = per_vertex([f.friction for f in fabrics], np.maximum)

        hinges = interior_hinges(tri, edges, edge_faces)
        interior = hinges[:, 3] >= 0
        tri_edges = face_edges[:, [1, 2, 0]].copy()  # the edge opposite vertex 0, 1, 2
        tri_edges[~interior[tri_edges]] = -1
        rest_angle = np.zeros(len(edges))
        if c.rest_curvature == "initial":
            rest_angle[interior] = hinge_angles_np(g.vertices, hinges[interior])
        K = bending_matrices(dm_inv, rest_area, k_bend)
        stencil = np.concatenate([tri, np.full((F, 3), -1)], axis=1)
        for i in range(3):
            e = tri_edges[:, i]
            has = e >= 0
            h = hinges[e[has]]
            in_tri = (h[:, 2:3] == tri[has]).any(axis=1)
            stencil[has, 3 + i] = np.where(in_tri, h[:, 3], h[:, 2])

        # nodes: seam groups (one degree of freedom each) or, while sewing, single vertices
        if sew:
            group = np.arange(V)
            pairs = g.seam_pairs.astype(np.int64)
            offsets = np.zeros((len(pairs), 3)) if sew_offsets is None else np.asarray(sew_offsets, float)
            if offsets.shape != (len(pairs), 3):
                raise BoltInputError(f"sew_offsets has shape {offsets.shape}, expected {(len(pairs), 3)}",
                                     element=f"garment {g.name!r}", fix="give one offset per seam pair")
            seam_hinges, seam_k = np.zeros((0, 4), dtype=np.int64), np.zeros(0)
        else:
            group = g.seam_group_of.astype(np.int64)
            pairs, offsets = np.zeros((0, 2), dtype=np.int64), np.zeros((0, 3))
            seam_hinges, seam_k = self._seam_hinges(edges, edge_faces, tri, rest_area, k_bend)
        self.seam_hinge_count = len(seam_hinges)
        _, node_of = np.unique(group, return_inverse=True)
        N = int(node_of.max()) + 1
        pinned_v = np.zeros(V, dtype=np.int32)
        if pinned is not None:
            pinned_v[np.asarray(pinned, dtype=np.int64)] = 1
        pinned_node = np.zeros(N, dtype=np.int32)
        np.maximum.at(pinned_node, node_of, pinned_v)

        # the node matrix pattern and each element block's slot in it
        sn = np.where(stencil >= 0, node_of[np.maximum(stencil, 0)], -1)
        keys = [_block_keys(sn, sn, N), _block_keys(node_of[seam_hinges], node_of[seam_hinges], N),
                _block_keys(node_of[pairs], node_of[pairs], N), np.arange(N) * (N + 1)]
        pattern = np.unique(np.concatenate([k.reshape(-1) for k in keys]))
        pattern = pattern[pattern >= 0]
        rows, cols = pattern // N, pattern % N
        self._indptr = np.searchsorted(rows, np.arange(N + 1)).astype(np.int32)
        self._indices = cols.astype(np.int32)
        self._block_rows, self._block_cols = rows, cols
        slot = lambda k: np.where(k >= 0, np.searchsorted(pattern, np.maximum(k, 0)), -1).astype(np.int32)
        pin_block = (pinned_node[rows] | pinned_node[cols]).astype(np.int32)
        pin_block[(rows == cols) & (pinned_node[rows] != 0)] = 2
        self.nnz_blocks = len(pattern)

        d = self.device
        arr = lambda a, dt: wp.array(np.ascontiguousarray(a), dtype=dt, device=d)
        cl = kernels.Cloth()
        cl.tri = arr(tri.astype(np.int32), wp.vec3i)
        cl.dm = arr(dm_inv.astype(np.float32), wp.mat22)
        cl.area = arr(rest_area.astype(np.float32), float)
        cl.k_stretch = arr(k_stretch.astype(np.float32), wp.vec3)
        cl.tri_edges = arr(tri_edges.astype(np.int32), wp.vec3i)
        cl.hinges = arr(np.maximum(hinges, 0).astype(np.int32), wp.vec4i)
        cl.rest_angle = arr(rest_angle.astype(np.float32), float)
        cl.k_bend = arr(K.astype(np.float32), wp.mat33)
        cl.stencil = arr(stencil.astype(np.int32), int)
        cl.tri_slots = arr(slot(keys[0]), int)
        cl.seam_hinges = arr(seam_hinges.astype(np.int32).reshape(-1, 4), wp.vec4i)
        cl.seam_k = arr(seam_k.astype(np.float32), float)
        cl.seam_rest = arr(np.zeros(len(seam_hinges), np.float32), float)
        cl.seam_slots = arr(slot(keys[1]).reshape(-1, 4, 4), int)
        cl.sew_pairs = arr(pairs.astype(np.int32).reshape(-1, 2), wp.vec2i)
        cl.sew_offset = arr(offsets.astype(np.float32).reshape(-1, 3), wp.vec3)
        cl.sew_slots = arr(slot(keys[2]).reshape(-1, 2, 2), int)
        cl.node_of = arr(node_of.astype(np.int32), int)
        cl.diag_slot = arr(slot(node_of * (N + 1)), int)
        cl.mass = arr(mass.astype(np.float32), float)
        cl.vertex_area = arr(vertex_area.astype(np.float32), float)
        cl.friction = arr((c.friction_scale * friction).astype(np.float32), float)
        cl.radius = arr(contact_clearance(g, c).astype(np.float32), float)
        cl.pinned = arr(pinned_v, int)
        hold_n, hold_d, hold_k = np.zeros((V, 3), np.float32), np.zeros(V, np.float32), np.zeros(V, np.float32)
        hold_two = np.zeros(V, np.int32)
        if holds is not None and len(holds.vertices):
            hv = np.asarray(holds.vertices, np.int64)
            if hv.min() < 0 or hv.max() >= V:
                raise BoltInputError(f"a held vertex is not one of the garment's {V}", element="holds",
                                     fix="hold vertices of this garment")
            hold_n[hv], hold_d[hv], hold_k[hv] = holds.normals, holds.offsets, holds.stiffness
            hold_two[hv] = holds.two_sided
        cl.hold_normal = arr(hold_n, wp.vec3)
        cl.hold_offset = arr(hold_d, float)
        cl.hold_k = arr(hold_k, float)
        cl.hold_two_sided = arr(hold_two, int)
        self._cl = cl
        self._pin_block = arr(pin_block, int)
        self._pinned_node = arr(pinned_node, int)
        self._has_pins = bool(pinned_node.any())

        p = kernels.Params()
        p.h = c.dt
        p.gravity = wp.vec3(*c.gravity)
        p.contact_k = c.contact_stiffness
        p.contact_damping = c.contact_damping
        p.friction_eps = c.friction_eps
        p.self_k = c.self_stiffness
        # a clearance wider than the mesh's own spacing would hold neighbouring rows apart
        rest_edges = np.linalg.norm(g.pattern[edges[:, 0]] - g.pattern[edges[:, 1]], axis=1)
        self.self_radius = min(c.self_radius, 0.4 * float(np.median(rest_edges)))
        p.self_radius = self.self_radius
        p.obstacle_radius = c.obstacle_radius
        p.sew_k = c.sew_stiffness
        p.reg = 0.0
        p.margin = c.contact_margin
        self._p = p

        ct = kernels.Contacts()
        ct.depth = wp.full(V, kernels.BIG, dtype=float, device=d)
        ct.normal = wp.zeros(V, dtype=wp.vec3, device=d)
        ct.touch = wp.zeros(V, dtype=int, device=d)
        cap = max(1024, V * c.self_capacity)
        ct.point = wp.zeros(cap, dtype=int, device=d)
        ct.tri = wp.zeros(cap, dtype=int, device=d)
        ct.bary = wp.zeros(cap, dtype=wp.vec3, device=d)
        ct.cnormal = wp.zeros(cap, dtype=wp.vec3, device=d)
        ct.count = wp.zeros(1, dtype=int, device=d)
        if obstacles is None:
            obstacles = (np.zeros((0, 3)), np.zeros((0, 3)))
        points, normals = (np.asarray(a, dtype=np.float64).reshape(-1, 3) for a in obstacles[:2])
        obstacle_edges = np.asarray(obstacles[2] if len(obstacles) > 2 else np.zeros((0, 2)), np.int64).reshape(-1, 2)
        if len(obstacle_edges) and (obstacle_edges.min() < 0 or obstacle_edges.max() >= len(points)):
            raise BoltInputError("an obstacle edge names a point that is not there", element=f"garment {g.name!r}",
                                 fix="give obstacle edges as pairs of indices into the obstacle points")
        if points.shape != normals.shape:
            raise BoltInputError(f"{len(points)} obstacle points but {len(normals)} normals",
                                 element=f"garment {g.name!r}", fix="give one outward normal per obstacle point")
        ct.obstacle = arr(points.astype(np.float32), wp.vec3)
        ct.obstacle_normal = arr(normals.astype(np.float32), wp.vec3)
        # the points an obstacle edge joins (the body's surface) take the obstacle_cone rule; lone
        # points (a lower layer's vertices) do not
        on_surface = np.zeros(len(points), dtype=np.int32)
        on_surface[obstacle_edges.reshape(-1)] = 1
        self._on_surface = arr(on_surface, int)
        self._c = ct
        self._distance = wp.zeros(V, dtype=float, device=d)
        self._found = wp.zeros(1, dtype=int, device=d)
        self.touch_solves = 0

        self.x = arr(g.vertices.astype(np.float32), wp.vec3)
        self.v = wp.zeros(V, dtype=wp.vec3, device=d)
        self._x_step = wp.zeros_like(self.x)
        self._x0 = wp.zeros_like(self.x)
        self._y = wp.zeros_like(self.x)
        self._values = wp.zeros(self.nnz_blocks, dtype=wp.mat33, device=d)
        self._grad = wp.zeros(N, dtype=wp.vec3, device=d)
        self._dx = wp.zeros(N, dtype=wp.vec3, device=d)
        self._scale = wp.ones(N, dtype=float, device=d)
        self._energy = wp.zeros(1, dtype=wp.float64, device=d)
        self._moved = wp.zeros(1, dtype=int, device=d)
        self._largest = wp.zeros(1, dtype=float, device=d)
        self._self_mesh = None
        seam_group = g.seam_group_of.astype(np.int64)
        self._seam_group = arr(seam_group.astype(np.int32), int)
        self._near_groups = arr(_near_groups(edges, seam_group, V), int)
        self._vertex_panel = arr(g.vertex_panel.astype(np.int32), int)
        if c.self_collision or len(points):
            self._self_mesh = wp.Mesh(points=self.x, indices=arr(tri.astype(np.int32).reshape(-1), int))
        self._ec = None
        self.edge_contacts = 0
        cloth_edges = c.self_collision and c.edge_contact != "off"
        if cloth_edges or len(obstacle_edges):
            if not cloth_edges:
                search = np.zeros(0, dtype=np.int64)
            elif c.edge_contact == "all":
                search = np.arange(len(edges))
            else:
                search = np.flatnonzero(edge_faces[:, 1] < 0)
            ec = kernels.EdgeContacts()
            ec.edges = arr(edges.astype(np.int32), wp.vec2i)
            ec.face_edges = arr(face_edges.astype(np.int32), wp.vec3i)
            ec.first_face = arr(edge_faces[:, 0].astype(np.int32), int)
            listed = np.zeros(len(edges), dtype=np.int32)
            listed[search] = 1
            ec.listed = arr(listed, int)
            ec.obstacle_edges = arr(obstacle_edges.astype(np.int32), wp.vec2i)
            cap = max(1024, 4 * len(search))
            ec.pair = wp.zeros(cap, dtype=wp.vec2i, device=d)
            ec.st = wp.zeros(cap, dtype=wp.vec2, device=d)
            ec.normal = wp.zeros(cap, dtype=wp.vec3, device=d)
            ec.count = wp.zeros(1, dtype=int, device=d)
            self._ec = ec
            self._edge_search = arr(search.astype(np.int32), int)
        self._indptr_wp = arr(self._indptr, int)
        self._indices_wp = arr(self._indices, int)
        self._node_size = arr(np.bincount(node_of, minlength=N).astype(np.int32), int)
        self._node_diag = arr(slot(np.arange(N) * (N + 1)), int)
        self._cg = {k: wp.zeros(N, dtype=wp.vec3, device=d) for k in ("r", "z", "p", "ap")}
        self._cg["inv"] = wp.zeros(N, dtype=wp.mat33, device=d)
        # fixed-order CG reductions: one part (a sequential sum) on the CPU, where a kernel runs
        # on one thread anyway; on a GPU enough parts to keep its threads busy
        self._cg_parts = min(N, c.cg_parts or (1 if wp.get_device(d).is_cpu else 1024))
        self._cg_chunk = -(-N // self._cg_parts)
        self._cg["parts"] = wp.zeros((self._cg_parts, 2), dtype=wp.float64, device=d)
        self._cg["state"] = wp.zeros(8, dtype=wp.float64, device=d)
        self._cg_check = c.cg_check_every or (1 if wp.get_device(d).is_cpu else 8)
        self.cg_iterations = 0
        self.rejected_steps = 0
        self.vertex_count, self.node_count = V, N
        self.self_contacts = 0
        self.contact_capacity_grown = 0
        self._last_move = c.max_step_move

    # -- set-up pieces -----------------------------------------------------------------------

    def _seam_hinges(self, edges, edge_faces, tri, rest_area, k_bend):
        """Angle springs across each sewn pair of outline edges (pieces sewn on top excepted)."""
        g = self.garment
        lookup = {(int(a), int(b)): e for e, (a, b) in enumerate(edges)}
        out, ks = [], []
        for seam in g.seams:
            a, b = seam.side_a, seam.side_b
            for i in range(len(a) - 1):
                ea = lookup.get((min(a[i], a[i + 1]), max(a[i], a[i + 1])))
                eb = lookup.get((min(b[i], b[i + 1]), max(b[i], b[i + 1])))
                if ea is None or eb is None or edge_faces[ea, 1] >= 0 or edge_faces[eb, 1] >= 0:
                    continue  # not a pair of outline edges (a piece sewn on top of a panel)
                if np.linalg.norm(g.seam_offsets[a[i]] - g.seam_offsets[b[i]]) > 1e-6:
                    continue
                fa, fb = tri[edge_faces[ea, 0]], tri[edge_faces[eb, 0]]
                ra = int(np.flatnonzero(fa == a[i])[0])
                forward = fa[(ra + 1) % 3] == a[i + 1]
                rb = int(np.flatnonzero(fb == b[i])[0])
                if (fb[(rb + 1) % 3] == b[i + 1]) == forward:
                    continue  # the two panels face opposite ways here: no flat rest angle exists
                x1, x2 = (a[i], a[i + 1]) if forward else (a[i + 1], a[i])
                length2 = float(np.sum((g.pattern[a[i + 1]] - g.pattern[a[i]]) ** 2))
                fa_i, fb_i = edge_faces[ea, 0], edge_faces[eb, 0]
                kb = 0.5 * (k_bend[fa_i, :2].mean() + k_bend[fb_i, :2].mean())
                out.append((x1, x2, int(fa.sum() - a[i] - a[i + 1]), int(fb.sum() - b[i] - b[i + 1])))
                ks.append(self.config.seam_bend_scale * kb * 3.0 * length2 / (rest_area[fa_i] + rest_area[fb_i]))
        return np.array(out, dtype=np.int64).reshape(-1, 4), np.array(ks)

    # -- the implicit step ---------------------------------------------------------------------

    def _evaluate(self, x: wp.array, assemble: bool, inertia: bool = True) -> float:
        d, cl, p, c = self.device, self._cl, self._p, self._c
        self._energy.zero_()
        if assemble:
            self._values.zero_()
            self._grad.zero_()
        a = int(assemble)
        out = [self._values, self._grad, self._energy]
        wp.launch(kernels.triangle_kernel, dim=len(self.garment.triangles), device=d, inputs=[cl, x, a] + out)
        n_seam = cl.seam_hinges.shape[0] + cl.sew_pairs.shape[0]
        if n_seam:
            wp.launch(kernels.seam_kernel, dim=n_seam, device=d, inputs=[cl, p, x, a] + out)
        wp.launch(kernels.vertex_kernel, dim=self.vertex_count, device=d,
                  inputs=[cl, p, c, x, self._x_step, self._y, int(inertia), a] + out)
        if inertia and self._self_mesh is not None and self.self_contacts:
            wp.launch(contact_kernels.self_contact_kernel, dim=min(self.self_contacts, c.point.shape[0]), device=d,
                      inputs=[cl, p, c, x, a] + out)
        if inertia and self._ec is not None and self.edge_contacts:
            wp.launch(contact_kernels.edge_contact_kernel, dim=self.edge_contacts, device=d,
                      inputs=[cl, p, c, self._ec, x, a] + out)
        if assemble and self._has_pins:
            wp.launch(contact_kernels.pin_kernel, dim=self.nnz_blocks, device=d,
                      inputs=[self._pin_block, self._values, self._grad, self._pinned_node])
        return float(self._energy.numpy()[0])

    def _solve(self) -> int:
        """dx = −H⁻¹ g on the node matrix; returns the CG iterations (0 for LU)."""
        cfg, d, n = self.config, self.device, self.node_count
        if self.config.linear_solver == "lu":
            import scipy.sparse as sp
            import scipy.sparse.linalg as spl

            vals = self._values.numpy().astype(np.float64)
            A = sp.bsr_matrix((vals, self._indices, self._indptr), shape=(3 * n, 3 * n)).tocsc()
            rhs = -self._grad.numpy().astype(np.float64).reshape(-1)
            lu = spl.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
            self._dx.assign(lu.solve(rhs).reshape(-1, 3).astype(np.float32))
            return 0
        w, parts, chunk = self._cg, self._cg["parts"], self._cg_chunk
        P, state, limit = self._cg_parts, self._cg["state"], cfg.cg_iterations
        wp.launch(cg_kernels.invert_diagonal_kernel, dim=n, device=d, inputs=[self._values, self._node_diag, w["inv"]])
        wp.launch(cg_kernels.cg_init_kernel, dim=P, device=d,
                  inputs=[self._grad, w["inv"], w["r"], w["z"], w["p"], self._dx, n, chunk, parts])
        wp.launch(cg_kernels.cg_start_kernel, dim=1, device=d, inputs=[parts, cfg.cg_tolerance**2, limit, state])
        launched = 0
        while True:
            for _ in range(min(self._cg_check, limit - launched)):
                wp.launch(cg_kernels.cg_spmv_kernel, dim=n, device=d,
                          inputs=[state, self._indptr_wp, self._indices_wp, self._values, w["p"], w["ap"]])
                wp.launch(cg_kernels.cg_pap_kernel, dim=P, device=d, inputs=[state, w["p"], w["ap"], n, chunk, parts])
                wp.launch(cg_kernels.cg_alpha_kernel, dim=1, device=d, inputs=[parts, state])
                wp.launch(cg_kernels.cg_update_kernel, dim=P, device=d,
                          inputs=[state, w["p"], w["ap"], w["inv"], self._dx, w["r"], w["z"], n, chunk, parts])
                wp.launch(cg_kernels.cg_beta_kernel, dim=1, device=d, inputs=[parts, limit, state])
                wp.launch(cg_kernels.cg_direction_kernel, dim=n, device=d, inputs=[state, w["z"], w["p"]])
                launched += 1
            scalars = state.numpy()  # the one read-back, every few iterations
            if scalars[cg_kernels.CG_ACTIVE] == 0.0 or launched >= limit:
                return int(scalars[cg_kernels.CG_ITERATIONS])

    def _relax(self, factor: float) -> None:
        """Shrink the Levenberg–Marquardt term by ``factor``, to zero once it is below ½."""
        p = self._p
        p.reg = 0.0 if p.reg < 0.5 else p.reg * factor

    def _newton_iteration(self) -> bool:
        """One damped Newton iteration with a backtracking line search.  A step the line search
        rejects is retried with a Levenberg–Marquardt term (a multiple of the inertia) until it
        is accepted; the term shrinks again after full steps.  Returns whether x moved."""
        c, d, V = self.config, self.device, self.vertex_count
        p = self._p
        for _ in range(c.max_retries + 1):
            e0 = self._evaluate(self.x, assemble=True)
            self.cg_iterations += self._solve()
            for _ in range(c.touch_passes if self.collider is not None else 0):
                self._found.zero_()
                wp.launch(contact_kernels.predict_touch_kernel, dim=V, device=d,
                          inputs=[self._dx, self._cl.node_of, self._c, self.x, self._x_step, c.contact_margin,
                                  self._found])
                if int(self._found.numpy()[0]) == 0:
                    break
                self._evaluate(self.x, assemble=True)
                self.cg_iterations += self._solve()
                self.touch_solves += 1
            noise = 1e-6 * abs(e0) + 1e-12  # round-off of a float32 state summed over the elements
            grad = self._grad.numpy().astype(np.float64)
            predicted = float(np.sum(grad * self._dx.numpy()))
            if predicted > -noise:
                # even the unfiltered Newton move cannot lower the energy beyond round-off: at rest
                self._relax(0.5)
                return False
            # the filters cut moves per node; a pair whose nodes were cut by different amounts
            # can still overshoot, so they run again on the cut move
            for _ in range(c.filter_passes):
                self._scale.fill_(1.0)
                if self.collider is not None:
                    wp.launch(contact_kernels.contact_filter_kernel, dim=V, device=d,
                              inputs=[self._dx, self._cl.node_of, self._node_size, self._c, self.x, self._x_step,
                                      c.contact_slack, self._scale])
                if self.self_contacts:
                    wp.launch(contact_kernels.self_filter_kernel, dim=self.self_contacts, device=d,
                              inputs=[self._cl, p, self._c, self.x, self._dx, c.contact_slack, self._scale])
                if self.edge_contacts:
                    wp.launch(contact_kernels.edge_filter_kernel, dim=self.edge_contacts, device=d,
                              inputs=[self._cl, p, self._c, self._ec, self.x, self._dx, c.contact_slack,
                                      self._scale])
                wp.launch(contact_kernels.clamp_kernel, dim=self.node_count, device=d,
                          inputs=[self._dx, self._scale, c.max_step_move])
            if float(np.sum(grad * self._dx.numpy())) > -noise:
                # what the contacts let through is no descent: the cloth rests against them (a
                # Levenberg–Marquardt term would only shrink a move the filters cut anyway)
                self._relax(0.5)
                return False
            wp.copy(self._x0, self.x)
            alpha = 1.0
            for _ in range(c.line_search_steps):
                wp.launch(contact_kernels.apply_kernel, dim=V, device=d,
                          inputs=[self._x0, self._dx, self._cl.node_of, alpha, self.x])
                if self._evaluate(self.x, assemble=False) <= e0 + noise:
                    shrink = 0.1 if alpha == 1.0 else 0.5
                    self._relax(shrink)
                    return True
                alpha *= 0.5
            wp.copy(self.x, self._x0)
            self.rejected_steps += 1
            if predicted > -c.rest_noise_factor * noise:
                # a move worth a few round-offs that no step length makes good: the energy's
                # round-off, not the model, decides here, so the cloth is at rest
                self._relax(0.5)
                return False
            p.reg = max(1.0, 4.0 * p.reg)
        # no step length under any damping lowers the energy: a minimum to within round-off (a
        # contact's kink), so the cloth is at rest and the next step starts undamped
        p.reg = 0.0
        return False

    def _grow(self, holder, fields, found: int) -> None:
        """Enlarge the pair arrays ``fields`` ((name, dtype), ...) of ``holder`` to hold ``found``
        pairs with room to spare, so that no contact is dropped."""
        cap = int(1.5 * found)
        for name, dtype in fields:
            setattr(holder, name, wp.zeros(cap, dtype=dtype, device=self.device))
        self.contact_capacity_grown += 1

    def _detect_contacts(self, ahead: float) -> int:
        """Cloth–cloth and obstacle–face pairs near enough to touch within this step (``ahead``:
        how far the cloth may move); the pair arrays grow when they overflow."""
        c, d, V = self.config, self.device, self.vertex_count
        while True:
            self._c.count.zero_()
            if c.self_collision:
                wp.launch(contact_kernels.detect_self_kernel, dim=V, device=d,
                          inputs=[self._self_mesh.id, self.x, self._cl.tri, self._seam_group, self._near_groups,
                                  self.self_radius + 2.0 * ahead, self.self_radius + 0.002, self._vertex_panel,
                                  int(c.self_collision_scope == "panel"), self._c])
            if self._c.obstacle.shape[0]:
                wp.launch(contact_kernels.detect_obstacle_kernel, dim=self._c.obstacle.shape[0], device=d,
                          inputs=[self._self_mesh.id, self.x, self._cl.tri, c.obstacle_radius + 2.0 * ahead,
                                  int(c.obstacle_cone), self._on_surface, self._c])
            found = int(self._c.count.numpy()[0])
            if found <= self._c.point.shape[0]:
                return found
            self._grow(self._c, (("point", int), ("tri", int), ("bary", wp.vec3), ("cnormal", wp.vec3)), found)

    def _detect_edge_contacts(self, ahead: float) -> int:
        """Edge pairs near enough to touch within this step (same look-ahead as the point
        pairs); the arrays grow when they overflow."""
        c, d, ec = self.config, self.device, self._ec
        while True:
            ec.count.zero_()
            if self._edge_search.shape[0]:
                wp.launch(contact_kernels.detect_edge_kernel, dim=self._edge_search.shape[0], device=d,
                          inputs=[self._self_mesh.id, self.x, self._seam_group, self._near_groups, self._edge_search,
                                  self.self_radius + 2.0 * ahead, self.self_radius + 0.002, self._vertex_panel,
                                  int(c.self_collision_scope == "panel"), ec])
            if ec.obstacle_edges.shape[0]:
                wp.launch(contact_kernels.detect_obstacle_edge_kernel, dim=ec.obstacle_edges.shape[0], device=d,
                          inputs=[self._self_mesh.id, self.x, c.obstacle_radius + 2.0 * ahead,
                                  int(c.obstacle_cone), self._c, ec])
            found = int(ec.count.numpy()[0])
            if found <= ec.pair.shape[0]:
                return found
            self._grow(ec, (("pair", wp.vec2i), ("st", wp.vec2), ("normal", wp.vec3)), found)

    def step(self) -> tuple[float, float, int]:
        """One implicit Euler step; returns (moving fraction, largest move [m], self-contacts)."""
        c, d, V = self.config, self.device, self.vertex_count
        wp.launch(contact_kernels.begin_step_kernel, dim=V, device=d,
                  inputs=[self.x, self.v, c.dt, wp.vec3(*c.gravity), self._cl.pinned],
                  outputs=[self._x_step, self._y])
        if self.collider is not None:
            self.collider.query_wp(self.x, self._distance, self._c.normal)
            wp.launch(contact_kernels.body_depth_kernel, dim=V, device=d,
                      inputs=[self._distance, self._cl.radius], outputs=[self._c.depth])
            self._c.touch.zero_()
        self.self_contacts = 0
        self.edge_contacts = 0
        if self._self_mesh is not None:
            self._self_mesh.refit()
            # look ahead by what the cloth may move this step: twice the last step's largest
            # move, at least 1 mm, at most the step's move limit
            ahead = min(c.max_step_move, 2.0 * self._last_move + 0.001)
            self.self_contacts = self._detect_contacts(ahead)
            if self._ec is not None:
                self.edge_contacts = self._detect_edge_contacts(ahead)
        for _ in range(c.newton_iterations):
            self._newton_iteration()
        self._moved.zero_()
        self._largest.zero_()
        wp.launch(contact_kernels.end_step_kernel, dim=V, device=d,
                  inputs=[self.x, self._x_step, c.dt, 1.0 - c.damping, c.settle_move],
                  outputs=[self.v, self._moved, self._largest])
        moved, self._last_move = int(self._moved.numpy()[0]), float(self._largest.numpy()[0])
        return moved / V, self._last_move, self.self_contacts

    def run(self, max_steps: int | None = None, until=None) -> SimulationResult:
        """Steps until the cloth settles (or ``until(solver)`` is true), at most ``max_steps``."""
        c = self.config
        budget = c.max_steps if max_steps is None else max_steps
        result = SimulationResult(positions=np.zeros((0, 3)), steps=0, settled=False, seconds=0.0)
        t0 = time.perf_counter()
        calm = 0
        for step in range(budget):
            moving, largest, pairs = self.step()
            result.moving_fraction.append(moving)
            result.max_move.append(largest)
            result.self_contacts.append(pairs)
            result.steps = step + 1
            # a step slowed by the Levenberg–Marquardt term is not evidence of rest
            calm = calm + 1 if moving < c.settle_fraction and self._p.reg == 0.0 else 0
            if step + 1 >= c.min_steps:
                done = until(self) if until is not None else calm >= c.settle_steps
                if done:
                    result.settled = True
                    break
        result.seconds = time.perf_counter() - t0
        result.positions = self.positions()
        result.contact_growths = self.contact_capacity_grown
        return result

    def positions(self) -> np.ndarray:
        return self.x.numpy().astype(np.float64)

    def set_sew_offsets(self, offsets: np.ndarray) -> None:
        """New targets x_a − x_b for the sewing springs (sewing mode), one per seam pair."""
        offsets = np.asarray(offsets, dtype=np.float32).reshape(-1, 3)
        if offsets.shape[0] != self._cl.sew_offset.shape[0]:
            raise BoltInputError(f"{offsets.shape[0]} sew offsets for {self._cl.sew_offset.shape[0]} sewing springs",
                                 element=f"garment {self.garment.name!r}", fix="give one offset per seam pair")
        self._cl.sew_offset.assign(offsets)

    # -- diagnostics (tests) -------------------------------------------------------------------

    def energy(self, x: np.ndarray | None = None) -> float:
        """Elastic (stretch, bending, seam bending, sewing) + gravity potential energy [J] at x."""
        xs = self.x if x is None else wp.array(np.asarray(x, np.float32), dtype=wp.vec3, device=self.device)
        return self._evaluate(xs, assemble=False, inertia=False)

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """Per-node gradient of :meth:`energy` at x [N,3]."""
        xs = wp.array(np.asarray(x, np.float32), dtype=wp.vec3, device=self.device)
        self._evaluate(xs, assemble=True, inertia=False)
        return self._grad.numpy().astype(np.float64)


def rest_model(config: ClothConfig) -> ClothConfig:
    """``config`` with the contact model a garment ends at rest in, and the drift check measures it
    in: every cloth edge against every other (``edge_contact="all"``, the untangling's settling
    has it; the settling before has the open borders' only, which is faster) and obstacle pairs
    along the normal only (``obstacle_cone``).  A garment that came to rest held by the
    untangling's edge pairs moved p99 4.2 mm, max 17 mm in a drift check without them and
    0.00 mm with them (rand_s01025 at 1.5 cm)."""
    return dataclasses.replace(config, edge_contact="all", obstacle_cone=True)


def come_to_rest(garment: Garment, collider, config: ClothConfig, *, obstacles=None, device=None) -> SimulationResult:
    """The rest phase: ``garment`` (settled) stepped on until at rest by ``config``'s rest
    thresholds (``rest_move``, ``rest_fraction``, at most ``rest_steps`` steps) in the
    :func:`rest_model`; the result's ``settled`` says whether it came to rest."""
    rest = dataclasses.replace(rest_model(config), settle_move=config.rest_move, settle_fraction=config.rest_fraction,
                               max_steps=config.rest_steps, min_steps=min(config.settle_steps, config.rest_steps))
    return ClothSolver(garment, collider, rest, obstacles=obstacles, device=device).run()


def contact_clearance(garment: Garment, config: ClothConfig) -> np.ndarray:
    """Per vertex, how far the cloth rests off the collider [m]: half the thickest fabric at the
    vertex plus ``config.contact_offset``."""
    tri = garment.triangles.astype(np.int64)
    thickness = np.array([p.fabric.thickness for p in garment.panels])[garment.triangle_panel]
    return _per_vertex(tri, thickness, garment.vertex_count, np.maximum) * 0.5 + config.contact_offset


def _per_vertex(tri: np.ndarray, per_triangle: np.ndarray, n: int, reduce) -> np.ndarray:
    out = np.zeros(n)
    reduce.at(out, tri.reshape(-1), np.repeat(per_triangle, 3))
    return out


def _near_groups(edges: np.ndarray, group: np.ndarray, n: int, width: int = 16) -> np.ndarray:
    """Per vertex, its seam group and those of its sewn mesh neighbours [n, width] (-1 padded):
    a triangle holding one of these is adjacent to the vertex, directly or across a seam."""
    sewn = np.bincount(group, minlength=n)[group] > 1
    e0, e1 = edges[:, 0], edges[:, 1]
    to0, to1 = sewn[e1], sewn[e0]  # neighbour e1 of e0 is sewn / neighbour e0 of e1 is sewn
    a = np.concatenate([np.arange(n), e0[to0], e1[to1]])
    b = np.concatenate([group, group[e1[to0]], group[e0[to1]]])
    ab = np.unique(np.stack([a, b], axis=1), axis=0)
    start = np.searchsorted(ab[:, 0], np.arange(n))
    rank = np.arange(len(ab)) - start[ab[:, 0]]
    keep = rank < width
    out = np.full((n, width), -1, dtype=np.int32)
    out[ab[keep, 0], rank[keep]] = ab[keep, 1]
    return out


def _block_keys(rows: np.ndarray, cols: np.ndarray, n: int) -> np.ndarray:
    """Keys r·n + c of all blocks (i, j) of each element's node lists [E,k] (-1 = absent)."""
    r = rows[:, :, None]
    c = cols[:, None, :]
    return np.where((r >= 0) & (c >= 0), r * n + c, -1)


def simulate(garment: Garment, collider: CollisionField | None = None, config: ClothConfig = ClothConfig(),
             **kwargs) -> SimulationResult:
    """Drape ``garment`` against ``collider`` to static equilibrium (see :class:`ClothSolver`)."""
    return ClothSolver(garment, collider, config, **kwargs).run()
