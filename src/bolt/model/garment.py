"""Garments: a 3D mesh with its 2D sewing pattern, panels, seams, fabric and layer."""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import mesh
from .errors import BoltInputError, FoldedPatternError, PatternError, SeamError, UnitsError
from .tol import tol
from .units import scale_fix

#: Semantic panel labels Bolt knows.  Decorative ones are dropped from the simulation proxy.
PANEL_LABELS = frozenset(
    {
        "body", "front", "back", "side", "sleeve", "collar", "cuff", "waistband", "hood",
        "leg", "skirt", "yoke", "placket", "lining", "pocket", "strap", "trim", "belt",
    }
)
DECORATIVE_LABELS = frozenset({"pocket", "strap", "trim"})
_HEX_COLOR = re.compile(r"#[0-9a-fA-F]{6}")


@dataclass(frozen=True)
class Fabric:
    """Fabric parameters, per unit of cloth area.

    Attributes:
        name: a short name, e.g. ``"cotton-jersey"``.
        stretch_warp, stretch_weft, stretch_shear: membrane stiffness [N/m] along the warp (the
            pattern's grain direction), the weft (across it) and in shear.
        bend_warp, bend_weft, bend_shear: bending stiffness [N·m] for curvature along the warp,
            the weft and the twist term of eq. (7).
        density: area density [kg/m²].
        thickness: cloth thickness [m], the collision offset between layers.
        friction: Coulomb friction coefficient [-].
        color: the cloth's colour as sRGB hex ``"#rrggbb"``, or None for the preset's colour of
            that name (docs/fabrics.md); it becomes the garment's material in every export.
    """

    name: str
    stretch_warp: float
    stretch_weft: float
    stretch_shear: float
    bend_warp: float
    bend_weft: float
    bend_shear: float
    density: float
    thickness: float
    friction: float = 0.3
    color: str | None = None

    def __post_init__(self) -> None:
        if self.color is not None and not (isinstance(self.color, str) and _HEX_COLOR.fullmatch(self.color)):
            raise BoltInputError(
                f"color = {self.color!r} is not an sRGB hex colour", element=f"fabric {self.name!r}",
                fix='write it as "#rrggbb", e.g. "#2f4a73"',
            )
        for f in dataclasses.fields(self):
            if f.name in ("name", "color"):
                continue
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0):
                raise BoltInputError(
                    f"{f.name} = {value!r} must be a finite, non-negative number",
                    element=f"fabric {self.name!r}", fix="check the fabric's parameters and units",
                )
        if self.density <= 0 or self.thickness <= 0:
            raise BoltInputError(
                "density and thickness must be positive", element=f"fabric {self.name!r}",
                fix="give density in kg/m² (e.g. 0.15) and thickness in metres (e.g. 0.0008)",
            )


#: Fabric presets.  Where each number comes from is in docs/fabrics.md: stretch and shear from
#: the initial slopes of KES-F tensile and shear curves, bending from KES-F bending rigidity B,
#: typical of each fabric class (not measurements of one specific cloth).
FABRICS = {
    f.name: f
    for f in (
        Fabric("cotton-jersey", 800.0, 500.0, 60.0, 2e-6, 1.5e-6, 1e-6, 0.16, 0.0008, 0.35, "#a3a7ad"),
        Fabric("cotton-poplin", 3000.0, 2200.0, 150.0, 6e-6, 5e-6, 3e-6, 0.12, 0.0005, 0.3, "#e9ecef"),
        Fabric("denim", 9000.0, 6000.0, 400.0, 3e-5, 2.5e-5, 1.5e-5, 0.40, 0.0012, 0.4, "#34507a"),
        Fabric("silk", 4000.0, 3000.0, 25.0, 2e-6, 1.5e-6, 1e-6, 0.06, 0.0002, 0.2, "#e6d7b9"),
        Fabric("wool-coat", 6000.0, 5000.0, 100.0, 5e-5, 4e-5, 2e-5, 0.50, 0.0020, 0.45, "#4b4f56"),
        Fabric("polyester", 2500.0, 2500.0, 120.0, 4e-6, 4e-6, 2e-6, 0.10, 0.0004, 0.25, "#2e3b5e"),
        Fabric("spandex", 300.0, 250.0, 30.0, 1e-6, 1e-6, 5e-7, 0.20, 0.0006, 0.5, "#26262b"),
        Fabric("fleece", 600.0, 500.0, 50.0, 1e-5, 1e-5, 6e-6, 0.30, 0.0025, 0.45, "#7d8c9a"),
        Fabric("reflective-tape", 20000.0, 20000.0, 2000.0, 4e-5, 4e-5, 2e-5, 0.25, 0.0006, 0.3, "#c9cdd2"),
    )
}


