"""Named bodies spanning the paper's range and beyond.

Phenotype values were chosen so that the measured BMI (mesh volume × 985 kg/m³ over height²)
falls in each preset's band; ``tests/bodies/test_presets.py`` checks every band.  In Anny,
gender 0 is male and 1 female; age 1/3 is about 11 years, 2/3 about 25, 1 about 90.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from ..model import BoltInputError

_CIRC = ("measure-waist-circ-incr", "measure-hips-circ-incr", "measure-bust-circ-incr",
         "measure-thigh-circ-incr", "measure-upperarm-circ-incr")


def _circ(amount: float, **extra: float) -> dict[str, float]:
    return {**{k: amount for k in _CIRC}, **extra}


@dataclass(frozen=True)
class Preset:
    """A named body: Anny parameters and the BMI band [kg/m²] it is meant to fall in."""

    name: str
    description: str
    phenotype: Mapping[str, float]
    local_changes: Mapping[str, float] = field(default_factory=dict)
    bmi_band: tuple[float, float] = (0.0, 100.0)


_M, _F = 0.0, 1.0
_H = 0.37  # Anny height giving ~1.77 m men and ~1.63 m women

PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("female-average", "adult woman, average build (BMI ~21)",
               dict(gender=_F, height=_H, weight=0.9), bmi_band=(18.5, 25)),
        Preset("male-average", "adult man, average build (BMI ~23.5)",
               dict(gender=_M, height=_H, weight=0.714), bmi_band=(18.5, 25)),
        Preset("female-slim", "slim adult woman", dict(gender=_F, height=_H, weight=0.2, muscle=0.4),
               bmi_band=(14, 19)),
        Preset("male-slim", "slim adult man", dict(gender=_M, height=_H, weight=0.0, muscle=0.3),
               bmi_band=(16, 20)),
        Preset("female-athletic", "muscular adult woman", dict(gender=_F, height=_H, weight=0.5, muscle=1.0),
               bmi_band=(17, 25)),
        Preset("male-athletic", "muscular adult man", dict(gender=_M, height=_H, weight=0.5, muscle=1.0),
               bmi_band=(19, 26)),
        Preset("female-overweight", "overweight adult woman (BMI 25-30)",
               dict(gender=_F, height=_H, weight=1.0, muscle=0.24), bmi_band=(25, 30)),
        Preset("male-overweight", "overweight adult man (BMI 25-30)",
               dict(gender=_M, height=_H, weight=1.0, muscle=0.4), bmi_band=(25, 30)),
        Preset("obese-1", "man, obesity class 1 (BMI 30-35)",
               dict(gender=_M, height=_H, weight=1.0, muscle=0.236), bmi_band=(30, 35)),
        Preset("obese-2", "man, obesity class 2 (BMI 35-40)",
               dict(gender=_M, height=_H, weight=1.0, muscle=0.086), bmi_band=(35, 40)),
        Preset("obese-3", "man, obesity class 3 (BMI >= 40)",
               dict(gender=_M, height=_H, weight=1.0, muscle=0.0), _circ(0.358), bmi_band=(40, 60)),
        Preset("female-obese-1", "woman, obesity class 1 (BMI 30-35)",
               dict(gender=_F, height=_H, weight=1.0, muscle=0.022), bmi_band=(30, 35)),
        Preset("female-obese-2", "woman, obesity class 2 (BMI 35-40)",
               dict(gender=_F, height=_H, weight=1.0, muscle=0.0), _circ(0.663), bmi_band=(35, 40)),
        Preset("female-obese-3", "woman, obesity class 3 (BMI >= 40)",
               dict(gender=_F, height=_H, weight=1.0, muscle=0.0),
               _circ(1.0, **{"torso-scale-horiz-incr": 0.4, "torso-scale-depth-incr": 0.4}),
               bmi_band=(40, 60)),
        Preset("child", "child of about 6 years", dict(gender=0.5, age=0.21), bmi_band=(12, 18)),
        Preset("teen", "teenage girl, about 15", dict(gender=_F, age=0.52, weight=0.5), bmi_band=(15, 23)),
        Preset("teen-male", "teenage boy, about 15", dict(gender=_M, age=0.52, weight=0.5), bmi_band=(15, 24)),
        Preset("elderly", "elderly woman, about 80", dict(gender=_F, age=0.92, height=0.3, weight=0.6),
               bmi_band=(17, 27)),
        Preset("elderly-male", "elderly man, about 80", dict(gender=_M, age=0.92, height=0.3, weight=0.6),
               bmi_band=(18, 27)),
        Preset("tall", "tall man, about 1.97 m", dict(gender=_M, height=0.55, weight=0.6), bmi_band=(18.5, 26)),
        Preset("short", "short woman, about 1.45 m", dict(gender=_F, height=0.2, weight=0.6), bmi_band=(16, 25)),
        Preset("pregnant", "pregnant woman, third trimester", dict(gender=_F, height=_H, weight=0.7),
               {"stomach-pregnant-incr": 1.0}, bmi_band=(18.5, 28)),
    )
}


def preset(name: str) -> Preset:
    """The preset called ``name``; BoltInputError listing the names otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise BoltInputError(
            f"unknown body preset {name!r}", element=f"preset {name!r}",
            fix=f"use one of: {', '.join(PRESETS)} (see `bolt body --list`)",
        ) from None


def make_preset(name: str, *, max_influences: int = 8):
    """Build the preset body called ``name`` (see :data:`PRESETS`)."""
    from .anny_adapter import make_body

    p = preset(name)
    return make_body(p.phenotype, p.local_changes, name=name, max_influences=max_influences)
