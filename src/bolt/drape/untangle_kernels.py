"""Warp kernels of the untangling (:mod:`bolt.drape.untangle`)."""

from __future__ import annotations

import warp as wp

from bolt.metrics.kernels import shared_corner

wp.set_module_options({"enable_backward": False})


# -- untangling: intersection contour minimization (Volino & Magnenat-Thalmann 2006) ---------------


@wp.func
def edge_crossing(p: wp.vec3d, q: wp.vec3d, a: wp.vec3d, b: wp.vec3d, c: wp.vec3d, n: wp.vec3d):
    """Where the segment pq crosses the triangle abc (unit normal ``n``): (x, y, z, 1), or 0s."""
    dp = wp.dot(p - a, n)
    dq = wp.dot(q - a, n)
    if (dp > wp.float64(0.0)) == (dq > wp.float64(0.0)) or dp == dq:
        return wp.vec4d()
    s = p + (q - p) * (dp / (dp - dq))
    zero = wp.float64(0.0)
    if wp.dot(wp.cross(b - a, s - a), n) < zero or wp.dot(wp.cross(c - b, s - b), n) < zero:
        return wp.vec4d()
    if wp.dot(wp.cross(a - c, s - c), n) < zero:
        return wp.vec4d()
    return wp.vec4d(s[0], s[1], s[2], wp.float64(1.0))


@wp.func
def pair_corner(A: wp.vec3i, B: wp.vec3i, ga: wp.array(dtype=int), gb: wp.array(dtype=int), same: int):
    """The corners (of A, of B) where two triangles of one mesh (``same``) meet at one seam group
    or vertex; negative when they do not (:func:`bolt.metrics.kernels.shared_corner`)."""
    if same == 0:
        return wp.vec2i(-1, -1)
    return shared_corner(wp.vec3i(ga[A[0]], ga[A[1]], ga[A[2]]), wp.vec3i(gb[B[0]], gb[B[1]], gb[B[2]]))


@wp.kernel
def crossings_kernel(
    pairs: wp.array(dtype=wp.vec2i), xa: wp.array(dtype=wp.vec3d), ta: wp.array(dtype=wp.vec3i),
    ga: wp.array(dtype=int), xb: wp.array(dtype=wp.vec3d), tb: wp.array(dtype=wp.vec3i), gb: wp.array(dtype=int),
    same: int, edge: wp.array(dtype=wp.vec3i), normal: wp.array(dtype=wp.vec3d), point: wp.array(dtype=wp.vec3d),
):
    """The edges of an intersecting pair's triangles that pierce the other triangle: six slots per
    pair (A's edges, then B's), ``edge`` = (first vertex, second vertex, 0 for an edge of A / 1 of
    B / −1 none), the pierced triangle's unit normal and where the edge pierces it.  Two
    triangles of the garment (``same``) that meet at a seam group touch there: only the edges
    opposite that corner count."""
    i = wp.tid()
    A = ta[pairs[i][0]]
    B = tb[pairs[i][1]]
    TA = wp.matrix_from_rows(xa[A[0]], xa[A[1]], xa[A[2]])
    TB = wp.matrix_from_rows(xb[B[0]], xb[B[1]], xb[B[2]])
    na = wp.normalize(wp.cross(TA[1] - TA[0], TA[2] - TA[0]))
    nb = wp.normalize(wp.cross(TB[1] - TB[0], TB[2] - TB[0]))
    corner = pair_corner(A, B, ga, gb, same)
    for k in range(3):
        hit = edge_crossing(TA[k], TA[(k + 1) % 3], TB[0], TB[1], TB[2], nb)
        if corner[0] >= 0 and k != (corner[0] + 1) % 3:
            hit = wp.vec4d()
        edge[6 * i + k] = wp.vec3i(A[k], A[(k + 1) % 3], wp.where(hit[3] > wp.float64(0.0), 0, -1))
        normal[6 * i + k] = nb
        point[6 * i + k] = wp.vec3d(hit[0], hit[1], hit[2])
        hit = edge_crossing(TB[k], TB[(k + 1) % 3], TA[0], TA[1], TA[2], na)
        if corner[1] >= 0 and k != (corner[1] + 1) % 3:
            hit = wp.vec4d()
        edge[6 * i + 3 + k] = wp.vec3i(B[k], B[(k + 1) % 3], wp.where(hit[3] > wp.float64(0.0), 1, -1))
        normal[6 * i + 3 + k] = na
        point[6 * i + 3 + k] = wp.vec3d(hit[0], hit[1], hit[2])


@wp.func
def crossing_grad(g: wp.vec3d, p: wp.vec3d, q: wp.vec3d, a: wp.vec3d, n: wp.vec3d):
    """The end P of an intersection segment where the edge pq crosses the plane (a, n), and
    ``g`` = dL/dP: dL/dp and dL/dq as the rows of a matrix (the plane held still)."""
    dp = wp.dot(p - a, n)
    dq = wp.dot(q - a, n)
    den = dp - dq
    s = dp / den
    gq = wp.dot(g, q - p) / (den * den)
    return wp.matrix_from_rows(g * (wp.float64(1.0) - s) - n * (gq * dq), g * s + n * (gq * dp),
                               wp.vec3d())


@wp.func
def barycentric(x: wp.vec3d, a: wp.vec3d, b: wp.vec3d, c: wp.vec3d):
    v0 = b - a
    v1 = c - a
    v2 = x - a
    d00 = wp.dot(v0, v0)
    d01 = wp.dot(v0, v1)
    d11 = wp.dot(v1, v1)
    d20 = wp.dot(v2, v0)
    d21 = wp.dot(v2, v1)
    den = d00 * d11 - d01 * d01
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return wp.vec3d(wp.float64(1.0) - v - w, v, w)


