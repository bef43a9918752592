"""Garment transfer 3D: the displacement field around the body (paper §4.1).

The displacement ``u`` that takes the source body onto the target body is extended to the space
around the body as a viscous, weakly and unilaterally compressible flow, and every garment vertex
is moved by ``u`` at its position. ``u`` minimizes

    E(u) = ½ ν ∫ D(u) : D(u)  +  ½ β ∫_{∂Ω_g} |u − u_body(Π(x))|²  +  (1/2γ) Σ_c |c| min(0, J_c(u) − 1)²

whose optimality conditions are the paper's viscous flow with the boundary condition (3) and the
unilateral compression term (2), with the pressure p_c = −min(0, J_c − 1)/γ eliminated. Notation:
ν the viscosity, D(u) = ½(∇u + ∇uᵀ), γ the compliance (0.01), J_c the mean of det(∇u + I) over
cell c, β the weight of the weak boundary condition, ∂Ω_g the quadrature points of the grid cells
that intersect the body, Π(x) the closest body point of x (a point inside the body carries the
condition at x, a point outside at Π(x): the paper's inside/outside rule).

Discretization (warp.fem): a sparse regular grid (``fem.Nanogrid``) of the cells within a band
around the source body wide enough to contain the garments; trilinear (Q1) vector displacement,
piecewise-constant (P0) pressure. Because the pressure block γ|c| is diagonal, the pressure is
eliminated cell by cell, which leaves the Schur complement

    S = A_ν + A_β + Bᵀ W B,    W = diag(a_c / (γ |c|)),   a_c = 1 if J_c < 1 else 0,

symmetric positive definite in the displacement alone, solved by preconditioned conjugate
gradients (block Jacobi by default, or a geometric multigrid V-cycle on the grid hierarchy).
Eq. (2) is solved by fixed-point iterations: at each one the compression term is linearized
around the current field (active cells a_c and bias b_c = (J_c − 1) − ⟨∇·u⟩_c, so that the
linear term equals the nonlinear one at the current field), S u = f − Bᵀ(W|c| b) is solved, and
the step towards its solution is halved until the energy E does not increase (the active set
otherwise flip-flops between iterations).

Outer loop: body and garments are displaced by the field, the displaced body is compared with the
target body and, while the discrepancy exceeds the tolerance, the problem is solved again from the
displaced body (a new band around it) for the remaining displacement.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
import warp as wp
import warp.sparse as wps
from warp import fem
from warp.optim.linear import LinearOperator, cg

from ..model.body import Body, check_same_topology, transfer_body
from ..model.errors import BoltInputError
from ..model.garment import Garment
from . import field_kernels as k

_GAUSS_1D = (0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0))
_GAUSS_3D = np.array([(a, b, c) for a in _GAUSS_1D for b in _GAUSS_1D for c in _GAUSS_1D], np.float32)


class GarmentOutsideBandError(BoltInputError):
    """A garment vertex too far from the source body for the field's band (§4.1)."""


