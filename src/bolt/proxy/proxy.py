"""The semantic proxy of a garment (paper §6).

Panels with a decorative label (pocket, strap, trim: :data:`bolt.model.garment.DECORATIVE_LABELS`)
are dropped to get the simulation proxy: the remaining vertices re-indexed, their triangles,
panels and the seams whose both sides stay inside the proxy.  Each removed vertex x is bound to
the proxy surface at its closest point c (triangle t, barycentrics b) with the world-space offset
d = x − c; after the proxy moves (transfer, drape) it is restored as

    x' = Σ_k b_k v'[t_k] + d.

As the paper says, this assumes every removed vertex has a nearby part of the proxy and that the
proxy does not rotate much (the offsets are world-space, not in a local frame).  With
``frame="local"`` the offset is kept in the bound triangle's frame (first edge, in-plane
perpendicular, normal) and turns with it: sewing uses that, because a panel wrapping round the
body while its seams close rotates by up to 90°.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..model import BoltInputError, Garment

#: Farthest a removed vertex may sit from the proxy surface [m]; farther breaks §6's assumption.
MAX_BIND_DISTANCE = 0.05


@dataclass(frozen=True, eq=False)
class Proxy:
    """A garment's simulation proxy and the binding of the vertices it dropped.

    Attributes:
        source: the detailed garment the proxy was made from.
        garment: the proxy garment (re-indexed; no decorative panels).
        kept: detailed-garment index of each proxy vertex, shape [P].
        removed: detailed-garment indices of the dropped vertices, shape [R].
        face: proxy triangle each removed vertex is bound to, shape [R].
        bary: barycentric coordinates on that triangle, shape [R, 3].
        offset: world-space offset from the closest proxy point [m], shape [R, 3].
        removed_panels: names of the dropped panels.
        removed_seams: how many seams were dropped (they touched a dropped panel).
        frame: ``"world"`` (the paper's) or ``"local"``: the space the offsets are in.
    """

    source: Garment
    garment: Garment
    kept: np.ndarray
    removed: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    offset: np.ndarray
    removed_panels: tuple[str, ...]
    removed_seams: int
    frame: str = "world"

    @property
    def is_identity(self) -> bool:
        """True when nothing was dropped (the proxy is the garment itself)."""
        return len(self.removed) == 0

    def restore(self, proxy_vertices: np.ndarray, *, device=None) -> np.ndarray:
        """Detailed-garment positions [m], [V, 3], from moved proxy positions [P, 3]."""
        proxy_vertices = np.asarray(proxy_vertices, dtype=np.float64)
        if proxy_vertices.shape != (self.garment.vertex_count, 3):
            raise BoltInputError(f"got {proxy_vertices.shape} proxy positions for {self.garment.vertex_count} "
                                 "proxy vertices", element=f"garment {self.source.name!r}",
                                 fix="pass the positions of the proxy garment's vertices")
        out = np.empty((self.source.vertex_count, 3))
        out[self.kept] = proxy_vertices
        if len(self.removed):
            out[self.removed] = _restore(proxy_vertices, self.garment.triangles, self.face, self.bary, self.offset,
                                         self.frame == "local", device)
        return out

    def restored(self, moved_proxy: Garment, detailed: Garment | None = None, *, device=None) -> Garment:
        """``detailed`` (default: the source garment; e.g. the refit garment, with its new
        pattern) at the positions restored from ``moved_proxy``."""
        base = self.source if detailed is None else detailed
        return base.with_vertices(self.restore(moved_proxy.vertices, device=device))

    def proxy_of(self, detailed: Garment) -> Garment:
        """The proxy of a garment with the source's topology (e.g. after a refit: new 3D
        positions and pattern), using this proxy's vertex selection."""
        if self.is_identity:
            return detailed
        return self.garment.with_vertices(detailed.vertices[self.kept]).with_pattern(detailed.pattern[self.kept])

    def summary(self) -> dict:
        dist = np.linalg.norm(self.offset, axis=1) if len(self.offset) else np.zeros(1)
        return {"removed_panels": list(self.removed_panels), "removed_vertices": int(len(self.removed)),
                "removed_seams": self.removed_seams, "proxy_vertices": self.garment.vertex_count,
                "offset_max_m": float(dist.max()), "offset_mean_m": float(dist.mean())}


