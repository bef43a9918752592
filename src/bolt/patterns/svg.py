"""SVG pictures of sewing patterns: panels, grain lines, seam marks and labels, in millimetres.

The drawing is :func:`bolt.io.pattern_export.pattern_svg` (the refit export's SVG writer) with its
``marks`` on: every seam's two sides in one colour with the seam's number beside both, notches at
the seam ends, each panel's name, semantic label and fabric.  A :class:`Pattern` is meshed flat
first (no body needed), so its curves are drawn as polylines at ``edge_length``.

    from bolt.patterns import build_pattern, write_pattern_svg

    write_pattern_svg("t-shirt.svg", build_pattern("t-shirt", body))
    write_pattern_svg("refit.svg", refit_garment, source_pattern=source.pattern)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model import Garment, PatternError
from .pattern import Pattern

#: Polyline resolution [m] of a pattern's curves in its picture.
SVG_EDGE_LENGTH = 0.01


def _garment_of(pattern_or_garment, edge_length: float) -> Garment:
    if isinstance(pattern_or_garment, Garment):
        return pattern_or_garment
    if isinstance(pattern_or_garment, Pattern):
        from .meshing import mesh_pattern

        garment, _ = mesh_pattern(pattern_or_garment, edge_length=edge_length)
        return garment
    raise PatternError(f"cannot draw a {type(pattern_or_garment).__name__}", element="pattern picture",
                       fix="pass a bolt.patterns.Pattern or a bolt.model.Garment")


def pattern_to_svg(pattern_or_garment: Pattern | Garment, *, source_pattern: np.ndarray | None = None,
                   edge_length: float = SVG_EDGE_LENGTH) -> str:
    """The SVG text (millimetres, +v up) of a pattern or of a garment's pattern.

    Args:
        pattern_or_garment: a sewing pattern, or a garment (its ``pattern`` [m] is drawn).
        source_pattern: for a garment, its pattern [V, 2] before a refit, drawn dashed beneath.
        edge_length: polyline resolution [m] of a Pattern's curves.
    """
    from ..io.pattern_export import pattern_svg

    return pattern_svg(_garment_of(pattern_or_garment, edge_length), source_pattern, marks=True)


def write_pattern_svg(path: str | Path, pattern_or_garment: Pattern | Garment, *,
                      source_pattern: np.ndarray | None = None, edge_length: float = SVG_EDGE_LENGTH) -> None:
    """Write :func:`pattern_to_svg` to ``path`` atomically."""
    from ..io.atomic import write_text_atomic

    write_text_atomic(path, pattern_to_svg(pattern_or_garment, source_pattern=source_pattern,
                                           edge_length=edge_length))


def write_library_svgs(out_dir, body_name: str = "female-average") -> list[Path]:
    """Write ``pattern_<name>.svg`` for every library garment sized for a preset body; returns
    the paths."""
    from ..bodies import make_preset
    from .library import build_pattern, garment_names

    out = Path(out_dir)
    body = make_preset(body_name)
    paths = []
    for name in garment_names():
        path = out / f"pattern_{name}.svg"
        write_pattern_svg(path, build_pattern(name, body))
        paths.append(path)
    return paths


if __name__ == "__main__":  # python -m bolt.patterns.svg OUT_DIR [BODY]
    import sys

    for p in write_library_svgs(sys.argv[1], *(sys.argv[2:3] or ["female-average"])):
        print(p)
