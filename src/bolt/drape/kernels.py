"""Warp kernels of the cloth engine: collision-field queries, the assembly of the implicit step's
energy, gradient and Hessian, and contact detection.  One module, so that a fresh machine
compiles it once.

Conventions: ``x`` positions [m], ``h`` the time step [s].  Each element kernel adds its energy
to ``energy[0]``, its gradient to the nodes' rows of ``grad`` and its positive semi-definite
Hessian blocks to ``values`` at precomputed block slots of the node matrix (``assemble`` = 0
computes the energy alone, for the line search).
"""

from __future__ import annotations

import warp as wp

from bolt.metrics.kernels import shared_corner

wp.set_module_options({"enable_backward": False})

BIG = 1.0e6


# -- collision field (§5.1) ------------------------------------------------------------------


@wp.kernel
def field_query_kernel(
    meshes: wp.array(dtype=wp.uint64),
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    accuracy: float,
    threshold: float,
    eps_sdf: float,
    # outputs
    distance: wp.array(dtype=float),
    normal: wp.array(dtype=wp.vec3),
):
    """Signed distance of the union of the colliders (min over meshes, less ``eps_sdf``) and its
    gradient.  The sign comes from the generalized winding number against ``threshold``, so an
    open garment is a solid whose openings are sealed."""
    i = wp.tid()
    p = points[i]
    best = float(BIG)
    best_n = wp.vec3(0.0, 1.0, 0.0)
    for m in range(meshes.shape[0]):
        q = wp.mesh_query_point_sign_winding_number(meshes[m], p, max_dist, accuracy, threshold)
        if q.result:
            c = wp.mesh_eval_position(meshes[m], q.face, q.u, q.v)
            delta = p - c
            d = wp.length(delta)
            if d > 1.0e-7:
                n = delta / d * q.sign
            else:
                n = wp.mesh_eval_face_normal(meshes[m], q.face)
            sd = d * q.sign
            if sd < best:
                best = sd
                best_n = n
    distance[i] = best - eps_sdf
    normal[i] = best_n


# -- element terms ---------------------------------------------------------------------------


@wp.func
def stretch_energy(x0: wp.vec3, x1: wp.vec3, x2: wp.vec3, dm: wp.mat22, area: float, k: wp.vec3):
    """Baraff–Witkin stretch and shear as an FEM energy (Kim 2020) in the warp/weft frame."""
    e1 = x1 - x0
    e2 = x2 - x0
    fu = e1 * dm[0, 0] + e2 * dm[1, 0]
    fv = e1 * dm[0, 1] + e2 * dm[1, 1]
    su = wp.length(fu) - 1.0
    sv = wp.length(fv) - 1.0
    s = wp.dot(fu, fv)
    return area * 0.5 * (k[0] * su * su + k[1] * sv * sv + k[2] * s * s)


