"""A Bolt garment's pattern (a refit one, say) written back as a GarmentCode specification.

GarmentCode describes a panel by the 2D vertices of its outline (centimetres), straight or
curved edges between them (a quadratic or cubic Bézier in coordinates relative to the edge)
and a rigid 3D placement (``translation`` in cm, ``rotation`` as XYZ Euler degrees); a stitch
sews one whole edge to one whole edge. A Bolt pattern is a triangle mesh's 2D coordinates, so
the writer:

- takes each panel's outline (counter-clockwise, as GarmentCode lists it seen from outside);
- cuts it at the ends of every seam side, so that each seam side is one GarmentCode edge and each
  seam one stitch: a straight edge where the side is straight within ``tolerance``, else the
  least-squares cubic Bézier through it (its end points held); the outline between seams is
  fitted by as few edges as keep it within ``tolerance`` (split where it strays most);
- places each panel by the rigid transform that best maps its flat pattern onto its 3D shape
  (least squares, a proper rotation), so GarmentCode lays the panels out where they are worn;
- keeps what GarmentCode has no field for in a ``"bolt"`` object at the top of the spec
  (:data:`EXTRAS`): the garment's name and layer, the fabrics (colours included), each panel's
  Bolt label, fabric and grain, each stitch's seam name, direction and gathering ratio.
  GarmentCode ignores it; :func:`bolt.patterns.read_garmentcode` restores it, so
  Bolt → GarmentCode → Bolt gives back the same panels, labels, fabrics, layer and seams.

GarmentCode's own ``label`` (the body part for its segmentation) is ``arm`` for sleeves and
cuffs, ``leg`` for legs and skirts, ``body`` otherwise.

What GarmentCode cannot hold is refused, naming it, rather than dropped: a panel with a hole,
a seam sewn inside a panel (a pocket onto a front), a seam all round an outline.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import Garment, PatternError, SeamError

#: the key of Bolt's extras in the spec, and their format
EXTRAS = "bolt"
EXTRAS_FORMAT = "bolt-garmentcode-extras"
EXTRAS_VERSION = 1
#: GarmentCode's body-part label of each Bolt label that is not "body"
GC_LABELS = {"sleeve": "arm", "cuff": "arm", "leg": "leg", "skirt": "leg"}
_CM = 100.0
#: least-squares rounds of a cubic fit, each re-projecting the points on the curve
FIT_ROUNDS = 12


@dataclass
class GarmentCodeExport:
    """A garment as a GarmentCode spec.

    Attributes:
        spec: the JSON object (``pattern``, ``properties`` and Bolt's extras).
        deviation_m: the largest distance [m] of the written outlines from the garment's pattern.
        seam_deviation_m: the largest of it on a seam side (one edge each, so not split to fit).
        notes: what the export decided.
    """

    spec: dict
    deviation_m: float
    seam_deviation_m: float
    notes: list[str] = field(default_factory=list)


def garment_to_garmentcode(garment: Garment, *, pattern: np.ndarray | None = None,
                           tolerance: float = 0.001) -> GarmentCodeExport:
    """``garment`` with its pattern (default ``garment.pattern``) as a GarmentCode spec (see the
    module docstring); ``tolerance`` [m]: how far an edge may stray from the pattern's outline.

    Raises:
        PatternError: a panel with a hole or an outline GarmentCode cannot take.
        SeamError: a seam sewn inside a panel, or all round an outline.
    """
    from ..io.garment_file import garment_metadata
    from ..io.pattern_export import loop_area, panel_outlines

    uv = np.asarray(garment.pattern if pattern is None else pattern, dtype=np.float64)
    loops = {}
    for outline in panel_outlines(garment, uv):
        name = garment.panels[outline.index].name
        if len(outline.loops) != 1:
            raise PatternError(f"panel has {len(outline.loops) - 1} hole(s); GarmentCode's panels have none",
                               element=f"panel {name!r}",
                               fix="write the pattern as Bolt JSON, SVG or DXF-AAMA, which keep holes")
        loop = np.asarray(outline.loops[0], dtype=np.int64)
        loops[outline.index] = loop if loop_area(uv[loop]) > 0 else loop[::-1]
    position = {k: {int(v): i for i, v in enumerate(loop)} for k, loop in loops.items()}

    sides = []  # per seam: ((panel, start position, end position, forward) for side a, for side b)
    for seam in garment.seams:
        found = []
        for label, side in (("a", seam.side_a), ("b", seam.side_b)):
            k = int(garment.vertex_panel[side[0]])
            found.append(_run_on(side, k, loops[k], position[k], seam.name, label, garment.panels[k].name))
        sides.append(found)

    metadata = garment_metadata(garment)
    panels_out, extras_panels = {}, {}
    edge_of = {}  # (panel, start position) -> GarmentCode edge index, for seam sides
    worst, worst_seam = 0.0, 0.0
    for k, loop in loops.items():
        panel = garment.panels[k]
        n = len(loop)
        seam_runs = {start: end for found in sides for (kk, start, end, _) in found if kk == k}
        cuts = sorted({p for s, e in seam_runs.items() for p in (s, e)})
        if not cuts:  # no seam: start anywhere, and at the point farthest from it
            cuts = [0, int(np.argmax(np.linalg.norm(uv[loop] - uv[loop[0]], axis=1)))]
        vertices, edges = [], []
        for c, start in enumerate(cuts):
            end = cuts[(c + 1) % len(cuts)]
            run = np.arange(start, start + (end - start) % n + 1) % n
            points = uv[loop[run]]
            if seam_runs.get(start) == end:
                pieces = [(0, *_fit(points, tolerance))]
                worst_seam = max(worst_seam, pieces[0][2])
                edge_of[(k, start)] = len(edges)
            else:
                pieces = _fit_free(points, tolerance)
            for a, controls, deviation in pieces:
                worst = max(worst, deviation)
                vertices.append(points[a])
                edges.append(controls)
        gc_edges = []
        for i, controls in enumerate(edges):
            e = {"endpoints": [i, (i + 1) % len(edges)]}
            if controls is not None:
                start, end = vertices[i], vertices[(i + 1) % len(edges)]
                d = end - start
                perp = np.array([-d[1], d[0]])
                rel = [[float((c - start) @ d / (d @ d)), float((c - start) @ perp / (d @ d))] for c in controls]
                e["curvature"] = {"type": "cubic", "params": rel}
            gc_edges.append(e)
        rotation, translation = _placement(uv[garment.vertex_panel == k], garment.vertices[garment.vertex_panel == k])
        panels_out[panel.name] = {
            "translation": [float(x) * _CM for x in translation], "rotation": [float(x) for x in rotation],
            "vertices": [[float(x) * _CM, float(y) * _CM] for x, y in vertices], "edges": gc_edges,
            "label": GC_LABELS.get(panel.label, "body")}
        extras_panels[panel.name] = {"label": panel.label, "fabric": panel.fabric.name,
                                     "grain_angle": float(panel.grain_angle)}

    stitches, extras_seams = [], []
    for seam, ((ka, sa, _, fa), (kb, sb, _, fb)) in zip(garment.seams, sides):
        stitches.append([{"panel": garment.panels[ka].name, "edge": edge_of[(ka, sa)]},
                         {"panel": garment.panels[kb].name, "edge": edge_of[(kb, sb)]}])
        extras_seams.append({"name": seam.name, "reverse": bool(fa != fb), "gathering": float(seam.gathering)})
    spec = {
        "pattern": {"panels": panels_out, "stitches": stitches, "panel_order": [p.name for p in garment.panels]},
        "properties": {"curvature_coords": "relative", "normalize_panel_translation": False,
                       "normalized_edge_loops": True, "units_in_meter": 100},
        EXTRAS: {"format": EXTRAS_FORMAT, "version": EXTRAS_VERSION, "name": garment.name,
                 "layer": int(garment.layer), "fabrics": metadata["fabrics"], "panels": extras_panels,
                 "seams": extras_seams},
    }
    notes = [f"outlines within {worst * 1000:.2f} mm of the pattern (seam sides, one edge each: "
             f"{worst_seam * 1000:.2f} mm)"]
    return GarmentCodeExport(spec, worst, worst_seam, notes)


def write_garmentcode(path: str | Path, garment: Garment, **kwargs) -> GarmentCodeExport:
    """Write :func:`garment_to_garmentcode`'s spec to ``path`` atomically; returns the export."""
    from ..io.atomic import write_text_atomic

    out = garment_to_garmentcode(garment, **kwargs)
    write_text_atomic(path, json.dumps(out.spec, indent=1))
    return out


def _run_on(side: np.ndarray, k: int, loop: np.ndarray, position: dict, seam: str, which: str, panel: str):
    """(panel, start and end position on the loop, whether it runs forward) of a seam side."""
    where = f"seam {seam!r} side {which}"
    pos = [position.get(int(v)) for v in side]
    if any(p is None for p in pos):
        raise SeamError(f"side {which} is sewn inside panel {panel!r}; GarmentCode sews edges to edges only",
                        element=where, fix="write the pattern as Bolt JSON, SVG or DXF-AAMA, which keep it")
    n = len(loop)
    step = (pos[1] - pos[0]) % n if len(pos) > 1 else 1
    if step not in (1, n - 1) or any((b - a) % n != step for a, b in zip(pos, pos[1:])):
        raise SeamError(f"side {which} does not run along the outline of panel {panel!r}", element=where,
                        fix="write the pattern as Bolt JSON, which keeps any seam")
    if len(pos) >= n:
        raise SeamError(f"side {which} runs all round panel {panel!r}; a GarmentCode edge has two ends",
                        element=where, fix="split the seam in two")
    forward = step == 1
    start, end = (pos[0], pos[-1]) if forward else (pos[-1], pos[0])
    return k, start, end, forward


def _distance_to_curve(points: np.ndarray, curve: np.ndarray) -> float:
    """Largest distance of ``points`` from the polyline ``curve``."""
    a, b = curve[:-1], curve[1:]
    d = b - a
    t = np.clip(np.einsum("pij,ij->pi", points[:, None] - a[None], d) / np.maximum((d * d).sum(1), 1e-30), 0, 1)
    closest = a[None] + t[..., None] * d[None]
    return float(np.linalg.norm(points[:, None] - closest, axis=2).min(axis=1).max())


def _fit(points: np.ndarray, tolerance: float):
    """One edge through ``points`` (ends held): (None, deviation) for a straight one within
    ``tolerance``, else ([c1, c2], deviation) for the least-squares cubic Bézier."""
    line = _distance_to_curve(points, points[[0, -1]])
    if line <= tolerance or len(points) < 4:
        return None, line
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    t = s / s[-1]  # chord-length parameters, then improved by projecting the points on the curve
    for _ in range(FIT_ROUNDS):
        b = _bernstein(t)
        rhs = points - np.outer(b[:, 0], points[0]) - np.outer(b[:, 3], points[-1])
        controls, *_ = np.linalg.lstsq(b[:, 1:3], rhs, rcond=None)
        ctrl = np.stack([points[0], controls[0], controls[1], points[-1]])
        d1 = 3 * np.diff(ctrl, axis=0)
        d2 = 2 * np.diff(d1, axis=0)
        r = _bernstein(t) @ ctrl - points
        first = _bernstein(t, 2) @ d1
        second = _bernstein(t, 1) @ d2
        step = np.einsum("ij,ij->i", r, first) / np.maximum(
            np.einsum("ij,ij->i", first, first) + np.einsum("ij,ij->i", r, second), 1e-30)
        t = np.clip(t - step, 0.0, 1.0)
        t[0], t[-1] = 0.0, 1.0
    curve = _bernstein(np.linspace(0.0, 1.0, 400)) @ ctrl
    deviation = _distance_to_curve(points, curve)
    return (None, line) if line <= deviation else (controls, deviation)


def _bernstein(t: np.ndarray, degree: int = 3) -> np.ndarray:
    """Bernstein basis of ``degree`` at parameters ``t``, shape [len(t), degree + 1]."""
    from math import comb

    t = np.asarray(t, np.float64)[:, None]
    k = np.arange(degree + 1)[None]
    return np.array([comb(degree, i) for i in range(degree + 1)])[None] * t ** k * (1 - t) ** (degree - k)


def _fit_free(points: np.ndarray, tolerance: float) -> list:
    """Edges through an outline part no seam runs along: as few as keep within ``tolerance``,
    split at the point farthest from the chord; (start index in ``points``, controls, deviation)."""
    controls, deviation = _fit(points, tolerance)
    if deviation <= tolerance or len(points) <= 3:
        return [(0, controls, deviation)]
    chord = points[-1] - points[0]
    normal = np.array([-chord[1], chord[0]]) / max(np.linalg.norm(chord), 1e-30)
    far = int(np.argmax(np.abs((points[1:-1] - points[0]) @ normal))) + 1
    left, right = _fit_free(points[:far + 1], tolerance), _fit_free(points[far:], tolerance)
    return left + [(i + far, c, d) for i, c, d in right]


def _placement(flat: np.ndarray, worn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """XYZ Euler angles [deg] and translation [m] of the proper rigid transform that best maps the
    flat panel (z = 0) onto its worn 3D points (least squares, Kabsch)."""
    from scipy.spatial.transform import Rotation

    p = np.column_stack([flat, np.zeros(len(flat))])
    cp, cq = p.mean(axis=0), worn.mean(axis=0)
    u, _, vt = np.linalg.svd((p - cp).T @ (worn - cq))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return Rotation.from_matrix(r).as_euler("xyz", degrees=True), cq - r @ cp