@dataclass(frozen=True)
class TransferConfig:
    """Options of the displacement-field transfer (§4.1). Lengths in metres.

    Attributes:
        cell_size: edge of a grid cell h [m].
        band_margin: added to the garments' largest distance from the body to get the band
            width outside the body [m]; the band also always covers two cells.
        band_max: largest accepted band width [m]: a garment vertex farther than
            ``band_max - band_margin`` from the source body is an error.
        viscosity: ν, weight of the symmetric-gradient term [-] (the scale of the problem is set
            by ν relative to 1/γ and β).
        compliance: γ of eq. (1)–(2) [-]; 0.01 in the paper.
        boundary_weight: β·h²/ν, the dimensionless weight of the weak boundary condition (3).
        unilateral: True for the nonlinear unilateral term of eq. (2); False for the linear
            compressibility of eq. (1), which also resists stretching.
        compression: False drops the pressure term entirely (viscosity and boundary only; used to
            measure what the compression term does).
        fixed_point_iterations: cap on the fixed-point iterations of eq. (2) per field solve.
        fixed_point_tol: stop the fixed-point iterations when no vertex of the field moves more
            than this between two iterations [m].
        outer_iterations: cap on the outer iterations (solve, displace, compare, restart).
        outer_tol: the outer loop stops when the ``outer_quantile`` quantile of the distances of
            the displaced source-body vertices to their targets is below this [m].
        outer_quantile: which quantile of the body discrepancy the tolerance applies to [-]. Not
            the maximum: where the body pinches (armpits, crotch, under the chin) two body parts
            share a cell and the compression term keeps the field from following the body
            exactly, by design.
        cg_tol: relative residual at which CG stops [-].
        cg_max_iterations: cap on CG iterations per linear solve.
        preconditioner: ``"diagonal"`` (block Jacobi) or ``"multigrid"`` (geometric V-cycle on
            the grid hierarchy: 3–10× fewer CG iterations, but slower per iteration and to set up
            on CPU; see docs/transfer.md for the measurements).
        coarse_node_count: the hierarchy stops at a grid with at most this many nodes, solved by
            a dense Cholesky factorization.
        smoothing_steps: block-Jacobi sweeps before and after each coarse correction.
        device: Warp device; None = ``wp.get_device()``.
    """

    cell_size: float = 0.02
    band_margin: float = 0.02
    band_max: float = 0.30
    viscosity: float = 1.0
    compliance: float = 0.01
    boundary_weight: float = 100.0
    unilateral: bool = True
    compression: bool = True
    fixed_point_iterations: int = 4
    fixed_point_tol: float = 1e-3
    outer_iterations: int = 3
    outer_tol: float = 4e-3
    outer_quantile: float = 0.95
    cg_tol: float = 1e-4
    cg_max_iterations: int = 400
    preconditioner: str = "diagonal"
    coarse_node_count: int = 1200
    smoothing_steps: int = 2
    device: str | None = None

    def __post_init__(self) -> None:
        positive = ("cell_size", "band_margin", "band_max", "viscosity", "compliance", "boundary_weight",
                    "fixed_point_tol", "outer_tol", "outer_quantile", "cg_tol")
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise BoltInputError(f"{name} = {value!r} must be a positive number", element=f"TransferConfig.{name}",
                                     fix="see the units in TransferConfig's docstring")
        for name in ("fixed_point_iterations", "outer_iterations", "cg_max_iterations", "coarse_node_count",
                     "smoothing_steps"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise BoltInputError(f"{name} = {value!r} must be a positive integer",
                                     element=f"TransferConfig.{name}", fix="give a count of at least 1")
        if self.outer_quantile > 1.0:
            raise BoltInputError(f"outer_quantile = {self.outer_quantile!r} must be in (0, 1]",
                                 element="TransferConfig.outer_quantile", fix="e.g. 0.95, or 1.0 for the maximum")
        if self.preconditioner not in ("multigrid", "diagonal"):
            raise BoltInputError(f"unknown preconditioner {self.preconditioner!r}",
                                 element="TransferConfig.preconditioner", fix="use 'multigrid' or 'diagonal'")
        if self.band_max <= self.band_margin + 2 * self.cell_size:
            raise BoltInputError(f"band_max {self.band_max} m leaves no room for a garment",
                                 element="TransferConfig.band_max",
                                 fix="make band_max larger than band_margin + 2 cell sizes")


@dataclass(frozen=True)
class FieldSolve:
    """Statistics of one field solve (one outer iteration).

    Attributes:
        discrepancy: the ``outer_quantile`` quantile of the distances of the displaced
            source-body vertices to their targets after this solve [m].
        discrepancy_max, discrepancy_mean: their maximum and mean [m].
        band_outside, band_inside: band widths outside and inside the body [m].
        cell_count, boundary_cell_count, dof_count: active cells, cells carrying the boundary
            condition, scalar displacement unknowns.
        fixed_point_iterations: fixed-point iterations of eq. (2) done.
        fixed_point_changes: largest change of the field [m] at each fixed-point iteration.
        energies: the discrete energy before the first and after each accepted fixed-point
            step (non-increasing: a step is halved, down to 1/16, until the energy does not
            increase; the iterations stop when no such step is found).
        cg_iterations: CG iterations of each fixed-point iteration.
        compressed_cells: cells with det(∇u + I) < 1 at the last linearization.
        seconds: wall time per stage [s] (grid, assemble, preconditioner, solve, interpolate).
    """

    discrepancy: float
    discrepancy_max: float
    discrepancy_mean: float
    band_outside: float
    band_inside: float
    cell_count: int
    boundary_cell_count: int
    dof_count: int
    fixed_point_iterations: int
    fixed_point_changes: tuple[float, ...]
    energies: tuple[float, ...]
    cg_iterations: tuple[int, ...]
    compressed_cells: int
    seconds: dict


@dataclass(frozen=True)
class TransferResult:
    """What :func:`transfer_garment` returns.

    Attributes:
        garments: the garments at their transferred positions (same pattern, panels, seams).
        vertices: transferred vertex positions per garment [m], each shape [V_i, 3].
        body_vertices: the source body displaced by the field [m], shape [B, 3]; within
            ``outer_tol`` of the target when ``converged``.
        converged: whether the outer loop reached ``outer_tol``.
        solves: one :class:`FieldSolve` per outer iteration.
        cell_size: grid cell edge used [m].
        seconds: total wall time per stage [s].
    """

    garments: tuple[Garment, ...]
    vertices: tuple[np.ndarray, ...]
    body_vertices: np.ndarray
    converged: bool
    solves: tuple[FieldSolve, ...]
    cell_size: float
    seconds: dict = field(default_factory=dict)

    @property
    def discrepancy(self) -> float:
        """Final largest body discrepancy [m]."""
        return self.solves[-1].discrepancy

    def summary(self) -> dict:
        """JSON-ready statistics (for report.json)."""
        return {
            "converged": self.converged,
            "discrepancy_m": self.discrepancy,
            "outer_iterations": len(self.solves),
            "cell_size_m": self.cell_size,
            "seconds": self.seconds,
            "solves": [asdict(s) for s in self.solves],
        }


# -- public entry point ----------------------------------------------------------------------


def transfer_garment(garment, source_body, target_body, config: TransferConfig = TransferConfig()) -> TransferResult:
    """Move garments fitted on ``source_body`` onto ``target_body`` by the displacement field (§4.1).

    One field is solved per body pair and moves all the given garments.

    Args:
        garment: a Garment or a sequence of Garments fitted on ``source_body``.
        source_body, target_body: bodies of one topology.
        config: :class:`TransferConfig`.

    The order (source_body, target_body, garment) is accepted as well: the bodies are told apart
    from the garments by type.

    Raises:
        TopologyMismatchError: the bodies do not share topology.
        GarmentOutsideBandError: a garment vertex is farther from the source body than
            ``config.band_max - config.band_margin``.
    """
    if isinstance(garment, Body):
        garment, source_body, target_body = target_body, garment, source_body
    if not (isinstance(source_body, Body) and isinstance(target_body, Body)):
        raise BoltInputError("transfer_garment needs a source and a target Body", element="bodies",
                             fix="call transfer_garment(garment, source_body, target_body, config)")
    garments = (garment,) if isinstance(garment, Garment) else tuple(garment)
    if not garments or not all(isinstance(g, Garment) for g in garments):
        raise BoltInputError("transfer_garment needs one Garment or a sequence of Garments",
                             element="garment", fix="pass the Garment objects to transfer")
    source_body, target_body = transfer_body(source_body), transfer_body(target_body)
    check_same_topology(source_body, target_body)
    device = wp.get_device(config.device)
    faces = np.asarray(source_body.faces, np.int32)
    body = np.asarray(source_body.vertices, np.float64)
    target = np.asarray(target_body.vertices, np.float64)
    counts = [g.vertex_count for g in garments]
    points = np.concatenate([np.asarray(g.vertices, np.float64) for g in garments])
    _check_band(body, faces, points, garments, counts, config, device)

    seconds: dict[str, float] = {}
    solves = []
    converged = False
    for _ in range(config.outer_iterations):
        displacement = target - body
        u_points, u_body, solve = _solve_field(body, faces, displacement, points, config, device)
        body = body + u_body
        points = points + u_points
        gap = np.linalg.norm(body - target, axis=1)
        discrepancy = float(np.quantile(gap, config.outer_quantile))
        solves.append(FieldSolve(discrepancy=discrepancy, discrepancy_max=float(gap.max()),
                                 discrepancy_mean=float(gap.mean()), **solve))
        for stage, t in solve["seconds"].items():
            seconds[stage] = seconds.get(stage, 0.0) + t
        if discrepancy <= config.outer_tol:
            converged = True
            break
    seconds["total"] = float(sum(seconds.values()))
    split = np.split(points, np.cumsum(counts)[:-1])
    return TransferResult(
        garments=tuple(g.with_vertices(v) for g, v in zip(garments, split)),
        vertices=tuple(split), body_vertices=body, converged=converged, solves=tuple(solves),
        cell_size=config.cell_size, seconds=seconds,
    )


def naive_transfer(source_body: Body, target_body: Body, garment: Garment, *, device=None) -> np.ndarray:
    """Baseline: each garment vertex keeps its offset from its closest source-body point.

    Returns the moved vertex positions [m], shape [V, 3].
    """
    source_body, target_body = transfer_body(source_body), transfer_body(target_body)
    check_same_topology(source_body, target_body)
    device = wp.get_device(device)
    disp = np.asarray(target_body.vertices, np.float64) - source_body.vertices
    mesh = _body_mesh(source_body.vertices, source_body.faces, disp, device)
    out = wp.zeros(garment.vertex_count, dtype=wp.vec3, device=device)
    wp.launch(k.closest_displacement_kernel, dim=garment.vertex_count,
              inputs=[mesh.id, wp.array(garment.vertices.astype(np.float32), dtype=wp.vec3, device=device), 10.0],
              outputs=[out], device=device)
    return garment.vertices + out.numpy().astype(np.float64)


# -- validation ------------------------------------------------------------------------------


def _body_mesh(vertices, faces, displacement, device) -> wp.Mesh:
    return wp.Mesh(
        points=wp.array(np.asarray(vertices, np.float32), dtype=wp.vec3, device=device),
        indices=wp.array(np.asarray(faces, np.int32).reshape(-1), dtype=wp.int32, device=device),
        velocities=wp.array(np.asarray(displacement, np.float32), dtype=wp.vec3, device=device),
        support_winding_number=True,
    )


def _signed_distance(mesh: wp.Mesh, points: np.ndarray, max_dist: float, device) -> np.ndarray:
    out = wp.zeros(len(points), dtype=float, device=device)
    wp.launch(k.signed_distance_kernel, dim=len(points),
              inputs=[mesh.id, wp.array(np.asarray(points, np.float32), dtype=wp.vec3, device=device), float(max_dist)],
              outputs=[out], device=device)
    return out.numpy().astype(np.float64)


def _check_band(body, faces, points, garments, counts, config, device) -> None:
    mesh = _body_mesh(body, faces, np.zeros_like(body), device)
    limit = config.band_max - config.band_margin
    d = _signed_distance(mesh, points, 2 * config.band_max, device)
    far = np.flatnonzero(np.abs(d) > limit)
    if len(far):
        i = int(far[np.argmax(np.abs(d[far]))])
        g = int(np.searchsorted(np.cumsum(counts), i, side="right"))
        local = i - (int(np.sum(counts[:g])) if g else 0)
        raise GarmentOutsideBandError(
            f"vertex is {abs(d[i]):.3f} m {'outside' if d[i] > 0 else 'inside'} the source body, beyond the "
            f"field's band ({limit:.3f} m); {len(far)} vertices are",
            file=garments[g].file, element=f"garment {garments[g].name!r} vertex {local}",
            fix="check that the garment was fitted on this source body (same position and units), "
                "or raise TransferConfig.band_max",
        )


# -- one field solve -------------------------------------------------------------------------


class _Timer:
    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.seconds[stage] = self.seconds.get(stage, 0.0) + now - self._t
        self._t = now


def _band_cells(mesh, body, points, config, device):
    """Active cells (voxel ijk, in the Nanogrid's order) and which of them carry the boundary term."""
    h = config.cell_size
    d_points = _signed_distance(mesh, points, 2 * config.band_max, device)
    band_out = max(float(d_points.max(initial=0.0)) + config.band_margin, 2 * h)
    band_in = max(float(-d_points.min(initial=0.0)) + config.band_margin, 0.0) if d_points.min(initial=0.0) < 0 else 0.0
    reach = 0.5 * np.sqrt(3.0) * h * 1.001  # a cell whose centre is within reach may intersect the body
    lo = np.floor((np.minimum(body.min(0), points.min(0)) - band_out) / h).astype(int) - 1
    hi = np.ceil((np.maximum(body.max(0), points.max(0)) + band_out) / h).astype(int) + 1
    axes = [np.arange(lo[a], hi[a]) for a in range(3)]
    ijk = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    d = _signed_distance(mesh, (ijk + 0.5) * h, band_out + 2 * h, device)
    keep = (np.abs(d) <= reach) | ((d > 0) & (d <= band_out + reach)) | ((d < 0) & (-d <= band_in + reach))
    volume = wp.Volume.allocate_by_voxels(wp.array(ijk[keep].astype(np.int32), dtype=wp.vec3i, device=device),
                                          voxel_size=h, translation=(0.5 * h,) * 3, device=device)
    cells = volume.get_voxels().numpy().astype(np.int64)
    # boundary flag in the Nanogrid's cell order
    key = lambda c: ((c[:, 0] - lo[0]) * len(axes[1]) + (c[:, 1] - lo[1])) * len(axes[2]) + (c[:, 2] - lo[2])
    d_cells = d[key(cells)]
    return volume, cells, np.abs(d_cells) <= reach, band_out, band_in


def _solve_field(body, faces, displacement, points, config: TransferConfig, device):
    """Solve the field for ``displacement`` of ``body`` and evaluate it at ``points`` and ``body``."""
    timer = _Timer()
    h = config.cell_size
    mesh = _body_mesh(body, faces, displacement, device)
    volume, cells, boundary, band_out, band_in = _band_cells(mesh, body, points, config, device)
    geo = fem.Nanogrid(volume)
    domain = fem.Cells(geo)
    u_space = fem.make_polynomial_space(geo, degree=1, dtype=wp.vec3)
    p_space = fem.make_polynomial_space(geo, degree=0, dtype=float)
    node_count = u_space.node_count()

    # boundary quadrature (eq. 3): 2×2×2 Gauss points per boundary cell, moved by the inside/outside rule
    origins = (cells[boundary] * h).astype(np.float32)
    gauss = len(_GAUSS_3D)
    qp_positions = wp.zeros(len(origins) * gauss, dtype=wp.vec3, device=device)
    qp_targets = wp.zeros(len(origins) * gauss, dtype=wp.vec3d, device=device)
    qp_inside = wp.zeros(len(origins) * gauss, dtype=wp.int32, device=device)
    wp.launch(k.boundary_points_kernel, dim=(len(origins), gauss),
              inputs=[mesh.id, wp.array(origins, dtype=wp.vec3, device=device),
                      wp.array(_GAUSS_3D, dtype=wp.vec3, device=device), float(h), float(4 * h)],
              outputs=[qp_positions, qp_targets, qp_inside], device=device)
    measures = np.where(qp_inside.numpy() >= 0, h**3 / gauss, 0.0).astype(np.float32)
    timer.lap("grid")

    u_test = fem.make_test(u_space, domain=domain)
    u_trial = fem.make_trial(u_space, domain=domain)
    p_test = fem.make_test(p_space, domain=domain)
    beta = config.boundary_weight * config.viscosity / h**2
    pic = fem.PicQuadrature(domain, positions=qp_positions, measures=wp.array(measures, dtype=float, device=device))
    a_matrix = fem.integrate(k.viscosity_form, fields={"u": u_trial, "v": u_test}, values={"nu": config.viscosity},
                             output_dtype=wp.float64)
    a_bc = fem.integrate(k.boundary_mass_form, quadrature=pic, fields={"u": u_trial, "v": u_test},
                         values={"weight": beta}, output_dtype=wp.float64)
    a_matrix += a_bc
    rhs_bc = fem.integrate(k.boundary_target_form, quadrature=pic, fields={"v": u_test},
                           values={"targets": qp_targets, "weight": beta}, output_dtype=wp.vec3d)
    b_matrix = fem.integrate(k.divergence_form, fields={"u": u_trial, "q": p_test}, output_dtype=wp.float64)
    bt_matrix = wps.bsr_transposed(b_matrix)
    timer.lap("assemble")

    solver = _SchurSolver(a_matrix, b_matrix, bt_matrix, u_space, config, device, timer)
    u_field = u_space.make_field()
    cell_count = geo.cell_count()
    cell_volume = h**3
    inv_gamma = 1.0 / config.compliance
    rhs_np = rhs_bc.numpy()
    div = wp.zeros(cell_count, dtype=wp.float64, device=device)
    weight = wp.zeros(cell_count, dtype=wp.float64, device=device)
    bias = wp.zeros(cell_count, dtype=wp.float64, device=device)
    active = wp.zeros(cell_count, dtype=wp.int32, device=device)
    au = wp.zeros(node_count, dtype=wp.vec3d, device=device)

    def jacobian(u: wp.array) -> wp.array:
        """∫_c det(∇u + I) per cell [m³]."""
        out = wp.zeros(cell_count, dtype=wp.float64, device=device)
        if config.compression and config.unilateral:
            wp.launch(k.to_vec3f_kernel, dim=node_count, inputs=[u], outputs=[u_field.dof_values], device=device)
            fem.integrate(k.jacobian_form, fields={"u": u_field, "q": p_test}, output=out, output_dtype=wp.float64)
        return out

    def energy(u: wp.array, jac: wp.array) -> float:
        """½uᵀAu − fᵀu + (1/2γ) Σ_c |c| min(0, J_c − 1)², the energy whose minimizer solves eq. (2)–(3)."""
        _mv(a_matrix, u, au)
        un = u.numpy()
        e = 0.5 * float(np.sum(un * au.numpy())) - float(np.sum(rhs_np * un))
        if config.compression and config.unilateral:
            e += 0.5 * inv_gamma * cell_volume * float(np.sum(np.minimum(0.0, jac.numpy() / cell_volume - 1.0) ** 2))
        return e

    u = wp.zeros(node_count, dtype=wp.vec3d, device=device)
    jac = jacobian(u)
    e = energy(u, jac)
    cg_iterations, changes, energies, compressed = [], [], [e], 0
    for _ in range(config.fixed_point_iterations):
        rhs = wp.clone(rhs_bc)
        if config.compression:
            if config.unilateral:
                _mv(b_matrix, u, div)
                wp.launch(k.pressure_weights_kernel, dim=cell_count,
                          inputs=[jac, div, wp.float64(cell_volume), wp.float64(inv_gamma), wp.float64(1e-5)],
                          outputs=[weight, bias, active], device=device)
                # rhs -= Bᵀ (w |c| b), the bias of the linearized eq. (2)
                wb = wp.array(weight.numpy() * bias.numpy() * cell_volume, dtype=wp.float64, device=device)
                _mv(bt_matrix, wb, rhs, alpha=-1.0, beta=1.0)
            else:  # eq. (1): linear, every cell, no bias
                weight.fill_(inv_gamma / cell_volume)
                active.fill_(1)
            compressed = int(active.numpy().sum())
        timer.lap("assemble")
        u_star, its = solver.solve(weight if config.compression else None, rhs, u)
        cg_iterations.append(its)
        if not (config.compression and config.unilateral):  # a linear problem: one solve
            changes.append(float(np.abs(u_star.numpy() - u.numpy()).max()))
            u = u_star
            break
        # damped step: halve it until the energy does not increase (the active set can flip-flop)
        step_dir = u_star.numpy() - u.numpy()
        step = 1.0
        while True:
            u_try = wp.array(u.numpy() + step * step_dir, dtype=wp.vec3d, device=device)
            jac_try = jacobian(u_try)
            e_try = energy(u_try, jac_try)
            if e_try <= e or step <= 1.0 / 16.0:
                break
            step *= 0.5
        timer.lap("solve")
        if e_try > e:  # no step lowers the energy: the linearization has nothing more to give
            changes.append(0.0)
            break
        u, jac, e = u_try, jac_try, e_try
        changes.append(step * float(np.abs(step_dir).max()))
        energies.append(e)
        if changes[-1] <= config.fixed_point_tol:
            break

    # move the body and the garments with the field
    wp.launch(k.to_vec3f_kernel, dim=node_count, inputs=[u], outputs=[u_field.dof_values], device=device)
    u_points = _evaluate(u_field, domain, points, device)
    u_body = _evaluate(u_field, domain, body, device)
    timer.lap("interpolate")
    stats = {"band_outside": band_out, "band_inside": band_in, "cell_count": int(cell_count),
             "boundary_cell_count": int(boundary.sum()), "dof_count": 3 * int(node_count),
             "fixed_point_iterations": len(cg_iterations), "fixed_point_changes": tuple(changes),
             "energies": tuple(energies), "cg_iterations": tuple(cg_iterations), "compressed_cells": compressed,
             "seconds": timer.seconds}
    return u_points, u_body, stats


def _evaluate(u_field, domain, points: np.ndarray, device) -> np.ndarray:
    """The field at arbitrary points of the band [m], shape [N, 3]."""
    pic = fem.PicQuadrature(domain, positions=wp.array(points.astype(np.float32), dtype=wp.vec3, device=device))
    out = wp.zeros(len(points), dtype=wp.vec3, device=device)
    fem.interpolate(u_field, dest=out, at=pic)
    return out.numpy().astype(np.float64)


# -- the Schur complement and its preconditioner -----------------------------------------------


def _mv(matrix: wps.BsrMatrix, x: wp.array, y: wp.array | None = None, alpha: float = 1.0,
        beta: float = 0.0) -> wp.array:
    """y = α A x + β y; on CPU without Warp's tiled product, which is ~1.5× slower there."""
    return wps.bsr_mv(matrix, x, y, alpha=alpha, beta=beta, tile_size=-1 if matrix.device.is_cpu else 0)


def _operator(matrix: wps.BsrMatrix, matvec, device) -> LinearOperator:
    """A LinearOperator over 3-vectors; on CPU given one explicit batch, which keeps Warp's CG
    dot products fast there (measured: 10–20× slower otherwise)."""
    n = matrix.nrow * 3
    offsets = wp.array([0, n], dtype=int, device=device) if device.is_cpu else None
    return LinearOperator(matrix.shape, matrix.dtype, device, matvec, batch_offsets=offsets)


class _SchurSolver:
    """Solves (A + Bᵀ W B) u = f by preconditioned CG, W diagonal per cell (eliminated pressure).

    The operator is applied matrix-free (three sparse products). The block-Jacobi preconditioner
    is rebuilt for each operator (cheap: one pass over B); the multigrid preconditioner is built
    once per field solve from the linear formulation, eq. (1), where every cell carries the
    pressure (W = 1/(γ|c|)), and reused across the fixed-point iterations of eq. (2), whose
    operators differ from it only by dropping the pressure of stretched cells.
    """

    def __init__(self, a_matrix, b_matrix, bt_matrix, u_space, config: TransferConfig, device, timer: _Timer):
        self.a, self.b, self.bt = a_matrix, b_matrix, bt_matrix
        self.config, self.device, self.timer = config, device, timer
        self.node_positions = u_space.node_positions().numpy().astype(np.float64)
        self.cell_values = wp.zeros(b_matrix.nrow, dtype=wp.float64, device=device)
        self._preconditioner = None

    def _multigrid(self) -> LinearOperator:
        """V-cycle of the linear formulation, eq. (1), where every cell carries the pressure."""
        cfg = self.config
        s = self.a
        if cfg.compression:
            w = 1.0 / (cfg.compliance * cfg.cell_size**3)
            s = wps.bsr_axpy(self.a, wps.bsr_mm(self.bt, self.b, alpha=w))
        coords = np.rint(self.node_positions / cfg.cell_size).astype(np.int64)
        return _Multigrid(s, coords, cfg, self.device).operator()

    def _block_jacobi(self, weight) -> LinearOperator:
        """Inverse of the 3×3 node blocks of A + Bᵀ diag(weight) B (exact for the current operator)."""
        device, n = self.device, self.a.nrow
        diagonal = wps.bsr_get_diag(self.a)
        if weight is not None:
            b = self.b
            wp.launch(k.pressure_diagonal_kernel, dim=b.nrow, inputs=[b.offsets, b.columns, b.values, weight],
                      outputs=[diagonal], device=device)
        inverse = wp.zeros(n, dtype=wp.mat33d, device=device)
        wp.launch(k.invert_blocks_kernel, dim=n, inputs=[diagonal], outputs=[inverse], device=device)

        def matvec(x, y, z, alpha, beta):
            wp.launch(k.block_diag_mv_kernel, dim=n, inputs=[inverse, x, y, wp.float64(alpha), wp.float64(beta)],
                      outputs=[z], device=device)

        return _operator(self.a, matvec, device)

    def operator(self, weight) -> LinearOperator:
        """x ↦ (A + Bᵀ diag(weight) B) x, matrix-free."""
        a, b, bt, t, device = self.a, self.b, self.bt, self.cell_values, self.device

        def matvec(x, y, z, alpha, beta):
            if beta != 0.0 and z.ptr != y.ptr:
                wp.copy(z, y)
            _mv(a, x, z, alpha=alpha, beta=beta)
            if weight is not None:
                _mv(b, x, t)
                wp.launch(k.scale_kernel, dim=t.shape[0], inputs=[weight], outputs=[t], device=device)
                _mv(bt, t, z, alpha=alpha, beta=1.0)

        return _operator(a, matvec, device)

    def solve(self, weight, rhs: wp.array, x0: wp.array) -> tuple[wp.array, int]:
        cfg = self.config
        self.timer.lap("assemble")
        if cfg.preconditioner == "diagonal":
            self._preconditioner = self._block_jacobi(weight)
        elif self._preconditioner is None:  # built once, reused across the fixed-point iterations
            self._preconditioner = self._multigrid()
        self.timer.lap("preconditioner")
        x = wp.clone(x0)
        iterations, _, _ = cg(self.operator(weight), rhs, x, tol=cfg.cg_tol, maxiter=cfg.cg_max_iterations,
                              M=self._preconditioner, check_every=5, use_cuda_graph=False)
        self.timer.lap("solve")
        return x, int(iterations)


def _prolongation(coords: np.ndarray, device) -> tuple[wps.BsrMatrix, np.ndarray]:
    """Trilinear prolongation from the 2h grid to the nodes ``coords`` (integer, in units of h).

    Returns the [fine, coarse] BSR matrix with 3×3 blocks w·I and the coarse node coordinates
    (in units of 2h).
    """
    lo, odd = coords // 2, coords % 2
    rows, keys, weights = [], [], []
    for corner in np.ndindex(2, 2, 2):
        c = np.asarray(corner)
        valid = np.all((c == 0) | (odd == 1), axis=1)
        w = np.prod(np.where(odd == 1, 0.5, 1.0), axis=1)
        rows.append(np.flatnonzero(valid))
        keys.append(lo[valid] + c)
        weights.append(w[valid])
    rows, keys, weights = np.concatenate(rows), np.concatenate(keys), np.concatenate(weights)
    coarse, cols = np.unique(keys, axis=0, return_inverse=True)
    blocks = weights[:, None, None] * np.eye(3)[None]
    p = wps.bsr_from_triplets(len(coords), len(coarse), wp.array(rows.astype(np.int32), dtype=int, device=device),
                              wp.array(cols.reshape(-1).astype(np.int32), dtype=int, device=device),
                              wp.array(blocks, dtype=wp.mat33d, device=device))
    return p, coarse


class _Level:
    def __init__(self, matrix: wps.BsrMatrix, device):
        n = matrix.nrow
        self.a = matrix
        self.x = wp.zeros(n, dtype=wp.vec3d, device=device)
        self.b = wp.zeros(n, dtype=wp.vec3d, device=device)
        self.r = wp.zeros(n, dtype=wp.vec3d, device=device)
        self.p = self.rt = None
        self.dinv = wp.zeros(n, dtype=wp.mat33d, device=device)
        wp.launch(k.invert_blocks_kernel, dim=n, inputs=[wps.bsr_get_diag(matrix)], outputs=[self.dinv], device=device)
        self.omega = 4.0 / (3.0 * self._largest_eigenvalue(device))

    def _largest_eigenvalue(self, device, iterations: int = 12) -> float:
        """λ_max(D⁻¹A) by power iteration (sets the Jacobi damping ω = 4 / (3 λ_max))."""
        rng = np.random.default_rng(0)
        v = wp.array(rng.standard_normal((self.a.nrow, 3)), dtype=wp.vec3d, device=device)
        lam = 1.0
        for _ in range(iterations):
            _mv(self.a, v, self.r)
            self.x.zero_()
            wp.launch(k.jacobi_update_kernel, dim=self.a.nrow, inputs=[self.dinv, self.r, wp.float64(1.0)],
                      outputs=[self.x], device=device)
            xv = self.x.numpy()
            lam = float(np.linalg.norm(xv) / max(np.linalg.norm(v.numpy()), 1e-300))
            v = wp.array(xv / max(np.linalg.norm(xv), 1e-300), dtype=wp.vec3d, device=device)
        return max(lam, 1e-12)


class _Multigrid:
    """Geometric multigrid V-cycle on the grid hierarchy h, 2h, 4h, ... (a CG preconditioner).

    Trilinear prolongation P between levels, Galerkin coarse operators A_{l+1} = Pᵀ A_l P,
    ``smoothing_steps`` damped block-Jacobi sweeps before and after the coarse correction
    (symmetric, so the V-cycle is a valid CG preconditioner), dense Cholesky on the coarsest grid.
    """

    def __init__(self, matrix: wps.BsrMatrix, coords: np.ndarray, config: TransferConfig, device):
        import scipy.linalg
        import scipy.sparse

        self.device, self.steps = device, config.smoothing_steps
        self.levels = [_Level(matrix, device)]
        while self.levels[-1].a.nrow > config.coarse_node_count and len(self.levels) < 10:
            fine = self.levels[-1]
            fine.p, coords = _prolongation(coords, device)
            fine.rt = wps.bsr_transposed(fine.p)
            self.levels.append(_Level(wps.bsr_mm(fine.rt, wps.bsr_mm(fine.a, fine.p)), device))
        a = self.levels[-1].a
        nnz = int(a.offsets.numpy()[a.nrow])
        dense = scipy.sparse.bsr_matrix(
            (a.values.numpy()[:nnz], a.columns.numpy()[:nnz], a.offsets.numpy()[: a.nrow + 1]),
            shape=(3 * a.nrow, 3 * a.ncol)).toarray()
        dense += np.eye(len(dense)) * (1e-12 * np.trace(dense) / len(dense))
        self.coarse = scipy.linalg.cho_factor(dense)
        self.out = wp.zeros(matrix.nrow, dtype=wp.vec3d, device=device)

    @property
    def level_sizes(self) -> list[int]:
        return [lev.a.nrow for lev in self.levels]

    def _smooth(self, lev: _Level, b: wp.array) -> None:
        wp.copy(lev.r, b)
        _mv(lev.a, lev.x, lev.r, alpha=-1.0, beta=1.0)
        wp.launch(k.jacobi_update_kernel, dim=lev.a.nrow, inputs=[lev.dinv, lev.r, wp.float64(lev.omega)],
                  outputs=[lev.x], device=self.device)

    def _cycle(self, level: int, b: wp.array) -> None:
        import scipy.linalg

        lev = self.levels[level]
        if level == len(self.levels) - 1:
            x = scipy.linalg.cho_solve(self.coarse, b.numpy().reshape(-1))
            lev.x.assign(wp.array(x.reshape(-1, 3), dtype=wp.vec3d, device=self.device))
            return
        lev.x.zero_()
        for _ in range(self.steps):
            self._smooth(lev, b)
        wp.copy(lev.r, b)
        _mv(lev.a, lev.x, lev.r, alpha=-1.0, beta=1.0)
        coarse = self.levels[level + 1]
        _mv(lev.rt, lev.r, coarse.b)
        self._cycle(level + 1, coarse.b)
        _mv(lev.p, coarse.x, lev.x, alpha=1.0, beta=1.0)
        for _ in range(self.steps):
            self._smooth(lev, b)

    def operator(self) -> LinearOperator:
        fine = self.levels[0]

        def matvec(x, y, z, alpha, beta):
            self._cycle(0, x)
            wp.launch(k.axpby_kernel, dim=fine.a.nrow, inputs=[fine.x, y, wp.float64(alpha), wp.float64(beta)],
                      outputs=[z], device=self.device)

        return _operator(fine.a, matvec, self.device)