@wp.func
def closest_on_triangle(p: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3):
    """Barycentric coordinates of the point of triangle abc closest to p (Ericson §5.1.5)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return wp.vec3(1.0, 0.0, 0.0)
    bp = p - b
    d3 = wp.dot(ab, bp)
    d4 = wp.dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return wp.vec3(0.0, 1.0, 0.0)
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        s = d1 / (d1 - d3)
        return wp.vec3(1.0 - s, s, 0.0)
    cp = p - c
    d5 = wp.dot(ab, cp)
    d6 = wp.dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return wp.vec3(0.0, 0.0, 1.0)
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        s = d2 / (d2 - d6)
        return wp.vec3(1.0 - s, 0.0, s)
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return wp.vec3(0.0, 1.0 - s, s)
    denom = 1.0 / (va + vb + vc)
    sv = vb * denom
    sw = vc * denom
    return wp.vec3(1.0 - sv - sw, sv, sw)


# -- global Newton assembly (implicit Euler) ---------------------------------------------------

mat63 = wp.types.matrix(shape=(6, 3), dtype=float)


@wp.struct
class Cloth:
    tri: wp.array(dtype=wp.vec3i)
    dm: wp.array(dtype=wp.mat22)
    area: wp.array(dtype=float)
    k_stretch: wp.array(dtype=wp.vec3)
    tri_edges: wp.array(dtype=wp.vec3i)
    hinges: wp.array(dtype=wp.vec4i)
    rest_angle: wp.array(dtype=float)
    k_bend: wp.array(dtype=wp.mat33)
    stencil: wp.array(dtype=int, ndim=2)  # [F,6]: own vertices, then the wing across edge i (-1)
    tri_slots: wp.array(dtype=int, ndim=3)  # [F,6,6] block index in the node matrix (-1)
    seam_hinges: wp.array(dtype=wp.vec4i)
    seam_k: wp.array(dtype=float)
    seam_rest: wp.array(dtype=float)
    seam_slots: wp.array(dtype=int, ndim=3)  # [H,4,4]
    sew_pairs: wp.array(dtype=wp.vec2i)
    sew_offset: wp.array(dtype=wp.vec3)
    sew_slots: wp.array(dtype=int, ndim=3)  # [P,2,2]
    node_of: wp.array(dtype=int)
    diag_slot: wp.array(dtype=int)
    mass: wp.array(dtype=float)
    vertex_area: wp.array(dtype=float)
    friction: wp.array(dtype=float)
    radius: wp.array(dtype=float)
    pinned: wp.array(dtype=int)
    hold_normal: wp.array(dtype=wp.vec3)  # per vertex: the side n·x ≥ d it is held on (k = 0: free)
    hold_offset: wp.array(dtype=float)
    hold_k: wp.array(dtype=float)
    hold_two_sided: wp.array(dtype=int)  # 1: held in the plane n·x = d from both sides


@wp.struct
class Params:
    h: float
    gravity: wp.vec3
    contact_k: float
    contact_damping: float
    friction_eps: float
    self_k: float
    self_radius: float
    obstacle_radius: float
    sew_k: float
    margin: float  # contacts this close [m] stiffen the step's matrix before they touch
    reg: float  # Levenberg–Marquardt term of the step's matrix, in units of the inertia m/h²


@wp.struct
class Contacts:
    # body and frozen lower layers: the union field at the step start, linearized per vertex
    depth: wp.array(dtype=float)
    normal: wp.array(dtype=wp.vec3)
    # 1 where this step's unconstrained Newton move would carry the vertex into the collider:
    # the step is solved again with that contact linearized (an active-set iteration)
    touch: wp.array(dtype=int)
    # cloth self-contact: point-triangle pairs found at the step start
    point: wp.array(dtype=int)
    tri: wp.array(dtype=int)
    bary: wp.array(dtype=wp.vec3)
    cnormal: wp.array(dtype=wp.vec3)
    count: wp.array(dtype=int)
    # frozen lower-layer vertices: point −(j+1) of a pair is obstacle[j], not a cloth vertex
    obstacle: wp.array(dtype=wp.vec3)
    obstacle_normal: wp.array(dtype=wp.vec3)


@wp.struct
class EdgeContacts:
    """Cloth edge–edge pairs (edges crossing without a vertex passing through a face: open panel
    borders curling over their own cloth, boundaries sliding past each other)."""

    edges: wp.array(dtype=wp.vec2i)  # all mesh edges
    face_edges: wp.array(dtype=wp.vec3i)  # each triangle's three edges
    first_face: wp.array(dtype=int)  # an edge is looked at through this one of its faces
    listed: wp.array(dtype=int)  # 1: the edge is one whose pairs are searched for
    pair: wp.array(dtype=wp.vec2i)
    st: wp.array(dtype=wp.vec2)  # closest points: e0 + s·(e1 − e0) and f0 + t·(f1 − f0)
    normal: wp.array(dtype=wp.vec3)  # from the second edge towards the first
    count: wp.array(dtype=int)
    # obstacle edges (the body's), between Contacts.obstacle points; a pair (f, −(j+1)) is cloth
    # edge f against obstacle edge j
    obstacle_edges: wp.array(dtype=wp.vec2i)


@wp.func
def closest_on_segments(p1: wp.vec3, q1: wp.vec3, p2: wp.vec3, q2: wp.vec3):
    """Parameters (s, t) of the closest points of segments p1q1 and p2q2 (Ericson §5.1.9)."""
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = wp.dot(d1, d1)
    e = wp.dot(d2, d2)
    f = wp.dot(d2, r)
    c = wp.dot(d1, r)
    b = wp.dot(d1, d2)
    denom = a * e - b * b
    s = float(0.0)
    if denom > 1.0e-12 * a * e:
        s = wp.clamp((b * f - c * e) / denom, 0.0, 1.0)
    t = (b * s + f) / wp.max(e, 1.0e-20)
    if t < 0.0:
        t = 0.0
        s = wp.clamp(-c / wp.max(a, 1.0e-20), 0.0, 1.0)
    elif t > 1.0:
        t = 1.0
        s = wp.clamp((b - c) / wp.max(a, 1.0e-20), 0.0, 1.0)
    return wp.vec2(s, t)


@wp.func
def hinge_grads(x1: wp.vec3, x2: wp.vec3, x3: wp.vec3, x4: wp.vec3):
    """The hinge angle and its gradient with respect to its four vertices."""
    e = x2 - x1
    le2 = wp.max(wp.dot(e, e), 1.0e-18)
    le = wp.sqrt(le2)
    ca = wp.cross(e, x3 - x1)
    cb = wp.cross(x4 - x1, e)
    la = wp.max(wp.length(ca), 1.0e-14)
    lb = wp.max(wp.length(cb), 1.0e-14)
    na = ca / la
    nb = cb / lb
    theta = wp.atan2(wp.dot(wp.cross(na, nb), e) / le, wp.dot(na, nb))
    g3 = na * (-le / la)
    g4 = nb * (-le / lb)
    s3 = wp.dot(x3 - x1, e) / le2
    s4 = wp.dot(x4 - x1, e) / le2
    g1 = -(g3 * (1.0 - s3) + g4 * (1.0 - s4))
    g2 = -(g3 * s3 + g4 * s4)
    return theta, g1, g2, g3, g4


@wp.func
def add_block(values: wp.array(dtype=wp.mat33), slot: int, b: wp.mat33):
    if slot >= 0:
        wp.atomic_add(values, slot, b)


@wp.func
def stencil_pos(s: wp.array(dtype=int, ndim=2), t: int, v: int):
    r = int(-1)
    for j in range(6):
        if s[t, j] == v:
            r = j
    return r


@wp.func
def set_row(G: mat63, r: int, g: wp.vec3):
    out = G
    if r >= 0:
        out[r, 0] = g[0]
        out[r, 1] = g[1]
        out[r, 2] = g[2]
    return out


@wp.func
def row(G: mat63, r: int):
    return wp.vec3(G[r, 0], G[r, 1], G[r, 2])


@wp.kernel
def triangle_kernel(
    cl: Cloth, x: wp.array(dtype=wp.vec3), assemble: int,
    values: wp.array(dtype=wp.mat33), grad: wp.array(dtype=wp.vec3), energy: wp.array(dtype=wp.float64),
):
    """Stretch (Kim 2020) and eq. (7) bending of one triangle: energy, node gradient and the
    Hessian blocks of its 6-vertex stencil (Gauss–Newton for bending and shear)."""
    t = wp.tid()
    tv = cl.tri[t]
    x0 = x[tv[0]]
    x1 = x[tv[1]]
    x2 = x[tv[2]]
    dm = cl.dm[t]
    A = cl.area[t]
    k = cl.k_stretch[t]
    e = stretch_energy(x0, x1, x2, dm, A, k)
    # bending: the three edge angles, their gradients over the stencil
    G0 = mat63(0.0)
    G1 = mat63(0.0)
    G2 = mat63(0.0)
    d = wp.vec3(0.0)
    for i in range(3):
        ei = cl.tri_edges[t][i]
        if ei >= 0:
            h = cl.hinges[ei]
            theta, g1, g2, g3, g4 = hinge_grads(x[h[0]], x[h[1]], x[h[2]], x[h[3]])
            d[i] = theta - cl.rest_angle[ei]
            if assemble == 1:
                G = mat63(0.0)
                G = set_row(G, stencil_pos(cl.stencil, t, h[0]), g1)
                G = set_row(G, stencil_pos(cl.stencil, t, h[1]), g2)
                G = set_row(G, stencil_pos(cl.stencil, t, h[2]), g3)
                G = set_row(G, stencil_pos(cl.stencil, t, h[3]), g4)
                if i == 0:
                    G0 = G
                if i == 1:
                    G1 = G
                if i == 2:
                    G2 = G
    K = cl.k_bend[t]
    mom = K * d
    e += 0.5 * wp.dot(d, mom)
    wp.atomic_add(energy, 0, wp.float64(e))
    if assemble == 0:
        return
    # stretch derivatives
    e1 = x1 - x0
    e2 = x2 - x0
    fu = e1 * dm[0, 0] + e2 * dm[1, 0]
    fv = e1 * dm[0, 1] + e2 * dm[1, 1]
    lu = wp.max(wp.length(fu), 1.0e-9)
    lv = wp.max(wp.length(fv), 1.0e-9)
    nu = fu / lu
    nv = fv / lv
    s = wp.dot(fu, fv)
    gu = nu * (k[0] * (lu - 1.0)) + fv * (k[2] * s)
    gv = nv * (k[1] * (lv - 1.0)) + fu * (k[2] * s)
    eye = wp.identity(n=3, dtype=float)
    huu = (wp.outer(nu, nu) + (eye - wp.outer(nu, nu)) * wp.max(0.0, 1.0 - 1.0 / lu)) * k[0]
    hvv = (wp.outer(nv, nv) + (eye - wp.outer(nv, nv)) * wp.max(0.0, 1.0 - 1.0 / lv)) * k[1]
    cu = wp.vec3(-(dm[0, 0] + dm[1, 0]), dm[0, 0], dm[1, 0])
    cv = wp.vec3(-(dm[0, 1] + dm[1, 1]), dm[0, 1], dm[1, 1])
    for a in range(6):
        va = cl.stencil[t, a]
        if va < 0:
            continue
        ga = row(G0, a) * mom[0] + row(G1, a) * mom[1] + row(G2, a) * mom[2]
        gsa = wp.vec3(0.0)
        if a < 3:
            ga += (gu * cu[a] + gv * cv[a]) * A
            gsa = fv * cu[a] + fu * cv[a]
        wp.atomic_add(grad, cl.node_of[va], ga)
        for b in range(6):
            if cl.stencil[t, b] < 0:
                continue
            ba = wp.vec3(row(G0, a) * K[0, 0] + row(G1, a) * K[1, 0] + row(G2, a) * K[2, 0])
            bb = wp.vec3(row(G0, a) * K[0, 1] + row(G1, a) * K[1, 1] + row(G2, a) * K[2, 1])
            bc = wp.vec3(row(G0, a) * K[0, 2] + row(G1, a) * K[1, 2] + row(G2, a) * K[2, 2])
            H = wp.outer(ba, row(G0, b)) + wp.outer(bb, row(G1, b)) + wp.outer(bc, row(G2, b))
            if a < 3 and b < 3:
                gsb = fv * cu[b] + fu * cv[b]
                H += (huu * (cu[a] * cu[b]) + hvv * (cv[a] * cv[b]) + wp.outer(gsa, gsb) * k[2]) * A
            add_block(values, cl.tri_slots[t, a, b], H)


@wp.kernel
def seam_kernel(
    cl: Cloth, p: Params, x: wp.array(dtype=wp.vec3), assemble: int,
    values: wp.array(dtype=wp.mat33), grad: wp.array(dtype=wp.vec3), energy: wp.array(dtype=wp.float64),
):
    """Seam bending springs (first H threads) and sewing springs (next P threads)."""
    i = wp.tid()
    nh = cl.seam_hinges.shape[0]
    if i < nh:
        h = cl.seam_hinges[i]
        theta, g1, g2, g3, g4 = hinge_grads(x[h[0]], x[h[1]], x[h[2]], x[h[3]])
        k = cl.seam_k[i]
        dth = theta - cl.seam_rest[i]
        wp.atomic_add(energy, 0, wp.float64(0.5 * k * dth * dth))
        if assemble == 1:
            gs = mat63(0.0)
            gs = set_row(gs, 0, g1)
            gs = set_row(gs, 1, g2)
            gs = set_row(gs, 2, g3)
            gs = set_row(gs, 3, g4)
            for a in range(4):
                wp.atomic_add(grad, cl.node_of[h[a]], row(gs, a) * (k * dth))
                for b in range(4):
                    add_block(values, cl.seam_slots[i, a, b], wp.outer(row(gs, a), row(gs, b)) * k)
        return
    j = i - nh
    pr = cl.sew_pairs[j]
    gap = x[pr[0]] - x[pr[1]] - cl.sew_offset[j]
    wp.atomic_add(energy, 0, wp.float64(0.5 * p.sew_k * wp.dot(gap, gap)))
    if assemble == 1:
        eye = wp.identity(n=3, dtype=float) * p.sew_k
        wp.atomic_add(grad, cl.node_of[pr[0]], gap * p.sew_k)
        wp.atomic_add(grad, cl.node_of[pr[1]], -gap * p.sew_k)
        add_block(values, cl.sew_slots[j, 0, 0], eye)
        add_block(values, cl.sew_slots[j, 1, 1], eye)
        add_block(values, cl.sew_slots[j, 0, 1], -eye)
        add_block(values, cl.sew_slots[j, 1, 0], -eye)


@wp.kernel
def vertex_kernel(
    cl: Cloth, p: Params, c: Contacts, x: wp.array(dtype=wp.vec3), x_step: wp.array(dtype=wp.vec3),
    y: wp.array(dtype=wp.vec3), inertia: int, assemble: int,
    values: wp.array(dtype=wp.mat33), grad: wp.array(dtype=wp.vec3), energy: wp.array(dtype=wp.float64),
):
    """Inertia and gravity of one vertex, its contact with the union field (penalty, normal
    damping and lagged, regularized Coulomb friction) and the spring holding it to a plane."""
    v = wp.tid()
    xv = x[v]
    m = cl.mass[v]
    g = -p.gravity * m
    e = -m * wp.dot(p.gravity, xv)
    H = wp.mat33(0.0)
    eye = wp.identity(n=3, dtype=float)
    if inertia == 1:
        w = m / (p.h * p.h)
        r = xv - y[v]
        # y already holds h²·g: the inertia term carries gravity in the incremental potential
        g = r * w
        e = 0.5 * w * wp.dot(r, r)
        H = eye * (w * (1.0 + p.reg))
        n = c.normal[v]
        dx = xv - x_step[v]
        phi = c.depth[v] + wp.dot(n, dx)
        if phi >= 0.0 and assemble == 1:
            if c.touch[v] == 1:
                # predicted to touch within this step: the contact's spring towards the offset
                # surface, so that the solved move lands the vertex on it instead of inside
                # (where the filter would have to cut it, leaving a move that is no descent)
                k = p.contact_k * cl.vertex_area[v]
                H += wp.outer(n, n) * k
                g += n * (k * phi)
            elif phi < p.margin:
                # near but not touching: the stiffness alone (see self_contact_kernel)
                H += wp.outer(n, n) * (p.contact_k * cl.vertex_area[v])
        if phi < 0.0:
            a = cl.vertex_area[v]
            k = p.contact_k * a
            kd = p.contact_damping * a / p.h
            dn = wp.dot(n, dx)
            nn = wp.outer(n, n)
            e += 0.5 * k * phi * phi + 0.5 * kd * dn * dn
            g += n * (k * phi + kd * dn)
            H += nn * (k + kd)
            # friction is lagged (IPC): the normal force from the step start, so that its
            # potential below is consistent with its gradient
            lam = k * wp.max(0.0, -c.depth[v])
            u = dx - n * dn
            lu = wp.length(u)
            mu = cl.friction[v] * lam
            eps = p.friction_eps
            if lu > eps:
                e += mu * (lu - 0.5 * eps)
                g += u * (mu / lu)
            else:
                e += mu * 0.5 * lu * lu / eps
                g += u * (mu / eps)
            H += (eye - nn) * (mu / wp.max(lu, eps))
    kh = cl.hold_k[v]
    if kh > 0.0:
        # held to a plane (a waistband at the waist's height): ½·k·min(n·x − d, 0)², or ½·k·(n·x − d)²
        # from both sides
        nh = cl.hold_normal[v]
        rh = wp.dot(nh, xv) - cl.hold_offset[v]
        if rh < 0.0 or cl.hold_two_sided[v] == 1:
            e += 0.5 * kh * rh * rh
            g += nh * (kh * rh)
            H += wp.outer(nh, nh) * kh
    wp.atomic_add(energy, 0, wp.float64(e))
    if assemble == 1:
        wp.atomic_add(grad, cl.node_of[v], g)
        add_block(values, cl.diag_slot[v], H)


@wp.func
def penalty(d: float, k: float):
    """Energy and gradient factor (dE/dd) of the one-sided penalty ½·k·min(d, 0)²."""
    if d < 0.0:
        return wp.vec2(0.5 * k * d * d, k * d)
    return wp.vec2(0.0, 0.0)


@wp.kernel
def self_contact_kernel(
    cl: Cloth, p: Params, c: Contacts, x: wp.array(dtype=wp.vec3), assemble: int,
    values: wp.array(dtype=wp.mat33), grad: wp.array(dtype=wp.vec3), energy: wp.array(dtype=wp.float64),
):
    """Point–triangle repulsion, distributed to the triangle by barycentric weights (Bridson 2002);
    diagonal Hessian blocks only (the pairs change every step, the matrix pattern does not)."""
    i = wp.tid()
    if i >= c.count[0]:
        return
    tv = cl.tri[c.tri[i]]
    b = c.bary[i]
    n = c.cnormal[i]
    pt = c.point[i]
    q = x[tv[0]] * b[0] + x[tv[1]] * b[1] + x[tv[2]] * b[2]
    area = (cl.vertex_area[tv[0]] + cl.vertex_area[tv[1]] + cl.vertex_area[tv[2]]) / 3.0
    xp = wp.vec3(0.0)
    radius = p.self_radius
    if pt >= 0:
        xp = x[pt]
        area = 0.5 * (area + cl.vertex_area[pt])
    else:
        xp = c.obstacle[-pt - 1]
        radius = p.obstacle_radius
    d = wp.dot(n, xp - q) - radius
    if d >= p.margin:
        return
    k = p.self_k * area
    eg = penalty(d, k)
    wp.atomic_add(energy, 0, wp.float64(eg[0]))
    if assemble == 1:
        # diagonal majorizer of k·JᵀJ, J = (1, −b0, −b1, −b2)⊗n: diag(|J_i|·Σ|J_j|) = 2k·(1, b_i),
        # so that a triangle vertex with a small weight is not thrown by 1/b_i; pairs within the
        # margin but not yet touching contribute the stiffness alone, so that the step does not
        # drive them in (the filter would then have to cut it)
        nn = wp.outer(n, n) * (2.0 * k)
        g = eg[1]
        if pt >= 0:
            wp.atomic_add(grad, cl.node_of[pt], n * g)
            add_block(values, cl.diag_slot[pt], nn)
        for r in range(3):
            wp.atomic_add(grad, cl.node_of[tv[r]], n * (-g * b[r]))
            add_block(values, cl.diag_slot[tv[r]], nn * b[r])


@wp.func
def near(groups: wp.array(dtype=int, ndim=2), i: int, g: int):
    found = int(0)
    for k in range(groups.shape[1]):
        if groups[i, k] == g:
            found = 1
    return found != 0


@wp.func
def beside(n: wp.vec3, delta: wp.vec3, dist: float, side_radius: float):
    """A pair side by side in the plane of a triangle (normal ``n``; ``delta`` between the
    closest points) and farther than ``side_radius``: the same sheet's next rows (or an edge met
    edge-on), which within a step could close that gap only by crushing the cloth between, so
    it is not looked for beyond ``side_radius``."""
    return dist >= side_radius and wp.abs(wp.dot(n, delta)) < 0.5 * dist


@wp.kernel
def detect_self_kernel(
    mesh: wp.uint64, x: wp.array(dtype=wp.vec3), tri: wp.array(dtype=wp.vec3i), group: wp.array(dtype=int),
    near_groups: wp.array(dtype=int, ndim=2), radius: float, side_radius: float, panel: wp.array(dtype=int),
    own_panel: int, c: Contacts,
):
    """Point–triangle pairs closer than ``radius`` (BVH query), skipping triangles adjacent to the
    point or joined to its neighbourhood by a seam (§5.2.3): a triangle is skipped when one of
    its vertices is in the seam group of the point or of one of the point's mesh neighbours.
    With ``own_panel`` = 1 only pairs within one panel count (sewing: folds of a panel)."""
    i = wp.tid()
    pos = x[i]
    q = wp.mesh_query_aabb(mesh, pos - wp.vec3(radius), pos + wp.vec3(radius))
    t = int(0)
    cap = c.point.shape[0]
    while wp.mesh_query_aabb_next(q, t):
        tv = tri[t]
        if own_panel == 1 and panel[tv[0]] != panel[i]:
            continue
        gv = wp.vec3i(group[tv[0]], group[tv[1]], group[tv[2]])
        if near(near_groups, i, gv[0]) or near(near_groups, i, gv[1]) or near(near_groups, i, gv[2]):
            continue
        a = x[tv[0]]
        b = x[tv[1]]
        cc = x[tv[2]]
        w = closest_on_triangle(pos, a, b, cc)
        delta = pos - (a * w[0] + b * w[1] + cc * w[2])
        dist = wp.length(delta)
        if dist >= radius:
            continue
        n = wp.normalize(wp.cross(b - a, cc - a))
        if beside(n, delta, dist, side_radius):
            continue
        if dist > 1.0e-8:
            n = delta / dist
        k = wp.atomic_add(c.count, 0, 1)
        if k < cap:
            c.point[k] = i
            c.tri[k] = t
            c.bary[k] = w
            c.cnormal[k] = n


@wp.kernel
def detect_edge_kernel(
    mesh: wp.uint64, x: wp.array(dtype=wp.vec3), group: wp.array(dtype=int),
    near_groups: wp.array(dtype=int, ndim=2), search: wp.array(dtype=int), radius: float, side_radius: float,
    panel: wp.array(dtype=int), own_panel: int, ec: EdgeContacts,
):
    """Edge pairs closer than ``radius``: each searched edge against the edges of the triangles
    near it (BVH query), each unordered pair once, skipping edges that share a vertex or a seam
    neighbourhood; pairs side by side in one sheet only within ``side_radius``."""
    k = wp.tid()
    e = search[k]
    ev = ec.edges[e]
    a0 = x[ev[0]]
    a1 = x[ev[1]]
    q = wp.mesh_query_aabb(mesh, wp.min(a0, a1) - wp.vec3(radius), wp.max(a0, a1) + wp.vec3(radius))
    t = int(0)
    cap = ec.pair.shape[0]
    while wp.mesh_query_aabb_next(q, t):
        fe = ec.face_edges[t]
        for r in range(3):
            f = fe[r]
            if ec.first_face[f] != t or f == e:
                continue
            if ec.listed[f] == 1 and f < e:
                continue  # found from f's side
            fv = ec.edges[f]
            if own_panel == 1 and panel[fv[0]] != panel[ev[0]]:
                continue
            if near(near_groups, ev[0], group[fv[0]]) or near(near_groups, ev[0], group[fv[1]]):
                continue
            if near(near_groups, ev[1], group[fv[0]]) or near(near_groups, ev[1], group[fv[1]]):
                continue
            b0 = x[fv[0]]
            b1 = x[fv[1]]
            st = closest_on_segments(a0, a1, b0, b1)
            delta = (a0 + (a1 - a0) * st[0]) - (b0 + (b1 - b0) * st[1])
            dist = wp.length(delta)
            if dist >= radius:
                continue
            tv = wp.mesh_get_index(mesh, 3 * t)
            nt = wp.normalize(wp.cross(x[wp.mesh_get_index(mesh, 3 * t + 1)] - x[tv],
                                       x[wp.mesh_get_index(mesh, 3 * t + 2)] - x[tv]))
            if beside(nt, delta, dist, side_radius):
                continue
            n = nt
            if dist > 1.0e-8:
                n = delta / dist
            elif wp.length(wp.cross(a1 - a0, b1 - b0)) > 1.0e-12:
                n = wp.normalize(wp.cross(a1 - a0, b1 - b0))
            j = wp.atomic_add(ec.count, 0, 1)
            if j < cap:
                ec.pair[j] = wp.vec2i(e, f)
                ec.st[j] = st
                ec.normal[j] = n


@wp.kernel
def detect_obstacle_edge_kernel(
    mesh: wp.uint64, x: wp.array(dtype=wp.vec3), radius: float, c: Contacts, ec: EdgeContacts,
):
    """Obstacle edges (the body's ridges) closer than ``radius`` to a cloth edge: the cloth's
    vertices are kept out of the body by the field and the body's vertices off the cloth's faces
    by the obstacle points; this keeps a body ridge from cutting through a cloth edge between
    them.  Only where the body's surface faces the way the cloth rests (as for the points)."""
    j = wp.tid()
    ob = ec.obstacle_edges[j]
    b0 = c.obstacle[ob[0]]
    b1 = c.obstacle[ob[1]]
    q = wp.mesh_query_aabb(mesh, wp.min(b0, b1) - wp.vec3(radius), wp.max(b0, b1) + wp.vec3(radius))
    t = int(0)
    cap = ec.pair.shape[0]
    while wp.mesh_query_aabb_next(q, t):
        fe = ec.face_edges[t]
        for r in range(3):
            f = fe[r]
            if ec.first_face[f] != t:
                continue
            fv = ec.edges[f]
            a0 = x[fv[0]]
            a1 = x[fv[1]]
            st = closest_on_segments(a0, a1, b0, b1)
            delta = (a0 + (a1 - a0) * st[0]) - (b0 + (b1 - b0) * st[1])
            if wp.length(delta) >= radius:
                continue
            # the cloth belongs on the outer side of the body: the field's gradient at the cloth
            # edge's closest point
            n = c.normal[fv[0]] * (1.0 - st[0]) + c.normal[fv[1]] * st[0]
            ln = wp.length(n)
            if ln < 1.0e-6:
                continue
            if wp.dot(c.obstacle_normal[ob[0]] + c.obstacle_normal[ob[1]], n) <= 0.0:
                continue
            k = wp.atomic_add(ec.count, 0, 1)
            if k < cap:
                ec.pair[k] = wp.vec2i(f, -(j + 1))
                ec.st[k] = st
                ec.normal[k] = n / ln


@wp.func
def edge_weights(st: wp.vec2):
    return wp.vec4(1.0 - st[0], st[0], st[1] - 1.0, -st[1])


@wp.func
def edge_vertices(ec: EdgeContacts, i: int):
    """The pair's four vertices: cloth indices, or −(k+1) for obstacle point k."""
    pr = ec.pair[i]
    ev = ec.edges[pr[0]]
    if pr[1] < 0:
        ob = ec.obstacle_edges[-pr[1] - 1]
        return wp.vec4i(ev[0], ev[1], -(ob[0] + 1), -(ob[1] + 1))
    fv = ec.edges[pr[1]]
    return wp.vec4i(ev[0], ev[1], fv[0], fv[1])


@wp.func
def pair_point(x: wp.array(dtype=wp.vec3), c: Contacts, v: int):
    if v >= 0:
        return x[v]
    return c.obstacle[-v - 1]


@wp.kernel
def edge_contact_kernel(
    cl: Cloth, p: Params, c: Contacts, ec: EdgeContacts, x: wp.array(dtype=wp.vec3), assemble: int,
    values: wp.array(dtype=wp.mat33), grad: wp.array(dtype=wp.vec3), energy: wp.array(dtype=wp.float64),
):
    """Edge–edge repulsion at the pair's closest points (fixed s, t and normal, as the
    point–triangle pairs), with the same diagonal majorizer: Σ|w| = 2; obstacle vertices are
    fixed."""
    i = wp.tid()
    if i >= ec.count[0]:
        return
    vv = edge_vertices(ec, i)
    w = edge_weights(ec.st[i])
    n = ec.normal[i]
    gap = wp.vec3(0.0)
    area = float(0.0)
    cloth = float(0.0)
    for r in range(4):
        gap += pair_point(x, c, vv[r]) * w[r]
        if vv[r] >= 0:
            area += cl.vertex_area[vv[r]]
            cloth += 1.0
    area = area / cloth
    radius = p.self_radius
    if vv[3] < 0:
        radius = p.obstacle_radius
    d = wp.dot(n, gap) - radius
    if d >= p.margin:
        return
    k = p.self_k * area
    eg = penalty(d, k)
    wp.atomic_add(energy, 0, wp.float64(eg[0]))
    if assemble == 1:
        nn = wp.outer(n, n) * (2.0 * k)
        g = eg[1]
        for r in range(4):
            if vv[r] >= 0:
                wp.atomic_add(grad, cl.node_of[vv[r]], n * (g * w[r]))
                add_block(values, cl.diag_slot[vv[r]], nn * wp.abs(w[r]))


@wp.kernel
def edge_filter_kernel(
    cl: Cloth, p: Params, c: Contacts, ec: EdgeContacts, x: wp.array(dtype=wp.vec3), dx: wp.array(dtype=wp.vec3),
    slack: float, scale: wp.array(dtype=float),
):
    """The self-contact filter for edge pairs: the fraction of the move that keeps the pair's
    linearized distance above the clearance less ``slack``, applied to its four nodes."""
    i = wp.tid()
    if i >= ec.count[0]:
        return
    vv = edge_vertices(ec, i)
    w = edge_weights(ec.st[i])
    n = ec.normal[i]
    gap = wp.vec3(0.0)
    move = wp.vec3(0.0)
    for r in range(4):
        gap += pair_point(x, c, vv[r]) * w[r]
        if vv[r] >= 0:
            move += dx[cl.node_of[vv[r]]] * w[r]
    radius = p.self_radius
    if vv[3] < 0:
        radius = p.obstacle_radius
    d = wp.dot(n, gap) - radius
    room = wp.max(d + slack, 0.0)
    dn = wp.dot(n, move)
    if dn < -room:
        f = room / (-dn)
        for r in range(4):
            if vv[r] >= 0:
                wp.atomic_min(scale, cl.node_of[vv[r]], f)


@wp.kernel
def detect_obstacle_kernel(
    mesh: wp.uint64, x: wp.array(dtype=wp.vec3), tri: wp.array(dtype=wp.vec3i), radius: float, c: Contacts,
):
    """Frozen lower-layer vertices closer than ``radius`` to a cloth triangle: the field keeps the
    cloth's vertices out of the lower layer, these pairs keep the lower layer's vertices from
    poking through the cloth's faces (the field's normals must be current: query it first)."""
    j = wp.tid()
    pos = c.obstacle[j]
    q = wp.mesh_query_aabb(mesh, pos - wp.vec3(radius), pos + wp.vec3(radius))
    t = int(0)
    cap = c.point.shape[0]
    while wp.mesh_query_aabb_next(q, t):
        tv = tri[t]
        a = x[tv[0]]
        b = x[tv[1]]
        cc = x[tv[2]]
        w = closest_on_triangle(pos, a, b, cc)
        delta = pos - (a * w[0] + b * w[1] + cc * w[2])
        dist = wp.length(delta)
        if dist >= radius:
            continue
        # the lower layer belongs on the inner side of the cloth, whichever side the point is on
        # now: the normal is minus the collision field's gradient at the closest point
        n = c.normal[tv[0]] * w[0] + c.normal[tv[1]] * w[1] + c.normal[tv[2]] * w[2]
        ln = wp.length(n)
        if ln < 1.0e-6:
            continue
        # only a surface facing the way the cloth rests on it is beneath the cloth: an arm beside
        # a torso garment faces the garment and is not an obstacle of it
        if wp.dot(c.obstacle_normal[j], n) <= 0.0:
            continue
        k = wp.atomic_add(c.count, 0, 1)
        if k < cap:
            c.point[k] = -(j + 1)
            c.tri[k] = t
            c.bary[k] = w
            c.cnormal[k] = -n / ln


@wp.kernel
def apply_kernel(
    x0: wp.array(dtype=wp.vec3), dx: wp.array(dtype=wp.vec3), node_of: wp.array(dtype=int),
    alpha: float, x: wp.array(dtype=wp.vec3),
):
    v = wp.tid()
    x[v] = x0[v] + dx[node_of[v]] * alpha


@wp.kernel
def contact_filter_kernel(
    dx: wp.array(dtype=wp.vec3), node_of: wp.array(dtype=int), node_size: wp.array(dtype=int), c: Contacts,
    x: wp.array(dtype=wp.vec3), x_step: wp.array(dtype=wp.vec3), slack: float, scale: wp.array(dtype=float),
):
    """Keep a Newton move from carrying a vertex more than ``slack`` into the collider (the step's
    matrix knows only the contacts active at its start; this stops a free vertex from being
    thrown deep into the body, as a CCD filter would).  A lone vertex loses only the excess of
    its inward component, so it can still slide along the surface; a seam group is scaled."""
    v = wp.tid()
    node = node_of[v]
    d = dx[node]
    n = c.normal[v]
    dn = wp.dot(n, d)
    if dn < 0.0:
        phi = c.depth[v] + wp.dot(n, x[v] - x_step[v])
        room = wp.max(phi + slack, 0.0)
        if dn < -room:
            if node_size[node] == 1:
                dx[node] = d - n * (dn + room)
            else:
                wp.atomic_min(scale, node, room / (-dn))


@wp.kernel
def predict_touch_kernel(
    dx: wp.array(dtype=wp.vec3), node_of: wp.array(dtype=int), c: Contacts, x: wp.array(dtype=wp.vec3),
    x_step: wp.array(dtype=wp.vec3), margin: float, found: wp.array(dtype=int),
):
    """Mark the vertices that the solved move would carry into the collider (linearized) and that
    are not yet in contact or within the margin; ``found`` counts the new ones."""
    v = wp.tid()
    if c.touch[v] == 1:
        return
    n = c.normal[v]
    phi = c.depth[v] + wp.dot(n, x[v] - x_step[v])
    if phi >= margin and phi + wp.dot(n, dx[node_of[v]]) < 0.0:
        c.touch[v] = 1
        wp.atomic_add(found, 0, 1)


@wp.kernel
def self_filter_kernel(
    cl: Cloth, p: Params, c: Contacts, x: wp.array(dtype=wp.vec3), dx: wp.array(dtype=wp.vec3),
    slack: float, scale: wp.array(dtype=float),
):
    """The same filter for cloth–cloth pairs: the fraction of the move that keeps each pair's
    linearized distance above its radius less ``slack``; applied to the point's and the
    triangle's nodes."""
    i = wp.tid()
    if i >= c.count[0]:
        return
    tv = cl.tri[c.tri[i]]
    b = c.bary[i]
    n = c.cnormal[i]
    pt = c.point[i]
    q = x[tv[0]] * b[0] + x[tv[1]] * b[1] + x[tv[2]] * b[2]
    xp = wp.vec3(0.0)
    radius = p.self_radius
    move = -(dx[cl.node_of[tv[0]]] * b[0] + dx[cl.node_of[tv[1]]] * b[1] + dx[cl.node_of[tv[2]]] * b[2])
    if pt >= 0:
        xp = x[pt]
        move += dx[cl.node_of[pt]]
    else:
        xp = c.obstacle[-pt - 1]
        radius = p.obstacle_radius
    d = wp.dot(n, xp - q) - radius
    room = wp.max(d + slack, 0.0)
    dn = wp.dot(n, move)
    if dn < -room:
        f = room / (-dn)
        if pt >= 0:
            wp.atomic_min(scale, cl.node_of[pt], f)
        for r in range(3):
            wp.atomic_min(scale, cl.node_of[tv[r]], f)


@wp.kernel
def clamp_kernel(dx: wp.array(dtype=wp.vec3), scale: wp.array(dtype=float), limit: float):
    i = wp.tid()
    d = dx[i] * scale[i]
    ld = wp.length(d)
    if ld > limit:
        d = d * (limit / ld)
    dx[i] = d


@wp.kernel
def begin_step_kernel(
    x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), h: float, gravity: wp.vec3,
    pinned: wp.array(dtype=int), x_step: wp.array(dtype=wp.vec3), y: wp.array(dtype=wp.vec3),
):
    i = wp.tid()
    x_step[i] = x[i]
    if pinned[i] != 0:
        y[i] = x[i]
    else:
        y[i] = x[i] + v[i] * h + gravity * (h * h)


