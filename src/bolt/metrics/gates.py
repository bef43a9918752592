"""Quality gates: the facts a fitted character must hold before it is called good.

A gate is a bound on one metric of one garment of a fitted character, read from the garment's
drape report (:func:`bolt.metrics.garment_report` plus the simulation summary) and from where
its openings sit on the body.  :func:`check_gates` lists every gate a character breaks; an empty
list means the character passes.

Openings ("hems": the hem of a skirt or a trouser leg, cuffs, the neckline, the waist) are the
garment's boundary loops that no seam closes.  Each one is anchored on the *source* body to the
body segment nearest its centre (ankle → knee, wrist → elbow, pelvis → spine, ...: joint
landmarks), as the fraction ``f`` of that segment where its centre projects:

    f = ((c − L) · (P − L)) / |P − L|²

with ``c`` the opening's centre, ``L`` the landmark and ``P`` the next landmark.  On the target
body the same opening should sit at the same fraction of the target's segment; the gate bounds
the distance between where it is and where that fraction puts it (2 cm by default), so trousers
that end well above the ankles of a tall body fail, while trousers that are shorter on a child
in proportion to the child's shins pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Body, BoltInputError, Garment

#: The body segments an opening's position is measured on: (landmark, the next one up the
#: chain).  Only joint landmarks: they sit where the skeleton puts them on any body shape,
#: while measured heights (the narrowest girth for the waist) wander on a heavy body.
LANDMARK_SEGMENTS = (
    ("ankle.L", "knee.L"), ("ankle.R", "knee.R"), ("knee.L", "hip.L"), ("knee.R", "hip.R"),
    ("wrist.L", "elbow.L"), ("wrist.R", "elbow.R"), ("elbow.L", "shoulder.L"), ("elbow.R", "shoulder.R"),
    ("shoulder.L", "neck"), ("shoulder.R", "neck"),
    ("pelvis", "spine-mid"), ("spine-mid", "chest"), ("chest", "neck"), ("neck", "head"),
)

#: Segments shorter than this are not measured on [m] (two landmarks at one joint).
MIN_SEGMENT = 0.01


#: Every gate's name, as :class:`GateFailure` names it ("settled" is ``require_settled``).
GATES = ("inside_body", "body_crossings", "self_intersections", "layer_crossings", "on_floor", "seam_gap",
         "stretch_excess", "opening_shift", "settled")
#: The gates about contact and seams: those a longer simulation can mend.
CONTACT_GATES = ("inside_body", "body_crossings", "self_intersections", "layer_crossings", "seam_gap", "settled")


@dataclass(frozen=True)
class QualityGates:
    """Bounds a fitted garment must keep (all inclusive).

    Attributes:
        enabled: False skips every gate (the character is reported, never judged).
        inside_body: cloth vertices inside the body [-].
        body_crossings: cloth triangles crossed by the body's triangles [-].
        self_intersections: intersecting triangle pairs of the garment with itself [-].
        layer_crossings: intersecting triangle pairs with any lower layer [-].
        on_floor: cloth vertices resting on the floor (``on_floor`` of the report: within 1 cm
            of the soles) [-]: a hem must hang above the floor; cloth longer than the body is
            tall piles there.
        seam_gap: largest distance between two sewn vertices [m].
        stretch_excess: how much the 95th percentile of the larger principal stretch (draped
            garment against its refit pattern) may exceed the same on the source garment
            against its own pattern [-]: the refit promises the source's strain (§4.2).  0.35
            catches a pattern that was not graded to the body (a garment far too small); the
            refit's own residual on the demo reaches +0.30 (obese-1's t-shirt).
        opening_shift: largest distance of an opening (hem, cuff, neckline, waist) from where its
            source position relative to the body's landmarks puts it on the target [m].  3 cm:
            the proportional model's own spread on the demo's four bodies reaches 2.5 cm.
        require_settled: the drape's simulation must report that it settled.
    """

    enabled: bool = True
    inside_body: int = 0
    body_crossings: int = 0
    self_intersections: int = 0
    layer_crossings: int = 0
    on_floor: int = 0
    seam_gap: float = 0.001
    stretch_excess: float = 0.35
    opening_shift: float = 0.03
    require_settled: bool = False

    def __post_init__(self) -> None:
        for name in ("inside_body", "body_crossings", "self_intersections", "layer_crossings", "on_floor"):
            if getattr(self, name) < 0:
                raise BoltInputError(f"gate {name} = {getattr(self, name)!r} is negative",
                                     element=f"QualityGates.{name}", fix="give a count >= 0")
        for name in ("seam_gap", "opening_shift"):
            if not getattr(self, name) >= 0.0:
                raise BoltInputError(f"gate {name} = {getattr(self, name)!r} is not a length >= 0",
                                     element=f"QualityGates.{name}", fix="give metres, e.g. 0.001")
        if not self.stretch_excess >= 0.0:
            raise BoltInputError(f"gate stretch_excess = {self.stretch_excess!r} is not >= 0",
                                 element="QualityGates.stretch_excess", fix="give a stretch ratio excess, e.g. 0.35")


@dataclass(frozen=True)
class GateFailure:
    """One broken gate: ``garment``, ``gate`` name, the measured ``value`` and the ``bound``."""

    garment: str
    gate: str
    value: float
    bound: float
    detail: str = ""

    def __str__(self) -> str:
        if self.gate == "settled":
            return f"{self.garment}: {self.detail}"
        extra = f" ({self.detail})" if self.detail else ""
        return f"{self.garment}: {self.gate} {_fmt(self.value)} > {_fmt(self.bound)}{extra}"

    def as_dict(self) -> dict:
        return {"garment": self.garment, "gate": self.gate, "value": float(self.value), "bound": float(self.bound),
                "detail": self.detail}


def _fmt(x: float) -> str:
    return f"{int(x)}" if float(x).is_integer() else f"{x:.4g}"


def openings(garment: Garment) -> list[np.ndarray]:
    """The garment's openings: boundary loops no seam closes, as vertex index arrays.

    A boundary edge is sewn when another boundary edge joins the same two seam groups; the
    unsewn boundary edges, connected through the seam groups, form the openings (a trouser
    leg's hem runs over two panels and is one opening).  Decorative panels (pockets, straps,
    trims) are attachments, not openings: their edges are left out.
    """
    edges, edge_faces = garment.edge_adjacency
    boundary = edges[edge_faces[:, 1] < 0]
    structural = ~np.array([p.is_decorative for p in garment.panels])[garment.vertex_panel]
    boundary = boundary[structural[boundary].all(axis=1)]
    if not len(boundary):
        return []
    group = garment.seam_group_of
    keys = np.sort(group[boundary], axis=1)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    hem = boundary[counts[inverse.ravel()] == 1]
    if not len(hem):
        return []
    # connected components of the hem edges over seam groups
    from ..model.mesh import connected_groups

    g = group[hem]
    labels = connected_groups(g, garment.vertex_count)
    roots = labels[g[:, 0]]
    out = []
    for r in np.unique(roots):
        out.append(np.unique(hem[roots == r]))
    return out


def _anchor(centre: np.ndarray, landmarks) -> tuple[str, str, float] | None:
    """The chain segment (landmark, next landmark) nearest ``centre`` and the fraction of it
    where ``centre`` projects; None when the body has no such landmarks."""
    best = None
    for name, up in LANDMARK_SEGMENTS:
        if name not in landmarks or up not in landmarks:
            continue
        a, b = np.asarray(landmarks[name]), np.asarray(landmarks[up])
        seg = b - a
        if np.linalg.norm(seg) < MIN_SEGMENT:
            continue
        f = float((centre - a) @ seg / (seg @ seg))
        d = float(np.linalg.norm(centre - (a + np.clip(f, 0.0, 1.0) * seg)))
        if best is None or d < best[0] - 1e-9:
            best = (d, name, up, f)
    return None if best is None else best[1:]


def opening_shifts(source: Garment, source_body: Body, fitted: Garment, target: Body, *,
                   loops: list[np.ndarray] | None = None) -> list[dict]:
    """Per opening of ``source`` (or per loop of ``loops``): its landmark anchor, its height on the
    source [m] and how far the fitted garment's opening is from where that anchor puts it on
    ``target`` [m].  ``fitted`` has the source's vertices (same topology).  Empty when either
    body lacks landmarks."""
    out = []
    for loop in openings(source) if loops is None else loops:
        anchor = _anchor(source.vertices[loop].mean(axis=0), source_body.landmarks)
        if anchor is None:
            continue
        name, up, f = anchor
        if name not in target.landmarks or up not in target.landmarks:
            continue
        lt, pt = np.asarray(target.landmarks[name]), np.asarray(target.landmarks[up])
        seg = pt - lt
        length = float(np.linalg.norm(seg))
        if length < MIN_SEGMENT:
            continue
        along = float((fitted.vertices[loop].mean(axis=0) - lt) @ seg) / length
        out.append({"landmark": name, "towards": up, "fraction": round(f, 4), "vertices": int(len(loop)),
                    "height_m": round(float(source.vertices[loop, 1].mean()), 4),
                    "shift_m": round(abs(along - f * length), 5), "moved_m": round(along - f * length, 5)})
    return out


#: Panels whose free edge is not where a garment hangs from: a collar stands up or folds over
#: (a turtle neck's top edge drops 10-15 cm as it folds, the garment staying put), a hood is
#: worn up over the head or falls down the back (rand_s01093's hood, placed behind the head,
#: rises 10 cm onto it while the dress stays put); the seam that sews it on is.
FOLDING_LABELS = frozenset({"collar", "hood"})


def hanging_opening_shift(placed: Garment, sewn: Garment, body: Body) -> list[dict]:
    """:func:`opening_shifts` of the one opening a garment hangs from, its highest (a waist, a
    neckline), from where the placement put it before sewing to where it is sewn on the same
    body: a move there down the body (away from the anchor's upper landmark) means the garment
    slid; ``shift_m`` is that move, 0 for a move up.  A hem may drop as the cloth drapes, and is
    left out; an opening may rise as the cloth settles over the body's curves (rand_s01023's
    neckline rises 3.5 cm on male-average as the front and back settle over the slope of the
    shoulders, its shoulder seams staying put), which is no slide.  A collar's or a hood's free
    edge (:data:`FOLDING_LABELS`) is not that opening: the neckline it is sewn to (the other side
    of its seams) stands in for it.  Empty when the body has no landmarks."""
    folding = np.array([p.label in FOLDING_LABELS for p in placed.panels])[placed.vertex_panel]
    loops = [loop for loop in openings(placed) if not folding[loop].all()]
    neckline = []  # the non-collar side of every seam between a collar and the rest
    for seam in placed.seams:
        a_folds, b_folds = folding[seam.side_a].all(), folding[seam.side_b].all()
        if a_folds != b_folds:
            neckline.append(seam.side_b if a_folds else seam.side_a)
    if neckline:
        loops.append(np.unique(np.concatenate(neckline)))
    shifts = opening_shifts(placed, body, sewn, body, loops=loops)
    if not shifts:
        return []
    top = max(shifts, key=lambda s: s["height_m"])
    return [{**top, "shift_m": max(0.0, -top["moved_m"])}]


def check_gates(metrics: dict, gates: QualityGates, *, garment: str, shifts: list[dict] = (),
                source_stretch: float | None = None) -> list[GateFailure]:
    """The gates one garment's drape metrics break (see :class:`QualityGates`).

    Args:
        metrics: the garment's drape report (``penetration``, ``body_intersections``,
            ``self_intersections``, ``lower_layer_intersections``, ``seam_gap_max_m``, ``strain``,
            ``simulation``); a missing metric is not judged.
        shifts: :func:`opening_shifts` of the garment.
        source_stretch: the source garment's ``stretch_max_p95`` against its own pattern (the
            stretch gate is not judged without it).
    """
    if not gates.enabled:
        return []
    fails = []

    def bound(gate, value, limit, detail=""):
        if value is not None and value > limit:
            fails.append(GateFailure(garment, gate, float(value), float(limit), detail))

    bound("inside_body", metrics.get("penetration", {}).get("count"), gates.inside_body)
    bound("body_crossings", metrics.get("body_intersections"), gates.body_crossings)
    bound("self_intersections", metrics.get("self_intersections"), gates.self_intersections)
    bound("on_floor", metrics.get("on_floor"), gates.on_floor)
    lower = metrics.get("lower_layer_intersections") or {}
    if lower:
        worst = max(lower, key=lower.get)
        bound("layer_crossings", sum(lower.values()), gates.layer_crossings, f"most with {worst!r}")
    bound("seam_gap", metrics.get("seam_gap_max_m"), gates.seam_gap)
    stretch = metrics.get("strain", {}).get("stretch_max_p95")
    if stretch is not None and source_stretch is not None:
        bound("stretch_excess", stretch - source_stretch, gates.stretch_excess,
              f"p95 stretch {stretch:.3f}, source {source_stretch:.3f}")
    if shifts:
        worst = max(shifts, key=lambda s: s["shift_m"])
        bound("opening_shift", worst["shift_m"], gates.opening_shift,
              f"opening at {worst['landmark']}, {worst['vertices']} vertices")
    if gates.require_settled and not metrics.get("simulation", {}).get("settled", True):
        fails.append(GateFailure(garment, "settled", 0.0, 1.0, "the drape did not settle"))
    return fails
