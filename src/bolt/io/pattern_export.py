"""Sewing patterns out, as CAD users take them: JSON, SVG, DXF-AAMA and a PNG preview.

Every writer takes a garment (its ``pattern`` is the pattern written, metres) and optionally a
``source_pattern`` [V, 2] of the same garment before a refit, drawn underneath (SVG, PNG) or
stored beside it (JSON).  Panels are laid out side by side (their pattern coordinates may
overlap: a tube's front and back share theirs); one offset per panel moves both outlines.

DXF follows AAMA/ASTM D6673 conventions in DXF R2000 (see :func:`pattern_dxf`): one BLOCK per
pattern piece inserted in model space, millimetres; layer 1 the piece boundary (closed polyline)
and its ``Piece Name:`` text, 2 turn points, 3 curve points, 4 notches (slits at the ends of
every seam), 7 the grain line, 8 internal lines (a seam side that runs inside a panel), 11
internal cut-outs (holes), 15 annotation text (size, sample size, category, material, quantity).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import Garment, PatternError
from .atomic import write_text_atomic

MM = 1000.0  # pattern metres → millimetres
NOTCH_LENGTH = 0.006  # [m]
PANEL_GAP = 0.05  # [m] between panels in the layout


@dataclass(frozen=True)
class PanelOutline:
    """One panel's outline loops in garment vertex indices.

    Attributes:
        index: panel index in the garment.
        loops: vertex index loops, the outer boundary first (largest area), then holes.
    """

    index: int
    loops: tuple[np.ndarray, ...]


def loop_area(points: np.ndarray) -> float:
    """Signed area of a closed polygon [m²] (positive = counter-clockwise)."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def panel_outlines(garment: Garment, pattern: np.ndarray | None = None) -> list[PanelOutline]:
    """Outline loops of every panel, outer loop first."""
    uv = garment.pattern if pattern is None else pattern
    loops: dict[int, list[np.ndarray]] = {i: [] for i in range(len(garment.panels))}
    for loop in garment.boundary_loops:
        loops[int(garment.vertex_panel[loop[0]])].append(loop)
    out = []
    for i, ls in loops.items():
        ls.sort(key=lambda lp: -abs(loop_area(uv[lp])))
        out.append(PanelOutline(i, tuple(ls)))
    return out


def panel_offsets(garment: Garment, patterns: list[np.ndarray], *, gap: float = PANEL_GAP,
                  row_width: float = 2.0) -> np.ndarray:
    """Layout offsets [m], shape [panels, 2]: panels in rows, left to right, no overlaps.

    The box of a panel covers it in every given pattern (source and refit).
    """
    vp = garment.vertex_panel
    offsets = np.zeros((len(garment.panels), 2))
    x = y = row_h = 0.0
    for i in range(len(garment.panels)):
        pts = np.concatenate([p[vp == i] for p in patterns])
        lo, hi = pts.min(0), pts.max(0)
        w, h = hi - lo
        if x > 0 and x + w > row_width:
            x, y, row_h = 0.0, y - row_h - gap, 0.0
        offsets[i] = (x - lo[0], y - hi[1])  # rows grow downwards
        x += w + gap
        row_h = max(row_h, h)
    return offsets