@wp.kernel
def icm_kernel(
    pairs: wp.array(dtype=wp.vec2i), xa: wp.array(dtype=wp.vec3d), ta: wp.array(dtype=wp.vec3i),
    ga: wp.array(dtype=int), xb: wp.array(dtype=wp.vec3d), tb: wp.array(dtype=wp.vec3i), gb: wp.array(dtype=int),
    b_moves: int, active: wp.array(dtype=int), edge: wp.array(dtype=wp.vec3i), point: wp.array(dtype=wp.vec3d),
    grad_a: wp.array(dtype=wp.vec3d), grad_b: wp.array(dtype=wp.vec3d),
):
    """Intersection contour minimization (Volino & Magnenat-Thalmann 2006): one intersecting pair
    (triangle A of mesh a, B of mesh b) adds the gradient of the length of its intersection
    segment with respect to the vertices to their seam groups' rows of ``grad``.

    Each end P of the segment is where an edge pq of one triangle crosses the other's plane:
    P = p + s (q − p), s = d_p / (d_p − d_q) with d the signed distances to that plane.  The
    end's edge vertices take dL/dp, dL/dq (dL/dP = the unit vector from the other end); the
    pierced triangle takes minus their sum by P's barycentric weights (moving the triangle is
    moving the edge the other way).  Summed over all pairs, the contributions of a contour point
    shared by two segments cancel where the contour runs straight: what is left shrinks it from
    its ends and its bends.  Pairs that only touch (a vertex on the other's plane) push each
    triangle on to the side it is on.  A pair of the garment's triangles that meet at a seam
    group has one end there: only its other end moves, back towards that corner.  Pairs with
    ``active`` = 0 are left out.  ``edge`` and ``point`` are :func:`crossings_kernel`'s for the
    same pairs and positions."""
    i = wp.tid()
    if active[i] == 0:
        return
    A = ta[pairs[i][0]]
    B = tb[pairs[i][1]]
    TA = wp.matrix_from_rows(xa[A[0]], xa[A[1]], xa[A[2]])
    TB = wp.matrix_from_rows(xb[B[0]], xb[B[1]], xb[B[2]])
    na = wp.normalize(wp.cross(TA[1] - TA[0], TA[2] - TA[0]))
    nb = wp.normalize(wp.cross(TB[1] - TB[0], TB[2] - TB[0]))
    found = int(0)
    p0 = wp.vec3d()
    p1 = wp.vec3d()
    k0 = int(0)
    k1 = int(0)
    for k in range(6):
        if edge[6 * i + k][2] >= 0:
            if found == 0:
                p0 = point[6 * i + k]
                k0 = k
            elif found == 1:
                p1 = point[6 * i + k]
                k1 = k
            found += 1
    ends = int(2)
    corner = pair_corner(A, B, ga, gb, b_moves)
    if found == 1 and corner[0] >= 0:
        p1 = (TA[corner[0]] + TB[corner[1]]) * wp.float64(0.5)  # the corner, which both triangles move
        ends = 1
        found = 2
    span = wp.length(p1 - p0)
    if found != 2 or span < wp.float64(1.0e-12):
        # touching: each goes on to the side it is on (a unit gradient against that side)
        third = wp.float64(1.0 / 3.0)
        da = nb * wp.sign(wp.dot((TA[0] + TA[1] + TA[2]) * third - TB[0], nb))
        db = na * wp.sign(wp.dot((TB[0] + TB[1] + TB[2]) * third - TA[0], na))
        for r in range(3):
            wp.atomic_sub(grad_a, ga[A[r]], da)
            if b_moves != 0:
                wp.atomic_sub(grad_b, gb[B[r]], db)
        return
    u = (p0 - p1) / span
    for end in range(ends):
        k = k0
        P = p0
        if end == 1:
            k = k1
            P = p1
            u = -u
        j = k % 3
        if k < 3:  # an edge of A through B
            G = crossing_grad(u, TA[j], TA[(j + 1) % 3], TB[0], nb)
            wp.atomic_add(grad_a, ga[A[j]], G[0])
            wp.atomic_add(grad_a, ga[A[(j + 1) % 3]], G[1])
            if b_moves != 0:
                w = barycentric(P, TB[0], TB[1], TB[2])
                for r in range(3):
                    wp.atomic_sub(grad_b, gb[B[r]], (G[0] + G[1]) * w[r])
        else:  # an edge of B through A
            G = crossing_grad(u, TB[j], TB[(j + 1) % 3], TA[0], na)
            if b_moves != 0:
                wp.atomic_add(grad_b, gb[B[j]], G[0])
                wp.atomic_add(grad_b, gb[B[(j + 1) % 3]], G[1])
            w = barycentric(P, TA[0], TA[1], TA[2])
            for r in range(3):
                wp.atomic_sub(grad_a, ga[A[r]], (G[0] + G[1]) * w[r])


@wp.kernel
def icm_apply_kernel(
    x: wp.array(dtype=wp.vec3d), group: wp.array(dtype=int), move: wp.array(dtype=wp.vec3d),
    grad: wp.array(dtype=wp.vec3d), step: wp.float64, y: wp.array(dtype=wp.vec3d), moved: wp.array(dtype=int),
):
    """Each vertex takes its seam group's pocket move plus a step down the contour gradient
    (``step`` × the gradient, its length capped at 1), at most ``step`` long in all."""
    i = wp.tid()
    g = group[i]
    G = grad[g]
    d = move[g] - G * (step / wp.max(wp.length(G), wp.float64(1.0)))
    y[i] = x[i]
    moved[i] = 0
    length = wp.length(d)
    if length == wp.float64(0.0):
        return
    if length > step:
        d = d * (step / length)
    y[i] = x[i] + d
    moved[i] = 1
