"""Sewing patterns: representation, meshing, the garment library, placement, file formats.

    from bolt.bodies import make_preset
    from bolt.patterns import build_pattern, mesh_pattern, read_garmentcode, read_pattern

    body = make_preset("female-average")
    pattern = build_pattern("t-shirt", body, ease=0.12)        # or read_pattern(path),
    #   read_garmentcode(path, body=body).pattern
    garment, info = mesh_pattern(pattern, edge_length=0.015, body=body)

``garment`` is a :class:`bolt.model.Garment`: panels packed in rows on one sheet in pattern space
(metres), 3D positions placed around the body (nothing inside it), one ``Seam`` per pattern seam
with exactly paired vertices (side a on an outline; side b on an outline or, for pieces sewn
onto a face, inside the host panel).  ``info`` (:class:`MeshInfo`) maps panels and edges to
vertex indices.  ``list_garments()`` lists the library for ``bolt sew --list``.
"""

from .dcc import DccImport, read_dcc_garment, write_dcc_obj, write_dcc_usd
from .garmentcode import GarmentCodeImport, garmentcode_to_pattern, read_garmentcode
from .library import GARMENTS, build_pattern, garment_names, list_garments
from .meshing import MeshInfo, mesh_pattern
from .pattern import (
    Edge,
    Hold,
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
from .svg import pattern_to_svg, write_library_svgs, write_pattern_svg

__all__ = [
    "DccImport",
    "read_dcc_garment",
    "write_dcc_obj",
    "write_dcc_usd",
    "pattern_to_svg",
    "write_library_svgs",
    "write_pattern_svg",
    "GARMENTS",
    "Edge",
    "GarmentCodeImport",
    "Hold",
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
