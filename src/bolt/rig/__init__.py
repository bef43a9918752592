"""Rig transfer (paper §7): skin weights from the body to every garment by the cloth normals,
posing by linear blend skinning, and the posed check."""

from .pose import (
    ARMS_DOWN,
    POSES,
    WALK,
    JointRotation,
    Pose,
    pose_character,
    posed_report,
    skin_points,
    skinning_matrices,
)
from .weights import (
    RigConfig,
    RigResult,
    dense_weights,
    top_influences,
    transfer_weights,
)

__all__ = [
    "ARMS_DOWN",
    "POSES",
    "WALK",
    "JointRotation",
    "Pose",
    "RigConfig",
    "RigResult",
    "dense_weights",
    "pose_character",
    "posed_report",
    "skin_points",
    "skinning_matrices",
    "top_influences",
    "transfer_weights",
]