def grain_line(garment: Garment, pattern: np.ndarray, panel: int, outline: PanelOutline | None = None) -> np.ndarray:
    """Grain line of a panel [m], shape [2, 2]: along the warp through a point inside the piece
    (its centroid, or the triangle centre with the most room along the warp when the centroid
    falls outside a concave piece), 60 % of the panel's extent in that direction, shortened
    where needed so that it stays inside the piece (at most 90 % of the way to the outline on
    either side).  ``outline``: the panel's, when the caller has it (:func:`panel_outlines`)."""
    from ..patterns.pattern import point_in_polygon

    a = garment.panels[panel].grain_angle
    d = np.array([np.cos(a), np.sin(a)])
    if outline is None:
        outline = next(o for o in panel_outlines(garment, pattern) if o.index == panel)
    loops = [pattern[lp] for lp in outline.loops]
    pts = pattern[garment.vertex_panel == panel]
    t = (pts - pts.mean(0)) @ d
    half = 0.3 * (t.max() - t.min())

    def inside(q) -> bool:
        q = np.asarray(q, dtype=np.float64)[None]
        return bool(point_in_polygon(q, loops[0])[0]) and not any(point_in_polygon(q, h)[0] for h in loops[1:])

    def reach(c) -> tuple[float, float]:
        """Distances from c along +d and -d to the nearest outline crossing."""
        fwd, back = np.inf, np.inf
        nrm = np.array([-d[1], d[0]])
        for loop in loops:
            p0, p1 = loop, np.roll(loop, -1, axis=0)
            s0, s1 = (p0 - c) @ nrm, (p1 - c) @ nrm
            cross = (s0 > 0) != (s1 > 0)
            w = s0[cross] / (s0[cross] - s1[cross])
            along = ((p0[cross] + w[:, None] * (p1[cross] - p0[cross])) - c) @ d
            if (along > 0).any():
                fwd = min(fwd, float(along[along > 0].min()))
            if (along < 0).any():
                back = min(back, float(-along[along < 0].max()))
        return fwd, back

    c = pts.mean(0)
    if not inside(c):
        # the triangle centre (strictly inside the piece) with the most room along the warp
        tris = garment.triangles[garment.triangle_panel == panel]
        centres = pattern[tris].mean(axis=1)
        c = max(centres, key=lambda q: min(reach(q)))
    fwd, back = reach(c)
    h = min(half, 0.9 * fwd, 0.9 * back)
    return np.stack([c - h * d, c + h * d])


