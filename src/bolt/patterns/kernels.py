"""Warp kernels of the pattern placement (same code on CPU and CUDA)."""

from __future__ import annotations

import warp as wp


@wp.kernel
def clear_radius_kernel(
    mesh: wp.uint64,
    origins: wp.array(dtype=wp.vec3),
    directions: wp.array(dtype=wp.vec3),
    gaps: wp.array(dtype=float),
    reach: float,
    # outputs
    radius: wp.array(dtype=float),
):
    """Distance along the ray origins[i] + r·directions[i] (unit) to where it last leaves the body.

    Hits are walked outward from the origin; a body part that the ray enters more than gaps[i]
    after it last left the body (a hand beside the hips) is ignored.  radius[i] = 0 when the ray
    never leaves the body within ``reach`` or never meets it.
    """
    i = wp.tid()
    o = origins[i]
    d = directions[i]
    q0 = wp.mesh_query_point_sign_winding_number(mesh, o, 1.0e6, 2.0, 0.5)
    inside = bool(False)  # noqa: UP018
    if q0.result:
        inside = q0.sign < 0.0
    t = float(0.0)  # noqa: UP018  (a dynamic Warp variable)
    last_exit = float(0.0)  # noqa: UP018
    for _k in range(24):
        q = wp.mesh_query_ray(mesh, o + t * d, d, reach - t)
        if not q.result:
            break
        hit = t + q.t
        if inside:
            last_exit = hit
            inside = False
        else:
            if hit - last_exit > gaps[i]:
                break
            inside = True
        t = hit + 1.0e-5
    radius[i] = last_exit


@wp.kernel
def push_out_kernel(
    mesh: wp.uint64,
    points: wp.array(dtype=wp.vec3),
    clearance: float,
    min_distance: float,
    # outputs
    out: wp.array(dtype=wp.vec3),
    moved: wp.array(dtype=wp.int32),
):
    """Points inside the body (winding number > 0.5), or outside but nearer than
    ``min_distance``, move along the outward normal n of their closest surface point c until
    they are ``clearance`` outside its tangent plane: p + ((c − p)·n + clearance) n.  Moving
    along the normal only keeps neighbouring points apart (a projection onto c would merge
    points that share a closest point)."""
    i = wp.tid()
    p = points[i]
    out[i] = p
    moved[i] = 0
    q = wp.mesh_query_point_sign_winding_number(mesh, p, 1.0e6, 2.0, 0.5)
    if q.result:
        c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
        if q.sign < 0.0 or wp.length(p - c) < min_distance:
            n = wp.mesh_eval_face_normal(mesh, q.face)
            out[i] = p + (wp.dot(c - p, n) + clearance) * n
            moved[i] = 1
