"""Resolution presets: ``draft``, ``standard`` and ``high``.

A preset names the cloth's edge length where Bolt meshes a pattern (``bolt sew``) and the
transfer grid's cell where it moves a garment onto another body (``bolt fit``, ``fit`` jobs of
``bolt batch``).  The cells follow the cloth: a cell resolves the field the garment moves by,
and the field must vary over a garment's folds no finer than its own triangles do.

An explicit ``--edge-length`` or ``--cell-size`` (``cell_size`` in a manifest's settings) wins
over the preset.  A fit moves the outfit's garments as they were meshed: a fit at ``high`` of a
garment sewn at ``draft`` keeps its 2.5 cm triangles (:func:`coarser_garments` names them in
the report), so sew the outfit at the quality it is to be fitted at.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import BoltInputError


@dataclass(frozen=True)
class Quality:
    """One preset.

    Attributes:
        name: ``draft``, ``standard`` or ``high``.
        edge_length: cloth edge length where a pattern is meshed [m].
        cell_size: transfer grid cell [m].
    """

    name: str
    edge_length: float
    cell_size: float


QUALITIES = {
    "draft": Quality("draft", edge_length=0.025, cell_size=0.03),
    "standard": Quality("standard", edge_length=0.015, cell_size=0.02),
    "high": Quality("high", edge_length=0.010, cell_size=0.015),
}
DEFAULT_QUALITY = "standard"
#: A garment whose median edge is this much longer than the preset's is named coarser [-].
COARSER = 1.25


def quality(name: str) -> Quality:
    """The preset called ``name``."""
    if name not in QUALITIES:
        raise BoltInputError(f"quality {name!r} is not known", element="quality",
                             fix=f"use one of {', '.join(QUALITIES)}")
    return QUALITIES[name]


def median_edge_length(garment) -> float:
    """Median length [m] of a garment's edges in its pattern (2D, rest lengths: a stretched drape
    does not count)."""
    edges = garment.topology[0]
    return float(np.median(np.linalg.norm(garment.pattern[edges[:, 0]] - garment.pattern[edges[:, 1]], axis=1)))


def coarser_garments(garments, preset: Quality) -> dict[str, float]:
    """The garments meshed coarser than ``preset`` (:func:`median_edge_length` over
    :data:`COARSER` × its edge length): ``{name: median edge [m]}``."""
    out = {}
    for g in garments:
        edge = median_edge_length(g)
        if edge > COARSER * preset.edge_length:
            out[g.name] = round(edge, 4)
    return out
