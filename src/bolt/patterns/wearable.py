"""Can this body wear this pattern?  The check before simulation.

A pattern drafted for another body can be too small for this one: a bodice whose girth is well
under the body's chest.  Sewing it anyway costs a whole simulation and ends in seams held open,
cloth inside the body or a garment stretched past what the fabric takes.  :func:`check_wearable`
measures, before any simulation, how much cloth goes round the body at its bust, waist and hips
and refuses the pattern with :class:`UnwearableError` where that is less than the body's girth
there divided by the stretch a worn garment may take (:data:`WEARABLE_STRETCH`).

How much cloth goes round: the placed garment is cut by the horizontal plane at the landmark's
height, and each cut segment is measured in the pattern (rest lengths, not the placed 3D ones),
over the panels that wrap the torso (sleeves and decorative pieces left out).  Only a band of
cloth that closes round the body is judged (:func:`cloth_girth`): where the cut ends (an
armhole, an open front, a backless design, a skirt that does not reach that high), the garment
does not have to go round there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Body, Garment, PatternError

#: The most a garment's girth may stretch round the body [-] before the pattern is refused.  By
#: measurement (cotton jersey, 3 cm edges, benchmarks/corpus.py), the boundary lies between
#: 1.20 and 1.24: a dress with a waistband round the hips needing 1.203 on male-average
#: (rand_s01049) sewed clean on every gate, and the corpus skirt rand_s01059 made narrower sewed
#: clean on female-average needing 1.16; designs needing 1.24-1.25 on obese-2 (rand_s01007,
#: rand_s01165: up to 16 vertices 1 cm inside the body) failed, as did the narrowed skirt at
#: 1.31 (6 cloth triangles crossed by the body), 1.41 (30) and 1.51 (66, a seam held open).
WEARABLE_STRETCH = 1.22
#: The landmarks where the girths are compared.
GIRTH_LANDMARKS = ("bust", "waist", "hips")
_LEFT_OUT = frozenset({"sleeve", "cuff", "pocket", "strap", "trim"})


class UnwearableError(PatternError):
    """A pattern too small for the body: less cloth goes round it at a landmark than its girth
    there allows, beyond what the fabric may stretch."""


@dataclass(frozen=True)
class GirthCheck:
    """One landmark's comparison.

    Attributes:
        landmark: ``"bust"``, ``"waist"`` or ``"hips"``.
        height_m: the plane's height [m].
        body_m: the body's girth there [m].
        cloth_m: the garment's rest length round the body there [m] (0 where it does not go
            round: ``closed`` False).
        closed: whether the cut goes all round the body axis.
        panels: the panels the cut crosses.
    """

    landmark: str
    height_m: float
    body_m: float
    cloth_m: float
    closed: bool
    panels: tuple[str, ...]

    @property
    def stretch_needed(self) -> float:
        """Body girth over cloth girth [-] (0 when the cut is open)."""
        return self.body_m / self.cloth_m if self.closed and self.cloth_m > 0 else 0.0


def cloth_girth(garment: Garment, height: float, centre_xz) -> tuple[float, bool, tuple[str, ...]]:
    """Rest length of the tightest band of cloth the plane y = ``height`` cuts round
    ``centre_xz``, over the panels that wrap the torso; whether there is such a band; its panels.

    The cut's segments (one per crossed triangle) are joined where they meet: on a shared mesh
    edge, or on the two sides of a seam (sewn vertices count as one; a seam whose sides the
    plane crosses once each is one meeting point).  A band is a chain of them
    that closes on itself round the centre.  A cut that ends (an armhole, an open front, a seam
    whose two sides the placement put at different heights) makes no band and is not judged."""
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    from ..bodies.measurements import plane_cut

    keep = np.flatnonzero(np.array([p.label not in _LEFT_OUT for p in garment.panels])[garment.triangle_panel])
    x, uv = np.asarray(garment.vertices, dtype=np.float64), np.asarray(garment.pattern, dtype=np.float64)
    crossed, edges, t = plane_cut(x, np.asarray(garment.triangles)[keep], height)
    n = len(crossed)
    if not n:
        return 0.0, False, ()
    group = np.asarray(garment.seam_group_of, dtype=np.int64)[edges]  # sewn vertices count as one
    ends = np.minimum(group[..., 0], group[..., 1]) * garment.vertex_count + np.maximum(group[..., 0], group[..., 1])
    p3 = x[edges[..., 0]] + t[..., None] * (x[edges[..., 1]] - x[edges[..., 0]])
    puv = uv[edges[..., 0]] + t[..., None] * (uv[edges[..., 1]] - uv[edges[..., 0]])
    _join_seam_crossings(garment, ends, edges)
    length = np.linalg.norm(puv[:, 0] - puv[:, 1], axis=1)
    keys, node = np.unique(ends, return_inverse=True)
    node = node.reshape(n, 2)
    degree = np.bincount(node.ravel(), minlength=len(keys))
    graph = sp.coo_matrix((np.ones(n), (node[:, 0], node[:, 1])), shape=(len(keys), len(keys)))
    _, label = csgraph.connected_components(graph, directed=False)
    best, best_panels = np.inf, ()
    panel_of = garment.triangle_panel[keep[crossed]]
    for comp in np.unique(label[node[:, 0]]):
        seg = np.flatnonzero(label[node[:, 0]] == comp)
        if not (degree[np.unique(node[seg])] == 2).all():
            continue  # the chain ends: no band
        if abs(_winding(seg, node, p3, centre_xz)) < 0.5:
            continue  # a band beside the centre (round a leg, a sleeve), not round it
        if length[seg].sum() < best:
            best = float(length[seg].sum())
            best_panels = tuple(sorted({garment.panels[i].name for i in np.unique(panel_of[seg])}))
    if not np.isfinite(best):
        return 0.0, False, ()
    return best, True, best_panels


def _join_seam_crossings(garment: Garment, ends: np.ndarray, edges: np.ndarray) -> None:
    """Give the cut's two crossings of a seam one key (in ``ends``, in place) where the plane
    crosses each side of the seam once: they meet when it is sewn, even where the plane cuts the
    sides at different edges (a curved dart leg, sides the placement put a little apart in
    height), which sewn-vertex keys alone would leave as two loose ends."""
    side_of = {}
    for s, seam in enumerate(garment.seams):
        for side, idx in ((0, seam.side_a), (1, seam.side_b)):
            for u, v in zip(idx[:-1], idx[1:]):
                side_of[(min(int(u), int(v)), max(int(u), int(v)))] = (s, side)
    hits: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for r, j in np.ndindex(*ends.shape):
        u, v = int(edges[r, j, 0]), int(edges[r, j, 1])
        where = side_of.get((min(u, v), max(u, v)))
        if where is not None:
            hits.setdefault(where, []).append((r, j))
    for s in {s for s, _ in hits}:
        a, b = hits.get((s, 0), []), hits.get((s, 1), [])
        if len(a) == 1 and len(b) == 1:
            for r, j in a + b:
                ends[r, j] = -(s + 1)


def _winding(seg: np.ndarray, node: np.ndarray, p3: np.ndarray, centre_xz) -> float:
    """Turns a closed chain of cut segments makes round ``centre_xz`` in the horizontal plane,
    walked segment to segment through their shared nodes (a seam's two sides, apart while the
    seams are open, are joined by the straight step between them)."""
    by_node: dict[int, list[int]] = {}
    for k in seg:
        for n in node[k]:
            by_node.setdefault(int(n), []).append(int(k))
    points, k, at = [], int(seg[0]), int(node[seg[0], 0])
    for _ in range(len(seg)):
        enter = 0 if node[k, 0] == at else 1
        points += [p3[k, enter], p3[k, 1 - enter]]
        at = int(node[k, 1 - enter])
        k = next(j for j in by_node[at] if j != k)
    xz = np.asarray(points)[:, [0, 2]] - np.asarray(centre_xz)
    angle = np.arctan2(xz[:, 1], xz[:, 0])
    step = np.diff(np.concatenate([angle, angle[:1]]))
    return float(((step + np.pi) % (2 * np.pi) - np.pi).sum() / (2 * np.pi))


def girth_checks(garment: Garment, body: Body) -> list[GirthCheck]:
    """The garment's cloth girth against the body's at each of :data:`GIRTH_LANDMARKS` the body
    has (``garment`` placed round ``body``, seams open)."""
    from ..bodies.measurements import girth

    out = []
    for name in GIRTH_LANDMARKS:
        if not body.landmarks or name not in body.landmarks:
            continue
        point = np.asarray(body.landmarks[name], dtype=np.float64)
        centre = point[[0, 2]]
        body_m = girth(np.asarray(body.vertices), np.asarray(body.faces), float(point[1]), centre)
        if body_m <= 0.0:
            continue
        cloth_m, closed, panels = cloth_girth(garment, float(point[1]), centre)
        out.append(GirthCheck(name, round(float(point[1]), 4), round(body_m, 4), round(cloth_m, 4), closed, panels))
    return out


def check_wearable(garment: Garment, body: Body, *, stretch: float = WEARABLE_STRETCH) -> list[GirthCheck]:
    """Refuse ``garment`` (placed round ``body``) where it is too small for the body.

    Returns the checks (for the report) when it can be worn.

    Raises:
        UnwearableError: naming the landmark, the panels, both girths and the shortfall (the
            caller adds the file: ``err.with_file``).
    """
    checks = girth_checks(garment, body)
    for c in checks:
        if c.closed and c.stretch_needed > stretch:
            short = c.body_m / stretch - c.cloth_m
            raise UnwearableError(
                f"{c.cloth_m * 100:.1f} cm of cloth goes round the {c.landmark} (y = {c.height_m:.2f} m), where "
                f"the body measures {c.body_m * 100:.1f} cm: it would stretch {(c.stretch_needed - 1) * 100:.0f} %, "
                f"{short * 100:.1f} cm short of the {(stretch - 1) * 100:.0f} % a worn garment may take",
                element=f"panels {', '.join(repr(p) for p in c.panels)}",
                fix="grade the pattern to this body (or draft it for a body this size, then `bolt fit` it "
                    "onto this one), or choose a body it fits")
    return checks
