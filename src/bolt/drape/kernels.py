"""Warp kernels of the cloth engine: collision-field queries, the assembly of the implicit step's
energy, gradient and Hessian, and the state (structs) the other kernels share.  Contact
detection, the step's filters and updates are in :mod:`bolt.drape.contact_kernels`, the linear
solver in :mod:`bolt.drape.cg_kernels` and the untangling in :mod:`bolt.drape.untangle_kernels`:
Warp compiles a module as one unit, and separate modules compile side by side on a fresh machine
(:func:`bolt.warmup.compile_kernels`), where all of them in one took 38 s on one core.

Conventions: ``x`` positions [m], ``h`` the time step [s].  Each element kernel adds its energy
to ``energy[0]``, its gradient to the nodes' rows of ``grad`` and its positive semi-definite
Hessian blocks to ``values`` at precomputed block slots of the node matrix (``assemble`` = 0
computes the energy alone, for the line search).
"""

from __future__ import annotations

import warp as wp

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
    # Warp unrolls these constant loops (36 blocks); the bending rows of a (ba, bb, bc) are formed
    # once per a, not once per block: the unrolled kernel then compiles in 18 s instead of 29 s,
    # and the assembly of a 12k-vertex garment took 22-24 ms instead of 30-40 ms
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
        ba = wp.vec3(row(G0, a) * K[0, 0] + row(G1, a) * K[1, 0] + row(G2, a) * K[2, 0])
        bb = wp.vec3(row(G0, a) * K[0, 1] + row(G1, a) * K[1, 1] + row(G2, a) * K[2, 1])
        bc = wp.vec3(row(G0, a) * K[0, 2] + row(G1, a) * K[1, 2] + row(G2, a) * K[2, 2])
        for b in range(6):
            if cl.stencil[t, b] < 0:
                continue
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
