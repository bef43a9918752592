"""Warp kernels and warp.fem integrands of the displacement-field transfer (§4.1).

Only ``@wp.kernel``, ``@wp.func`` and ``@fem.integrand`` definitions live here; the solver that
launches them is :mod:`bolt.transfer.field`.
"""

from __future__ import annotations

import warp as wp
from warp import fem

wp.set_module_options({"enable_backward": False})


# -- band and boundary quadrature ------------------------------------------------------------


@wp.kernel
def signed_distance_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    # outputs
    distance: wp.array(dtype=float),
):
    """Signed distance of each point to the closed body [m], positive outside (winding number).

    Points farther than ``max_dist`` get ``+max_dist`` (inside or out: they are not in the band).
    """
    i = wp.tid()
    p = points[i]
    q = wp.mesh_query_point_sign_winding_number(mesh, p, max_dist, 2.0, 0.5)
    if q.result:
        d = wp.length(p - wp.mesh_eval_position(mesh, q.face, q.u, q.v))
        distance[i] = q.sign * d
    else:
        distance[i] = max_dist


@wp.kernel
def boundary_points_kernel(
    mesh: wp.uint64,
    cell_origins: wp.array(dtype=wp.vec3),
    gauss: wp.array(dtype=wp.vec3),
    cell_size: float,
    max_dist: float,
    # outputs
    positions: wp.array(dtype=wp.vec3),
    targets: wp.array(dtype=wp.vec3d),
    inside: wp.array(dtype=wp.int32),
):
    """Quadrature points of the boundary term, eq. (3), with the paper's inside/outside rule.

    For Gauss point x of a cell that intersects the body, Π(x) is its closest body point and the
    target is the body displacement there (the mesh's velocities hold the displacement [m]).
    Inside the body the condition is enforced at x; outside, at Π(x) (x projected onto the body).
    """
    cell, g = wp.tid()
    i = cell * gauss.shape[0] + g
    x = cell_origins[cell] + cell_size * gauss[g]
    q = wp.mesh_query_point_sign_winding_number(mesh, x, max_dist, 2.0, 0.5)
    if q.result:
        target = wp.mesh_eval_velocity(mesh, q.face, q.u, q.v)
        targets[i] = wp.vec3d(target)
        if q.sign < 0.0:
            positions[i] = x
            inside[i] = 1
        else:
            positions[i] = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
            inside[i] = 0
    else:
        positions[i] = x
        targets[i] = wp.vec3d(0.0, 0.0, 0.0)
        inside[i] = -1


@wp.kernel
def closest_displacement_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    # outputs
    displacement: wp.array(dtype=wp.vec3),
):
    """The body displacement at each point's closest body point (the naive transfer)."""
    i = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, points[i], max_dist)
    if q.result:
        displacement[i] = wp.mesh_eval_velocity(mesh, q.face, q.u, q.v)
    else:
        displacement[i] = wp.vec3(0.0, 0.0, 0.0)


# -- multigrid smoother ----------------------------------------------------------------------


@wp.kernel
def invert_blocks_kernel(
    blocks: wp.array(dtype=wp.mat33d),
    # outputs
    inverse: wp.array(dtype=wp.mat33d),
):
    """Inverse of each 3×3 diagonal block (block-Jacobi smoother)."""
    i = wp.tid()
    inverse[i] = wp.inverse(blocks[i])


@wp.kernel
def jacobi_update_kernel(
    inverse_diagonal: wp.array(dtype=wp.mat33d),
    residual: wp.array(dtype=wp.vec3d),
    omega: wp.float64,
    # outputs
    x: wp.array(dtype=wp.vec3d),
):
    """x += ω D⁻¹ r (damped block Jacobi)."""
    i = wp.tid()
    x[i] = x[i] + omega * (inverse_diagonal[i] * residual[i])


@wp.kernel
def axpby_kernel(
    a: wp.array(dtype=wp.vec3d),
    b: wp.array(dtype=wp.vec3d),
    alpha: wp.float64,
    beta: wp.float64,
    # outputs
    out: wp.array(dtype=wp.vec3d),
):
    """out = α a + β b (``out`` may alias ``b``)."""
    i = wp.tid()
    out[i] = alpha * a[i] + beta * b[i]


