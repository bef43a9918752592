"""Warp kernels of the quality metrics (same code on CPU and CUDA)."""

from __future__ import annotations

import warp as wp


@wp.kernel
def inside_depth_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    threshold: float,
    # outputs
    inside: wp.array(dtype=wp.int32),
    depth: wp.array(dtype=float),
):
    """inside[i] = winding number of points[i] > threshold; depth = distance to the surface."""
    i = wp.tid()
    p = points[i]
    q = wp.mesh_query_point_sign_winding_number(mesh, p, max_dist, 2.0, threshold)
    if q.result:
        closest = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        d = wp.length(p - closest)
        if q.sign < 0.0:
            inside[i] = 1
            depth[i] = d
        else:
            inside[i] = 0
            depth[i] = 0.0


@wp.func
def orient3d(a: wp.vec3d, b: wp.vec3d, c: wp.vec3d, d: wp.vec3d, rel_eps: wp.float64) -> int:
    """Sign of the volume of (a, b, c, d); 0 when below ``rel_eps`` × the edge-length product.

    The plane-side test uses a relative filter (1e-12) so that exactly flat configurations (a
    grid of pattern triangles) read as coplanar rather than as random round-off signs; the
    edge-side tests use the raw sign (0), so that near-coplanar edges are not taken as touching.
    """
    u = b - a
    v = c - a
    w = d - a
    det = wp.dot(wp.cross(u, v), w)
    scale = wp.length(u) * wp.length(v) * wp.length(w)
    eps = rel_eps * scale
    if det > eps:
        return 1
    if det < -eps:
        return -1
    return 0


@wp.func
def segment_crosses_triangle(p: wp.vec3d, q: wp.vec3d, a: wp.vec3d, b: wp.vec3d, c: wp.vec3d) -> bool:
    """True when segment pq passes through triangle abc (touching counts)."""
    plane_eps = wp.float64(1.0e-12)
    sp = orient3d(a, b, c, p, plane_eps)
    sq = orient3d(a, b, c, q, plane_eps)
    if sp == sq:
        return False  # same side, or both on the plane (coplanar pairs are not reported)
    zero = wp.float64(0.0)
    s1 = orient3d(p, q, a, b, zero)
    s2 = orient3d(p, q, b, c, zero)
    s3 = orient3d(p, q, c, a, zero)
    pos = (s1 >= 0) and (s2 >= 0) and (s3 >= 0)
    neg = (s1 <= 0) and (s2 <= 0) and (s3 <= 0)
    return pos or neg


@wp.func
def triangles_intersect(
    a0: wp.vec3d, a1: wp.vec3d, a2: wp.vec3d, b0: wp.vec3d, b1: wp.vec3d, b2: wp.vec3d
) -> bool:
    """Non-coplanar triangle-triangle intersection: some edge of one crosses the other."""
    if segment_crosses_triangle(a0, a1, b0, b1, b2):
        return True
    if segment_crosses_triangle(a1, a2, b0, b1, b2):
        return True
    if segment_crosses_triangle(a2, a0, b0, b1, b2):
        return True
    if segment_crosses_triangle(b0, b1, a0, a1, a2):
        return True
    if segment_crosses_triangle(b1, b2, a0, a1, a2):
        return True
    if segment_crosses_triangle(b2, b0, a0, a1, a2):
        return True
    return False


@wp.func
def shared_corner(ga: wp.vec3i, gb: wp.vec3i) -> wp.vec2i:
    """Of two triangles' vertex groups (a vertex, or a seam group): the corners (of a, of b) of the
    one group they share; (-1, -1) when they share none, (-2, -2) when they share more."""
    n = int(0)
    ka = int(-1)
    kb = int(-1)
    for k in range(3):
        for m in range(3):
            if ga[k] == gb[m]:
                n += 1
                ka = k
                kb = m
    if n == 0:
        return wp.vec2i(-1, -1)
    if n > 1:
        return wp.vec2i(-2, -2)
    return wp.vec2i(ka, kb)


@wp.kernel
def triangle_pairs_kernel(
    bvh: wp.uint64,
    query_points: wp.array(dtype=wp.vec3d),
    query_tris: wp.array(dtype=wp.vec3i),
    query_group: wp.array(dtype=wp.int32),
    tree_points: wp.array(dtype=wp.vec3d),
    tree_tris: wp.array(dtype=wp.vec3i),
    tree_group: wp.array(dtype=wp.int32),
    same_mesh: int,
    query_index: wp.array(dtype=wp.int32),
    queried: wp.array(dtype=wp.int32),
    capacity: int,
    # outputs
    count: wp.array(dtype=wp.int32),
    pairs: wp.array(dtype=wp.vec2i),
):
    """Intersecting (query, tree) triangle pairs, for the query triangles ``query_index`` (one per
    thread).

    With ``same_mesh`` (query and tree one mesh) a pair is tested once: a tree triangle j that is
    queried too (``queried[j]``) only for j > i, one that is not for any j != i, and the pair is
    written (smaller, larger); the vertex groups (a vertex, or the vertices joined by a seam)
    decide how: pairs sharing two or three groups (an edge) are skipped; pairs sharing one meet
    there, so they intersect only where the edge opposite that corner in one crosses the other
    (what libigl tests for a shared vertex).  With ``same_mesh`` = 2 every pair sharing a group
    is skipped (seams still open).
    """
    i = query_index[wp.tid()]
    t = query_tris[i]
    a0 = query_points[t[0]]
    a1 = query_points[t[1]]
    a2 = query_points[t[2]]
    lo = wp.vec3(float(wp.min(wp.min(a0[0], a1[0]), a2[0])), float(wp.min(wp.min(a0[1], a1[1]), a2[1])),
                 float(wp.min(wp.min(a0[2], a1[2]), a2[2])))
    hi = wp.vec3(float(wp.max(wp.max(a0[0], a1[0]), a2[0])), float(wp.max(wp.max(a0[1], a1[1]), a2[1])),
                 float(wp.max(wp.max(a0[2], a1[2]), a2[2])))
    pad = wp.vec3(1.0e-6, 1.0e-6, 1.0e-6)
    query = wp.bvh_query_aabb(bvh, lo - pad, hi + pad)
    j = int(0)
    while wp.bvh_query_next(query, j):
        if same_mesh != 0 and (j == i or (j < i and queried[j] != 0)):
            continue
        s = tree_tris[j]
        b0 = tree_points[s[0]]
        b1 = tree_points[s[1]]
        b2 = tree_points[s[2]]
        hit = bool(False)
        corner = wp.vec2i(-1, -1)
        if same_mesh != 0:
            corner = shared_corner(wp.vec3i(query_group[t[0]], query_group[t[1]], query_group[t[2]]),
                                   wp.vec3i(tree_group[s[0]], tree_group[s[1]], tree_group[s[2]]))
        if corner[0] == -1:
            hit = triangles_intersect(a0, a1, a2, b0, b1, b2)
        elif corner[0] >= 0 and same_mesh == 1:
            ka = corner[0]
            kb = corner[1]
            hit = segment_crosses_triangle(query_points[t[(ka + 1) % 3]], query_points[t[(ka + 2) % 3]], b0, b1, b2)
            if not hit:
                hit = segment_crosses_triangle(tree_points[s[(kb + 1) % 3]], tree_points[s[(kb + 2) % 3]],
                                               a0, a1, a2)
        if hit:
            slot = wp.atomic_add(count, 0, 1)
            if slot < capacity:
                if same_mesh != 0 and j < i:
                    pairs[slot] = wp.vec2i(j, i)
                else:
                    pairs[slot] = wp.vec2i(i, j)
