"""Bolt's data model: the contract between stages (metres, seconds, +Y up, +Z forward)."""

from .body import (
    MAX_INFLUENCES,
    Body,
    Skeleton,
    check_same_topology,
    check_skin_weights,
    limit_influences,
    skin_weight_problems,
    transfer_body,
)
from .errors import (
    BoltError,
    BoltInputError,
    DegenerateTriangleError,
    DuplicateFaceError,
    EmptyMeshError,
    FileFormatError,
    FoldedPatternError,
    IndexRangeError,
    MeshError,
    NonFiniteError,
    NonManifoldError,
    OrientationError,
    PatternError,
    SeamError,
    SkeletonError,
    SkinWeightError,
    TopologyMismatchError,
    UnitsError,
)
from .garment import DECORATIVE_LABELS, FABRICS, PANEL_LABELS, Fabric, Garment, Panel, Seam
from .outfit import Character, Outfit
from .tol import Tolerances, tol

__all__ = [
    "MAX_INFLUENCES", "Body", "Skeleton", "check_same_topology", "transfer_body", "check_skin_weights",
    "limit_influences", "skin_weight_problems", "BoltError", "BoltInputError",
    "DegenerateTriangleError", "DuplicateFaceError", "EmptyMeshError", "FileFormatError", "FoldedPatternError",
    "IndexRangeError", "MeshError", "NonFiniteError", "NonManifoldError", "OrientationError", "PatternError",
    "SeamError", "SkeletonError", "SkinWeightError", "TopologyMismatchError", "UnitsError",
    "DECORATIVE_LABELS", "FABRICS", "PANEL_LABELS", "Fabric", "Garment", "Panel", "Seam",
    "Character", "Outfit", "Tolerances", "tol",
]
