"""Warp kernels of the rig stage: weight transfer by cloth normals (§7), smoothing, skinning.

Only ``@wp.kernel``/``@wp.func`` live here; ``weights.py`` and ``pose.py`` launch them.
"""

from __future__ import annotations

import warp as wp

#: ``source`` codes written by :func:`transfer_weights_kernel`.
SOURCE_NORMAL = wp.constant(0)
SOURCE_CLOSEST = wp.constant(1)

_MAX_SKIPS = wp.constant(8)  # back-facing surfaces a normal ray may pass through before it gives up


@wp.func
def face_normal(body_points: wp.array(dtype=wp.vec3), body_faces: wp.array(dtype=wp.int32), face: int):
    """Unnormalized outward normal (b - a) × (c - a) of body face ``face``."""
    a = body_points[body_faces[3 * face + 0]]
    b = body_points[body_faces[3 * face + 1]]
    c = body_points[body_faces[3 * face + 2]]
    return wp.cross(b - a, c - a)


@wp.func
def barycentric(p: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3):
    """Barycentric coordinates of the projection of ``p`` on triangle abc, clamped to the triangle."""
    e0 = b - a
    e1 = c - a
    e2 = p - a
    d00 = wp.dot(e0, e0)
    d01 = wp.dot(e0, e1)
    d11 = wp.dot(e1, e1)
    d20 = wp.dot(e2, e0)
    d21 = wp.dot(e2, e1)
    den = d00 * d11 - d01 * d01
    v = 1.0 / 3.0
    w = 1.0 / 3.0
    if den > 0.0:
        v = (d11 * d20 - d01 * d21) / den
        w = (d00 * d21 - d01 * d20) / den
    v = wp.clamp(v, 0.0, 1.0)
    w = wp.clamp(w, 0.0, 1.0)
    u = wp.max(1.0 - v - w, 0.0)
    s = u + v + w
    return wp.vec3(u / s, v / s, w / s)


@wp.func
def splat_face_weights(
    row: int,
    face: int,
    point: wp.vec3,
    body_points: wp.array(dtype=wp.vec3),
    body_faces: wp.array(dtype=wp.int32),
    body_joints: wp.array2d(dtype=wp.int32),
    body_weights: wp.array2d(dtype=float),
    dense: wp.array2d(dtype=float),
):
    """dense[row, j] += Σ_corners bary_c · w_c(j): the body's weights interpolated at ``point``."""
    i0 = body_faces[3 * face + 0]
    i1 = body_faces[3 * face + 1]
    i2 = body_faces[3 * face + 2]
    bary = barycentric(point, body_points[i0], body_points[i1], body_points[i2])
    for c in range(3):
        vb = i0
        if c == 1:
            vb = i1
        if c == 2:
            vb = i2
        for k in range(body_joints.shape[1]):
            w = body_weights[vb, k]
            if w > 0.0:
                j = body_joints[vb, k]
                dense[row, j] = dense[row, j] + bary[c] * w


