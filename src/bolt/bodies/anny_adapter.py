"""Bodies from the Anny parametric model (Z-up in Anny, converted to Bolt's Y-up frame)."""

from __future__ import annotations

import functools
import os
from typing import Mapping

import numpy as np

from ..model import Body, BoltInputError, Skeleton, limit_influences
from .measurements import measure_body

#: Anny phenotype parameters and their defaults (all in [0, 1]).  In Anny, gender 0 is male and
#: 1 female; age 0 is a baby, 1/3 a child of about 11, 2/3 a young adult of 25, 1 an old adult.
PHENOTYPE_DEFAULTS = {
    "gender": 0.5, "age": 2.0 / 3.0, "muscle": 0.5, "weight": 0.5, "height": 0.5, "proportions": 0.5,
}

# Anny's frame: Z up, facing -Y.  Bolt's: Y up, facing +Z.  (x, y, z) -> (x, z, -y).
_ANNY_TO_BOLT = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

#: Bolt's landmark name -> Anny joint whose bind-pose origin marks it.
LANDMARK_JOINTS = {
    "pelvis": "root", "spine-low": "spine05", "spine-mid": "spine03", "chest": "spine01",
    "neck": "neck01", "head": "head",
    "shoulder.L": "upperarm01.L", "shoulder.R": "upperarm01.R",
    "elbow.L": "lowerarm01.L", "elbow.R": "lowerarm01.R",
    "wrist.L": "wrist.L", "wrist.R": "wrist.R",
    "hip.L": "upperleg01.L", "hip.R": "upperleg01.R",
    "knee.L": "lowerleg01.L", "knee.R": "lowerleg01.R",
    "ankle.L": "foot.L", "ankle.R": "foot.R",
}


@functools.lru_cache(maxsize=1)
def anny_model():
    """The Anny model with every local change enabled, built once per process.

    Anny itself caches the expensive construction on disk (``~/.cache/anny``, or
    ``ANNY_CACHE_DIR``), so only the first process on a machine pays about a minute.
    """
    import anny
    import torch  # noqa: F401  (Anny needs it; imported here so `import bolt` stays light)

    return anny.Anny(local_changes="default")


@functools.lru_cache(maxsize=1)
def anny_faces() -> np.ndarray:
    """Anny's triangles (every Anny body shares them), read-only, built once per process."""
    faces = anny_model().get_triangular_faces().cpu().numpy().astype(np.int64)
    faces.setflags(write=False)
    return faces


