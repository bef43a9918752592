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
    """A mesh with its BVH built once, for many intersection queries: one that does not move (a
    body, a lower layer) against moving meshes (:meth:`intersections`), or one that moves a
    little between queries of itself (:meth:`refit`, :meth:`self_intersections`)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, *, group: np.ndarray | None = None, device=None):
        self.device = _device(device)
        self.vertices = np.asarray(vertices, np.float64)
        self.faces = np.asarray(faces, np.int32).reshape(-1, 3)
        d = self.device
        if len(self.faces):
            lowers, uppers = self._bounds()
            self.bvh = wp.Bvh(wp.array(lowers, dtype=wp.vec3, device=d), wp.array(uppers, dtype=wp.vec3, device=d))
        else:
            self.bvh = None
        self.tp = wp.array(self.vertices, dtype=wp.vec3d, device=d)
        self.tt = wp.array(self.faces, dtype=wp.vec3i, device=d)
        # seam group per vertex (each its own by default), for queries of the mesh with itself
        self.group = np.arange(len(self.vertices), dtype=np.int32) if group is None else np.asarray(group, np.int32)
        self.tg = wp.array(self.group, dtype=wp.int32, device=d)

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Each face's box (lower and upper corners, padded) at the current vertices, float32."""
        tri = self.vertices[self.faces]
        pad = 1e-6
        return (tri.min(axis=1) - pad).astype(np.float32), (tri.max(axis=1) + pad).astype(np.float32)

    def intersections(self, vertices: np.ndarray, faces: np.ndarray, *, previous: np.ndarray | None = None,
                      moved: np.ndarray | None = None) -> np.ndarray:
        """Intersecting triangle pairs (face of the given mesh, face of this one), shape [n, 2].

        ``previous`` (this call's result before the given mesh's vertices ``moved``, a mask)
        makes it incremental: only the faces with a moved vertex are queried, the pairs of the
        others are kept; the result is the same as a whole query's."""
        faces = np.asarray(faces, np.int32).reshape(-1, 3)
        d = self.device
        mesh = (wp.array(np.asarray(vertices, np.float64), dtype=wp.vec3d, device=d),
                wp.array(faces, dtype=wp.vec3i, device=d), wp.zeros(len(vertices), dtype=wp.int32, device=d))
        if previous is None or moved is None:
            return _triangle_pairs(mesh, len(faces), self, 0)
        dirty = np.asarray(moved, bool)[faces].any(axis=1)
        kept = previous[~dirty[previous[:, 0]]]
        found = _triangle_pairs(mesh, len(faces), self, 0, query=np.flatnonzero(dirty))
        return _sorted_pairs(np.concatenate([kept, found]))

    def refit(self, vertices: np.ndarray) -> StaticMesh:
        """Move the mesh to ``vertices`` (same faces) for the next queries: the BVH keeps its
        tree and only its boxes are refit (Warp's ``Bvh.refit``), for a mesh queried again and
        again as it moves a little (the untangling's garment: building the tree anew each
        iteration was an eighth of a sewing's time).  The pairs found are the same as with a tree
        built at ``vertices``; only the query's speed depends on how far the mesh has moved."""
        self.vertices = np.asarray(vertices, np.float64)
        if self.bvh is not None:
            lowers, uppers = self._bounds()
            self.bvh.lowers.assign(lowers)
            self.bvh.uppers.assign(uppers)
            self.bvh.refit()
        self.tp.assign(self.vertices)
        return self

    def self_intersections(self, *, sewn: bool = True, previous: np.ndarray | None = None,
                           moved: np.ndarray | None = None) -> np.ndarray:
        """Intersecting triangle pairs (i < j) within this mesh at its vertices, welded by its
        groups as :func:`self_intersections` has it, shape [n, 2].

        ``previous`` (the pairs before the vertices ``moved``, a mask, and the mesh was refit)
        makes it incremental: only the triangles with a moved vertex are queried, against every
        triangle; pairs of two unmoved ones are kept.  The result is the same as a whole query's
        (the untangling moves a few vertices an iteration: a whole query each time was most of
        its time)."""
        mesh, same = (self.tp, self.tt, self.tg), 1 if sewn else 2  # queried against itself: no copies
        if previous is None or moved is None:
            return _triangle_pairs(mesh, len(self.faces), self, same)
        dirty = np.asarray(moved, bool)[self.faces].any(axis=1)
        kept = previous[~(dirty[previous[:, 0]] | dirty[previous[:, 1]])]
        found = _triangle_pairs(mesh, len(self.faces), self, same, query=np.flatnonzero(dirty), queried=dirty)
        return _sorted_pairs(np.concatenate([kept, found]))


def _sorted_pairs(pairs: np.ndarray) -> np.ndarray:
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs


def _triangle_pairs(mesh, n_faces: int, static: StaticMesh, same: int, *, query: np.ndarray | None = None,
                    queried: np.ndarray | None = None) -> np.ndarray:
    """The intersecting pairs of ``mesh``'s faces ``query`` (default all ``n_faces``) with
    ``static``; ``mesh`` is (points, triangles, vertex groups) as Warp arrays.  With ``same`` (one
    mesh), ``queried`` flags the faces that are queried (default all)."""
    device = static.device
    query = np.arange(n_faces, dtype=np.int32) if query is None else np.asarray(query, np.int32)
    if len(query) == 0 or len(static.faces) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    queried = np.ones(n_faces, np.int32) if queried is None else np.asarray(queried, np.int32)
    qi = wp.array(query, dtype=wp.int32, device=device)
    qd = wp.array(queried, dtype=wp.int32, device=device)
    capacity = max(1024, len(query))
    while True:
        count = wp.zeros(1, dtype=wp.int32, device=device)
        pairs = wp.zeros(capacity, dtype=wp.vec2i, device=device)
        wp.launch(kernels.triangle_pairs_kernel, dim=len(query),
                  inputs=[static.bvh.id, *mesh, static.tp, static.tt, static.tg, same, qi, qd, capacity],
                  outputs=[count, pairs], device=device)
        n = int(count.numpy()[0])
        if n <= capacity:
            return _sorted_pairs(pairs.numpy()[:n])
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
    return StaticMesh(vertices, faces, group=vertex_group, device=device).self_intersections(sewn=sewn)


def mesh_intersections(vertices_a, faces_a, vertices_b, faces_b, *, device=None) -> np.ndarray:
    """Intersecting triangle pairs (face of a, face of b) between two meshes, shape [n, 2]."""
    return StaticMesh(vertices_b, faces_b, device=device).intersections(vertices_a, faces_a)
