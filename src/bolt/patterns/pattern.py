"""Sewing patterns: panels with closed 2D outlines of named edges, and the seams between them.

All coordinates are metres in each panel's own 2D frame (u to the right, v up, the panel seen
from outside the garment).  An outline runs counter-clockwise.  Edges are straight lines,
quadratic or cubic Bézier curves, or circular arcs; each has an exact arc-length
parametrisation (closed form for lines and arcs, Gauss–Legendre quadrature + Newton for
Béziers) so that meshing can put seam vertices at matching arc-length positions.

A seam joins side a (an outline edge) to side b: another outline edge, or a polyline *inside*
a panel, for a piece sewn onto the face of another (a patch pocket, a reflective strap: the
paper's Fig. 6).  Every object validates itself on construction and raises
:class:`~bolt.model.errors.PatternError` or :class:`~bolt.model.errors.SeamError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..model import FABRICS, PANEL_LABELS, Fabric, PatternError, SeamError

#: Edge kinds and how many control points each carries (besides its two end points).
EDGE_KINDS = {"line": 0, "quadratic": 1, "cubic": 2, "arc": 0}

#: Two outline points closer than this [m] are the same point (closure check).
CLOSE_TOL = 1e-6
#: Smallest panel area accepted [m²] (1 cm²).
MIN_PANEL_AREA = 1e-4
#: Relative mismatch accepted between the two sides of a seam (times its gathering ratio).
SEAM_LENGTH_REL = 0.01

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_PIECES = 16


def _pt(p) -> np.ndarray:
    a = np.asarray(p, dtype=np.float64).reshape(2)
    return a


@dataclass(frozen=True, eq=False)
class Edge:
    """One edge of a panel outline, from ``start`` to ``end`` [m].

    Attributes:
        name: unique within its panel (seams refer to it).
        start, end: end points [m], shape [2].
        kind: ``"line"``, ``"quadratic"`` (one control point), ``"cubic"`` (two) or ``"arc"``.
        controls: Bézier control points [m], shape [k, 2] (k = 0, 1, 2).
        bulge: for an arc, tan(θ/4) of its included angle θ, positive when the arc turns
            counter-clockwise (bulges to the right of start → end); 0 is a straight line.
    """

    name: str
    start: np.ndarray
    end: np.ndarray
    kind: str = "line"
    controls: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    bulge: float = 0.0

    def __post_init__(self) -> None:
        element = f"edge {self.name!r}"
        if self.kind not in EDGE_KINDS:
            raise PatternError(f"unknown edge kind {self.kind!r}", element=element,
                               fix=f"use one of {', '.join(EDGE_KINDS)}")
        start, end = _pt(self.start), _pt(self.end)
        controls = np.asarray(self.controls, dtype=np.float64).reshape(-1, 2)
        if len(controls) != EDGE_KINDS[self.kind]:
            raise PatternError(f"a {self.kind} edge needs {EDGE_KINDS[self.kind]} control points, "
                               f"got {len(controls)}", element=element, fix="give the right control points")
        if not (np.isfinite(start).all() and np.isfinite(end).all() and np.isfinite(controls).all()
                and np.isfinite(self.bulge)):
            raise PatternError("edge coordinates are not finite", element=element, fix="give finite metres")
        if np.linalg.norm(end - start) < CLOSE_TOL:
            raise PatternError("edge starts and ends at the same point", element=element,
                               fix="remove the zero-length edge")
        if self.kind == "arc" and abs(self.bulge) > 1e3:
            raise PatternError(f"arc bulge {self.bulge!r} is too large", element=element,
                               fix="split a near-full circle into two arcs")
        for name, a in (("start", start), ("end", end), ("controls", controls)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    # -- evaluation ---------------------------------------------------------------------------

    def _bezier(self) -> np.ndarray:
        return np.concatenate([self.start[None], self.controls, self.end[None]])

    def _arc(self):
        """(centre [2], radius, start angle, signed sweep) of an arc edge."""
        chord = self.end - self.start
        c = np.linalg.norm(chord)
        theta = 4.0 * np.arctan(self.bulge)
        radius = c / (2.0 * abs(np.sin(theta / 2.0)))
        mid = 0.5 * (self.start + self.end)
        left = np.array([-chord[1], chord[0]]) / c
        # centre on the left of start→end for a counter-clockwise sweep of less than π
        h = radius * np.cos(theta / 2.0)
        centre = mid + np.sign(theta) * h * left
        a0 = np.arctan2(*(self.start - centre)[::-1])
        return centre, radius, a0, theta

    def circle(self) -> tuple[np.ndarray, float]:
        """(centre [2], radius) of an arc edge's circle."""
        centre, radius, _, _ = self._arc()
        return centre, radius

    def point(self, t) -> np.ndarray:
        """Points at curve parameters ``t`` in [0, 1], shape [n, 2]."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))[:, None]
        if self.kind == "line" or (self.kind == "arc" and self.bulge == 0.0):
            return self.start + t * (self.end - self.start)
        if self.kind == "arc":
            centre, radius, a0, theta = self._arc()
            a = a0 + t[:, 0] * theta
            return centre + radius * np.stack([np.cos(a), np.sin(a)], axis=1)
        p = self._bezier()
        n = len(p) - 1
        from math import comb

        return sum(comb(n, k) * t**k * (1 - t) ** (n - k) * p[k] for k in range(n + 1))

    def _speed(self, t: np.ndarray) -> np.ndarray:
        p = self._bezier()
        n = len(p) - 1
        d = n * np.diff(p, axis=0)
        from math import comb

        t = t[:, None]
        deriv = sum(comb(n - 1, k) * t**k * (1 - t) ** (n - 1 - k) * d[k] for k in range(n))
        return np.linalg.norm(deriv, axis=1)

    def _gauss(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """∫ |B'(t)| dt over each [lo, hi] by 8-point Gauss–Legendre."""
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        x = (mid[:, None] + half[:, None] * _GL_X[None]).reshape(-1)
        return (self._speed(x).reshape(len(lo), -1) @ _GL_W) * half

    @cached_property
    def _piece_lengths(self) -> np.ndarray:
        """Cumulative arc length at the ends of 16 equal parameter pieces, shape [17]."""
        edges = np.linspace(0.0, 1.0, _PIECES + 1)
        return np.concatenate([[0.0], np.cumsum(self._gauss(edges[:-1], edges[1:]))])

    def length_at(self, t) -> np.ndarray:
        """Arc length from the start to parameter ``t`` [m] (Gauss–Legendre on 16 pieces)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if self.kind in ("line", "arc"):
            return t * self.length
        k = np.clip((t * _PIECES).astype(np.int64), 0, _PIECES - 1)
        return self._piece_lengths[k] + self._gauss(k / _PIECES, t)

    @cached_property
    def length(self) -> float:
        """Arc length of the edge [m]."""
        if self.kind == "line" or (self.kind == "arc" and self.bulge == 0.0):
            return float(np.linalg.norm(self.end - self.start))
        if self.kind == "arc":
            _, radius, _, theta = self._arc()
            return float(radius * abs(theta))
        return float(self._piece_lengths[-1])

    def t_at_length(self, s) -> np.ndarray:
        """Curve parameters where the arc length from the start is ``s`` [m] (Newton + bisection)."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=np.float64)), 0.0, self.length)
        if self.kind in ("line", "arc"):
            return s / self.length
        t = s / self.length
        lo, hi = np.zeros_like(t), np.ones_like(t)
        for _ in range(40):
            f = self.length_at(t) - s
            lo = np.where(f < 0, t, lo)
            hi = np.where(f > 0, t, hi)
            if np.abs(f).max() <= 1e-13 * max(self.length, 1e-9):
                break
            step = t - f / np.maximum(self._speed(t), 1e-12)
            t = np.where((step > lo) & (step < hi), step, 0.5 * (lo + hi))
        return t

    def points_at_fractions(self, fractions) -> np.ndarray:
        """Points at the given fractions of the arc length, shape [n, 2] [m]."""
        f = np.asarray(fractions, dtype=np.float64)
        return self.point(self.t_at_length(f * self.length))

    def polyline(self, segments: int | None = None) -> np.ndarray:
        """A dense polyline of the edge (start and end included), shape [n, 2]."""
        if segments is None:
            segments = 1 if self.kind == "line" or (self.kind == "arc" and self.bulge == 0) else 32
        return self.point(np.linspace(0.0, 1.0, segments + 1))

    def reversed(self, name: str | None = None) -> Edge:
        """The same curve run from end to start."""
        return Edge(name or self.name, self.end, self.start, self.kind, self.controls[::-1], -self.bulge)

    def transformed(self, matrix: np.ndarray, offset: np.ndarray) -> Edge:
        """The edge under p → matrix @ p + offset (a rotation keeps arcs arcs)."""
        m = np.asarray(matrix, dtype=np.float64)
        f = lambda p: np.asarray(p) @ m.T + offset
        bulge = self.bulge * np.sign(np.linalg.det(m))
        return Edge(self.name, f(self.start), f(self.end), self.kind, f(self.controls) if len(self.controls)
                    else self.controls, bulge)