def anny_skin(max_influences: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Anny's skin weights, at most ``max_influences`` per vertex: (joints, weights)."""
    model = anny_model()
    return limit_influences(
        model.vertex_bone_indices.cpu().numpy().astype(np.int64),
        model.vertex_bone_weights.double().cpu().numpy(),
        max_influences,
    )


def phenotype_labels() -> list[str]:
    return list(PHENOTYPE_DEFAULTS)


def local_change_labels() -> list[str]:
    return list(anny_model().local_change_labels)


def _check_parameters(phenotype: Mapping[str, float], local_changes: Mapping[str, float]) -> None:
    for key, value in phenotype.items():
        if key not in PHENOTYPE_DEFAULTS:
            raise BoltInputError(
                f"unknown phenotype parameter {key!r}", element=f"phenotype {key}",
                fix=f"use one of {', '.join(PHENOTYPE_DEFAULTS)}",
            )
        if not (isinstance(value, (int, float)) and 0.0 <= float(value) <= 1.0):
            raise BoltInputError(
                f"phenotype value {value!r} is outside [0, 1]", element=f"phenotype {key}",
                fix="give a number between 0 and 1",
            )
    if local_changes:
        labels = set(local_change_labels())
        for key, value in local_changes.items():
            if key not in labels:
                close = sorted(label for label in labels if key.split("-")[0] in label)[:6]
                raise BoltInputError(
                    f"unknown local change {key!r}", element=f"local change {key}",
                    fix=f"use an Anny local-change label{' such as ' + ', '.join(close) if close else ''}",
                )
            if not (isinstance(value, (int, float)) and -1.0 <= float(value) <= 1.0):
                raise BoltInputError(
                    f"local change value {value!r} is outside [-1, 1]", element=f"local change {key}",
                    fix="give a number between -1 and 1",
                )


def make_body(
    phenotype: Mapping[str, float] | None = None,
    local_changes: Mapping[str, float] | None = None,
    *,
    name: str = "body",
    max_influences: int = 8,
) -> Body:
    """A rigged body from Anny, in Bolt's frame (metres, +Y up, facing +Z, feet on y = 0).

    Args:
        phenotype: Anny phenotype values in [0, 1] (gender, age, muscle, weight, height,
            proportions); missing keys take :data:`PHENOTYPE_DEFAULTS`.
        local_changes: Anny local changes in [-1, 1], e.g. ``{"stomach-pregnant-incr": 1}``.
        name: the body's name in reports.
        max_influences: skin influences kept per vertex (Anny uses up to 9; Bolt keeps ≤ 8).

    Returns:
        A :class:`Body` with skeleton, skin weights, landmarks and measurements; its provenance
        records the parameters.
    """
    import torch

    phenotype = dict(phenotype or {})
    local_changes = dict(local_changes or {})
    _check_parameters(phenotype, local_changes)
    values = {**PHENOTYPE_DEFAULTS, **{k: float(v) for k, v in phenotype.items()}}
    model = anny_model()
    faces = anny_faces()
    joints, weights = anny_skin(max_influences)
    limb = _limb_of_triangle(faces, joints, weights, model.bone_labels)
    spread = {"legs": 0.0, "arms": 0.0}
    while True:
        with torch.no_grad():
            out = model(
                pose_parameters=_spread_pose(model, spread) if any(spread.values()) else None,
                phenotype_kwargs=values,
                local_changes_kwargs={k: float(v) for k, v in local_changes.items()} or None,
            )
        vertices = out["vertices"][0].double().cpu().numpy() @ _ANNY_TO_BOLT.T
        crossing = _limbs_crossing(vertices, faces, limb)
        widen = [k for k, n in crossing.items() if n and spread[k] < MAX_SPREAD_DEG]
        if not widen:
            break
        for k in widen:
            spread[k] += SPREAD_STEP_DEG
    bone_poses = out["bone_poses"][0].double().cpu().numpy()

    root = bone_poses[0, :3, 3] @ _ANNY_TO_BOLT.T
    shift = np.array([-root[0], -vertices[:, 1].min(), -root[2]])
    vertices = vertices + shift
    to_bolt = np.eye(4)
    to_bolt[:3, :3] = _ANNY_TO_BOLT
    to_bolt[:3, 3] = shift
    bind = to_bolt @ bone_poses

    skeleton = Skeleton(
        joint_names=tuple(model.bone_labels),
        parents=np.asarray(model.bone_parents, dtype=np.int64),
        bind_matrices=bind,
    )
    landmarks = skeleton_landmarks(skeleton)
    provenance = {
        "model": "anny",
        "anny_version": _anny_version(),
        "phenotype": values,
        "local_changes": local_changes,
        "spread_deg": spread,
        "limbs_crossing": crossing,
        "frame": "metres, +Y up, facing +Z, feet on y=0, root joint on x=z=0",
    }
    measurements, extra = measure_body(vertices, faces, landmarks)
    return Body(
        vertices=vertices, faces=faces, skeleton=skeleton, skin_joints=joints, skin_weights=weights,
        landmarks={**landmarks, **extra}, measurements=measurements, provenance=provenance, name=name,
    )


#: A heavy body's thighs (and upper arms and torso) interpenetrate in Anny's rest pose: obese-3's
#: upper legs cross each other at 62 triangle pairs, female-obese-3's arms cross her torso at 103.
#: Cloth between them is then inside the body whatever the drape does (obese-3's trousers kept 22
#: vertices inside the body through every retry).  The legs and the arms are spread, each side
#: by this step [deg] about the joint's own abduction axis, until they no longer cross, at most
#: by :data:`MAX_SPREAD_DEG`; bodies whose limbs are apart keep the rest pose exactly.
SPREAD_STEP_DEG = 2.0
MAX_SPREAD_DEG = 16.0
_SPREAD_BONES = {"legs": ("upperleg01.L", "upperleg01.R"), "arms": ("upperarm01.L", "upperarm01.R")}


def _spread_pose(model, spread: Mapping[str, float]) -> dict:
    """Anny pose parameters rotating each upper leg and upper arm outwards by ``spread`` [deg]
    (about the bone's local axis 1: + moves the left limb to +X, − the right one to −X)."""
    import math

    import torch

    pose = {}
    for key, (left, right) in _SPREAD_BONES.items():
        for bone, sign in ((left, 1.0), (right, -1.0)):
            a = math.radians(sign * spread[key])
            r = torch.eye(4, dtype=torch.float32)[None].clone()
            r[0, 0, 0], r[0, 0, 2], r[0, 2, 0], r[0, 2, 2] = math.cos(a), -math.sin(a), math.sin(a), math.cos(a)
            pose[bone] = r
    return pose


def _limb_of_triangle(faces, joints, weights, bone_labels) -> np.ndarray:
    """Per triangle: 1/2 left/right leg, 3/4 left/right arm (upper and lower, hands left out),
    5 torso, 0 anything else; from the joint with the most weight at its first vertex."""
    names = np.asarray(bone_labels)[joints[np.arange(len(joints)), np.argmax(weights, axis=1)]]
    code = np.zeros(len(names), dtype=np.int8)
    for i, n in enumerate(names):
        side = 1 if n.endswith(".L") else 2 if n.endswith(".R") else 0
        if n.startswith(("upperleg", "lowerleg")) and side:
            code[i] = side
        elif n.startswith(("upperarm", "lowerarm")) and side:
            code[i] = 2 + side
        elif n.startswith(("spine", "root", "pelvis", "breast")):
            code[i] = 5
    return code[faces[:, 0]]


def _limbs_crossing(vertices, faces, limb) -> dict[str, int]:
    """Triangle pairs where the two legs cross each other ("legs") and where an arm crosses the
    torso ("arms")."""
    from ..metrics import mesh_intersections

    out = {}
    for key, (a, b) in (("legs", ((1,), (2,))), ("arms", ((3, 4), (5,)))):
        fa, fb = faces[np.isin(limb, a)], faces[np.isin(limb, b)]
        pairs = mesh_intersections(vertices, fa, vertices, fb) if len(fa) and len(fb) else np.zeros((0, 2), int)
        # neighbours meeting at a shared vertex (the armpit's skin) touch, they do not cross
        shared = (fa[pairs[:, 0]][:, :, None] == fb[pairs[:, 1]][:, None, :]).any(axis=(1, 2))
        out[key] = int((~shared).sum())
    return out


def skeleton_landmarks(skeleton: Skeleton) -> dict[str, np.ndarray]:
    """Bolt's landmarks at the bind-pose origins of an Anny skeleton's joints; empty when the
    skeleton lacks one of Anny's joint names."""
    if not all(joint in skeleton.joint_names for joint in LANDMARK_JOINTS.values()):
        return {}
    bind = skeleton.bind_matrices
    return {key: np.asarray(bind[skeleton.index(joint), :3, 3]) for key, joint in LANDMARK_JOINTS.items()}


def with_landmarks(body: Body) -> Body:
    """An Anny-rigged body read from a file (which keeps no landmarks) with its landmarks (from
    its skeleton) and measurements; ``body`` itself when it has landmarks or no Anny rig."""
    import dataclasses

    if body.landmarks or body.skeleton is None:
        return body
    landmarks = skeleton_landmarks(body.skeleton)
    if not landmarks:
        return body
    measurements, extra = measure_body(body.vertices, body.faces, landmarks)
    return dataclasses.replace(body, landmarks={**landmarks, **extra},
                               measurements={**measurements, **dict(body.measurements)})


def limbs_crossing(body: Body) -> dict[str, int]:
    """Triangle pairs where ``body``'s two legs cross each other ("legs") and where an arm
    crosses its torso ("arms"), for a body rigged with Anny's joint names (others: 0, 0).  A
    body built here has none (:data:`SPREAD_STEP_DEG`); a body from a file may."""
    if not body.is_rigged:
        return {"legs": 0, "arms": 0}
    limb = _limb_of_triangle(body.faces, body.skin_joints, body.skin_weights, body.skeleton.joint_names)
    return _limbs_crossing(body.vertices, body.faces, limb)


def _anny_version() -> str:
    import importlib.metadata

    return importlib.metadata.version("anny")


def anny_cache_dir() -> str:
    return os.environ.get("ANNY_CACHE_DIR", os.path.expanduser("~/.cache/anny"))