@wp.kernel
def end_step_kernel(
    x: wp.array(dtype=wp.vec3), x_step: wp.array(dtype=wp.vec3), h: float, keep: float,
    moved_threshold: float, v: wp.array(dtype=wp.vec3), moved: wp.array(dtype=int),
    largest: wp.array(dtype=float),
):
    """New velocity (globally damped: ``keep`` = 1 − damping) and motion statistics: moved[0]
    += vertices moved more than the threshold, largest[0] = max displacement."""
    i = wp.tid()
    d = x[i] - x_step[i]
    v[i] = d * (keep / h)
    ld = wp.length(d)
    if ld > moved_threshold:
        wp.atomic_add(moved, 0, 1)
    wp.atomic_max(largest, 0, ld)


@wp.kernel
def body_depth_kernel(
    distance: wp.array(dtype=float), radius: wp.array(dtype=float), depth: wp.array(dtype=float)
):
    i = wp.tid()
    depth[i] = distance[i] - radius[i]


@wp.kernel
def pin_kernel(pin_block: wp.array(dtype=int), values: wp.array(dtype=wp.mat33), grad: wp.array(dtype=wp.vec3),
               pinned_node: wp.array(dtype=int)):
    """Pinned nodes: their rows and columns of the matrix become the identity (pin_block 1 =
    clear, 2 = identity on the diagonal) and their gradient rows zero."""
    i = wp.tid()
    if pin_block[i] == 1:
        values[i] = wp.mat33(0.0)
    if pin_block[i] == 2:
        values[i] = wp.identity(n=3, dtype=float)
    if i < pinned_node.shape[0]:
        if pinned_node[i] != 0:
            grad[i] = wp.vec3(0.0)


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
