"""Closed-form test garments for the rig: sleeves around Anny's upper arm at a set distance from the skin."""

from __future__ import annotations

import numpy as np
import warp as wp

from bolt.model import FABRICS, Garment, Panel, Seam
from bolt.rig import JointRotation, Pose

#: upper arms turned 20° toward the body from Anny's A-pose: a pinched armpit (1-2 cm between arm and torso)
PINCH = Pose("arms-in-20", (JointRotation("upperarm01.L", (0, 0, 1), -20), JointRotation("upperarm01.R", (0, 0, 1), 20)))


@wp.kernel
def _first_hit_kernel(mesh: wp.uint64, origins: wp.array(dtype=wp.vec3), dirs: wp.array(dtype=wp.vec3),
                      out: wp.array(dtype=float)):
    i = wp.tid()
    q = wp.mesh_query_ray(mesh, origins[i], dirs[i], 1.0)
    out[i] = wp.where(q.result, q.t, -1.0)


def ray_hits(body, origins, dirs) -> np.ndarray:
    """Distance along each ray to the first body surface (-1 when none within 1 m)."""
    mesh = wp.Mesh(points=wp.array(body.vertices.astype(np.float32), dtype=wp.vec3),
                   indices=wp.array(body.faces.astype(np.int32).reshape(-1), dtype=wp.int32))
    out = wp.empty(len(origins), dtype=float)
    wp.launch(_first_hit_kernel, dim=len(origins), inputs=[mesh.id, wp.array(origins.astype(np.float32), dtype=wp.vec3),
                                                           wp.array(dirs.astype(np.float32), dtype=wp.vec3)],
              outputs=[out])
    return out.numpy().astype(np.float64)


def arm_frame(body, side="L"):
    """(shoulder origin, unit axis to the elbow, length, two unit radial axes) of the upper arm."""
    sk = body.skeleton
    a = sk.joint_positions[sk.index(f"upperarm01.{side}")]
    b = sk.joint_positions[sk.index(f"lowerarm01.{side}")]
    axis = (b - a) / np.linalg.norm(b - a)
    e1 = np.cross(axis, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    return a, axis, float(np.linalg.norm(b - a)), e1, e2


def arm_sleeve(body, offset: float, *, side="L", nu=32, nv=14, start=0.0, end=0.8, name="sleeve", layer=0,
               fabric="cotton-jersey") -> Garment:
    """A tube around the upper arm, each vertex ``offset`` [m] out from the arm's skin along the
    radial ray from the bone axis; one panel (the tube unrolled) closed by one seam.

    Rings run from ``start`` to ``end`` (fractions of the shoulder → elbow bone).
    """
    a, axis, length, e1, e2 = arm_frame(body, side)
    s = np.linspace(start, end, nv) * length
    theta = np.linspace(0.0, 2 * np.pi, nu + 1)
    centres = a[None] + s[:, None] * axis[None]                              # [nv, 3]
    dirs = np.cos(theta)[:, None] * e1[None] + np.sin(theta)[:, None] * e2[None]  # [nu+1, 3]
    origins = np.repeat(centres, nu + 1, axis=0)
    rays = np.tile(dirs, (nv, 1))
    r = ray_hits(body, origins, rays)
    if (r < 0).any():
        raise RuntimeError("a sleeve ray found no arm skin")
    r = r.reshape(nv, nu + 1)
    r[:, -1] = r[:, 0]
    verts = origins + rays * (r.reshape(-1, 1) + offset)
    mean_radius = float((r + offset).mean())
    uv = np.stack(np.meshgrid(theta * mean_radius, s), axis=-1).reshape(-1, 2)
    idx = lambda i, j: j * (nu + 1) + i
    tris = []
    for j in range(nv - 1):
        for i in range(nu):
            p, q, t, u = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            tris += [(p, q, t), (p, t, u)]  # outward normals (theta runs e1 → e2 about the arm axis)
    seam = Seam(np.array([idx(nu, j) for j in range(nv)]), np.array([idx(0, j) for j in range(nv)]), name="underarm")
    return Garment(name=name, vertices=verts, pattern=uv, triangles=np.array(tris),
                   triangle_panel=np.zeros(len(tris), dtype=np.int64),
                   panels=(Panel("sleeve", "sleeve", FABRICS[fabric]),), seams=(seam,), layer=layer)


def descendants(skeleton, name: str) -> np.ndarray:
    """Indices of joint ``name`` and all joints below it."""
    root = skeleton.index(name)
    inside = np.zeros(skeleton.joint_count, dtype=bool)
    inside[root] = True
    for j, p in enumerate(skeleton.parents):
        if p >= 0 and inside[p]:
            inside[j] = True
    return np.flatnonzero(inside)