def make_proxy(garment: Garment, *, max_bind_distance: float = MAX_BIND_DISTANCE, frame: str = "world",
               device=None) -> Proxy:
    """The simulation proxy of ``garment`` (§6): decorative panels dropped, their vertices bound
    with offsets in world space (the paper's) or, ``frame="local"``, in their triangle's frame.

    Raises:
        BoltInputError: every panel is decorative, or a removed vertex is farther than
            ``max_bind_distance`` from the proxy (the paper's assumption does not hold).
    """
    if frame not in ("world", "local"):
        raise BoltInputError(f"unknown proxy frame {frame!r}", element="make_proxy", fix='use "world" or "local"')
    drop = np.array([p.is_decorative for p in garment.panels])
    if not drop.any():
        return identity_proxy(garment)
    if drop.all():
        raise BoltInputError("every panel is decorative (pocket, strap, trim): the proxy would be empty",
                             file=garment.file, element=f"garment {garment.name!r}",
                             fix="label the garment's main pieces with a structural label (front, back, ...)")
    proxy_garment, kept = garment.select_panels(~drop)
    removed = np.flatnonzero(drop[garment.vertex_panel])
    face, bary, offset = _bind(proxy_garment.vertices, proxy_garment.triangles, garment.vertices[removed],
                               max_bind_distance, frame == "local", device)
    unbound = face < 0
    if unbound.any():
        v = int(removed[np.flatnonzero(unbound)[0]])
        raise BoltInputError(
            f"{int(unbound.sum())} vertices of decorative panels are farther than {max_bind_distance * 100:.0f} cm "
            "from the rest of the garment", file=garment.file, element=f"vertex {v}",
            fix="sew decorative pieces (pockets, straps, trims) onto a structural panel, or label the piece "
            "with a structural label so that it is simulated",
        )
    removed_panels = tuple(p.name for p, d in zip(garment.panels, drop) if d)
    return Proxy(garment, proxy_garment, kept, removed, face, bary, offset, removed_panels,
                 len(garment.seams) - len(proxy_garment.seams), frame)


def identity_proxy(garment: Garment) -> Proxy:
    """The proxy that keeps every panel (the garment simulated as it is)."""
    empty = np.zeros(0, dtype=np.int64)
    return Proxy(garment, garment, np.arange(garment.vertex_count), empty, empty.astype(np.int32),
                 np.zeros((0, 3)), np.zeros((0, 3)), (), 0)


def _bind(vertices, triangles, points, max_dist, local, device):
    from .kernels import bind_points_kernel

    device = wp.get_device(device)
    mesh = wp.Mesh(points=wp.array(vertices, dtype=wp.vec3, device=device),
                   indices=wp.array(np.asarray(triangles, np.int32).reshape(-1), dtype=wp.int32, device=device))
    n = len(points)
    face = wp.zeros(n, dtype=wp.int32, device=device)
    bary = wp.zeros(n, dtype=wp.vec3, device=device)
    offset = wp.zeros(n, dtype=wp.vec3, device=device)
    wp.launch(bind_points_kernel, dim=n, inputs=[mesh.id, wp.array(points, dtype=wp.vec3, device=device),
                                                 float(max_dist), int(local)],
              outputs=[face, bary, offset], device=device)
    return face.numpy(), bary.numpy().astype(np.float64), offset.numpy().astype(np.float64)


def _restore(vertices, triangles, face, bary, offset, local, device):
    from .kernels import restore_points_kernel

    device = wp.get_device(device)
    n = len(face)
    out = wp.zeros(n, dtype=wp.vec3, device=device)
    wp.launch(restore_points_kernel, dim=n,
              inputs=[wp.array(vertices, dtype=wp.vec3, device=device),
                      wp.array(np.asarray(triangles, np.int32), dtype=wp.int32, device=device),
                      wp.array(face, dtype=wp.int32, device=device), wp.array(bary, dtype=wp.vec3, device=device),
                      wp.array(offset, dtype=wp.vec3, device=device), int(local)],
              outputs=[out], device=device)
    return out.numpy().astype(np.float64)
