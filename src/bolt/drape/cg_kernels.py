"""Warp kernels of the cloth engine's linear solver: block-Jacobi preconditioned conjugate
gradients on the node matrix (:meth:`bolt.drape.solver.ClothSolver._solve`)."""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})


# -- block-Jacobi preconditioned conjugate gradients on the node matrix ------------------------


@wp.kernel
def invert_diagonal_kernel(
    values: wp.array(dtype=wp.mat33), node_diag: wp.array(dtype=int), inv: wp.array(dtype=wp.mat33)
):
    i = wp.tid()
    b = values[node_diag[i]]
    if wp.abs(wp.determinant(b)) > 1.0e-30:
        inv[i] = wp.inverse(b)
    else:
        inv[i] = wp.identity(n=3, dtype=float)


# -- conjugate gradients, on the device ----------------------------------------------------------
#
# The scalars of the iteration (r·z, r·r, p·Ap, α, β) live in a small float64 state array on the
# device, written by one-thread kernels, so that the host reads only the "still running" flag, and
# only every few iterations.  Every dot product is summed in a fixed order: the vectors are cut into
# ``parts`` chunks of consecutive nodes (one thread each, in index order), and one thread adds the
# chunks' sums in order.  The result depends on the number of parts, never on thread scheduling,
# so two runs on one device give the same bits; on the CPU one part reproduces a plain sequential
# sum.  Every kernel after convergence is a no-op (the state's "active" flag), so reading the flag
# less often changes the launches, not the result.

CG_RZ, CG_RR, CG_PAP, CG_TARGET, CG_ACTIVE, CG_ITERATIONS, CG_ALPHA, CG_BETA = range(8)


@wp.func
def parts_sum(parts: wp.array2d(dtype=wp.float64), column: int):
    """The chunks' sums of one dot product (``column`` of ``parts``), added in chunk order."""
    total = wp.float64(0.0)
    for t in range(parts.shape[0]):
        total += parts[t, column]
    return total


@wp.kernel
def cg_spmv_kernel(
    state: wp.array(dtype=wp.float64), indptr: wp.array(dtype=int), indices: wp.array(dtype=int),
    values: wp.array(dtype=wp.mat33), x: wp.array(dtype=wp.vec3), y: wp.array(dtype=wp.vec3),
):
    """y = A x (block CSR), while the iteration runs."""
    i = wp.tid()
    if state[CG_ACTIVE] == wp.float64(0.0):
        return
    acc = wp.vec3(0.0)
    for k in range(indptr[i], indptr[i + 1]):
        acc += values[k] * x[indices[k]]
    y[i] = acc


@wp.kernel
def cg_init_kernel(
    b: wp.array(dtype=wp.vec3), inv: wp.array(dtype=wp.mat33), r: wp.array(dtype=wp.vec3),
    z: wp.array(dtype=wp.vec3), p: wp.array(dtype=wp.vec3), x: wp.array(dtype=wp.vec3),
    n: int, chunk: int, parts: wp.array2d(dtype=wp.float64),
):
    """Over one chunk: x = 0, r = −b (b holds the gradient: solve H dx = −g), z = M⁻¹r, p = z;
    the chunk's r·z and r·r."""
    t = wp.tid()
    rz = wp.float64(0.0)
    rr = wp.float64(0.0)
    for i in range(t * chunk, wp.min(t * chunk + chunk, n)):
        ri = -b[i]
        zi = inv[i] * ri
        x[i] = wp.vec3(0.0)
        r[i] = ri
        z[i] = zi
        p[i] = zi
        rz += wp.float64(wp.dot(ri, zi))
        rr += wp.float64(wp.dot(ri, ri))
    parts[t, 0] = rz
    parts[t, 1] = rr


