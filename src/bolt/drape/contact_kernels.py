"""Warp kernels of the cloth engine's contacts and step: cloth-cloth and obstacle pairs (detection,
penalties, the move filters) and the begin/end of an implicit step (:mod:`bolt.drape.solver`)."""

from __future__ import annotations

import warp as wp

from .kernels import Cloth, Contacts, EdgeContacts, Params, add_block, closest_on_segments, closest_on_triangle

wp.set_module_options({"enable_backward": False})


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


#: An obstacle pair (a body vertex and a cloth face, a body edge and a cloth edge) acts along the
#: collision field's normal, so it is kept only where the two lie that way from each other (within
#: 45°), not side by side, unless they are this close [m]: beside a face, a body vertex's depth
#: along the normal says nothing about how near it is, and the pair would throw the cloth.
POKE_DISTANCE = wp.constant(0.002)


@wp.kernel
def detect_obstacle_edge_kernel(
    mesh: wp.uint64, x: wp.array(dtype=wp.vec3), radius: float, cone: int, c: Contacts, ec: EdgeContacts,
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
            dist = wp.length(delta)
            if dist >= radius:
                continue
            # the cloth belongs on the outer side of the body: the field's gradient at the cloth
            # edge's closest point
            n = c.normal[fv[0]] * (1.0 - st[0]) + c.normal[fv[1]] * st[0]
            ln = wp.length(n)
            if ln < 1.0e-6:
                continue
            if wp.dot(c.obstacle_normal[ob[0]] + c.obstacle_normal[ob[1]], n) <= 0.0:
                continue
            # over the ridge, not beside it (as for the points)
            if cone == 1 and wp.dot(delta, n) < 0.7 * dist * ln and dist > POKE_DISTANCE:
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
    mesh: wp.uint64, x: wp.array(dtype=wp.vec3), tri: wp.array(dtype=wp.vec3i), radius: float, cone: int,
    on_surface: wp.array(dtype=int), c: Contacts,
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
        # the pair acts along the normal: it holds a point beneath the face, not one beside it (a
        # torso vertex level with a sleeve's edge) or beyond it, whose depth along the normal says
        # nothing about how near it is
        beneath = -wp.dot(delta, n) / ln
        if cone == 1 and on_surface[j] == 1 and beneath < 0.7 * dist and dist > POKE_DISTANCE:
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
