"""Sewing patterns: representation, meshing, the garment library, placement, file formats."""

from .garmentcode import GarmentCodeImport, garmentcode_to_pattern, read_garmentcode
from .library import GARMENTS, build_pattern, garment_names, list_garments
from .meshing import MeshInfo, mesh_pattern
from .pattern import (
    Edge,
    Pattern,
    PatternPanel,
    PatternSeam,
    Placement,
    SeamSide,
    arc,
    cubic,
    line,
    quadratic,
)
from .pattern_file import (
    pattern_from_dict,
    pattern_to_dict,
    read_pattern,
    write_pattern,
)
from .pictures import render_pattern, save_pattern_png
from .placement import PlacementConfig, body_envelope, place

__all__ = [
    "GARMENTS",
    "Edge",
    "GarmentCodeImport",
    "MeshInfo",
    "Pattern",
    "PatternPanel",
    "PatternSeam",
    "Placement",
    "PlacementConfig",
    "SeamSide",
    "arc",
    "body_envelope",
    "build_pattern",
    "cubic",
    "garment_names",
    "garmentcode_to_pattern",
    "line",
    "list_garments",
    "mesh_pattern",
    "pattern_from_dict",
    "pattern_to_dict",
    "place",
    "quadratic",
    "read_garmentcode",
    "read_pattern",
    "render_pattern",
    "save_pattern_png",
    "write_pattern",
]