def line(name, start, end) -> Edge:
    return Edge(name, start, end, "line")


def quadratic(name, start, control, end) -> Edge:
    return Edge(name, start, end, "quadratic", np.array([control], dtype=np.float64))


def cubic(name, start, c1, c2, end) -> Edge:
    return Edge(name, start, end, "cubic", np.array([c1, c2], dtype=np.float64))


def arc(name, start, end, bulge) -> Edge:
    return Edge(name, start, end, "arc", bulge=float(bulge))


@dataclass(frozen=True)
class Placement:
    """How :func:`bolt.patterns.place` puts a panel around the body (all lengths in metres).

    Attributes:
        part: ``"torso"``, ``"arm.L"``, ``"arm.R"``, ``"leg.L"``, ``"leg.R"``, ``"neck"``,
            ``"on-panel"`` (sewn onto the face of ``host``) or ``"rigid"`` (``matrix`` given).
        angle: direction [deg] of the panel's centre line around the part's axis: 90 = the
            body's front, -90 = its back, 0 = the character's left, 180 = its right.
        v0: where pattern v = 0 sits along the part's axis [m]: the height above the floor
            for ``torso``/``neck`` and trouser legs; the distance from the wrist for arms.
        u0: the pattern u of the panel's centre line [m] (torso, neck, a trouser leg above the
            crotch; round a limb each row is centred on ``angle``).
        clearance: extra distance outside the body [m] (a layer's offset).
        host: for ``on-panel``, the panel this one is sewn onto; for a ``torso`` insert (a
            godet sewn into a slit), the panel whose wrap it shares (its ellipse, so that the
            insert meets the slit).
        host_offset: for ``on-panel``, (du, dv, angle [deg]): this panel's frame in the host's.
        matrix: for ``rigid``, a 4×4 transform from (u, v, 0) [m] to Bolt's frame.
        girth_share: the largest share of the girth (of the ellipse or tube it wraps) the panel
            may cover where it is widest; the wrap grows where the panel is wider (0.5 for a
            front or back, 1 for a band that goes all round).
    """

    part: str
    angle: float = 90.0
    v0: float = 0.0
    u0: float = 0.0
    clearance: float = 0.0
    host: str | None = None
    host_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    matrix: tuple[tuple[float, ...], ...] | None = None
    girth_share: float = 0.5


