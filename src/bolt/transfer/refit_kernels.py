"""Warp kernels of the sewing-pattern refit (§4.2): per-triangle tangent frames and the
per-seam-group ADMM local step.  Same code on CPU and CUDA; everything in float64, as the
positional penalty ε ≈ 1e-8 of eq. (5) sits far below float32 round-off.
"""

from __future__ import annotations

import warp as wp

mat32d = wp.types.matrix(shape=(3, 2), dtype=wp.float64)


@wp.func
def sqrt_spd2(c: wp.mat22d) -> wp.mat22d:
    """√C of a 2×2 symmetric positive-definite C: (C + √det C · I) / √(tr C + 2 √det C)."""
    s = wp.sqrt(wp.determinant(c))
    t = wp.sqrt(c[0, 0] + c[1, 1] + wp.float64(2.0) * s)
    zero = wp.float64(0.0)
    return (c + wp.mat22d(s, zero, zero, s)) / t


@wp.func
def edge_matrix(x0: wp.vec3d, x1: wp.vec3d, x2: wp.vec3d) -> mat32d:
    """E = [x1 − x0, x2 − x0], 3×2."""
    e0 = x1 - x0
    e1 = x2 - x0
    return mat32d(e0[0], e1[0], e0[1], e1[1], e0[2], e1[2])


@wp.kernel
def refit_frames_kernel(
    source: wp.array(dtype=wp.vec3d),
    target: wp.array(dtype=wp.vec3d),
    triangles: wp.array(dtype=wp.vec3i),
    dm_inv: wp.array(dtype=wp.mat22d),
    # outputs
    bind: wp.array(dtype=wp.mat22d),
    stretch_ref: wp.array(dtype=wp.mat22d),
    stretch_target: wp.array(dtype=wp.mat22d),
):
    """Tangent frames of §4.2.1–4.2.2 for one triangle.

    F_ref = E_src M and F_tgt = E_tgt M (M = dm_inv binds the unit warp/weft vectors to the
    edges); polar decompositions F = R S; strain swap F' = R_tgt S_ref; rebinding by the
    pseudo-inverse, b = (Eᵀ E)⁻¹ Eᵀ F', so that E_tgt b ≈ F'.
    """
    t = wp.tid()
    tri = triangles[t]
    m = dm_inv[t]
    es = edge_matrix(source[tri[0]], source[tri[1]], source[tri[2]])
    et = edge_matrix(target[tri[0]], target[tri[1]], target[tri[2]])
    f_ref = es * m
    f_tgt = et * m
    s_ref = sqrt_spd2(wp.transpose(f_ref) * f_ref)
    s_tgt = sqrt_spd2(wp.transpose(f_tgt) * f_tgt)
    r_tgt = f_tgt * wp.inverse(s_tgt)
    f_new = r_tgt * s_ref
    ete = wp.transpose(et) * et
    bind[t] = wp.inverse(ete) * (wp.transpose(et) * f_new)
    stretch_ref[t] = s_ref
    stretch_target[t] = s_tgt


@wp.kernel
def edge_local_step_kernel(
    x: wp.array(dtype=wp.vec2d),
    term_vertex: wp.array(dtype=wp.int32),
    term_prev: wp.array(dtype=wp.int32),
    term_next: wp.array(dtype=wp.int32),
    rest0: wp.array(dtype=wp.vec2d),
    rest1: wp.array(dtype=wp.vec2d),
    stiffness: wp.array(dtype=wp.float64),
    group_start: wp.array(dtype=wp.int32),
    group_terms: wp.array(dtype=wp.int32),
    rho: wp.float64,
    # outputs
    z0: wp.array(dtype=wp.vec2d),
    z1: wp.array(dtype=wp.vec2d),
    u0: wp.array(dtype=wp.vec2d),
    u1: wp.array(dtype=wp.vec2d),
    scale: wp.array(dtype=wp.float64),
    energy: wp.array(dtype=wp.float64),
):
    """ADMM z- and u-update (Overby et al. 2017) of one group of edge terms W_i, eq. (6).

    A group is the edge neighbourhoods of vertices sewn together; they share one scale S.
    With penalty weights w_i = ρ k_i (k_i = stiffness of term i) and v_i = D_i x + u_i:
        S = Σ k_i v_i·z_iʳ / Σ k_i |z_iʳ|²,  z_i = (S z_iʳ + ρ v_i) / (1 + ρ),  u_i ← v_i − z_i.
    Also writes the group's edge energy Σ W_i at x itself (scale fitted to D_i x), for the
    objective history.
    """
    g = wp.tid()
    lo = group_start[g]
    hi = group_start[g + 1]
    num_x = wp.float64(0.0)
    num_v = wp.float64(0.0)
    den = wp.float64(0.0)
    for k in range(lo, hi):
        i = group_terms[k]
        xi = x[term_vertex[i]]
        d0 = x[term_prev[i]] - xi
        d1 = x[term_next[i]] - xi
        r0 = rest0[i]
        r1 = rest1[i]
        w = stiffness[i]
        num_x += w * (wp.dot(d0, r0) + wp.dot(d1, r1))
        num_v += w * (wp.dot(d0 + u0[i], r0) + wp.dot(d1 + u1[i], r1))
        den += w * (wp.dot(r0, r0) + wp.dot(r1, r1))
    s_x = num_x / den
    s_v = num_v / den
    one = wp.float64(1.0)
    e = wp.float64(0.0)
    for k in range(lo, hi):
        i = group_terms[k]
        xi = x[term_vertex[i]]
        d0 = x[term_prev[i]] - xi
        d1 = x[term_next[i]] - xi
        r0 = rest0[i]
        r1 = rest1[i]
        w = stiffness[i]
        a0 = d0 - s_x * r0
        a1 = d1 - s_x * r1
        e += wp.float64(0.5) * w * (wp.dot(a0, a0) + wp.dot(a1, a1))
        v0 = d0 + u0[i]
        v1 = d1 + u1[i]
        n0 = (s_v * r0 + rho * v0) / (one + rho)
        n1 = (s_v * r1 + rho * v1) / (one + rho)
        z0[i] = n0
        z1[i] = n1
        u0[i] = v0 - n0
        u1[i] = v1 - n1
    scale[g] = s_v
    energy[g] = e