@wp.kernel
def cg_start_kernel(parts: wp.array2d(dtype=wp.float64), tolerance2: wp.float64, limit: int,
                    state: wp.array(dtype=wp.float64)):
    """One thread: the first r·z and r·r, the target residual, whether to iterate at all."""
    rz = parts_sum(parts, 0)
    rr = parts_sum(parts, 1)
    state[CG_RZ] = rz
    state[CG_RR] = rr
    state[CG_TARGET] = tolerance2 * rr
    state[CG_ITERATIONS] = wp.float64(0.0)
    state[CG_ACTIVE] = wp.float64(0.0)
    if rr > wp.float64(0.0) and limit > 0:
        state[CG_ACTIVE] = wp.float64(1.0)


@wp.kernel
def cg_pap_kernel(
    state: wp.array(dtype=wp.float64), p: wp.array(dtype=wp.vec3), ap: wp.array(dtype=wp.vec3),
    n: int, chunk: int, parts: wp.array2d(dtype=wp.float64),
):
    """Over one chunk: p·Ap."""
    t = wp.tid()
    if state[CG_ACTIVE] == wp.float64(0.0):
        return
    s = wp.float64(0.0)
    for i in range(t * chunk, wp.min(t * chunk + chunk, n)):
        s += wp.float64(wp.dot(p[i], ap[i]))
    parts[t, 0] = s


@wp.kernel
def cg_alpha_kernel(parts: wp.array2d(dtype=wp.float64), state: wp.array(dtype=wp.float64)):
    """One thread: α = r·z / p·Ap; a matrix not positive along p stops the iteration."""
    if state[CG_ACTIVE] == wp.float64(0.0):
        return
    pap = parts_sum(parts, 0)
    state[CG_PAP] = pap
    if pap <= wp.float64(0.0):
        state[CG_ACTIVE] = wp.float64(0.0)
    else:
        state[CG_ALPHA] = state[CG_RZ] / pap


@wp.kernel
def cg_update_kernel(
    state: wp.array(dtype=wp.float64), p: wp.array(dtype=wp.vec3), ap: wp.array(dtype=wp.vec3),
    inv: wp.array(dtype=wp.mat33), x: wp.array(dtype=wp.vec3), r: wp.array(dtype=wp.vec3),
    z: wp.array(dtype=wp.vec3), n: int, chunk: int, parts: wp.array2d(dtype=wp.float64),
):
    """Over one chunk: x += αp, r −= αAp, z = M⁻¹r; the chunk's r·z and r·r."""
    t = wp.tid()
    if state[CG_ACTIVE] == wp.float64(0.0):
        return
    alpha = float(state[CG_ALPHA])
    rz = wp.float64(0.0)
    rr = wp.float64(0.0)
    for i in range(t * chunk, wp.min(t * chunk + chunk, n)):
        x[i] = x[i] + p[i] * alpha
        ri = r[i] - ap[i] * alpha
        zi = inv[i] * ri
        r[i] = ri
        z[i] = zi
        rz += wp.float64(wp.dot(ri, zi))
        rr += wp.float64(wp.dot(ri, ri))
    parts[t, 0] = rz
    parts[t, 1] = rr


@wp.kernel
def cg_beta_kernel(parts: wp.array2d(dtype=wp.float64), limit: int, state: wp.array(dtype=wp.float64)):
    """One thread: β = r·z (new) / r·z (old); the iteration stops at the target residual or at
    ``limit`` iterations."""
    if state[CG_ACTIVE] == wp.float64(0.0):
        return
    rz = parts_sum(parts, 0)
    rr = parts_sum(parts, 1)
    state[CG_BETA] = rz / state[CG_RZ]
    state[CG_RZ] = rz
    state[CG_RR] = rr
    done = state[CG_ITERATIONS] + wp.float64(1.0)
    state[CG_ITERATIONS] = done
    if rr <= state[CG_TARGET] or done >= wp.float64(limit):
        state[CG_ACTIVE] = wp.float64(0.0)


@wp.kernel
def cg_direction_kernel(state: wp.array(dtype=wp.float64), z: wp.array(dtype=wp.vec3), p: wp.array(dtype=wp.vec3)):
    """p = z + βp, while the iteration runs."""
    i = wp.tid()
    if state[CG_ACTIVE] == wp.float64(0.0):
        return
    p[i] = z[i] + p[i] * float(state[CG_BETA])
