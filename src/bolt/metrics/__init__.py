"""Quality metrics used by every stage and every report."""

from ..model.body import skin_weight_problems
from .cloth import deformation_gradients, seam_gaps, seam_length_mismatch, strain_summary, triangle_strain
from .geometry import Penetration, body_penetration, mesh_intersections, self_intersections
from .report import garment_report, skin_weight_report

__all__ = [
    "skin_weight_problems", "deformation_gradients", "seam_gaps", "seam_length_mismatch", "strain_summary",
    "triangle_strain", "Penetration", "body_penetration", "mesh_intersections", "self_intersections",
    "garment_report", "skin_weight_report",
]
