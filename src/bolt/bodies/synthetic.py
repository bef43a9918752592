"""Bodies of another topology made from Anny, where the truth is known: for the registration's
tests and benchmark (a studio's scan or avatar is not an Anny mesh; these stand in for one).

- :func:`posed_anny`: Anny's vertices in Bolt's frame with the arms and legs spread by given
  angles (a T-pose is about 45° of arm spread beyond Anny's A-pose);
- :func:`other_topology`: a mesh decimated to another vertex count (libigl's edge collapse),
  optionally refined first (a finer mesh than Anny's), with holes cut at the eyes and the mouth
  as a scan has them.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np


def posed_anny(phenotype: Mapping[str, float] | None = None, *, arms_deg: float = 0.0,
               legs_deg: float = 0.0) -> np.ndarray:
    """Anny's vertices [m] (Bolt's frame, feet on y = 0) for ``phenotype``, with each upper arm
    and upper leg turned outwards by ``arms_deg`` / ``legs_deg`` from the rest pose."""
    import torch

    from .anny_adapter import _ANNY_TO_BOLT, PHENOTYPE_DEFAULTS, _spread_pose, anny_model

    model = anny_model()
    with torch.no_grad():
        out = model(pose_parameters=_spread_pose(model, {"arms": arms_deg, "legs": legs_deg}),
                    phenotype_kwargs={**PHENOTYPE_DEFAULTS, **dict(phenotype or {})})
    v = out["vertices"][0].double().numpy() @ _ANNY_TO_BOLT.T
    return v - [0.0, v[:, 1].min(), 0.0]


def other_topology(vertices: np.ndarray, faces: np.ndarray, *, faces_kept: float = 0.5, refine: int = 0,
                   holes: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices, faces)`` remeshed: split ``refine`` times (each 4× the faces, on the same
    surface), then decimated to ``faces_kept`` of the original face count; with ``holes``, the
    faces at the eyes and the mouth removed (for a body standing on y = 0, facing +Z)."""
    import igl

    v, f = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    target = int(len(f) * faces_kept)
    if refine:
        v, f = igl.upsample(v, f, refine)
    v, f, _, _ = igl.decimate(v, f, target)
    if holes:
        top = v[:, 1].max()
        c = v[f].mean(axis=1)
        front = c[:, 2] > np.percentile(v[v[:, 1] > top - 0.25, 2], 90)
        eyes = front & (np.abs(c[:, 1] - (top - 0.115)) < 0.012) & (np.abs(np.abs(c[:, 0]) - 0.032) < 0.015)
        mouth = front & (np.abs(c[:, 1] - (top - 0.185)) < 0.008) & (np.abs(c[:, 0]) < 0.022)
        f = f[~(eyes | mouth)]
        used = np.unique(f)
        remap = np.full(len(v), -1)
        remap[used] = np.arange(len(used))
        v, f = v[used], remap[f]
    return v, f
