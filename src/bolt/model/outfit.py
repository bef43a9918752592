"""Outfits (garments in layer order) and characters (a body wearing an outfit)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from .body import Body
from .errors import BoltInputError
from .garment import Garment


@dataclass(frozen=True, eq=False)
class Outfit:
    """Garments worn together, each with its own layer number (0 = next to the skin).

    Garments may share a layer when they do not overlap (a shirt and trousers); ``layers``
    gives them grouped in drape order.
    """

    garments: tuple[Garment, ...]
    name: str = "outfit"

    def __post_init__(self) -> None:
        garments = tuple(self.garments)
        if not garments:
            raise BoltInputError("outfit has no garments", element=f"outfit {self.name!r}",
                                 fix="list at least one garment")
        names = [g.name for g in garments]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise BoltInputError(f"garment name {dup!r} is used twice", element=f"outfit {self.name!r}",
                                 fix="give every garment of an outfit a unique name")
        object.__setattr__(self, "garments", garments)

    @property
    def layers(self) -> list[tuple[int, tuple[Garment, ...]]]:
        """(layer number, garments) in ascending layer order."""
        numbers = sorted({g.layer for g in self.garments})
        return [(n, tuple(g for g in self.garments if g.layer == n)) for n in numbers]


@dataclass(frozen=True, eq=False)
class Character:
    """A target body with its draped, refitted, rigged garments and the quality report."""

    body: Body
    garments: tuple[Garment, ...]
    garment_skin: Mapping[str, tuple[Any, Any]] = field(default_factory=dict)
    report: Mapping[str, Any] = field(default_factory=dict)
    name: str = "character"
