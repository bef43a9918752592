"""Warp kernels of the semantic proxy (§6): bind points to a mesh, restore them from it."""

from __future__ import annotations

import warp as wp


@wp.kernel(enable_backward=False)
def bind_points_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    max_dist: float,
    # outputs
    face: wp.array(dtype=wp.int32),
    bary: wp.array(dtype=wp.vec3),
    offset: wp.array(dtype=wp.vec3),
):
    """Closest point c on the mesh of each point x: face, barycentrics and x - c (world space)."""
    i = wp.tid()
    x = points[i]
    q = wp.mesh_query_point_no_sign(mesh, x, max_dist)
    if q.result:
        u = q.u
        v = q.v
        c = wp.mesh_eval_position(mesh, q.face, u, v)
        face[i] = q.face
        bary[i] = wp.vec3(u, v, 1.0 - u - v)
        offset[i] = x - c
    else:
        face[i] = -1


@wp.kernel(enable_backward=False)
def restore_points_kernel(
    vertices: wp.array(dtype=wp.vec3),
    triangles: wp.array(dtype=wp.int32, ndim=2),
    face: wp.array(dtype=wp.int32),
    bary: wp.array(dtype=wp.vec3),
    offset: wp.array(dtype=wp.vec3),
    # outputs
    points: wp.array(dtype=wp.vec3),
):
    """x = Σ_k b_k v[t_k] + offset: the bound point over the moved mesh."""
    i = wp.tid()
    f = face[i]
    b = bary[i]
    p = b[0] * vertices[triangles[f, 0]] + b[1] * vertices[triangles[f, 1]] + b[2] * vertices[triangles[f, 2]]
    points[i] = p + offset[i]
