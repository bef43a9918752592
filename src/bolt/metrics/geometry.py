"""Penetration and triangle–triangle intersections, on Warp (CPU or CUDA)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from . import kernels


@dataclass(frozen=True)
class Penetration:
    """Garment points inside a closed body.

    Attributes:
        count: points inside (generalized winding number > 0.5).
        percent: 100 × count / points.
        max_depth: largest distance of an inside point to the surface [m].
        inside: per-point flag, shape [N].
        depth: per-point depth [m] (0 outside), shape [N].
    """

    count: int
    percent: float
    max_depth: float
    inside: np.ndarray
    depth: np.ndarray

    def summary(self) -> dict:
        return {"count": self.count, "percent": self.percent, "max_depth_m": self.max_depth}


def _device(device):
    return wp.get_device(device)


def body_penetration(body_vertices: np.ndarray, body_faces: np.ndarray, points: np.ndarray, *,
                     threshold: float = 0.5, device=None) -> Penetration:
    """Which ``points`` [N, 3] lie inside the body surface (winding number > ``threshold``)."""
    device = _device(device)
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if len(points) == 0:
        return Penetration(0, 0.0, 0.0, np.zeros(0, bool), np.zeros(0))
    mesh = wp.Mesh(
        points=wp.array(np.asarray(body_vertices, np.float32), dtype=wp.vec3, device=device),
        indices=wp.array(np.asarray(body_faces, np.int32).reshape(-1), dtype=wp.int32, device=device),
        support_winding_number=True,
    )
    inside = wp.zeros(len(points), dtype=wp.int32, device=device)
    depth = wp.zeros(len(points), dtype=float, device=device)
    wp.launch(kernels.inside_depth_kernel, dim=len(points),
              inputs=[mesh.id, wp.array(points, dtype=wp.vec3, device=device), 1.0e6, threshold],
              outputs=[inside, depth], device=device)
    flags = inside.numpy().astype(bool)
    d = depth.numpy().astype(np.float64)
    count = int(flags.sum())
    return Penetration(count, 100.0 * count / len(points), float(d.max()) if count else 0.0, flags, d)


class StaticMesh:
    """A mesh that does not move (a body, a lower layer) with its BVH built once, for many
    intersection queries against moving meshes (:meth:`intersections`)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, *, group: np.ndarray | None = None, device=None):
        self.device = _device(device)
        self.vertices = np.asarray(vertices, np.float64)
        self.faces = np.asarray(faces, np.int32).reshape(-1, 3)
        tri = self.vertices[self.faces]
        pad = 1e-6
        d = self.device
        self.bvh = wp.Bvh(wp.array((tri.min(axis=1) - pad).astype(np.float32), dtype=wp.vec3, device=d),
                          wp.array((tri.max(axis=1) + pad).astype(np.float32), dtype=wp.vec3, device=d)) \
            if len(self.faces) else None
        self.tp = wp.array(self.vertices, dtype=wp.vec3d, device=d)
        self.tt = wp.array(self.faces, dtype=wp.vec3i, device=d)
        group = np.zeros(len(self.vertices)) if group is None else group  # seam group per vertex
        self.tg = wp.array(np.asarray(group, np.int32), dtype=wp.int32, device=d)

    def intersections(self, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """Intersecting triangle pairs (face of the given mesh, face of this one), shape [n, 2]."""
        return _triangle_pairs(vertices, faces, np.zeros(len(vertices)), self, 0)


def _triangle_pairs(pa, fa, ga, static: StaticMesh, same: int) -> np.ndarray:
    device = static.device
    pa = np.asarray(pa, np.float64)
    fa = np.asarray(fa, np.int32).reshape(-1, 3)
    if len(fa) == 0 or len(static.faces) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    bvh = static.bvh
    arrays = dict(
        qp=wp.array(pa, dtype=wp.vec3d, device=device), qt=wp.array(fa, dtype=wp.vec3i, device=device),
        qg=wp.array(np.asarray(ga, np.int32), dtype=wp.int32, device=device),
        tp=static.tp, tt=static.tt, tg=static.tg,
    )
    capacity = max(1024, len(fa))
    while True:
        count = wp.zeros(1, dtype=wp.int32, device=device)
        pairs = wp.zeros(capacity, dtype=wp.vec2i, device=device)
        wp.launch(kernels.triangle_pairs_kernel, dim=len(fa),
                  inputs=[bvh.id, arrays["qp"], arrays["qt"], arrays["qg"], arrays["tp"], arrays["tt"], arrays["tg"],
                          same, capacity],
                  outputs=[count, pairs], device=device)
        n = int(count.numpy()[0])
        if n <= capacity:
            out = pairs.numpy()[:n].astype(np.int64)
            return out[np.lexsort((out[:, 1], out[:, 0]))] if n else out.reshape(0, 2)
        capacity = n


def self_intersections(vertices: np.ndarray, faces: np.ndarray, *, vertex_group: np.ndarray | None = None,
                       sewn: bool = True, device=None) -> np.ndarray:
    """Intersecting triangle pairs (i < j) within one mesh, shape [n, 2].

    The mesh is taken as welded where ``vertex_group`` gives vertices one group (a seam group:
    ``Garment.seam_group_of``), as libigl counts a welded mesh: pairs that share two groups (an
    edge) are skipped; pairs that share one meet at that corner and count only where the edge
    opposite it in one crosses the other.  ``sewn=False`` skips every pair that shares a group:
    on a garment whose seams are still open (placed, not sewn) such a pair is two ends that the
    sewing will join, not a fold.  Coplanar overlapping pairs are not reported (cloth triangles
    are never exactly coplanar).
    """
    group = np.arange(len(vertices)) if vertex_group is None else np.asarray(vertex_group)
    return _triangle_pairs(vertices, faces, group, StaticMesh(vertices, faces, group=group, device=device),
                           1 if sewn else 2)


def mesh_intersections(vertices_a, faces_a, vertices_b, faces_b, *, device=None) -> np.ndarray:
    """Intersecting triangle pairs (face of a, face of b) between two meshes, shape [n, 2]."""
    return StaticMesh(vertices_b, faces_b, device=device).intersections(vertices_a, faces_a)