@wp.kernel
def transfer_weights_kernel(
    mesh: wp.uint64,
    body_points: wp.array(dtype=wp.vec3),
    body_faces: wp.array(dtype=wp.int32),
    body_joints: wp.array2d(dtype=wp.int32),
    body_weights: wp.array2d(dtype=float),
    points: wp.array(dtype=wp.vec3),
    normals: wp.array(dtype=wp.vec3),
    search_distance: float,
    use_normals: int,
    # outputs
    dense: wp.array2d(dtype=float),
    source: wp.array(dtype=wp.int32),
    hit_points: wp.array(dtype=wp.vec3),
    hit_distance: wp.array(dtype=float),
):
    """Body point of each cloth point, and the body's skin weights interpolated there (§7).

    Normal search (``use_normals`` = 1), both directions along the smoothed cloth normal n:
      * along -n (into the body): the first *front-facing* body surface within
        ``search_distance`` [m]; back faces on the way (the cloth point lies inside another body
        part) are passed through;
      * along +n: the first body surface, accepted only when it is *back-facing* (the cloth
        point sank into the body and this is where it comes out).
    The nearer accepted hit wins. A front-facing hit along +n is another body part beyond the
    cloth (the torso seen from a sleeve's inner side, Fig. 7) and is rejected. When neither
    direction finds a surface, or with ``use_normals`` = 0, the closest body point is used.
    """
    tid = wp.tid()
    p = points[tid]
    n = normals[tid]
    best_t = float(1.0e30)  # noqa: UP018 (a dynamic Warp variable)
    best_face = int(-1)  # noqa: UP018, RUF046
    best_point = p
    if use_normals != 0:
        # along -n, skipping back faces
        d = -n
        start = p
        travelled = float(0.0)  # noqa: UP018
        for _step in range(_MAX_SKIPS):
            remaining = search_distance - travelled
            if remaining <= 0.0:
                break
            q = wp.mesh_query_ray(mesh, start, d, remaining)
            if not q.result:
                break
            if wp.dot(face_normal(body_points, body_faces, q.face), d) < 0.0:
                best_t = travelled + q.t
                best_face = q.face
                best_point = start + d * q.t
                break
            step = q.t + 1.0e-5
            start = start + d * step
            travelled = travelled + step
        # along +n, only an exit through a back face
        q = wp.mesh_query_ray(mesh, p, n, search_distance)
        if q.result and q.t < best_t and wp.dot(face_normal(body_points, body_faces, q.face), n) > 0.0:
            best_t = q.t
            best_face = q.face
            best_point = p + n * q.t
    if best_face >= 0:
        source[tid] = SOURCE_NORMAL
    else:
        cq = wp.mesh_query_point_no_sign(mesh, p, 1.0e6)
        best_face = cq.face
        best_point = wp.mesh_eval_position(mesh, cq.face, cq.u, cq.v)
        best_t = wp.length(best_point - p)
        source[tid] = SOURCE_CLOSEST
    hit_points[tid] = best_point
    hit_distance[tid] = best_t
    splat_face_weights(tid, best_face, best_point, body_points, body_faces, body_joints, body_weights, dense)


@wp.kernel
def outward_offset_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    # outputs
    outward: wp.array(dtype=wp.vec3),
):
    """Direction away from the body at each point: (p − closest) × sign (sign < 0 inside)."""
    tid = wp.tid()
    p = points[tid]
    q = wp.mesh_query_point(mesh, p, 1.0e6)
    if q.result:
        c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        outward[tid] = (p - c) * q.sign
    else:
        outward[tid] = wp.vec3(0.0)


@wp.kernel
def smooth_rows_kernel(
    values: wp.array2d(dtype=float),
    offsets: wp.array(dtype=wp.int32),
    neighbors: wp.array(dtype=wp.int32),
    alpha: float,
    # outputs
    out: wp.array2d(dtype=float),
):
    """One Jacobi step of umbrella smoothing: out_i = (1 − α) x_i + α · mean_{j ∈ N(i)} x_j."""
    i, c = wp.tid()
    start = offsets[i]
    end = offsets[i + 1]
    x = values[i, c]
    if end > start:
        s = float(0.0)  # noqa: UP018
        for e in range(start, end):
            s += values[neighbors[e], c]
        x = (1.0 - alpha) * x + alpha * s / float(end - start)
    out[i, c] = x


@wp.kernel
def skin_points_kernel(
    points: wp.array(dtype=wp.vec3),
    joints: wp.array2d(dtype=wp.int32),
    weights: wp.array2d(dtype=float),
    matrices: wp.array(dtype=wp.mat44),
    # outputs
    out: wp.array(dtype=wp.vec3),
):
    """Linear blend skinning: x' = Σ_k w_k · M_{j_k} x, with M_j = posed_j · bind_j⁻¹."""
    i = wp.tid()
    p = points[i]
    acc = wp.vec3(0.0)
    for k in range(joints.shape[1]):
        w = weights[i, k]
        if w > 0.0:
            acc += w * wp.transform_point(matrices[joints[i, k]], p)
    out[i] = acc
