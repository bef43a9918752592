"""Typed input errors.

Every problem found in user input raises one subclass of :class:`BoltInputError`.  The message
always names three things: *where* (the file, when there is one), *what* (the element: a vertex,
a face, a seam, a panel) and *how to fix it*.
"""

from __future__ import annotations


class BoltError(Exception):
    """Base of every error Bolt raises on purpose."""


class BoltInputError(BoltError, ValueError):
    """Bad input: a file, a mesh, a pattern or a parameter that Bolt refuses to use.

    Args:
        problem: what is wrong, one sentence without a trailing period.
        file: the file the data came from, if any.
        element: the offending element, e.g. ``"vertex 17"`` or ``"seam 'side-left'"``.
        fix: what the user should do about it.
    """

    def __init__(
        self,
        problem: str,
        *,
        file: str | None = None,
        element: str | None = None,
        fix: str | None = None,
    ) -> None:
        self.problem = problem
        self.file = None if file is None else str(file)
        self.element = element
        self.fix = fix
        super().__init__(self._format())

    def _format(self) -> str:
        where = ": ".join(part for part in (self.file, self.element) if part)
        text = f"{where}: {self.problem}" if where else self.problem
        if self.fix:
            text += f". Fix: {self.fix}"
        return text

    def with_file(self, file: str | None) -> "BoltInputError":
        """The same error naming ``file`` (used by readers that validate after parsing)."""
        if file is None or self.file is not None:
            return self
        clone = type(self).__new__(type(self))
        BoltInputError.__init__(
            clone, self.problem, file=str(file), element=self.element, fix=self.fix
        )
        return clone


class FileFormatError(BoltInputError):
    """A file that cannot be parsed: truncated, malformed, wrong format or version."""


class MeshError(BoltInputError):
    """A mesh that breaks an invariant (finite values, index ranges, manifoldness, ...)."""


class NonFiniteError(MeshError):
    """NaN or infinite coordinates."""


class IndexRangeError(MeshError):
    """A face or seam index outside the vertex range, or negative."""


class DegenerateTriangleError(MeshError):
    """A triangle with repeated vertices or zero area (in 3D or in the pattern)."""


class DuplicateFaceError(MeshError):
    """Two faces on the same three vertices."""


class NonManifoldError(MeshError):
    """An edge shared by more than two triangles."""


class EmptyMeshError(MeshError):
    """A mesh with no vertices or no faces."""


class OrientationError(MeshError):
    """Faces wound the wrong way: a closed surface inside out (negative signed volume), or a
    face wound against its neighbours (two faces crossing an edge in the same direction)."""


class UnitsError(BoltInputError):
    """Coordinates whose size says they are not in metres (or, for a body, not +Y up)."""


class TopologyMismatchError(BoltInputError):
    """Two bodies (or garments) that should share topology and do not."""


class PatternError(BoltInputError):
    """A garment's 2D pattern or panel data is missing or inconsistent."""


class FoldedPatternError(PatternError):
    """A panel whose 2D pattern folds over itself: some of its triangles turn clockwise and
    others counter-clockwise."""


class SeamError(BoltInputError):
    """A seam that cannot be sewn: wrong vertices, unequal sides or lengths."""


class SkinWeightError(BoltInputError):
    """Skin weights that are negative, not normalized, duplicated or out of range."""


class SkeletonError(BoltInputError):
    """A skeleton with bad parents, names or bind matrices."""
