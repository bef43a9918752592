"""The units check every pattern reader runs before meshing: no garment panel is larger than
:data:`MAX_PANEL_SIZE` and no pattern's largest panel is smaller than :data:`MIN_PATTERN_SIZE`.

A pattern in the wrong units is refused here, naming the panel, its measured size and the fix,
instead of being meshed: a pattern in centimetres read as metres is 100 times too large, so at
the default edge length it has 10 000 times the triangles (a run of > 6 min and 9.7 GB).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from ..model import UnitsError

#: A panel larger than this [m] (either side of its bounding box) says the units are wrong.
MAX_PANEL_SIZE = 3.0
#: A pattern whose largest panel is smaller than this [m] says the units are wrong.
MIN_PATTERN_SIZE = 0.02
#: A typical largest panel [m] (a front, a skirt panel), for the units guess.
TYPICAL_PANEL_SIZE = 0.5


def check_pattern_size(points: Mapping[str, np.ndarray], *, file: str | None, fix: Callable[[float], str],
                       units_note: str = "") -> None:
    """Refuse a pattern whose units make it absurdly large or small.

    Args:
        points: per panel name, its outline points [m] as read (shape [n, 2]), in pattern order.
        file: the file, for the message.
        fix: the fix text from the largest panel's size [m] (it knows the file's units field).
        units_note: appended to the measured size, e.g. ``" with units_in_meter 100"``.

    Raises:
        UnitsError: naming the file, the panel (or the pattern), the measured size and the fix.
    """
    if not points:
        return
    extents = {name: np.ptp(np.asarray(p, dtype=np.float64).reshape(-1, 2), axis=0) for name, p in points.items()}
    name, ext = max(extents.items(), key=lambda kv: float(kv[1].max()))
    big = float(ext.max())
    if MIN_PATTERN_SIZE <= big <= MAX_PANEL_SIZE:
        return
    if big > MAX_PANEL_SIZE:
        raise UnitsError(f"panel is {ext[0]:.3g} m × {ext[1]:.3g} m{units_note}; no garment panel "
                         f"is larger than {MAX_PANEL_SIZE:g} m", file=file, element=f"panel {name!r}", fix=fix(big))
    raise UnitsError(f"the whole pattern is tiny: its largest panel, {name!r}, is {big * 100:.3g} cm across"
                     f"{units_note}; no garment's largest panel is smaller than {MIN_PATTERN_SIZE * 100:g} cm",
                     file=file, element="pattern", fix=fix(big))


def power_of_ten_fix(big: float) -> float:
    """The power of ten (10⁻³ … 10³, not 1) that brings a largest panel of ``big`` [m] nearest a
    typical panel size."""
    return min((10.0**k for k in (-3, -2, -1, 1, 2, 3)), key=lambda c: abs(np.log(big * c / TYPICAL_PANEL_SIZE)))


def metres_fix(big: float) -> str:
    """The fix for a file that stores metres (Bolt's pattern file), from the largest panel's
    size ``big`` [m]: too large, the unit the coordinates look like and its factor
    (:func:`bolt.model.units.scale_fix`); too small, the power of ten that makes it a garment."""
    from ..model.units import scale_fix

    describe = lambda m: f"{m * 100:.3g} cm wide"  # noqa: E731
    if big > MAX_PANEL_SIZE:
        fix = scale_fix(big, what="the pattern", noun="largest panel", lo=MIN_PATTERN_SIZE, hi=MAX_PANEL_SIZE,
                        typical=TYPICAL_PANEL_SIZE, penalty={"inches": 1.1, "feet": 3.0}, describe=describe)
    else:
        factor = power_of_ten_fix(big)
        fix = (f"the pattern is {factor:g} times too small: scale its coordinates by {factor:g} "
               f"(giving a {describe(big * factor)} largest panel)")
    return fix + "; the file stores metres"
