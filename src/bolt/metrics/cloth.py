"""Seam and strain metrics of a garment in a given 3D configuration."""

from __future__ import annotations

import numpy as np

from ..model import Garment
from ..model.garment import polyline_length


def seam_gaps(garment: Garment, positions: np.ndarray | None = None, *, keep_offsets: bool = True) -> np.ndarray:
    """3D gap of every sewn vertex pair [m], shape [pairs].

    With ``keep_offsets`` the gap is measured against the garment's seam offsets (a pocket sewn
    on at an offset has gap 0 when the offset is kept); otherwise it is the plain distance.
    """
    x = garment.vertices if positions is None else np.asarray(positions, np.float64)
    pairs = garment.seam_pairs
    if len(pairs) == 0:
        return np.zeros(0)
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    if keep_offsets:
        off = garment.seam_offsets
        d = d - (off[pairs[:, 0]] - off[pairs[:, 1]])
    return np.linalg.norm(d, axis=1)


def seam_length_mismatch(garment: Garment, pattern: np.ndarray | None = None) -> np.ndarray:
    """Relative 2D length difference of each seam, |L_a − g·L_b| / max(L_a, g·L_b), shape [seams]."""
    uv = garment.pattern if pattern is None else np.asarray(pattern, np.float64)
    out = []
    for s in garment.seams:
        la, lb = polyline_length(uv, s.side_a), s.gathering * polyline_length(uv, s.side_b)
        out.append(abs(la - lb) / max(la, lb))
    return np.array(out)


def deformation_gradients(garment: Garment, positions: np.ndarray | None = None) -> np.ndarray:
    """F = [x1 − x0, x2 − x0] · Dm⁻¹ per triangle, shape [F, 3, 2] (columns: warp, weft)."""
    x = garment.vertices if positions is None else np.asarray(positions, np.float64)
    t = garment.triangles
    ds = np.stack([x[t[:, 1]] - x[t[:, 0]], x[t[:, 2]] - x[t[:, 0]]], axis=2)
    dm_inv, _ = garment.rest_frames
    return ds @ dm_inv


def triangle_strain(garment: Garment, positions: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-triangle strain of the 2D → 3D map.

    Returns arrays of shape [F]: ``stretch_max`` and ``stretch_min`` (principal stretches,
    1 = rest), ``warp`` and ``weft`` (stretch along the grain and across it) and ``shear``
    (cosine of the angle between the deformed warp and weft directions, 0 = no shear).
    """
    f = deformation_gradients(garment, positions)
    s = np.linalg.svd(f, compute_uv=False)
    warp = np.linalg.norm(f[:, :, 0], axis=1)
    weft = np.linalg.norm(f[:, :, 1], axis=1)
    shear = np.einsum("ij,ij->i", f[:, :, 0], f[:, :, 1]) / (warp * weft)
    return {"stretch_max": s[:, 0], "stretch_min": s[:, 1], "warp": warp, "weft": weft, "shear": shear}


def strain_summary(garment: Garment, positions: np.ndarray | None = None) -> dict[str, float]:
    """Area-weighted summary of :func:`triangle_strain` for reports."""
    st = triangle_strain(garment, positions)
    _, area = garment.rest_frames
    w = area / area.sum()
    return {
        "stretch_max_p95": float(np.percentile(st["stretch_max"], 95)),
        "stretch_min_p05": float(np.percentile(st["stretch_min"], 5)),
        "warp_mean": float(w @ st["warp"]),
        "weft_mean": float(w @ st["weft"]),
        "shear_abs_mean": float(w @ np.abs(st["shear"])),
    }
