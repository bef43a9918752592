"""Pattern → triangle mesh, with exact seam vertex pairs.

Each panel is triangulated by Shewchuk's ``triangle`` (quality ``q30``, area bound from the
target edge length, no Steiner points on segments: ``YY``).  Before that, every sewn edge is
sampled at the same arc-length fractions k/n on both sides of its seam (n from the longer
side), so seam vertex i of side a is sewn to vertex i of side b exactly.  Interior attachment
paths (a pocket sewn onto a front) are inserted as constrained segments, so the host panel has
vertices along them.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ..model import Garment, Panel, PatternError, Seam, tol
from .pattern import Pattern, PatternPanel, SeamSide, path_length

#: Ratio of the mean edge length triangle produces to the edge of an equilateral triangle of
#: the area bound (measured: ~20 % shorter), used to pick the area bound.
EDGE_SHRINK = 0.8
#: Gap between panels in the garment's 2D layout [m].
LAYOUT_GAP = 0.05


def layout_offsets(boxes, gap: float = LAYOUT_GAP) -> list[np.ndarray]:
    """Translations [m] that pack panel bounding boxes into a roughly square sheet, no overlaps.

    Shelf packing, tallest first (next-fit decreasing height): each row starts ``gap`` above the
    tallest box of the previous one.  Rows are tried as wide as 1, 1.25, 1.5 and 2 times the
    square root of the boxes' total area (gaps included), never narrower than the widest box,
    and the sheet with the smallest diagonal is kept.  Panels keep their own orientation (the
    grain is not turned).  Laid side by side instead, a ruffled skirt's 1.5 m strips ran to
    18 m, three times any garment's extent.

    Args:
        boxes: per panel its (lo, hi) corners [m] in its own 2D frame.
        gap: space between neighbouring boxes [m].

    Returns:
        Per panel, the offset (layout = local + offset), in the order of ``boxes``.
    """
    lows = [np.asarray(lo, np.float64) for lo, _ in boxes]
    sizes = [np.asarray(hi, np.float64) - lo for lo, (_, hi) in zip(lows, boxes)]
    if not sizes:
        return []
    order = sorted(range(len(sizes)), key=lambda i: -sizes[i][1])  # stable: ties keep pattern order
    side = float(np.sqrt(sum((w + gap) * (h + gap) for w, h in sizes)))
    widest = max(float(w) for w, _ in sizes)
    best, best_diag = None, np.inf
    for factor in (1.0, 1.25, 1.5, 2.0):
        row_width = max(widest, factor * side)
        corners: list[np.ndarray] = [np.zeros(2)] * len(sizes)
        x = y = row_h = sheet_w = 0.0
        for i in order:
            w, h = sizes[i]
            if x > 0.0 and x + w > row_width + 1e-12:
                x, y, row_h = 0.0, y + row_h + gap, 0.0
            corners[i] = np.array([x, y])
            sheet_w = max(sheet_w, x + w)
            x += w + gap
            row_h = max(row_h, h)
        diag = float(np.hypot(sheet_w, y + row_h))
        if diag < best_diag - 1e-12:
            best, best_diag = corners, diag
    return [c - lo for c, lo in zip(best, lows)]


@dataclass
class MeshInfo:
    """What meshing did, for placement, sewing and tests.

    Attributes:
        edge_length: target edge length [m].
        panel_vertices: per panel name, the garment vertex indices of the panel [n].
        panel_offset: per panel name, the 2D translation [m] from the panel's own frame to the
            garment's pattern layout (pattern = local + offset).
        edge_vertices: per (panel, edge) the vertex indices along the edge, start to end.
        path_vertices: per seam index, the host vertex indices along an interior path.
        seam_fractions: per seam index, the arc-length fractions of its vertex pairs, [n].
        attachment_seams: indices of the seams whose side b runs inside a panel (pieces sewn
            onto a face): after placement their sides are exactly the intended seam offset
            apart (``PlacementConfig.attach_offset`` along the host's normal); every other seam
            is meant to close (offset 0).  Garment seam i is pattern seam i.
    """

    edge_length: float
    panel_vertices: dict[str, np.ndarray] = field(default_factory=dict)
    panel_offset: dict[str, np.ndarray] = field(default_factory=dict)
    edge_vertices: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)
    path_vertices: dict[int, np.ndarray] = field(default_factory=dict)
    seam_fractions: dict[int, np.ndarray] = field(default_factory=dict)
    attachment_seams: tuple[int, ...] = ()

    def local_pattern(self, garment: Garment, panel: str) -> np.ndarray:
        """The panel's vertices in its own 2D frame [m], shape [n, 2]."""
        idx = self.panel_vertices[panel]
        return garment.pattern[idx] - self.panel_offset[panel]


def _segment_counts(pattern: Pattern, edge_length: float) -> tuple[dict, dict]:
    """Segments per edge (sewn edges: the same on both sides) and per interior path."""
    counts: dict[tuple[str, str], int] = {}
    path_counts: dict[int, int] = {}
    for p in pattern.panels:
        for e in p.edges:
            counts[(p.name, e.name)] = max(1, int(np.ceil(e.length / edge_length - 1e-9)))
    for i, s in enumerate(pattern.seams):
        la, lb = pattern.side_length(s.a), pattern.side_length(s.b)
        n = max(2, int(np.ceil(max(la, lb) / edge_length - 1e-9)))
        # a curve sampled by chords comes out shorter than its partner: refine (up to 4×) until
        # the sampled sides agree as well as the curves do, or to half the model's tolerance
        intrinsic = abs(la - s.gathering * lb) / max(la, s.gathering * lb)
        for _ in range(7):
            ca, cb = path_length(_side_polyline(pattern, s.a, n)), path_length(_side_polyline(pattern, s.b, n))
            sampled = abs(ca - s.gathering * cb) / max(ca, s.gathering * cb)
            if sampled <= max(0.5 * tol.seam_length_rel, intrinsic + 0.1 * tol.seam_length_rel):
                break
            n = int(np.ceil(n * 1.25))
        counts[(s.a.panel, s.a.edge)] = n
        if s.b.is_interior:
            path_counts[i] = n
        else:
            counts[(s.b.panel, s.b.edge)] = n
    return counts, path_counts


def _side_polyline(pattern: Pattern, side: SeamSide, n: int) -> np.ndarray:
    fractions = np.arange(n + 1) / n
    if side.is_interior:
        return path_points(side.path, fractions)
    return pattern.panel(side.panel).edge(side.edge).points_at_fractions(fractions)


def path_points(path: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Points at arc-length ``fractions`` of a polyline [n, 2]."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.asarray(fractions) * cum[-1]
    return np.stack([np.interp(s, cum, path[:, k]) for k in range(2)], axis=1)


def _side_fractions(n: int, reverse: bool) -> np.ndarray:
    f = np.arange(n + 1) / n
    return f[::-1] if reverse else f


def _triangulate_panel(panel: PatternPanel, counts, paths, area: float):
    """Triangulate one panel.  Returns (points [V,2], triangles [F,3], per edge its vertex ids,
    per seam index its path vertex ids)."""
    import triangle

    points, segments, edge_ids = [], [], {}
    for e in panel.edges:
        n = counts[(panel.name, e.name)]
        pts = e.points_at_fractions(np.arange(n) / n)
        start = len(points)
        points.extend(pts)
        edge_ids[e.name] = np.append(np.arange(start, start + n), -1)  # -1: next edge's start
    total = len(points)
    names = [e.name for e in panel.edges]
    for k, name in enumerate(names):
        nxt = edge_ids[names[(k + 1) % len(names)]][0]
        edge_ids[name][-1] = nxt
    for i in range(total):
        segments.append((i, (i + 1) % total))
    path_ids = {}
    for seam_index, (path, n) in paths.items():
        pts = path_points(path, np.arange(n + 1) / n)
        start = len(points)
        points.extend(pts)
        ids = np.arange(start, start + n + 1)
        segments.extend(itertools.pairwise(ids))
        path_ids[seam_index] = ids
    pts = np.array(points)
    out = triangle.triangulate({"vertices": pts, "segments": np.array(segments, dtype=np.int32)},
                               f"pq30a{area:.10f}YYQ")
    verts = out["vertices"]
    if len(verts) < len(pts) or np.abs(verts[: len(pts)] - pts).max() > 1e-12:
        raise PatternError("triangle changed the panel's boundary points", element=f"panel {panel.name!r}",
                           fix="check the outline for duplicate points or attachment paths touching it")
    tris = out["triangles"].astype(np.int64)
    # keep counter-clockwise triangles
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    cross = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    tris[cross < 0] = tris[cross < 0][:, [0, 2, 1]]
    return verts, tris, edge_ids, path_ids


def check_edge_length(edge_length: float) -> None:
    """Refuse a target edge length outside 1 mm – 50 cm (PatternError)."""
    if not (isinstance(edge_length, (int, float, np.floating)) and np.isfinite(edge_length)
            and 0.001 <= edge_length <= 0.5):
        raise PatternError(f"edge length {edge_length!r} m is out of range", element="meshing",
                           fix="give a target edge length between 0.001 and 0.5 metres (default 0.015)")


def mesh_pattern(pattern: Pattern, *, edge_length: float = 0.015, body=None, placement=None):
    """Mesh a pattern into a :class:`bolt.model.Garment`.

    Args:
        pattern: the sewing pattern.
        edge_length: target triangle edge length [m] (default 1.5 cm).
        body: a :class:`bolt.model.Body`; when given, the garment's 3D positions come from
            :func:`bolt.patterns.place` around it.  Without a body the panels lie flat in the
            plane z = 0 at their 2D layout.
        placement: a :class:`bolt.patterns.PlacementConfig` (defaults if None).

    Returns:
        (garment, info): the garment (pattern coordinates in metres, panels packed into a
        roughly square sheet by :func:`layout_offsets`, :data:`LAYOUT_GAP` apart) and a
        :class:`MeshInfo`.
    """
    check_edge_length(edge_length)
    counts, path_counts = _segment_counts(pattern, edge_length)
    paths_of: dict[str, dict[int, tuple[np.ndarray, int]]] = {p.name: {} for p in pattern.panels}
    for i, s in enumerate(pattern.seams):
        if s.b.is_interior:
            # sampled in path order; the seam's pairing reverses it if asked
            paths_of[s.b.panel][i] = (s.b.path, path_counts[i])
    area = np.sqrt(3.0) / 4.0 * (edge_length / EDGE_SHRINK) ** 2
    info = MeshInfo(edge_length=edge_length)
    all_uv, all_tris, tri_panel, panels = [], [], [], []
    meshed = [_triangulate_panel(panel, counts, paths_of[panel.name], area) for panel in pattern.panels]
    offsets = layout_offsets([(m[0].min(0), m[0].max(0)) for m in meshed])
    base = 0
    for pi, (panel, (verts, tris, edge_ids, path_ids), offset) in enumerate(zip(pattern.panels, meshed, offsets)):
        info.panel_offset[panel.name] = offset
        info.panel_vertices[panel.name] = np.arange(base, base + len(verts))
        for name, ids in edge_ids.items():
            info.edge_vertices[(panel.name, name)] = ids + base
        for si, ids in path_ids.items():
            info.path_vertices[si] = ids + base
        all_uv.append(verts + offset)
        all_tris.append(tris + base)
        tri_panel.append(np.full(len(tris), pi))
        panels.append(Panel(panel.name, panel.label, pattern.panel_fabric(panel), float(panel.grain_angle)))
        base += len(verts)
    seams = []
    for i, s in enumerate(pattern.seams):
        n = counts[(s.a.panel, s.a.edge)]
        a = _side_ids(info, s.a, i)
        b = _side_ids(info, s.b, i)
        if len(a) != len(b) or len(a) != n + 1:
            raise PatternError(f"seam sides got {len(a)} and {len(b)} vertices", element=s.label,
                               fix="report this as a bug in bolt.patterns.meshing")
        frac = np.arange(n + 1) / n
        if a[0] == b[0] or a[-1] == b[-1]:
            # a dart: both sides share their apex; the apex is not sewn to itself
            keep = (a != b)
            a, b, frac = a[keep], b[keep], frac[keep]
        info.seam_fractions[i] = frac
        seams.append(Seam(a, b, gathering=float(s.gathering), name=s.name or f"seam-{i}"))
    info.attachment_seams = tuple(i for i, s in enumerate(pattern.seams) if s.b.is_interior)
    uv = np.concatenate(all_uv)
    flat = np.concatenate([uv, np.zeros((len(uv), 1))], axis=1)
    garment = Garment(
        name=pattern.name, vertices=flat, pattern=uv, triangles=np.concatenate(all_tris),
        triangle_panel=np.concatenate(tri_panel), panels=tuple(panels), seams=tuple(seams), layer=int(pattern.layer),
    )
    if body is not None:
        from .placement import place

        garment = place(garment, pattern, info, body, config=placement)
    return garment, info


def _side_ids(info: MeshInfo, side: SeamSide, seam_index: int) -> np.ndarray:
    ids = info.path_vertices[seam_index] if side.is_interior else info.edge_vertices[(side.panel, side.edge)]
    return ids[::-1].copy() if side.reverse else ids.copy()

