"""Unified collision signed-distance field (paper §5.1).

Each collider is a triangle mesh: the body (closed) or a garment (open).  The sign of a point
comes from the generalized winding number against a threshold (0.25, the paper's value), which
seals a garment's openings (neck, sleeves, waist), so that the next layer is pushed out of the
whole garment volume, not only off its surface.  Several colliders combine as a union: the
minimum of their signed distances, less an offset ε_sdf that slightly expands the field.  The
field's gradient, the collision normal, is the unit vector from the closest surface point.

Queries go straight to each collider's BVH (``wp.Mesh``), so a query costs one closest-point
search per collider and the union grows linearly with the number of layers.  A baked narrow-band
grid was measured against this in ``benchmarks/drape.py`` (see the issue note).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..model.body import floor_height
from ..model.mesh import as_points, as_triangles
from . import kernels


@dataclass(frozen=True)
class FieldConfig:
    """Collision-field settings.

    Attributes:
        winding_threshold: a point is inside a collider when its generalized winding number
            exceeds this [-] (paper: 0.25).
        eps_sdf: offset subtracted from the union's distance [m] (paper: 0.2, read as 2 mm).
        max_distance: search radius of the closest-point queries [m]; points farther from every
            collider read as free.
        accuracy: β of the fast winding number approximation (higher = more exact, slower).
    """

    winding_threshold: float = 0.25
    eps_sdf: float = 0.002
    max_distance: float = 1.0
    accuracy: float = 2.0


def floor_slab(body_vertices: np.ndarray, margin: float = 1.5, depth: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """The ground the body stands on, as a closed box (vertices [8,3], outward faces [12,3]): its
    top face at the body's lowest point (the soles), reaching ``margin`` [m] beyond the body's
    footprint, ``depth`` [m] thick.  A collider, so that cloth longer than the body is tall rests
    on the floor instead of falling past the soles and round the feet; closed, so that its
    winding number reads the slab as solid.  Deep, so that cloth placed below the floor (a
    design longer than the body) is nearest to the top face and pushed up, not out through the
    bottom."""
    v = np.asarray(body_vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    x0, x1, z0, z1 = lo[0] - margin, hi[0] + margin, lo[2] - margin, hi[2] + margin
    y1 = floor_height(v)
    y0 = y1 - depth
    corners = np.array([[x, y, z] for y in (y0, y1) for z in (z0, z1) for x in (x0, x1)])
    # corner index = 4·top + 2·back + right; each face wound outwards
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], dtype=np.int64)
    return corners, faces


def outward_faces(vertices: np.ndarray, faces: np.ndarray, face_group: np.ndarray,
                  reference: CollisionField) -> np.ndarray:
    """``faces`` with every group (panel) turned to face away from ``reference`` (the body).

    The winding number of an open garment is +1 inside only if its faces point outwards; a
    panel whose pattern was wound the other way would read the whole garment volume as outside.
    Each group votes, by area, on whether its normals agree with the reference field's gradient
    at its triangles; groups that disagree are flipped.  The garment itself is not changed, only
    the collider built from it.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)  # length = 2·area
    _, grad = reference.query((a + b + c) / 3.0)
    vote = np.einsum("ij,ij->i", n, grad)
    groups = np.asarray(face_group, dtype=np.int64)
    total = np.zeros(groups.max() + 1)
    np.add.at(total, groups, vote)
    flip = total[groups] < 0
    out = f.copy()
    out[flip] = out[flip][:, [0, 2, 1]]
    return out


class CollisionField:
    """The union of the colliders' signed-distance fields.

    Args:
        colliders: sequence of (vertices [V,3], faces [F,3]) meshes, body first.
        config: :class:`FieldConfig`.
        device: Warp device (None = default).
    """

    def __init__(self, colliders, config: FieldConfig = FieldConfig(), device=None):
        self.config = config
        self.device = wp.get_device(device)
        self._meshes = []
        for verts, faces in colliders:
            v = as_points(verts, 3, what="collider vertex")
            f = as_triangles(faces, len(v))
            self._meshes.append(
                wp.Mesh(
                    points=wp.array(v.astype(np.float32), dtype=wp.vec3, device=self.device),
                    indices=wp.array(f.astype(np.int32).reshape(-1), dtype=int, device=self.device),
                    support_winding_number=True,
                )
            )
        self._index_meshes()

    def _index_meshes(self) -> None:
        """The Warp array of the colliders' BVH ids the query kernel loops over."""
        self._ids = wp.array(np.array([m.id for m in self._meshes], dtype=np.uint64), dtype=wp.uint64,
                             device=self.device)

    @property
    def layers(self) -> int:
        return len(self._meshes)

    def union(self, other: CollisionField) -> CollisionField:
        """A field over this field's colliders and ``other``'s (meshes are shared, not copied)."""
        out = CollisionField.__new__(CollisionField)
        out.config = self.config
        out.device = self.device
        out._meshes = self._meshes + other._meshes
        out._index_meshes()
        return out

    def query_wp(self, points: wp.array, distance: wp.array, normal: wp.array) -> None:
        """Signed distance (negative inside) and unit gradient at ``points``, into Warp arrays."""
        c = self.config
        wp.launch(
            kernels.field_query_kernel, dim=len(points), device=self.device,
            inputs=[self._ids, points, c.max_distance, c.accuracy, c.winding_threshold, c.eps_sdf],
            outputs=[distance, normal],
        )

    def query(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance [N] and gradient [N,3] of the union field at ``points`` [N,3]."""
        p = wp.array(np.asarray(points, dtype=np.float32).reshape(-1, 3), dtype=wp.vec3, device=self.device)
        d = wp.empty(len(p), dtype=float, device=self.device)
        n = wp.empty(len(p), dtype=wp.vec3, device=self.device)
        self.query_wp(p, d, n)
        return d.numpy().astype(np.float64), n.numpy().astype(np.float64)
