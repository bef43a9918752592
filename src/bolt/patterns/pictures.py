"""PNG pictures of patterns: the 2D panels laid out side by side, each seam in its own colour.

Drawn with PIL (no plotting library).  Seams between two outline edges colour both edges the
same; a piece sewn onto a panel's face colours its edge and the path on its host.
"""

from __future__ import annotations

import colorsys

import numpy as np

from .pattern import Pattern

_LABEL_FILL = {"pocket": (250, 200, 160), "strap": (250, 245, 150), "collar": (200, 220, 250),
               "cuff": (200, 220, 250), "waistband": (200, 220, 250)}


def _seam_colour(k: int, count: int) -> tuple[int, int, int]:
    r, g, b = colorsys.hsv_to_rgb((k * 0.618034) % 1.0, 0.85, 0.85)
    return int(r * 255), int(g * 255), int(b * 255)


def render_pattern(pattern: Pattern, *, pixels_per_metre: float = 600.0, gap: float = 0.05) -> np.ndarray:
    """An RGB image [H, W, 3] uint8 of the pattern's panels, seams coloured, panel names written."""
    from PIL import Image, ImageDraw

    offsets, x = {}, gap
    heights = []
    for p in pattern.panels:
        poly = p.outline
        lo, hi = poly.min(0), poly.max(0)
        offsets[p.name] = np.array([x - lo[0], gap - lo[1]])
        x += hi[0] - lo[0] + gap
        heights.append(hi[1] - lo[1])
    width_m, height_m = x, max(heights) + 2 * gap + 0.04
    s = pixels_per_metre
    img = Image.new("RGB", (int(width_m * s) + 1, int(height_m * s) + 1), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    to_px = lambda pts, name: [(float(u * s), float((height_m - v) * s)) for u, v in pts + offsets[name]]
    for p in pattern.panels:
        draw.polygon(to_px(p.outline, p.name), fill=_LABEL_FILL.get(p.label, (225, 225, 225)), outline=(60, 60, 60))
    for k, seam in enumerate(pattern.seams):
        colour = _seam_colour(k, len(pattern.seams))
        for side in (seam.a, seam.b):
            panel = pattern.panel(side.panel)
            pts = side.path if side.path is not None else panel.edge(side.edge).polyline(48)
            draw.line(to_px(pts, panel.name), fill=colour, width=4)
            start = to_px(pts[:1] if not side.reverse else pts[-1:], panel.name)[0]
            draw.ellipse([start[0] - 5, start[1] - 5, start[0] + 5, start[1] + 5], fill=colour)
    for p in pattern.panels:
        c = to_px(p.outline.mean(0, keepdims=True), p.name)[0]
        draw.text((c[0] - 3 * len(p.name), c[1]), p.name, fill=(0, 0, 0))
    return np.asarray(img)


def save_pattern_png(path, pattern: Pattern, **kwargs) -> None:
    """Write :func:`render_pattern` to ``path`` atomically."""
    from ..render import save_png

    save_png(path, render_pattern(pattern, **kwargs))


def render_placed(garment, body, *, height: int = 480) -> np.ndarray:
    """Front, side and back views [H, W, 3] of a placed garment around ``body``; decorative
    panels in their own colours."""
    from ..render import BODY_COLOR, render

    meshes = [(body.vertices, body.faces, BODY_COLOR)]
    for k, panel in enumerate(garment.panels):
        faces = garment.triangles[garment.triangle_panel == k]
        base = {"strap": (0.95, 0.9, 0.2), "pocket": (0.95, 0.5, 0.15)}.get(panel.label, (0.25, 0.45, 0.85))
        shade = 0.8 + 0.4 * ((k * 0.618) % 1.0)
        meshes.append((garment.vertices, faces, tuple(min(1.0, c * shade) for c in base)))
    views = [render(meshes, view=v, height=height) for v in ("front", "side", "back")]
    tallest = max(v.shape[0] for v in views)
    pad = [np.pad(v, ((0, tallest - v.shape[0]), (0, 0), (0, 0)), constant_values=255) for v in views]
    return np.concatenate(pad, axis=1)


def write_library_pictures(out_dir, body_name: str = "female-average", *, edge_length: float = 0.015) -> list:
    """Write ``pattern_<name>.png`` (2D panels) and ``placed_<name>.png`` (around the body) for
    every library garment; returns the paths."""
    from pathlib import Path

    from ..bodies import make_preset
    from ..render import save_png
    from .library import build_pattern, garment_names
    from .meshing import mesh_pattern

    out = Path(out_dir)
    body = make_preset(body_name)
    paths = []
    for name in garment_names():
        pattern = build_pattern(name, body)
        save_pattern_png(out / f"pattern_{name}.png", pattern, pixels_per_metre=400)
        garment, _ = mesh_pattern(pattern, edge_length=edge_length, body=body)
        save_png(out / f"placed_{name}.png", render_placed(garment, body))
        paths += [out / f"pattern_{name}.png", out / f"placed_{name}.png"]
    return paths


if __name__ == "__main__":  # python -m bolt.patterns.pictures OUT_DIR [BODY]
    import sys

    for p in write_library_pictures(sys.argv[1], *(sys.argv[2:3] or ["female-average"])):
        print(p)
