"""Pictures of the rig: weight heat maps on a garment, the posed character."""

from __future__ import annotations

import numpy as np

from ..model import Body, Garment
from ..render import BODY_COLOR, GARMENT_COLOR, render

_LEVELS = 24
# a perceptual-ish ramp: dark blue (0) → cyan → yellow → red (1)
_RAMP = np.array([[0.10, 0.15, 0.45], [0.15, 0.55, 0.85], [0.55, 0.85, 0.55], [0.98, 0.85, 0.25],
                  [0.85, 0.15, 0.10]])


def heat_color(value: float) -> tuple[float, float, float]:
    """RGB of a weight in [0, 1] on the blue → red ramp."""
    x = float(np.clip(value, 0, 1)) * (len(_RAMP) - 1)
    i = min(int(x), len(_RAMP) - 2)
    t = x - i
    return tuple(float(c) for c in (1 - t) * _RAMP[i] + t * _RAMP[i + 1])


def heat_meshes(vertices: np.ndarray, faces: np.ndarray, values: np.ndarray) -> list:
    """``render`` meshes colouring each face by the mean of its corner ``values`` [V] in [0, 1]."""
    face_value = np.asarray(values)[faces].mean(axis=1)
    level = np.clip((face_value * _LEVELS).astype(int), 0, _LEVELS - 1)
    return [(vertices, faces[level == k], heat_color((k + 0.5) / _LEVELS)) for k in range(_LEVELS)
            if (level == k).any()]


def captioned(image: np.ndarray, text: str) -> np.ndarray:
    """``image`` with a line of ``text`` drawn above it."""
    from PIL import Image, ImageDraw

    canvas = Image.new("RGB", (image.shape[1], image.shape[0] + 18), (255, 255, 255))
    canvas.paste(Image.fromarray(image), (0, 18))
    ImageDraw.Draw(canvas).text((4, 3), text, fill=(0, 0, 0))
    return np.asarray(canvas)


def _row(images: list[np.ndarray], gap: int = 8) -> np.ndarray:
    height = max(i.shape[0] for i in images)
    parts = []
    for k, image in enumerate(images):
        pad = np.full((height, image.shape[1] + (gap if k else 0), 3), 255, np.uint8)
        pad[:image.shape[0], (gap if k else 0):] = image
        parts.append(pad)
    return np.concatenate(parts, axis=1)


def weight_heatmaps(body: Body, garment: Garment, rig, joints: list[int], *, view: str = "front",
                    height: int = 360, device=None) -> np.ndarray:
    """One picture per joint, side by side: the garment coloured by that joint's weight over the body."""
    dense = rig.dense(body.skeleton.joint_count)
    images = []
    for j in joints:
        meshes = [(body.vertices, body.faces, (0.85, 0.85, 0.85)), *heat_meshes(garment.vertices, garment.triangles,
                                                                                dense[:, j])]
        image = _framed(meshes, garment.vertices, view, height, device)
        images.append(captioned(image, f"{garment.name}: weight of {body.skeleton.joint_names[j]} (blue 0, red 1)"))
    return _row(images)


def _framed(meshes, focus: np.ndarray, view, height, device) -> np.ndarray:
    """Render ``meshes`` cropped to a box around ``focus`` points (body triangles outside are cut)."""
    lo, hi = focus.min(0) - 0.08, focus.max(0) + 0.08
    cut = []
    for v, f, c in meshes:
        inside = ((v[f] >= lo) & (v[f] <= hi)).all(axis=2).any(axis=1)
        if inside.any():
            used, faces = np.unique(f[inside], return_inverse=True)  # the renderer frames on all given points
            cut.append((v[used], faces.reshape(-1, 3), c))
    return render(cut, view=view, height=height, device=device)


def posed_pictures(body: Body, garments: list[Garment], frames: list[tuple[str, np.ndarray, list[np.ndarray]]], *,
                   height: int = 480, device=None) -> np.ndarray:
    """Front views of the character in each of ``frames`` (name, body vertices, garment vertices),
    then a side view of the last; body in skin colour, garments in alternating shades of blue."""
    images = []
    views = [(f, "front") for f in frames] + [(frames[-1], "side")]
    for (name, body_v, garment_vs), view in views:
        meshes = [(body_v, body.faces, BODY_COLOR)]
        for k, (g, v) in enumerate(zip(garments, garment_vs)):
            shade = 0.7 + 0.5 * (k % 2)
            meshes.append((v, g.triangles, tuple(float(min(1.0, c * shade)) for c in GARMENT_COLOR)))
        images.append(captioned(render(meshes, view=view, height=height, device=device), f"{name} ({view})"))
    return _row(images)