def notches(garment: Garment, pattern: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """Slit notches at both ends of every seam side on an outline: (panel, [2, 2] segment [m])
    from the outline point inwards, perpendicular to the outline."""
    uv = pattern
    where: dict[int, tuple[int, int, int]] = {}  # vertex → (prev, next, orientation sign)
    for outline in panel_outlines(garment, uv):
        for loop in outline.loops:
            sign = 1 if loop_area(uv[loop]) > 0 else -1
            for k, v in enumerate(loop):
                where.setdefault(int(v), (int(loop[k - 1]), int(loop[(k + 1) % len(loop)]), sign))
    out, seen = [], set()
    for seam in garment.seams:
        for side in (seam.side_a, seam.side_b):
            for v in (int(side[0]), int(side[-1])):
                if v in seen or v not in where:
                    continue
                seen.add(v)
                prev, nxt, sign = where[v]
                tangent = uv[nxt] - uv[prev]
                tangent /= max(np.linalg.norm(tangent), 1e-12)
                inward = sign * np.array([-tangent[1], tangent[0]])  # interior on the left of a CCW loop
                out.append((int(garment.vertex_panel[v]), np.stack([uv[v], uv[v] + NOTCH_LENGTH * inward])))
    return out


def interior_seam_lines(garment: Garment) -> list[tuple[int, np.ndarray]]:
    """Seam sides that run inside a panel (placement lines): (panel, vertex indices)."""
    edges, edge_faces = garment.edge_adjacency
    boundary = np.zeros(garment.vertex_count, dtype=bool)
    boundary[edges[edge_faces[:, 1] < 0].reshape(-1)] = True
    return [(int(garment.vertex_panel[s.side_b[0]]), s.side_b) for s in garment.seams if not boundary[s.side_b].all()]


def _check_source(garment: Garment, source_pattern) -> np.ndarray | None:
    if source_pattern is None:
        return None
    sp = np.asarray(source_pattern, dtype=np.float64)
    if sp.shape != garment.pattern.shape or not np.isfinite(sp).all():
        raise PatternError(f"source pattern has shape {sp.shape} (finite: {bool(np.isfinite(sp).all())}), "
                           f"expected finite {garment.pattern.shape}", element=f"garment {garment.name!r}",
                           fix="pass the pattern of the same garment before the refit")
    return sp


# -- JSON -----------------------------------------------------------------------------------


def pattern_to_dict(garment: Garment, source_pattern: np.ndarray | None = None) -> dict:
    """The pattern as a JSON-ready dict (format ``bolt-pattern`` version 1, metres)."""
    sp = _check_source(garment, source_pattern)
    uv = garment.pattern
    panels = []
    for outline in panel_outlines(garment):
        p = garment.panels[outline.index]
        entry = {
            "name": p.name, "label": p.label, "fabric": p.fabric.name, "grain_angle": p.grain_angle,
            "outline": uv[outline.loops[0]].tolist(), "holes": [uv[lp].tolist() for lp in outline.loops[1:]],
            "outline_vertices": outline.loops[0].tolist(),
            "grain_line": grain_line(garment, uv, outline.index, outline).tolist(),
            "area": abs(loop_area(uv[outline.loops[0]])) - sum(abs(loop_area(uv[lp])) for lp in outline.loops[1:]),
        }
        if sp is not None:
            entry["source_outline"] = sp[outline.loops[0]].tolist()
        panels.append(entry)
    d = {
        "format": "bolt-pattern", "version": 1, "units": "m", "garment": garment.name,
        "panels": panels,
        "seams": [{"name": s.name, "side_a": s.side_a.tolist(), "side_b": s.side_b.tolist(),
                   "gathering": s.gathering} for s in garment.seams],
        "notches": [{"panel": garment.panels[p].name, "segment": seg.tolist()} for p, seg in notches(garment, uv)],
        "pattern": uv.tolist(),
    }
    if sp is not None:
        d["source_pattern"] = sp.tolist()
    return d


def write_pattern_json(path: str | Path, garment: Garment, source_pattern: np.ndarray | None = None) -> None:
    write_text_atomic(path, json.dumps(pattern_to_dict(garment, source_pattern)))


# -- SVG ------------------------------------------------------------------------------------


def seam_colour(k: int) -> str:
    """A distinct colour for seam k (golden-ratio hues), as ``#rrggbb``."""
    import colorsys

    r, g, b = colorsys.hsv_to_rgb((k * 0.618034) % 1.0, 0.85, 0.8)
    return f"#{int(r * 255):02x}{int(g * 255):02x}{int(b * 255):02x}"


def _seam_marks(garment: Garment, uv: np.ndarray, xy, escape) -> list[str]:
    """Each seam's two sides as polylines in the seam's colour, its number written beside the
    middle of both sides (towards the panel's centre), its name as the tooltip."""
    vp = garment.vertex_panel
    out = []
    for k, seam in enumerate(garment.seams):
        colour = seam_colour(k)
        title = escape(seam.name or f"seam {k + 1}")
        out.append(f'<g class="seam" id="seam-{k + 1}"><title>{title}</title>')
        for side in (seam.side_a, seam.side_b):
            panel = int(vp[side[0]])
            x, y = xy(uv[side], panel)
            out.append(f'<polyline class="seam-side" stroke="{colour}" points="'
                       + " ".join(f"{a:.3f},{b:.3f}" for a, b in zip(x, y)) + '"/>')
            mid = uv[side[len(side) // 2]]
            towards = uv[vp == panel].mean(0) - mid
            at = mid + 0.007 * towards / max(float(np.linalg.norm(towards)), 1e-12)
            tx, ty = xy(at, panel)
            out.append(f'<text class="seam-mark" fill="{colour}" x="{float(tx):.3f}" y="{float(ty) + 3:.3f}">'
                       f"{k + 1}</text>")
        out.append("</g>")
    return out


def pattern_svg(garment: Garment, source_pattern: np.ndarray | None = None, *, marks: bool = False) -> str:
    """SVG in millimetres: refit outlines (solid), source outlines (dashed), grain lines with an
    arrow head, seam notches, panel labels.  +v of the pattern points up in the picture.

    Args:
        marks: also draw every seam's two sides in the seam's own colour with its number beside
            both (matching marks, as on a paper pattern), and each panel's semantic label and
            fabric under its name.  Off by default (the refit export's picture).
    """
    from xml.sax.saxutils import escape

    sp = _check_source(garment, source_pattern)
    uv = garment.pattern
    patterns = [uv] if sp is None else [uv, sp]
    off = panel_offsets(garment, patterns)
    vp = garment.vertex_panel

    def xy(p, panel):
        q = (p + off[panel]) * MM
        return q[..., 0], -q[..., 1]

    def path(points, panel):
        x, y = xy(points, panel)
        return "M " + " L ".join(f"{a:.3f},{b:.3f}" for a, b in zip(x, y)) + " Z"

    all_pts = np.concatenate([p + off[vp] for p in patterns]) * MM
    lo, hi = all_pts.min(0) - 20, all_pts.max(0) + 20
    w, h = hi - lo
    body = []
    for outline in panel_outlines(garment):
        i = outline.index
        name = escape(garment.panels[i].name)
        body.append(f'<g id="panel-{i}" class="panel"><title>{name}</title>')
        if sp is not None:
            for loop in outline.loops:
                body.append(f'<path class="source" d="{path(sp[loop], i)}"/>')
        for loop in outline.loops:
            body.append(f'<path class="refit" d="{path(uv[loop], i)}"/>')
        g = grain_line(garment, uv, i, outline)
        (x0, x1), (y0, y1) = xy(g, i)
        body.append(f'<line class="grain" x1="{x0:.3f}" y1="{y0:.3f}" x2="{x1:.3f}" y2="{y1:.3f}" '
                    'marker-end="url(#arrow)"/>')
        cx, cy = xy(uv[vp == i].mean(0), i)
        body.append(f'<text class="label" x="{float(cx):.3f}" y="{float(cy) - 8:.3f}">{name}</text>')
        if marks:
            p = garment.panels[i]
            body.append(f'<text class="sublabel" x="{float(cx):.3f}" y="{float(cy) + 6:.3f}">'
                        f"{escape(p.label)} · {escape(p.fabric.name)}</text>")
        body.append("</g>")
    for panel, seg in notches(garment, uv):
        (x0, x1), (y0, y1) = xy(seg, panel)
        body.append(f'<line class="notch" x1="{x0:.3f}" y1="{y0:.3f}" x2="{x1:.3f}" y2="{y1:.3f}"/>')
    for panel, side in interior_seam_lines(garment):
        x, y = xy(uv[side], panel)
        body.append('<polyline class="internal" points="' + " ".join(f"{a:.3f},{b:.3f}" for a, b in zip(x, y)) + '"/>')
    if marks:
        body += _seam_marks(garment, uv, xy, escape)
    style = (".source{fill:none;stroke:#999;stroke-width:0.8;stroke-dasharray:4 3}"
             ".refit{fill:#dfe8f5;fill-opacity:0.5;stroke:#1f4e9c;stroke-width:1}"
             ".grain{stroke:#b03030;stroke-width:0.8}.notch{stroke:#000;stroke-width:1}"
             ".internal{fill:none;stroke:#2a8a2a;stroke-width:0.8;stroke-dasharray:2 2}"
             ".label{font-family:sans-serif;font-size:12px;text-anchor:middle;fill:#222}")
    if marks:
        style += (".seam-side{fill:none;stroke-width:2.2;stroke-opacity:0.85}"
                  ".seam-mark{font-family:sans-serif;font-size:9px;font-weight:bold;text-anchor:middle}"
                  ".sublabel{font-family:sans-serif;font-size:9px;text-anchor:middle;fill:#555}")
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1f}mm" height="{h:.1f}mm" '
        f'viewBox="{lo[0]:.3f} {-hi[1]:.3f} {w:.3f} {h:.3f}">\n'
        f'<title>{escape(garment.name)} pattern (mm)</title>\n<style>{style}</style>\n'
        '<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="6" markerHeight="6" '
        'orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#b03030"/></marker></defs>\n'
        + "\n".join(body) + "\n</svg>\n"
    )


def write_pattern_svg(path: str | Path, garment: Garment, source_pattern: np.ndarray | None = None, *,
                      marks: bool = False) -> None:
    write_text_atomic(path, pattern_svg(garment, source_pattern, marks=marks))


# -- DXF-AAMA -------------------------------------------------------------------------------

AAMA_LAYERS = {"1": "boundary", "2": "turn points", "3": "curve points", "4": "notches", "7": "grain line",
               "8": "internal lines", "11": "internal cut-outs", "15": "annotation text"}
#: An outline vertex where the boundary turns by more than this is a turn point (a corner) [deg];
#: one where it turns by less than CURVE_ANGLE lies on a straight line and is neither.
TURN_ANGLE = 20.0
CURVE_ANGLE = 0.5


def outline_points(loop_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the turn points (corners: the outline turns by more than :data:`TURN_ANGLE`)
    and of the curve points (turns between :data:`CURVE_ANGLE` and that) of a closed loop."""
    prev, nxt = np.roll(loop_xy, 1, axis=0), np.roll(loop_xy, -1, axis=0)
    u, w = loop_xy - prev, nxt - loop_xy
    cos = np.einsum("ij,ij->i", u, w) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1), 1e-15)
    turn = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return np.flatnonzero(turn > TURN_ANGLE), np.flatnonzero((turn > CURVE_ANGLE) & (turn <= TURN_ANGLE))


def pattern_dxf(garment: Garment, *, size: str | None = None, sample_size: str | None = None):
    """The pattern as an ezdxf document: DXF-AAMA (ASTM D6673 layers) in DXF R2000, millimetres.

    One BLOCK per piece, named as the piece, inserted in model space; in it: layer 1 the
    boundary (closed polyline) and the ``Piece Name:`` text, 2 turn points and 3 curve points
    (POINTs on the boundary's vertices, :func:`outline_points`), 4 notches, 7 the grain line
    (inside the piece), 8 internal lines, 11 internal cut-outs, 15 the annotation text
    (``Size:``, ``Sample Size:``, ``Category:``, ``Material:``, ``Quantity:``).  The header says
    millimetres (``$INSUNITS`` 4, ``$MEASUREMENT`` 1) and holds the drawing's extents.

    Args:
        size: the size the pattern is for (a refit: the target body's name); the garment's
            name when not given.
        sample_size: the size it was graded from (a refit: the source body's name); the same
            as ``size`` when not given.
    """
    import ezdxf

    uv = garment.pattern
    doc = ezdxf.new("R2000", units=4)  # $INSUNITS 4 (mm), $MEASUREMENT 1 (metric)
    for name in AAMA_LAYERS:
        doc.layers.add(name)
    msp = doc.modelspace()
    off = panel_offsets(garment, [uv])
    by_panel: dict[int, list[np.ndarray]] = {}
    for panel, seg in notches(garment, uv):
        by_panel.setdefault(panel, []).append(seg)
    internal: dict[int, list[np.ndarray]] = {}
    for panel, side in interior_seam_lines(garment):
        internal.setdefault(panel, []).append(side)
    size = size or garment.name
    sample_size = sample_size or size
    used: set[str] = set()
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    mm = lambda pts: [tuple(map(float, q)) for q in np.asarray(pts) * MM]  # noqa: E731
    for outline in panel_outlines(garment):
        i = outline.index
        p = garment.panels[i]
        block_name = _block_name(p.name, used)
        blk = doc.blocks.new(block_name)
        outer = uv[outline.loops[0]]
        blk.add_polyline2d(mm(outer), close=True, dxfattribs={"layer": "1"})
        turns, curves = outline_points(outer)
        for layer, idx in (("2", turns), ("3", curves)):
            for q in mm(outer[idx]):
                blk.add_point(q, dxfattribs={"layer": layer})
        for loop in outline.loops[1:]:
            blk.add_polyline2d(mm(uv[loop]), close=True, dxfattribs={"layer": "11"})
        g = mm(grain_line(garment, uv, i, outline))
        blk.add_line(g[0], g[1], dxfattribs={"layer": "7"})
        for seg in by_panel.get(i, []):
            s = mm(seg)
            blk.add_line(s[0], s[1], dxfattribs={"layer": "4"})
        for side in internal.get(i, []):
            blk.add_polyline2d(mm(uv[side]), dxfattribs={"layer": "8"})
        c = mm(uv[garment.vertex_panel == i].mean(0, keepdims=True))[0]
        texts = (f"Piece Name: {block_name}", f"Size: {size}", f"Sample Size: {sample_size}",
                 f"Category: {p.label}", f"Material: {p.fabric.name}", "Quantity: 1")
        for k, text in enumerate(texts):
            layer = "1" if k == 0 else "15"
            blk.add_text(text, dxfattribs={"layer": layer, "height": 8.0, "insert": (c[0], c[1] - 12.0 * k)})
        msp.add_blockref(block_name, tuple(map(float, off[i] * MM)))
        placed = (outer + off[i]) * MM
        lo, hi = np.minimum(lo, placed.min(0)), np.maximum(hi, placed.max(0))
    msp.add_text(f"Style Name: {garment.name}", dxfattribs={"layer": "15", "height": 10.0, "insert": (0.0, 40.0)})
    msp.add_text("Units: METRIC", dxfattribs={"layer": "15", "height": 10.0, "insert": (0.0, 25.0)})
    # the style texts sit at x = 0 above the pieces
    lo, hi = np.minimum(lo, [0.0, 0.0]), np.maximum(hi, [0.0, 50.0])
    # ezdxf writes the header's extents from the model space's on saving
    msp.dxf.extmin = (float(lo[0]), float(lo[1]), 0.0)
    msp.dxf.extmax = (float(hi[0]), float(hi[1]), 0.0)
    return doc


def _block_name(name: str, used: set[str]) -> str:
    """The piece's name as its block's name: DXF table names may not hold ``<>/\\":;?*|=`` (and
    no leading or trailing space); those characters become ``_``, and a repeated name is
    numbered."""
    bad = set('<>/\\":;?*|=`')
    base = "".join("_" if ch in bad or ord(ch) < 32 else ch for ch in name).strip() or "piece"
    out, k = base, 1
    while out in used:
        k += 1
        out = f"{base}_{k}"
    used.add(out)
    return out


def write_pattern_dxf(path: str | Path, garment: Garment, *, size: str | None = None,
                      sample_size: str | None = None) -> None:
    """Write :func:`pattern_dxf` atomically."""
    stream = io.StringIO()
    pattern_dxf(garment, size=size, sample_size=sample_size).write(stream)
    write_text_atomic(path, stream.getvalue())


# -- PNG ------------------------------------------------------------------------------------


def render_pattern(garment: Garment, source_pattern: np.ndarray | None = None, *, width: int = 1200):
    """A PIL image of the pattern: refit mesh (light), source outline (grey), refit outline
    (blue), grain lines (red, dot at the head), placement lines of pieces sewn inside a panel
    (green), notches (black), labels."""
    from PIL import Image, ImageDraw

    sp = _check_source(garment, source_pattern)
    uv = garment.pattern
    patterns = [uv] if sp is None else [uv, sp]
    off = panel_offsets(garment, patterns)
    vp = garment.vertex_panel
    pts = np.concatenate([p + off[vp] for p in patterns])
    lo, hi = pts.min(0), pts.max(0)
    margin = 30
    scale = (width - 2 * margin) / max(hi[0] - lo[0], 1e-9)
    height = int((hi[1] - lo[1]) * scale) + 2 * margin
    img = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(img)

    def px(p, panel):
        q = p + off[panel]
        return [(float(margin + (a - lo[0]) * scale), float(margin + (hi[1] - b) * scale)) for a, b in np.atleast_2d(q)]

    tri_panel = garment.triangle_panel
    for t, tri in enumerate(garment.triangles):
        draw.polygon(px(uv[tri], tri_panel[t]), fill=(225, 234, 248), outline=(190, 200, 220))
    for outline in panel_outlines(garment):
        i = outline.index
        for loop in outline.loops:
            closed = np.append(loop, loop[0])
            if sp is not None:
                draw.line(px(sp[closed], i), fill=(150, 150, 150), width=3)
            draw.line(px(uv[closed], i), fill=(31, 78, 156), width=2)
        g = px(grain_line(garment, uv, i, outline), i)
        draw.line(g, fill=(176, 48, 48), width=2)
        draw.ellipse([g[1][0] - 4, g[1][1] - 4, g[1][0] + 4, g[1][1] + 4], fill=(176, 48, 48))
        c = px(uv[vp == i].mean(0), i)[0]
        draw.text((c[0] + 6, c[1] - 14), garment.panels[i].name, fill=(20, 20, 20))
    for panel, side in interior_seam_lines(garment):
        draw.line(px(uv[side], panel), fill=(42, 138, 42), width=2)
    for panel, seg in notches(garment, uv):
        draw.line(px(seg, panel), fill=(0, 0, 0), width=3)
    return img


def write_pattern_png(path: str | Path, garment: Garment, source_pattern: np.ndarray | None = None,
                      *, width: int = 1200) -> None:
    from .atomic import write_bytes_atomic

    buf = io.BytesIO()
    render_pattern(garment, source_pattern, width=width).save(buf, format="PNG")
    write_bytes_atomic(path, buf.getvalue())
