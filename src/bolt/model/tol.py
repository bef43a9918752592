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
        max_panel_extent: a pattern panel whose bounding-box diagonal exceeds this [m] is taken
            to be in centimetres (or other units).
        max_up_ratio: a body whose extent along x or z is more than this many times its height
            along +Y is taken to be lying down (a Z-up mesh) [-].
        max_mesh_file_bytes: mesh files (OBJ, native garment JSON) larger than this [bytes] are
            refused before parsing: no body or garment Bolt can drape is that large.
    """

    min_triangle_area: float = 1e-12
    seam_length_rel: float = 0.01
    weight_sum: float = 1e-4
    max_body_height: float = 3.0
    min_body_height: float = 0.3
    max_garment_extent: float = 6.0
    max_panel_extent: float = 6.0
    max_up_ratio: float = 2.0
    max_mesh_file_bytes: int = 128 * 2**20


tol = Tolerances()