@dataclass(frozen=True)
class Panel:
    """One pattern piece.

    Attributes:
        name: unique within its garment.
        label: semantic label, one of :data:`PANEL_LABELS`.
        fabric: its fabric.
        grain_angle: angle [rad] of the warp direction from the pattern's +u axis.
    """

    name: str
    label: str
    fabric: Fabric
    grain_angle: float = 0.0

    def __post_init__(self) -> None:
        if self.label not in PANEL_LABELS:
            raise PatternError(
                f"unknown semantic label {self.label!r}", element=f"panel {self.name!r}",
                fix=f"use one of {', '.join(sorted(PANEL_LABELS))}",
            )
        if not np.isfinite(self.grain_angle):
            raise PatternError(
                "grain angle is not finite", element=f"panel {self.name!r}", fix="give the angle in radians"
            )

    @property
    def is_decorative(self) -> bool:
        return self.label in DECORATIVE_LABELS


@dataclass(frozen=True, eq=False)
class Seam:
    """Two sewn polylines, vertex ``side_a[i]`` sewn to ``side_b[i]``.

    Side a runs along a panel outline. Side b runs along an outline too (an edge-to-edge seam),
    or inside a panel, for a piece sewn on top of another (a pocket sewn onto a shirt front: the
    drape keeps the pocket at its seam offset from the front).

    Attributes:
        side_a, side_b: garment vertex indices, ordered along each edge, equal counts.
        gathering: 2D length of side a over that of side b (1 for a plain seam).
        name: optional, for messages.
    """

    side_a: np.ndarray
    side_b: np.ndarray
    gathering: float = 1.0
    name: str = ""

    def __post_init__(self) -> None:
        a = np.array(self.side_a).reshape(-1)
        b = np.array(self.side_b).reshape(-1)
        label = f"seam {self.name!r}" if self.name else "seam"
        if len(a) != len(b):
            raise SeamError(
                f"side a has {len(a)} vertices and side b {len(b)}", element=label,
                fix="mesh both sewn edges with the same number of vertices",
            )
        if len(a) < 2:
            raise SeamError(f"a seam needs at least 2 vertex pairs, got {len(a)}", element=label,
                            fix="remove the seam or give both edges")
        for side in (a, b):
            if not np.issubdtype(side.dtype, np.integer):
                raise SeamError("seam vertex indices are not integers", element=label,
                                fix="write integer vertex indices")
        if not (np.isfinite(self.gathering) and self.gathering > 0):
            raise SeamError(f"gathering ratio {self.gathering!r} must be positive", element=label,
                            fix="use 1 for a plain seam")
        a = a.astype(np.int64)
        b = b.astype(np.int64)
        a.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "side_a", a)
        object.__setattr__(self, "side_b", b)

    @property
    def pairs(self) -> np.ndarray:
        """Sewn vertex pairs, shape [n, 2]."""
        return np.stack([self.side_a, self.side_b], axis=1)


# unit guesses for the fix of a units error: (plausible range, typical size [m]); inches are rarer
_GARMENT_GUESS = dict(lo=0.05, hi=6.0, typical=1.0, penalty={"inches": 1.1, "feet": 3.0})
_PATTERN_GUESS = dict(lo=0.05, hi=24.0, typical=2.0, penalty={"inches": 1.1, "feet": 3.0})
_PANEL_GUESS = dict(lo=0.02, hi=6.0, typical=0.7, penalty={"inches": 1.1, "feet": 3.0})


def polyline_length(points: np.ndarray, indices: np.ndarray) -> float:
    """Length of the polyline through ``points[indices]`` [m]."""
    p = points[indices]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


