"""Metric summaries as JSON-ready dicts, the shape every report.json uses."""

from __future__ import annotations

import numpy as np

from ..model import Body, Garment
from ..model.body import floor_height, skin_weight_problems
from .cloth import seam_gaps, seam_length_mismatch, strain_summary
from .geometry import body_penetration, mesh_intersections, self_intersections


def skin_weight_report(joints: np.ndarray, weights: np.ndarray, joint_count: int) -> dict:
    """Validity of sparse skin weights: problems found and the influence count."""
    problems = skin_weight_problems(np.asarray(joints), np.asarray(weights), joint_count=joint_count)
    return {
        "valid": not problems,
        "invalid_vertices": len(problems),
        "first_problem": None if not problems else {"vertex": problems[0][0], "reason": problems[0][1]},
        "max_influences": int((np.asarray(weights) > 0).sum(axis=1).max()) if len(weights) else 0,
    }


FLOOR_BAND = 0.01
"""Height above the body's lowest point [m] below which a cloth vertex counts as on the floor:
the floor collider's clearance (about 3 mm) and a fold's thickness."""


def garment_report(garment: Garment, body: Body | None = None, lower: list[Garment] = (), *, device=None) -> dict:
    """Penetration into ``body``, cloth triangles crossed by the body's (``body_intersections``:
    a body ridge between cloth vertices), cloth vertices on the floor (``on_floor``: within
    :data:`FLOOR_BAND` of the body's soles), self- and lower-layer intersections, seams and strain."""
    out: dict = {"vertices": garment.vertex_count, "triangles": len(garment.triangles)}
    if body is not None:
        floor = floor_height(body.vertices)
        out["on_floor"] = int((np.asarray(garment.vertices)[:, 1] < floor + FLOOR_BAND).sum())
        out["penetration"] = body_penetration(body.vertices, body.faces, garment.vertices, device=device).summary()
        out["body_intersections"] = int(len(mesh_intersections(garment.vertices, garment.triangles, body.vertices,
                                                               body.faces, device=device)))
    out["self_intersections"] = int(len(self_intersections(garment.vertices, garment.triangles,
                                                           vertex_group=garment.seam_group_of, device=device)))
    out["lower_layer_intersections"] = {
        g.name: int(len(mesh_intersections(garment.vertices, garment.triangles, g.vertices, g.triangles,
                                           device=device)))
        for g in lower
    }
    gaps = seam_gaps(garment)
    mism = seam_length_mismatch(garment)
    out["seam_gap_max_m"] = float(gaps.max()) if len(gaps) else 0.0
    out["seam_length_mismatch_max"] = float(mism.max()) if len(mism) else 0.0
    out["strain"] = strain_summary(garment)
    return out
