"""Guessing the units of a mesh from its size, for the fix of a :class:`UnitsError`.

Bolt never rescales data itself: the guess only makes the error message say which factor to
apply (and what size that gives), computed from the measured size rather than assumed.
"""

from __future__ import annotations

import math

#: Units a mesh is commonly exported in, as (name, metres per unit).
UNITS = (("centimetres", 0.01), ("millimetres", 0.001), ("inches", 0.0254), ("feet", 0.3048))


def unit_guesses(size: float, *, lo: float, hi: float, typical: float,
                 penalty: dict[str, float] | None = None) -> list[tuple[str, float, float]]:
    """Units that would make ``size`` (in file units) a plausible size in metres.

    Args:
        size: the measured size in file units (a height, a bounding-box diagonal).
        lo, hi: the plausible range in metres.
        typical: a typical size in metres; guesses closer to it (in log scale) come first.
        penalty: per unit name, a log-scale handicap for rarer units (e.g. inches for garments).

    Returns:
        (unit name, metres per unit, resulting size in metres), best guess first; empty when
        no common unit gives a plausible size.
    """
    penalty = penalty or {}
    out = []
    for name, scale in UNITS:
        metres = size * scale
        if lo <= metres <= hi:
            out.append((abs(math.log(metres / typical)) + penalty.get(name, 0.0), name, scale, metres))
    out.sort()
    return [(name, scale, metres) for _, name, scale, metres in out]


def scale_fix(size: float, *, what: str, noun: str, lo: float, hi: float, typical: float,
              penalty: dict[str, float] | None = None, describe=None) -> str:
    """The fix text of a units error: the best unit guess and its factor, then an alternative.

    Args:
        what: what to scale, e.g. ``"the mesh"`` or ``"positions and pattern"``.
        noun: what the result is, for the size note, e.g. ``"tall body"``.
        describe: formats the resulting size in metres (default ``"1.70 m"``).
    """
    describe = describe or (lambda m: f"{m:.2f} m")
    guesses = unit_guesses(size, lo=lo, hi=hi, typical=typical, penalty=penalty)
    if not guesses:
        factor = typical / size
        return (f"give {what} in metres; no common unit (cm, mm, inch, foot) gives a plausible size, "
                f"so check the export: a factor of about {factor:.3g} would give a {typical:g} m {noun}")
    name, scale, metres = guesses[0]
    text = f"{what} looks like {name}: scale it by {scale:g} (giving a {describe(metres)} {noun})"
    if len(guesses) > 1:
        alt, alt_scale, alt_metres = guesses[1]
        text += f"; if it is in {alt}, scale it by {alt_scale:g} ({describe(alt_metres)})"
    return text