PLACEMENT_PARTS = ("torso", "arm.L", "arm.R", "leg.L", "leg.R", "neck", "on-panel", "rigid")


def _segments_intersect(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Proper intersections between segments p [n,2,2] and q [m,2,2], boolean [n, m]."""
    def orient(a, b, c):
        return np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                       - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))
    a, b = p[:, None, 0], p[:, None, 1]
    c, d = q[None, :, 0], q[None, :, 1]
    return (orient(a, b, c) * orient(a, b, d) < 0) & (orient(c, d, a) * orient(c, d, b) < 0)


def polygon_area(points: np.ndarray) -> float:
    """Signed area of a closed polygon [m²], positive counter-clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def point_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test of ``points`` [n, 2] against a closed ``polygon`` [m, 2]."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    px, py = points[:, None, 0], points[:, None, 1]
    straddle = (a[None, :, 1] > py) != (b[None, :, 1] > py)
    t = (py - a[None, :, 1]) / np.where(straddle, b[None, :, 1] - a[None, :, 1], 1.0)
    x = a[None, :, 0] + t * (b[None, :, 0] - a[None, :, 0])
    return ((straddle & (x > px)).sum(axis=1) % 2) == 1


@dataclass(frozen=True, eq=False)
class PatternPanel:
    """One pattern piece: a closed counter-clockwise outline of named edges.

    Attributes:
        name: unique within its pattern.
        label: semantic label, one of :data:`bolt.model.PANEL_LABELS`.
        edges: the outline, each edge starting where the previous one ends.
        grain_angle: warp direction [rad] from the panel's +u axis.
        fabric: its fabric, or None for the pattern's default.
        placement: how to put it around a body, or None.
    """

    name: str
    label: str
    edges: tuple[Edge, ...]
    grain_angle: float = np.pi / 2
    fabric: Fabric | None = None
    placement: Placement | None = None

    def __post_init__(self) -> None:
        element = f"panel {self.name!r}"
        object.__setattr__(self, "edges", tuple(self.edges))
        if self.label not in PANEL_LABELS:
            raise PatternError(f"unknown semantic label {self.label!r}", element=element,
                               fix=f"use one of {', '.join(sorted(PANEL_LABELS))}")
        if len(self.edges) == 0:
            raise PatternError("panel has no edges (an empty panel)", element=element,
                               fix="give the panel a closed outline or remove it")
        names = [e.name for e in self.edges]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise PatternError(f"edge name {dup!r} is used twice", element=f"{element} edge {dup!r}",
                               fix="give each edge of a panel its own name")
        for i, e in enumerate(self.edges):
            nxt = self.edges[(i + 1) % len(self.edges)]
            gap = float(np.linalg.norm(e.end - nxt.start))
            if gap > CLOSE_TOL:
                raise PatternError(
                    f"outline is not closed: edge {e.name!r} ends {gap * 100:.3g} cm from where edge "
                    f"{nxt.name!r} starts", element=element,
                    fix="make each edge start at the end point of the previous one, the last ending at "
                    "the first's start",
                )
        if self.placement is not None and self.placement.part not in PLACEMENT_PARTS:
            raise PatternError(f"unknown placement part {self.placement.part!r}", element=element,
                               fix=f"use one of {', '.join(PLACEMENT_PARTS)}")
        if not np.isfinite(self.grain_angle):
            raise PatternError("grain angle is not finite", element=element, fix="give it in radians")
        outline = self.outline
        self._check_simple(outline)
        area = polygon_area(outline)
        if abs(area) < MIN_PANEL_AREA:
            raise PatternError(f"panel encloses {abs(area) * 1e4:.3g} cm² (an empty panel)", element=element,
                               fix="give the panel a real outline, in metres")
        if area < 0:
            raise PatternError("outline runs clockwise", element=element,
                               fix="list the edges counter-clockwise (the panel seen from outside)")

    def _check_simple(self, outline: np.ndarray) -> None:
        seg = np.stack([outline, np.roll(outline, -1, axis=0)], axis=1)
        hits = _segments_intersect(seg, seg)
        n = len(seg)
        idx = np.arange(n)
        near = (np.abs(idx[:, None] - idx[None]) <= 1) | (np.abs(idx[:, None] - idx[None]) == n - 1)
        hits &= ~near
        if hits.any():
            i, j = np.argwhere(hits)[0]
            owner = self._owner[[i, j]]
            raise PatternError(
                f"outline crosses itself (edges {self.edges[owner[0]].name!r} and {self.edges[owner[1]].name!r})",
                element=f"panel {self.name!r}", fix="redraw the outline so that it does not cross itself",
            )

    @cached_property
    def _polyline_parts(self) -> list[np.ndarray]:
        return [e.polyline()[:-1] for e in self.edges]

    @cached_property
    def outline(self) -> np.ndarray:
        """A dense closed polygon of the outline (last point not repeated), shape [n, 2]."""
        return np.concatenate(self._polyline_parts)

    @cached_property
    def _owner(self) -> np.ndarray:
        return np.concatenate([np.full(len(p), i) for i, p in enumerate(self._polyline_parts)])

    @property
    def area(self) -> float:
        """Area of the panel [m²]."""
        return polygon_area(self.outline)

    def edge(self, name: str) -> Edge:
        for e in self.edges:
            if e.name == name:
                return e
        raise SeamError(f"panel {self.name!r} has no edge {name!r}", element=f"panel {self.name!r}",
                        fix=f"use one of {', '.join(e.name for e in self.edges)}")

    def edge_index(self, name: str) -> int:
        return self.edges.index(self.edge(name))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which points [n, 2] lie inside the outline."""
        return point_in_polygon(np.asarray(points, dtype=np.float64).reshape(-1, 2), self.outline)


@dataclass(frozen=True, eq=False)
class SeamSide:
    """One side of a seam.

    Attributes:
        panel: the panel's name.
        edge: an outline edge of that panel, or None when ``path`` is given.
        path: a polyline strictly inside the panel [m], shape [n, 2] (side b only): where a
            piece is sewn onto the panel's face.
        reverse: run the edge (or path) from its end to its start.
    """

    panel: str
    edge: str | None = None
    path: np.ndarray | None = None
    reverse: bool = False

    def __post_init__(self) -> None:
        if (self.edge is None) == (self.path is None):
            raise SeamError("a seam side names an edge or gives a path, not both or neither",
                            element=f"seam side on panel {self.panel!r}", fix="give edge= or path=")
        if self.path is not None:
            p = np.asarray(self.path, dtype=np.float64).reshape(-1, 2)
            if len(p) < 2 or not np.isfinite(p).all() or (np.linalg.norm(np.diff(p, axis=0), axis=1) < CLOSE_TOL).any():
                raise SeamError("a seam path needs 2 or more distinct finite points",
                                element=f"seam path on panel {self.panel!r}", fix="give the polyline in metres")
            p.setflags(write=False)
            object.__setattr__(self, "path", p)

    @property
    def is_interior(self) -> bool:
        return self.path is not None


@dataclass(frozen=True, eq=False)
class PatternSeam:
    """Side a (an outline edge) sewn to side b (an outline edge or an interior path).

    Point at arc-length fraction f of side a is sewn to the point at fraction f of side b (each
    side run in its own direction, reversed when its ``reverse`` is set).

    Attributes:
        a, b: the two sides.
        gathering: length of side a over that of side b (1 for a plain seam; > 1 gathers a).
        name: for messages.
    """

    a: SeamSide
    b: SeamSide
    gathering: float = 1.0
    name: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.gathering) and self.gathering > 0):
            raise SeamError(f"gathering ratio {self.gathering!r} must be positive", element=self.label,
                            fix="use 1 for a plain seam")
        if self.a.is_interior:
            raise SeamError("side a runs inside a panel", element=self.label,
                            fix="side a must be an outline edge; give the interior path as side b")

    @property
    def label(self) -> str:
        return f"seam {self.name!r}" if self.name else "seam"


def path_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


HOLD_KINDS = ("waist", "underarm", "neck.L", "neck.R")


@dataclass(frozen=True)
class Hold:
    """An outline edge held at a body landmark while the garment is sewn and first settles, then
    let go (GarmentCode's *attachment constraints*, which its designs mark by edge labels):

    - ``"waist"``: the edge is held at the height of the body's waist (a skirt's or trousers'
      waistband, a dress's waist seam: GarmentCode's ``lower_interface``);
    - ``"underarm"``: at the height of the underarm (the top of a strapless bodice,
      ``strapless_top``);
    - ``"neck.L"`` / ``"neck.R"``: kept from going farther out than the side of the neck, on the
      body's left / right (a neckline or a lapel's edge, ``left_collar`` / ``right_collar``);

    a vertex the placement put lower than its landmark (or farther in than the side of the neck)
    is held where it was placed instead.  Only the one coordinate is held, so the cloth still
    closes round the body.  Without it the closing (no friction, so that seams can slide into
    place) lets a loose waistband or a strapless top slip down, a tight waistband ride up, or a
    wide neckline slide off the shoulders, before friction holds it.

    Attributes:
        kind: one of :data:`HOLD_KINDS`.
        panel, edge: the held outline edge.
    """

    kind: str
    panel: str
    edge: str

    def __post_init__(self) -> None:
        if self.kind not in HOLD_KINDS:
            raise PatternError(f"hold kind {self.kind!r} is not known", element=f"hold on {self.panel!r}",
                               fix=f"use one of {', '.join(HOLD_KINDS)}")


@dataclass(frozen=True, eq=False)
class Pattern:
    """A sewing pattern: panels and seams, a default fabric and a layer.

    Attributes:
        name: short name (``"t-shirt"``).
        panels: the pieces; names unique.
        seams: sewn pairs of sides.
        layer: 0 is worn closest to the skin.
        fabric: default fabric of panels that do not name one.
        description: one line for listings.
        holds: outline edges held at body landmarks while sewing (:class:`Hold`).
    """

    name: str
    panels: tuple[PatternPanel, ...]
    seams: tuple[PatternSeam, ...] = ()
    layer: int = 0
    fabric: Fabric = FABRICS["cotton-jersey"]
    description: str = ""
    holds: tuple[Hold, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "panels", tuple(self.panels))
        object.__setattr__(self, "seams", tuple(self.seams))
        object.__setattr__(self, "holds", tuple(self.holds))
        element = f"pattern {self.name!r}"
        if not self.panels:
            raise PatternError("pattern has no panels", element=element, fix="give at least one panel")
        names = [p.name for p in self.panels]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise PatternError(f"panel name {dup!r} is used twice", element=f"panel {dup!r}",
                               fix="give each panel a unique name")
        if not isinstance(self.layer, (int, np.integer)) or self.layer < 0:
            raise PatternError(f"layer {self.layer!r} must be a non-negative integer", element=element,
                               fix="number layers from 0 (closest to the skin)")
        for p in self.panels:
            pl = p.placement
            if pl is not None and (pl.part == "on-panel" or pl.host is not None) and pl.host not in names:
                raise PatternError(f"placement host {pl.host!r} is not a panel of the pattern",
                                   element=f"panel {p.name!r}", fix="name the panel it is sewn onto")
        used: dict[tuple[str, str], str] = {}
        for s in self.seams:
            for side in (s.a, s.b):
                if side.panel not in names:
                    raise SeamError(f"no panel named {side.panel!r}", element=s.label,
                                    fix=f"use one of {', '.join(names)}")
                panel = self.panel(side.panel)
                if side.edge is not None:
                    panel.edge(side.edge)
                    key = (side.panel, side.edge)
                    if key in used:
                        raise SeamError(f"edge {side.edge!r} of panel {side.panel!r} is already sewn by "
                                        f"{used[key]}", element=s.label,
                                        fix="sew each edge once; split the edge to sew its parts to different panels")
                    used[key] = s.label
                else:
                    inside = panel.contains(side.path)
                    if not inside.all():
                        raise SeamError(
                            f"path point {side.path[~inside][0].round(4).tolist()} lies outside panel {side.panel!r}",
                            element=s.label, fix="keep attachment paths strictly inside the host panel",
                        )
            la, lb = self.side_length(s.a), self.side_length(s.b)
            mismatch = abs(la - s.gathering * lb) / max(la, s.gathering * lb)
            if mismatch > SEAM_LENGTH_REL:
                raise SeamError(
                    f"the sides are {la * 100:.2f} cm and {lb * 100:.2f} cm long ({mismatch:.1%} apart; "
                    f"gathering ratio {s.gathering:g}, tolerance {SEAM_LENGTH_REL:.0%})", element=s.label,
                    fix="make the sewn edges the same length, or set the seam's gathering ratio",
                )

        for h in self.holds:
            if h.panel not in names:
                raise PatternError(f"hold {h.kind!r} names no panel of the pattern ({h.panel!r})",
                                   element=f"hold on {h.panel!r}", fix=f"use one of {', '.join(names)}")
            self.panel(h.panel).edge(h.edge)

    def panel(self, name: str) -> PatternPanel:
        for p in self.panels:
            if p.name == name:
                return p
        raise PatternError(f"no panel named {name!r}", element=f"pattern {self.name!r}",
                           fix=f"use one of {', '.join(p.name for p in self.panels)}")

    def side_length(self, side: SeamSide) -> float:
        """Length of a seam side in the pattern [m]."""
        if side.path is not None:
            return path_length(side.path)
        return self.panel(side.panel).edge(side.edge).length

    def panel_fabric(self, panel: PatternPanel) -> Fabric:
        return panel.fabric or self.fabric