@wp.kernel
def pressure_weights_kernel(
    jacobian: wp.array(dtype=wp.float64),
    divergence: wp.array(dtype=wp.float64),
    cell_volume: wp.float64,
    inv_compliance: wp.float64,
    threshold: wp.float64,
    # outputs
    weight: wp.array(dtype=wp.float64),
    bias: wp.array(dtype=wp.float64),
    active: wp.array(dtype=wp.int32),
):
    """Per-cell linearization of eq. (2) around the current field.

    With ``J = ⟨det(∇u + I)⟩`` and ``d = ⟨∇·u⟩`` (cell means, from the integrals divided by the
    cell volume), a compressed cell (J < 1) gets the penalty weight 1/(γ|c|) on (∫_c ∇·u)² and
    the bias b = (J − 1) − d, so that ``d + b`` is the nonlinear ``min(0, J − 1)`` at the current
    iterate; a stretched cell gets no pressure (the term is unilateral). ``threshold`` keeps
    round-off (single-precision gradients, ~1e-7) from activating cells that are not compressed.
    """
    c = wp.tid()
    j = jacobian[c] / cell_volume
    d = divergence[c] / cell_volume
    if j < wp.float64(1.0) - threshold:
        weight[c] = inv_compliance / cell_volume
        bias[c] = (j - wp.float64(1.0)) - d
        active[c] = 1
    else:
        weight[c] = wp.float64(0.0)
        bias[c] = wp.float64(0.0)
        active[c] = 0


# -- integrands ------------------------------------------------------------------------------


@fem.integrand
def viscosity_form(s: fem.Sample, u: fem.Field, v: fem.Field, nu: float):
    """ν D(u) : D(v), D the symmetric gradient."""
    return nu * wp.ddot(fem.D(u, s), fem.D(v, s))


@fem.integrand
def boundary_mass_form(s: fem.Sample, u: fem.Field, v: fem.Field, weight: float):
    """β u · v at the boundary quadrature points, eq. (3)."""
    return weight * wp.dot(u(s), v(s))


@fem.integrand
def boundary_target_form(s: fem.Sample, v: fem.Field, targets: wp.array(dtype=wp.vec3d), weight: float):
    """β u_body(Π(x)) · v at the boundary quadrature points, eq. (3)."""
    t = targets[s.qp_index]
    return weight * wp.dot(wp.vec3(float(t[0]), float(t[1]), float(t[2])), v(s))


@fem.integrand
def divergence_form(s: fem.Sample, u: fem.Field, q: fem.Field):
    """q ∇·u (q piecewise constant per cell)."""
    return q(s) * fem.div(u, s)


@fem.integrand
def jacobian_form(s: fem.Sample, u: fem.Field, q: fem.Field):
    """q det(∇u + I), the volume ratio of eq. (2)."""
    return q(s) * wp.determinant(fem.grad(u, s) + wp.identity(n=3, dtype=float))


@wp.kernel
def to_vec3f_kernel(
    source: wp.array(dtype=wp.vec3d),
    # outputs
    dest: wp.array(dtype=wp.vec3),
):
    """Double-precision solution vector → the single-precision field's dof values."""
    i = wp.tid()
    dest[i] = wp.vec3(source[i])


@wp.kernel
def scale_kernel(
    weight: wp.array(dtype=wp.float64),
    # outputs
    x: wp.array(dtype=wp.float64),
):
    """x *= w, elementwise."""
    i = wp.tid()
    x[i] = weight[i] * x[i]


mat13d = wp.types.matrix(shape=(1, 3), dtype=wp.float64)


@wp.kernel
def pressure_diagonal_kernel(
    offsets: wp.array(dtype=int),
    columns: wp.array(dtype=int),
    values: wp.array(dtype=mat13d),
    weight: wp.array(dtype=wp.float64),
    # outputs
    diagonal: wp.array(dtype=wp.mat33d),
):
    """diagonal[n] += Σ_c w_c B_cnᵀ B_cn, the node blocks of Bᵀ W B (one thread per cell)."""
    c = wp.tid()
    w = weight[c]
    if w != wp.float64(0.0):
        for k in range(offsets[c], offsets[c + 1]):
            b = values[k]
            g = wp.vec3d(b[0, 0], b[0, 1], b[0, 2])
            wp.atomic_add(diagonal, columns[k], w * wp.outer(g, g))


@wp.kernel
def block_diag_mv_kernel(
    inverse_diagonal: wp.array(dtype=wp.mat33d),
    x: wp.array(dtype=wp.vec3d),
    y: wp.array(dtype=wp.vec3d),
    alpha: wp.float64,
    beta: wp.float64,
    # outputs
    z: wp.array(dtype=wp.vec3d),
):
    """z = α D⁻¹ x + β y (block-Jacobi preconditioner; ``z`` may alias ``y``)."""
    i = wp.tid()
    z[i] = alpha * (inverse_diagonal[i] * x[i]) + beta * y[i]
