"""One home for the tolerances every validator and metric shares (SI units)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Validation tolerances.

    Attributes:
        min_triangle_area: smallest accepted triangle area [m²], in 3D and in the pattern.
        seam_length_rel: accepted relative difference of the two 2D lengths of a seam [-].
        weight_sum: accepted deviation of a vertex's skin weights from a sum of one [-].
        max_body_height: a body taller than this [m] is taken to be in centimetres.
        max_garment_extent: a garment whose bounding-box diagonal exceeds this [m], or a
            pattern wider than this, is taken to be in centimetres.
        min_body_height: a body shorter than this [m] is taken to be in the wrong units.
    """

    min_triangle_area: float = 1e-12
    seam_length_rel: float = 0.01
    weight_sum: float = 1e-4
    max_body_height: float = 3.0
    min_body_height: float = 0.3
    max_garment_extent: float = 6.0


tol = Tolerances()
