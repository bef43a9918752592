"""Warp kernels of the semantic proxy (§6): bind points to a mesh, restore them from it."""

from __future__ import annotations

import warp as wp


@wp.func
def face_frame(a: wp.vec3, b: wp.vec3, c: wp.vec3):
    """The orthonormal frame of a triangle, as matrix columns: its first edge, the in-plane
    perpendicular and the normal."""
    e1 = wp.normalize(b - a)
    n = wp.normalize(wp.cross(b - a, c - a))
    return wp.matrix_from_cols(e1, wp.cross(n, e1), n)


@wp.kernel(enable_backward=False)
def bind_points_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    local: int,
    # outputs
    face: wp.array(dtype=wp.int32),
    bary: wp.array(dtype=wp.vec3),
    offset: wp.array(dtype=wp.vec3),
):
    """Closest point c on the mesh of each point x: face, barycentrics and x - c, in world space
    or (``local`` = 1) in the face's frame (see :func:`face_frame`)."""
    i = wp.tid()
    x = points[i]
    q = wp.mesh_query_point_no_sign(mesh, x, max_dist)
    if q.result:
        u = q.u
        v = q.v
        c = wp.mesh_eval_position(mesh, q.face, u, v)
        face[i] = q.face
        bary[i] = wp.vec3(u, v, 1.0 - u - v)
        d = x - c
        if local == 1:
            fr = face_frame(wp.mesh_get_point(mesh, 3 * q.face), wp.mesh_get_point(mesh, 3 * q.face + 1),
                            wp.mesh_get_point(mesh, 3 * q.face + 2))
            d = wp.transpose(fr) * d
        offset[i] = d
    else:
        face[i] = -1


@wp.kernel(enable_backward=False)
def restore_points_kernel(
    vertices: wp.array(dtype=wp.vec3),
    triangles: wp.array(dtype=wp.int32, ndim=2),
    face: wp.array(dtype=wp.int32),
    bary: wp.array(dtype=wp.vec3),
    offset: wp.array(dtype=wp.vec3),
    local: int,
    # outputs
    points: wp.array(dtype=wp.vec3),
):
    """x = Σ_k b_k v[t_k] + offset (rotated with the face when ``local`` = 1): the bound point
    over the moved mesh."""
    i = wp.tid()
    f = face[i]
    b = bary[i]
    v0 = vertices[triangles[f, 0]]
    v1 = vertices[triangles[f, 1]]
    v2 = vertices[triangles[f, 2]]
    d = offset[i]
    if local == 1:
        d = face_frame(v0, v1, v2) * d
    points[i] = b[0] * v0 + b[1] * v1 + b[2] * v2 + d