@dataclass(frozen=True, eq=False)
class Garment:
    """A garment fitted on a body.

    Attributes:
        name: a short name (``"t-shirt"``).
        vertices: 3D positions on the body [m], shape [V, 3].
        pattern: 2D pattern coordinates [m], shape [V, 2]; each vertex belongs to one panel.
        triangles: shape [F, 3], indices into vertices.
        triangle_panel: panel index per triangle, shape [F].
        panels: the pattern pieces.
        seams: sewn vertex pairs between panel boundaries (or within one panel, for darts).
        layer: 0 is worn closest to the body; higher layers go over lower ones.
        file: where it was read from, for messages.
    """

    name: str
    vertices: np.ndarray
    pattern: np.ndarray | None
    triangles: np.ndarray
    triangle_panel: np.ndarray
    panels: tuple[Panel, ...]
    seams: tuple[Seam, ...] = ()
    layer: int = 0
    file: str | None = None

    def __post_init__(self) -> None:
        file = self.file
        v = mesh.as_points(self.vertices, 3, what="vertex", file=file)
        if self.pattern is None:
            raise PatternError(
                "garment has no pattern coordinates", file=file, element=f"garment {self.name!r}",
                fix="export the garment with its 2D pattern as UVs in metres (one UV per vertex), "
                "or import it from its sewing pattern",
            )
        uv = mesh.as_points(self.pattern, 2, what="pattern coordinate", file=file)
        if len(uv) != len(v):
            raise PatternError(
                f"{len(uv)} pattern coordinates for {len(v)} vertices", file=file,
                fix="give exactly one pattern coordinate per vertex",
            )
        self._check_units(v, uv)
        f = mesh.as_triangles(self.triangles, len(v), file=file)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "pattern", uv)
        object.__setattr__(self, "triangles", f)
        object.__setattr__(self, "panels", tuple(self.panels))
        object.__setattr__(self, "seams", tuple(self.seams))
        if not isinstance(self.layer, (int, np.integer)) or self.layer < 0:
            raise PatternError(f"layer {self.layer!r} must be a non-negative integer", file=file,
                               fix="number layers from 0 (closest to the skin)")
        mesh.check_areas(v, f, what="3D", file=file)
        mesh.check_areas(uv, f, what="pattern (2D)", file=file)
        self._check_panels()
        self._check_panel_sizes()
        self._check_folds()
        object.__setattr__(self, "_topology", mesh.edge_topology(f, file=file))
        self._check_seams()

    # -- validation -------------------------------------------------------------------------

    def _check_units(self, v: np.ndarray, uv: np.ndarray) -> None:
        """Refuse a garment whose 3D size or pattern size says it is not in metres (cheap: runs
        before any topology is built)."""
        if not len(v):
            return
        extent = float(np.linalg.norm(v.max(0) - v.min(0)))
        if extent > tol.max_garment_extent:
            raise UnitsError(
                f"garment spans {extent:.4g} units in 3D (bounding-box diagonal); Bolt works in metres "
                f"and refuses garments over {tol.max_garment_extent:g} m",
                file=self.file, element=f"garment {self.name!r}",
                fix=scale_fix(extent, what="the garment", noun="garment", **_GARMENT_GUESS)
                + "; scale its pattern coordinates by the same factor",
            )
        pattern_extent = float(np.linalg.norm(uv.max(0) - uv.min(0)))
        if pattern_extent > tol.max_garment_extent * 4:
            raise UnitsError(
                f"the pattern spans {pattern_extent:.4g} units (bounding-box diagonal of all panels); "
                "Bolt works in metres",
                file=self.file, element=f"garment {self.name!r} pattern",
                fix=scale_fix(pattern_extent, what="the pattern", noun="pattern layout", **_PATTERN_GUESS),
            )

    def _check_panel_sizes(self) -> None:
        """Refuse a panel larger than any garment's: its pattern is not in metres."""
        uv = self.pattern
        vp = self._vertex_panel
        count = len(self.panels)
        lo = np.full((count, 2), np.inf)
        hi = np.full((count, 2), -np.inf)
        np.minimum.at(lo, vp, uv)
        np.maximum.at(hi, vp, uv)
        diag = np.linalg.norm(hi - lo, axis=1)
        big = diag > tol.max_panel_extent
        if big.any():
            p = int(np.argmax(diag))
            w, h = (hi[p] - lo[p]).tolist()
            raise UnitsError(
                f"panel is {w:.4g} x {h:.4g} units in the pattern; Bolt works in metres and no panel "
                f"is over {tol.max_panel_extent:g} m across",
                file=self.file, element=f"panel {self.panels[p].name!r}",
                fix=scale_fix(float(diag[p]), what="the pattern", noun="panel (diagonal)", **_PANEL_GUESS)
                + " (and the 3D positions too, if they are in the same units)",
            )

    def _check_folds(self) -> None:
        """Refuse a panel whose pattern triangles turn both ways: the pattern folds over itself.

        A panel whose triangles all turn clockwise is a mirrored panel, which is allowed (e.g.
        from a DCC tool's UVs); only mixed windings within one panel are a fold.
        """
        sign = mesh.signed_areas(self.pattern, self.triangles) > 0
        tp = self.triangle_panel
        count = len(self.panels)
        total = np.bincount(tp, minlength=count)
        ccw = np.bincount(tp, weights=sign, minlength=count).astype(np.int64)
        mixed = (ccw > 0) & (ccw < total)
        if not mixed.any():
            return
        p = int(np.flatnonzero(mixed)[0])
        minority_ccw = ccw[p] <= total[p] - ccw[p]
        bad = np.flatnonzero((tp == p) & (sign == minority_ccw))
        t = int(bad[0])
        turn, other = ("counter-clockwise", "clockwise") if minority_ccw else ("clockwise", "counter-clockwise")
        raise FoldedPatternError(
            f"the pattern folds over itself: {len(bad)} of {int(total[p])} triangles of the panel turn "
            f"{turn} while the others turn {other} (flipped, overlapping pattern triangles)",
            file=self.file, element=f"panel {self.panels[p].name!r} triangle {t} {self.triangles[t].tolist()}",
            fix="unfold the panel's pattern without overlaps (every triangle of a panel must turn the "
            "same way in 2D; counter-clockwise is the convention); Bolt does not unfold patterns",
        )

    def _check_panels(self) -> None:
        file = self.file
        if not self.panels:
            raise PatternError("garment has no panels", file=file, element=f"garment {self.name!r}",
                               fix="give at least one panel")
        names = [p.name for p in self.panels]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise PatternError(f"panel name {dup!r} is used twice", file=file, element=f"panel {dup!r}",
                               fix="give each panel a unique name")
        tp = np.array(self.triangle_panel).reshape(-1)
        if tp.shape != (len(self.triangles),) or not np.issubdtype(tp.dtype, np.integer):
            raise PatternError(
                f"triangle_panel has {tp.size} entries for {len(self.triangles)} triangles", file=file,
                fix="give one integer panel index per triangle",
            )
        tp = tp.astype(np.int64)
        bad = (tp < 0) | (tp >= len(self.panels))
        if bad.any():
            t = int(np.flatnonzero(bad)[0])
            raise PatternError(
                f"triangle refers to panel {int(tp[t])} but there are {len(self.panels)} panels",
                file=file, element=f"face {t}", fix="fix the panel indices",
            )
        counts = np.bincount(tp, minlength=len(self.panels))
        if (counts == 0).any():
            p = int(np.flatnonzero(counts == 0)[0])
            raise PatternError("panel has no triangles", file=file, element=f"panel {names[p]!r}",
                               fix="remove the empty panel")
        tp.setflags(write=False)
        object.__setattr__(self, "triangle_panel", tp)
        corners = self.triangles.reshape(-1)
        corner_panel = np.repeat(tp, 3)
        lo = np.full(len(self.vertices), len(self.panels), dtype=np.int64)
        hi = np.full(len(self.vertices), -1, dtype=np.int64)
        np.minimum.at(lo, corners, corner_panel)
        np.maximum.at(hi, corners, corner_panel)
        clash = (hi >= 0) & (lo != hi)
        if clash.any():
            vert = int(np.flatnonzero(clash)[0])
            raise PatternError(
                f"vertex {vert} is used by panels {names[lo[vert]]!r} and {names[hi[vert]]!r}",
                file=file, element=f"vertex {vert}",
                fix="split the vertex: each panel needs its own copy, joined to the other by a seam",
            )
        vp = hi
        if (vp < 0).any():
            vert = int(np.flatnonzero(vp < 0)[0])
            raise PatternError(
                f"vertex is not used by any triangle ({int((vp < 0).sum())} such vertices)",
                file=file, element=f"vertex {vert}", fix="remove unused vertices before export",
            )
        vp.setflags(write=False)
        object.__setattr__(self, "_vertex_panel", vp)

    def _check_seams(self) -> None:
        file = self.file
        boundary = np.zeros(len(self.vertices), dtype=bool)
        edges, edge_faces, _ = self._topology
        boundary[edges[edge_faces[:, 1] < 0].reshape(-1)] = True
        for s, seam in enumerate(self.seams):
            label = f"seam {seam.name!r}" if seam.name else f"seam {s}"
            for side_name, side in (("a", seam.side_a), ("b", seam.side_b)):
                bad = (side < 0) | (side >= len(self.vertices))
                if bad.any():
                    raise SeamError(
                        f"side {side_name} refers to vertex {int(side[bad][0])}, outside 0..{len(self.vertices) - 1}",
                        file=file, element=label, fix="fix the seam's vertex indices",
                    )
                if len(np.unique(side)) != len(side):
                    raise SeamError(f"side {side_name} repeats a vertex", file=file, element=label,
                                    fix="list each vertex of a seam side once")
                # side a is an outline edge; side b may run inside its panel, for a piece sewn on
                # top of another (a pocket or a strap on a vest front: the paper's Fig. 6)
                interior = ~boundary[side]
                if side_name == "a" and interior.any():
                    raise SeamError(
                        f"side {side_name} uses vertex {int(side[interior][0])}, which is inside its panel, "
                        "not on its boundary",
                        file=file, element=label, fix="side a of a seam must run along a panel outline (only side b may lie inside a panel, for a piece sewn on top of another); list the outline side first",
                    )
                panels = np.unique(self._vertex_panel[side])
                if len(panels) != 1:
                    raise SeamError(
                        f"side {side_name} runs over panels {[self.panels[p].name for p in panels]}",
                        file=file, element=label, fix="split the seam at the panel corners",
                    )
            if (seam.side_a == seam.side_b).any():
                raise SeamError("a vertex is sewn to itself", file=file, element=label,
                                fix="sew distinct vertices")
            la = polyline_length(self.pattern, seam.side_a)
            lb = polyline_length(self.pattern, seam.side_b)
            mismatch = abs(la - seam.gathering * lb) / max(la, seam.gathering * lb)
            if mismatch > tol.seam_length_rel:
                raise SeamError(
                    f"the sides are {la * 100:.2f} cm and {lb * 100:.2f} cm long in the pattern "
                    f"({mismatch:.1%} apart; gathering ratio {seam.gathering:g}, tolerance "
                    f"{tol.seam_length_rel:.0%})",
                    file=file, element=label,
                    fix="make the sewn edges the same length, or set the seam's gathering ratio",
                )

    # -- derived data (computed once) --------------------------------------------------------

    @property
    def vertex_count(self) -> int:
        return len(self.vertices)

    @property
    def vertex_panel(self) -> np.ndarray:
        """Panel index of each vertex, shape [V]."""
        return self._vertex_panel

    @property
    def topology(self):
        """(edges [E,2], edge_faces [E,2] (-1 = boundary), face_edges [F,3])."""
        return self._topology

    @cached_property
    def seam_pairs(self) -> np.ndarray:
        """All sewn vertex pairs of all seams, shape [n, 2]."""
        if not self.seams:
            return np.zeros((0, 2), dtype=np.int64)
        return np.concatenate([s.pairs for s in self.seams])

    @cached_property
    def seam_group_of(self) -> np.ndarray:
        """For each vertex, the smallest vertex index it is sewn to (itself if not sewn), [V]."""
        out = mesh.connected_groups(self.seam_pairs, self.vertex_count)
        out.setflags(write=False)
        return out

    @cached_property
    def seam_groups(self) -> list[np.ndarray]:
        """Sets of vertices joined by one or more seams (each of size ≥ 2)."""
        labels = self.seam_group_of
        sewn = np.flatnonzero(labels != np.arange(self.vertex_count))
        roots = np.unique(labels[sewn])
        order = np.argsort(labels, kind="stable")
        sorted_labels = labels[order]
        groups = []
        for r in roots:
            lo, hi = np.searchsorted(sorted_labels, [r, r + 1])
            groups.append(order[lo:hi].copy())
        return groups

    @cached_property
    def seam_offsets(self) -> np.ndarray:
        """Offset of each vertex from the centroid of its seam group in this drape [m], [V, 3].

        Zero for unsewn vertices and for seams whose vertices coincide; non-zero for panels
        sewn on at an offset (a pocket on a shirt front), which the simulator keeps.
        """
        labels = self.seam_group_of
        sums = np.zeros_like(self.vertices)
        np.add.at(sums, labels, self.vertices)
        counts = np.bincount(labels, minlength=self.vertex_count).astype(np.float64)
        centroid = sums[labels] / counts[labels][:, None]
        out = self.vertices - centroid
        out.setflags(write=False)
        return out

    @cached_property
    def boundary_loops(self) -> list[np.ndarray]:
        """Closed boundary loops of the garment mesh (the panel outlines), vertex indices."""
        edges, edge_faces, _ = self._topology
        return mesh.boundary_loops(edges, edge_faces, self.triangles)

    @cached_property
    def edge_adjacency(self) -> tuple[np.ndarray, np.ndarray]:
        """(edges [E,2], edge_faces [E,2]): each edge's two triangles, -1 on a boundary."""
        edges, edge_faces, _ = self._topology
        return edges, edge_faces

    @cached_property
    def rest_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-triangle 2D rest frames in the warp/weft basis of the panel's grain.

        Returns:
            dm_inv: inverse of [p1 - p0, p2 - p0] in (warp, weft) coordinates, shape [F, 2, 2];
                the deformation gradient of a 3D triangle is ``[x1 - x0, x2 - x0] @ dm_inv``.
            rest_area: pattern area of each triangle [m²], shape [F].
        """
        angles = np.array([p.grain_angle for p in self.panels])[self.triangle_panel]
        c, s = np.cos(angles), np.sin(angles)
        uv = self.pattern
        e1 = uv[self.triangles[:, 1]] - uv[self.triangles[:, 0]]
        e2 = uv[self.triangles[:, 2]] - uv[self.triangles[:, 0]]
        # project onto warp (c, s) and weft (-s, c)
        dm = np.empty((len(self.triangles), 2, 2))
        dm[:, 0, 0] = c * e1[:, 0] + s * e1[:, 1]
        dm[:, 1, 0] = -s * e1[:, 0] + c * e1[:, 1]
        dm[:, 0, 1] = c * e2[:, 0] + s * e2[:, 1]
        dm[:, 1, 1] = -s * e2[:, 0] + c * e2[:, 1]
        area = 0.5 * np.abs(np.linalg.det(dm))
        dm_inv = np.linalg.inv(dm)
        dm_inv.setflags(write=False)
        area.setflags(write=False)
        return dm_inv, area

    def with_vertices(self, vertices: np.ndarray) -> "Garment":
        """The same garment (pattern, panels, seams) at new 3D positions."""
        return dataclasses.replace(self, vertices=vertices)

    def with_pattern(self, pattern: np.ndarray) -> "Garment":
        """The same garment with new 2D pattern coordinates (e.g. after refit)."""
        return dataclasses.replace(self, pattern=pattern)

    def select_panels(self, keep: np.ndarray) -> tuple["Garment", np.ndarray]:
        """The garment made of the panels where ``keep`` [panels] is true, with the seams that
        join kept vertices only, and the indices of its vertices in this garment."""
        keep = np.asarray(keep, dtype=bool)
        keep_vertex = keep[self.vertex_panel]
        kept = np.flatnonzero(keep_vertex)
        new_index = np.full(self.vertex_count, -1, dtype=np.int64)
        new_index[kept] = np.arange(len(kept))
        keep_tri = keep[self.triangle_panel]
        panel_index = np.full(len(self.panels), -1, dtype=np.int64)
        panel_index[keep] = np.arange(int(keep.sum()))
        seams = tuple(Seam(new_index[s.side_a], new_index[s.side_b], gathering=s.gathering, name=s.name)
                      for s in self.seams if keep_vertex[s.side_a].all() and keep_vertex[s.side_b].all())
        part = Garment(
            name=self.name, vertices=self.vertices[kept], pattern=self.pattern[kept],
            triangles=new_index[self.triangles[keep_tri]], triangle_panel=panel_index[self.triangle_panel[keep_tri]],
            panels=tuple(p for p, k in zip(self.panels, keep) if k), seams=seams, layer=self.layer, file=self.file,
        )
        return part, kept
