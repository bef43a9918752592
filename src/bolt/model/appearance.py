"""What a garment looks like: its materials, made from its fabrics and panel labels.

One rule serves every export (GLB, USD) and every render, so a garment has the same colours in
Bolt's pictures, in Blender and in a game engine:

- the garment's main panels get one material per fabric, coloured by the fabric
  (``Fabric.color``, else the colour of the preset of that name, else :data:`DEFAULT_COLOR`);
- its decorative panels (labels in ``DECORATIVE_LABELS``: pockets, straps, trim) get one material
  per label and fabric, so a vest's reflective strips and its pockets are materials of their own;
  a decorative piece of a fabric the main panels also use is drawn :data:`TRIM_SHADE` darker, or it
  could not be told from the panel it is sewn on.

Colours are sRGB in [0, 1] here; glTF and USD store linear values (:func:`srgb_to_linear`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from .garment import FABRICS, Fabric, Garment

#: the body's colour in exports and renders (sRGB)
BODY_RGB = (0.82, 0.66, 0.56)
#: colour of a fabric that has none and no preset of its name (sRGB hex)
DEFAULT_COLOR = "#9a9ea5"
#: factor on the sRGB colour of a decorative piece of the main panels' own fabric
TRIM_SHADE = 0.78


@dataclass(frozen=True)
class Material:
    """One material of a garment.

    Attributes:
        name: Bolt's name, ``garment/fabric`` for main panels, ``garment/label`` for decorative
            ones (``garment/label-fabric`` where one label spans several fabrics).
        color: sRGB in [0, 1].
        panels: indices of the panels it covers.
    """

    name: str
    color: tuple[float, float, float]
    panels: tuple[int, ...]


def hex_to_rgb(text: str) -> tuple[float, float, float]:
    """``"#rrggbb"`` as sRGB floats in [0, 1]."""
    return tuple(int(text[k:k + 2], 16) / 255.0 for k in (1, 3, 5))


def fabric_color(fabric: Fabric) -> tuple[float, float, float]:
    """The fabric's sRGB colour: its own, else its preset's, else :data:`DEFAULT_COLOR`."""
    preset = FABRICS.get(fabric.name)
    return hex_to_rgb(fabric.color or (preset.color if preset is not None else None) or DEFAULT_COLOR)


def srgb_to_linear(rgb) -> tuple[float, ...]:
    """sRGB components in [0, 1] to linear ones (IEC 61966-2-1)."""
    c = np.asarray(rgb, np.float64)
    return tuple(float(x) for x in np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4))


def linear_to_srgb(rgb) -> tuple[float, ...]:
    """Linear components in [0, 1] to sRGB ones (the inverse of :func:`srgb_to_linear`)."""
    c = np.clip(np.asarray(rgb, np.float64), 0.0, 1.0)
    return tuple(float(x) for x in np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055))


def garment_materials(garment: Garment) -> tuple[list[Material], np.ndarray]:
    """The garment's materials (see the module docstring) and each triangle's material index [F]."""
    panels = garment.panels
    main_fabrics = {p.fabric.name for p in panels if not p.is_decorative}
    groups: dict[tuple[str, str], list[int]] = {}
    for k, p in enumerate(panels):
        groups.setdefault(("", p.fabric.name) if not p.is_decorative else (p.label, p.fabric.name), []).append(k)
    label_fabrics = Counter(label for label, _ in groups)  # fabrics per decorative label
    materials = []
    panel_material = np.empty(len(panels), np.int64)
    for (label, fabric_name), members in groups.items():
        fabric = panels[members[0]].fabric
        color = fabric_color(fabric)
        if not label:
            name = f"{garment.name}/{fabric_name}"
        else:
            name = f"{garment.name}/{label}" if label_fabrics[label] == 1 else f"{garment.name}/{label}-{fabric_name}"
            if fabric_name in main_fabrics:
                color = tuple(TRIM_SHADE * c for c in color)
        panel_material[members] = len(materials)
        materials.append(Material(name=name, color=color, panels=tuple(members)))
    return materials, panel_material[garment.triangle_panel]
