"""GarmentCode's ``specification.json`` → a Bolt :class:`Pattern`.

GarmentCode (Korosteleva & Sorkine-Hornung 2023) writes a pattern as panels of 2D vertices in
centimetres (``properties.units_in_meter: 100``), edges over vertex indices with optional
``curvature``, and ``stitches`` pairing (panel, edge) with (panel, edge).  The conversions:

- units: ``properties.units_in_meter`` is required (a spec without it is refused rather than
  guessed); a panel larger than :data:`MAX_PANEL_SIZE` (3 m) or a pattern whose largest panel
  is smaller than :data:`MIN_PATTERN_SIZE` (2 cm) is refused with the likely units fix;
- curvature, ``relative`` coordinates: a control point (t, k) sits at ``start + t·e + k·e⊥``
  with e = end − start and e⊥ = (−e_y, e_x); ``quadratic`` has one, ``cubic`` two;
  ``circle`` carries (radius, large_arc, right) and becomes an arc of bulge −2·c_y, where
  c_y = (r ∓ √(r² − d²/4))/d is GarmentCode's relative sagitta (negated when ``right``);
- outlines: GarmentCode lists each loop counter-clockwise as seen from outside the body, so
  the back panels (and mirrored pieces: skirt backs, waistband backs) are clockwise in their
  own 2D frame.  The orientation is decided from the exact signed area of the outline, curves
  included (a circle-skirt panel's vertices alone can be collinear, or wind the other way than
  its arcs); a clockwise panel's 2D frame is mirrored (u → −u) and its 3D transform composed
  with the same mirror: the rest shape and the 3D panel are unchanged;
- placement: ``translation`` (cm) and ``rotation`` (XYZ Euler, degrees) place each flat panel
  around a Y-up body facing +Z, as in Bolt.  On a target body the design keeps its layout and
  is shifted up or down so that it hangs from the same landmark as on GarmentCode's body (172
  cm): its shoulder line at the neck joint for a design reaching above the bust line, else the
  waist (a skirt's top edge lands on the body's waist); the horizontal translation grows with
  the bust where the body is larger (99.8 cm); then :func:`place` pushes it clear of the skin.
  By default (``wrap=True``) unrotated front and back panels are wrapped around the torso
  instead (centre line where GarmentCode's x = 0 falls, height from the
  translation), which brings their seams much closer together than flat panels;
- stitches → seams: each stitch runs its sides the way GarmentCode's simulator sews them, the
  end of the first side to the start of the second (two outlines that are both
  counter-clockwise seen from outside run along the edge they share in opposite directions;
  a dart's two edges meet at their shared apex), and start to start for ``"right_wrong"``.
  Choosing the direction that brings the 3D end points of GarmentCode's layout together
  instead turned 24 of the corpus's 1,083 stitches the wrong way, short edges placed apart (a
  waistband section, a pant cuff, a sleeve's back half), which welded both ends of a side into
  one point and pinched the cloth there.  GarmentCode has no gathering
  ratio: a stitch whose sides differ by more than 1 % gets the ratio of their lengths, and
  the import reports it.  A third entry ``"right_wrong"`` (right side sewn to wrong side) is
  sewn as a plain seam and reported.  A spec without ``stitches`` is refused; an empty list
  only with ``allow_no_stitches=True``;
- edge labels: GarmentCode's simulator holds the edges labelled ``lower_interface`` (a
  waistband), ``strapless_top`` and ``left_collar`` / ``right_collar`` at body landmarks while
  the garment is sewn (its attachment constraints); they become the pattern's
  :class:`~bolt.patterns.pattern.Hold` s (:data:`GC_HOLD_LABELS`).  Other labels are ignored.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import FABRICS, PANEL_LABELS, Body, BoltInputError, FileFormatError, PatternError
from .pattern import (
    CLOSE_TOL,
    SEAM_LENGTH_REL,
    Edge,
    Hold,
    Pattern,
    PatternPanel,
    PatternSeam,
    Placement,
    SeamSide,
)
from .units import MAX_PANEL_SIZE, MIN_PATTERN_SIZE, check_pattern_size, power_of_ten_fix  # noqa: F401

#: GarmentCode's reference body (assets/bodies/mean_all): height and bust [m].
GC_BODY_HEIGHT = 1.7199
GC_BODY_BUST = 0.998407
#: Heights above the floor on that body [m], from its measurements: the neck (height less
#: head_l 26.33 cm), the bust line (neck less bust_line 25.69 cm) and the waist (neck less
#: waist_line 36.89 cm; GarmentCode's skirts start there, at y = 108.8 cm).
GC_NECK_HEIGHT = GC_BODY_HEIGHT - 0.263262
GC_BUST_HEIGHT = GC_NECK_HEIGHT - 0.256947
GC_WAIST_HEIGHT = GC_NECK_HEIGHT - 0.368913
#: Its armscye depth (the underarm below the neck), neck width and shoulder width [m].
GC_ARMSCYE_DEPTH = 0.128679
GC_NECK_WIDTH = 0.189328
GC_SHOULDER_WIDTH = 0.364568
#: Where GarmentCode's bodices put the neck ends of their shoulder seams [m]: 141.4 cm, the
#: median over the corpus's tops (28 of 30 within 140-143 cm).  Sewn on Anny bodies, that
#: point rests at the height of the body's neck joint (female-average and male-average: within
#: 2 cm), which is the landmark it is placed at.
GC_SHOULDER_HEIGHT = 1.414

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_UNIT_NAMES = {1.0: "metres", 10.0: "decimetres", 100.0: "centimetres", 1000.0: "millimetres"}
_MIRROR_U = np.diag([-1.0, 1.0])


@dataclass
class GarmentCodeImport:
    """A converted pattern and what the conversion did.

    Attributes:
        pattern: the Bolt pattern.
        mirrored: panels whose 2D frame was mirrored (u → −u) to run counter-clockwise.
        notes: one line per conversion worth reporting (gathering ratios set, ...).
    """

    pattern: Pattern
    mirrored: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _label(name: str, label) -> str:
    """A panel's semantic label: from its name first (GarmentCode names its pieces by what they
    are: ``left_collar_back``, ``wb_front``, ``right_hood``, ``sl_left_cuff_f``), else from its
    ``label`` where that is one of Bolt's, else ``body``.  GarmentCode's own ``label`` is the
    body part a piece covers, for its segmentation ("body", "leg", "arm"): a collar, a hood and
    a waistband are all "body" there, skirt panels "leg"."""
    n = name.lower()
    for key, value in (("sleeve", "sleeve"), ("cuff", "cuff"), ("collar", "collar"), ("hood", "hood"),
                       ("wb", "waistband"), ("waist", "waistband"), ("skirt", "skirt"), ("pant", "leg"),
                       ("ftorso", "front"), ("front", "front"), ("btorso", "back"), ("back", "back")):
        if key in n:
            return value
    if isinstance(label, str) and label in PANEL_LABELS:
        return label
    return "body"


def _extras(spec: dict, panels_spec: dict, stitches: list, file: str) -> dict | None:
    """Bolt's extras of a spec Bolt wrote (:mod:`bolt.patterns.garmentcode_export`), checked
    against its panels and stitches, with fabrics made; None when the spec has none."""
    from ..model import Fabric
    from .garmentcode_export import EXTRAS, EXTRAS_FORMAT, EXTRAS_VERSION

    extras = spec.get(EXTRAS)
    if extras is None:
        return None

    def bad(problem: str, element: str = EXTRAS):
        return FileFormatError(problem, file=file, element=element,
                               fix=f"write the spec again with Bolt, or remove {EXTRAS!r} to import it as plain "
                                   "GarmentCode")

    if not isinstance(extras, dict) or extras.get("format") != EXTRAS_FORMAT:
        raise bad(f"not a {EXTRAS_FORMAT} object")
    if extras.get("version") != EXTRAS_VERSION:
        raise bad(f"version {extras.get('version')!r} is not supported (this Bolt reads {EXTRAS_VERSION})")
    try:
        fabrics = {n: Fabric(name=n, **params) for n, params in extras["fabrics"].items()}
        panels = {}
        for pname in panels_spec:
            p = extras["panels"][pname]
            if p["label"] not in PANEL_LABELS or p["fabric"] not in fabrics or not _is_number(p["grain_angle"]):
                raise bad(f"panel {pname!r}: {p}", f"{EXTRAS}.panels")
            panels[pname] = {"label": p["label"], "fabric": fabrics[p["fabric"]], "grain_angle": p["grain_angle"]}
        seams = [{"name": str(x["name"]), "reverse": bool(x["reverse"]), "gathering": float(x["gathering"])}
                 for x in extras["seams"]]
        name, layer = str(extras["name"]), int(extras["layer"])
    except (KeyError, TypeError, ValueError, AttributeError) as err:
        raise bad(f"lacks or mangles {err}") from None
    except BoltInputError as err:
        raise err.with_file(file) from None
    if len(seams) != len(stitches):
        raise bad(f"{len(seams)} seams for {len(stitches)} stitches", f"{EXTRAS}.seams")
    return {"name": name, "layer": layer, "panels": panels, "seams": seams}


def _rotation(euler_deg) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", np.asarray(euler_deg, dtype=np.float64), degrees=True).as_matrix()


def _in_plane(rot: np.ndarray) -> bool:
    """Whether a rotation turns a panel in its own (x, y) plane only, by some angle other than 0."""
    return abs(rot[2, 2] - 1.0) < 1e-9 and not np.allclose(rot, np.eye(3), atol=1e-6)


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _is_index(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def signed_area(edges) -> float:
    """Exact signed area [m²] enclosed by a closed outline of edges, curves included; positive
    counter-clockwise.  Green's theorem edge by edge: a line's chord term; an arc's chord term
    plus its circular segment r²/2·(θ − sin θ), θ the signed sweep; a Bézier's ½∫ B × B′ dt by
    8-point Gauss–Legendre (exact for cubics and lower)."""
    total = 0.0
    for e in edges:
        chord = 0.5 * float(e.start[0] * e.end[1] - e.start[1] * e.end[0])
        if e.kind == "line" or (e.kind == "arc" and e.bulge == 0.0):
            total += chord
        elif e.kind == "arc":
            _, radius, _, theta = e._arc()
            total += chord + 0.5 * radius**2 * (theta - math.sin(theta))
        else:
            p = np.concatenate([e.start[None], e.controls, e.end[None]])
            n = len(p) - 1
            t = 0.5 * (_GL_X + 1.0)
            b = sum(math.comb(n, k) * (t**k * (1 - t) ** (n - k))[:, None] * p[k] for k in range(n + 1))
            d = n * np.diff(p, axis=0)
            db = sum(math.comb(n - 1, k) * (t**k * (1 - t) ** (n - 1 - k))[:, None] * d[k] for k in range(n))
            total += 0.25 * float(_GL_W @ (b[:, 0] * db[:, 1] - b[:, 1] * db[:, 0]))
    return total


def _vertices(panel_name, spec, scale, file) -> np.ndarray:
    """A panel's vertices [m], shape [n, 2], each checked to be two finite numbers."""
    where = f"panel {panel_name!r}"
    if not isinstance(spec, dict):
        raise FileFormatError(f"panel is a {type(spec).__name__}, not an object", file=file, element=where,
                              fix="give each panel as an object with 'vertices', 'edges', 'translation' "
                              "and 'rotation'")
    for key in ("vertices", "edges"):
        if key not in spec:
            raise FileFormatError(f"panel has no {key!r} list", file=file, element=where,
                                  fix=f"give the panel's {key!r} (GarmentCode writes 'vertices' and 'edges' "
                                  "for every panel)")
    verts = spec["vertices"]
    if not isinstance(verts, list) or len(verts) < 2:
        raise FileFormatError(f"'vertices' must be a list of at least 2 [x, y] points, got {str(verts)[:60]}",
                              file=file, element=where, fix="give the outline's corner points as [x, y] pairs")
    for i, v in enumerate(verts):
        if not (isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)):
            raise FileFormatError(f"vertex {i} is {str(v)[:60]}, not two finite numbers", file=file,
                                  element=f"{where} vertex {i}",
                                  fix="give each vertex as [x, y] in the spec's units (units_in_meter)")
    for key in ("translation", "rotation"):
        value = spec.get(key, [0, 0, 0])
        if not (isinstance(value, list) and len(value) == 3 and all(_is_number(x) for x in value)):
            raise FileFormatError(f"{key!r} is {str(value)[:60]}, not three finite numbers", file=file,
                                  element=where, fix=f"give the panel's {key} as [x, y, z]"
                                  + (" in degrees (XYZ Euler)" if key == "rotation" else ""))
    return np.asarray(verts, dtype=np.float64) * scale


def _curved_edge(name, start, end, curv, scale, file, where) -> Edge:
    counts = {"quadratic": 1, "cubic": 2, "circle": 3}
    kind = curv.get("type") if isinstance(curv, dict) else None
    if kind not in counts:
        raise FileFormatError(f"unknown curvature type {kind!r}", file=file, element=where,
                              fix="use quadratic, cubic or circle, as {\"type\": ..., \"params\": [...]}")
    params = curv.get("params")
    d = end - start
    if kind == "circle":
        if not (isinstance(params, list) and len(params) == 3 and _is_number(params[0]) and params[0] > 0):
            raise FileFormatError(f"circle curvature params {str(params)[:60]} are not [radius, large_arc, right]",
                                  file=file, element=where, fix="give a positive radius and two flags")
        radius, large_arc, right = float(params[0]) * scale, bool(params[1]), bool(params[2])
        chord = float(np.linalg.norm(d))
        centre = np.sqrt(max(radius**2 - chord**2 / 4, 0.0))
        cy = (radius + centre if large_arc else radius - centre) / chord
        cy = -cy if right else cy
        return Edge(name, start, end, "arc", bulge=-2.0 * cy)
    if not (isinstance(params, list) and len(params) == counts[kind]
            and all(isinstance(c, list) and len(c) == 2 and all(_is_number(x) for x in c) for c in params)):
        raise FileFormatError(f"{kind} curvature params {str(params)[:60]} are not {counts[kind]} [t, k] pair(s)",
                              file=file, element=where,
                              fix=f"give {counts[kind]} control point(s) in coordinates relative to the edge")
    perp = np.array([-d[1], d[0]])
    controls = np.array([start + c[0] * d + c[1] * perp for c in params], dtype=np.float64)
    return Edge(name, start, end, kind, controls)


def _edges(panel_name, spec, verts, scale, file) -> list[Edge]:
    """A panel's edges [m]."""
    raw = spec["edges"]
    if not isinstance(raw, list) or not raw:
        raise FileFormatError("'edges' must be a non-empty list", file=file, element=f"panel {panel_name!r}",
                              fix="give the outline's edges as {\"endpoints\": [i, j]} objects")
    n = len(verts)
    edges = []
    for k, e in enumerate(raw):
        where = f"panel {panel_name!r} edge {k}"
        pts = e.get("endpoints") if isinstance(e, dict) else None
        if not (isinstance(pts, list) and len(pts) == 2 and all(_is_index(x) and 0 <= x < n for x in pts)):
            raise FileFormatError(f"bad edge end points {str(pts)[:60]}", file=file, element=where,
                                  fix=f"give 'endpoints': [i, j], vertex indices from 0 to {n - 1}")
        i, j = pts
        start, end = verts[i], verts[j]
        if np.linalg.norm(end - start) < CLOSE_TOL:
            raise PatternError(f"zero-length edge: vertices {i} and {j} are at the same point "
                               f"({start[0] / scale:.6g}, {start[1] / scale:.6g}) in the spec's units", file=file,
                               element=f"{where} (vertices {i} -> {j})",
                               fix="remove the edge (join its neighbours) or move one of the two vertices")
        try:
            curv = e.get("curvature")
            edges.append(Edge(f"e{k}", start, end) if curv is None
                         else _curved_edge(f"e{k}", start, end, curv, scale, file, where))
        except BoltInputError as err:
            if err.file is not None:
                raise
            raise type(err)(err.problem, file=file, element=where, fix=err.fix) from None
    return edges


def _check_size(vertices: dict[str, np.ndarray], units: float, file) -> None:
    """Refuse a pattern whose units make it absurdly large or small (before meshing)."""

    def fix(big: float) -> str:
        factor = power_of_ten_fix(big)
        new_units = units / factor
        named = _UNIT_NAMES.get(new_units)
        likely = f"the coordinates look like {named}: " if named else ""
        return (f"{likely}set properties.units_in_meter to {new_units:g} (the largest panel would then be "
                f"{big * factor * 100:.3g} cm across), or rescale the vertices")

    check_pattern_size(vertices, file=file, fix=fix, units_note=f" with units_in_meter {units:g}")


def _wrap_placement(edges, matrix, *, gc_translation, mirrored: bool, height, leg: bool = False) -> Placement | None:
    """A torso wrap for an unrotated panel in front of or behind the body: its centre line is
    where GarmentCode's x = 0 falls in the panel (u0), its v = 0 at the translation's height on
    the body (``height``: GarmentCode's y [m] → the body's).  A panel reaching the centre line
    from one side is half a front or back (a quarter of the girth); one straddling it, a whole
    front or back.

    A trouser piece (``leg``: GarmentCode's pants and their cuffs) is the front or back half of
    a tube round the leg on its side below the crotch (and a quarter of the torso above it), as
    the library's trousers are.  Wrapped round both legs as one, like a skirt, its inseam was
    closed through the gap between the legs (male-average's shins, 1-21 self-intersecting pairs
    in each of the corpus's three pants)."""
    tx, ty, tz = gc_translation
    if abs(tz) < 1e-3:
        return None
    xs = np.concatenate([e.polyline()[:, 0] for e in edges])
    world_x = (-xs if mirrored else xs) + tx
    straddles = world_x.min() < -0.02 and world_x.max() > 0.02
    angle, v0, u0 = 90.0 if tz > 0 else -90.0, float(height(ty)), float(tx if mirrored else -tx)
    if leg:
        # the side by the middle of the panel's extent (GarmentCode lays a flared cuff out
        # across the centre line); u grows toward the body's left (+x, Placement.angle 0) on a
        # front and toward its right on a back, as in the torso wrap
        side = "L" if world_x.min() + world_x.max() > 0 else "R"
        return Placement(f"leg.{side}", angle=angle, v0=v0, u0=u0, girth_share=0.5)
    return Placement("torso", angle=angle, v0=v0, u0=u0, girth_share=0.5 if straddles else 0.25)


def _height_on(body: Body, panels_spec: dict, verts: dict, order, scale: float):
    """GarmentCode's heights [m] → the body's: one vertical shift, which keeps the design's
    layout (its panels are not graded, so neither is the space between them) and puts the
    garment where it hangs from at the same landmark: for a garment reaching above GarmentCode's
    bust line (tops, dresses, jumpsuits) its shoulder line (:data:`GC_SHOULDER_HEIGHT`) at the
    body's neck joint, else GarmentCode's waist at the body's waist (skirts, pants).  Without
    those landmarks (a body file), heights scale with the body's height."""
    top = -np.inf
    for pname in order:
        ps = panels_spec[pname]
        rot = _rotation(ps.get("rotation", [0, 0, 0]))
        xy = np.c_[verts[pname], np.zeros(len(verts[pname]))]
        top = max(top, float((xy @ rot.T)[:, 1].max() + float(ps.get("translation", [0, 0, 0])[1]) * scale))
    hangs_from, at = ("neck", GC_SHOULDER_HEIGHT) if top > GC_BUST_HEIGHT else ("waist", GC_WAIST_HEIGHT)
    landmark = body.landmarks.get(hangs_from) if body.landmarks else None
    if landmark is None:
        sy = float(body.measurements.get("height", GC_BODY_HEIGHT)) / GC_BODY_HEIGHT
        return lambda y: y * sy
    shift = float(landmark[1]) - at
    return lambda y: y + shift


def _quarter_turn(k: int) -> np.ndarray:
    c, s = np.round(np.cos(k * np.pi / 2)), np.round(np.sin(k * np.pi / 2))
    return np.array([[c, -s], [s, c]])


def _sleeve_placement(edges, matrix, body: Body):
    """A tube around the nearer arm for a sleeve panel: its 2D frame is turned by a multiple of
    90° so that +v runs up the arm toward the shoulder (GarmentCode draws sleeves lengthwise
    along u), its cap end 2 cm down the arm from the shoulder joint as the library's sleeves.

    Returns (turned edges, placement, quarter turns, 2D shift), or None when no turn lines up
    with the arm.
    """
    from .placement import limb_proximal_length

    a = matrix[:3, :3]
    centre = np.concatenate([e.polyline() for e in edges]).mean(axis=0)
    world = a @ np.array([*centre, 0.0]) + matrix[:3, 3]
    side = "L" if world[0] > 0 else "R"
    lm = body.landmarks
    if f"shoulder.{side}" not in lm or f"elbow.{side}" not in lm:
        return None
    up_arm = lm[f"shoulder.{side}"] - lm[f"elbow.{side}"]
    up_arm = up_arm / np.linalg.norm(up_arm)
    best, best_dot = None, 0.7
    for k in range(4):
        # pattern frame turned by k quarter turns: old = R(-k) new, so new +v is old R(-k) e_v
        v_old = _quarter_turn(-k) @ np.array([0.0, 1.0])
        d = a @ np.array([*v_old, 0.0])
        dot = float(d @ up_arm / np.linalg.norm(d))
        if dot > best_dot:
            best, best_dot = k, dot
    if best is None:
        return None
    r = _quarter_turn(best)
    turned = [e.transformed(r, np.zeros(2)) for e in edges]
    pts = np.concatenate([e.polyline() for e in turned])
    shift = np.array([-0.5 * (pts[:, 0].min() + pts[:, 0].max()), -pts[:, 1].min()])
    turned = [e.transformed(np.eye(2), shift) for e in turned]
    length = float(pts[:, 1].max() - pts[:, 1].min())
    front = (a @ np.array([0.0, 0.0, 1.0]) * np.sign(np.linalg.det(a)))[2] > 0
    part = f"arm.{side}"
    v0 = limb_proximal_length(body, part) - length - 0.02
    return turned, Placement(part, angle=90.0 if front else -90.0, v0=v0), best, shift



def _laid_out(points: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """2D panel points [n, 2] placed in GarmentCode's 3D layout by the panel's 4×4 transform."""
    return (np.c_[points, np.zeros(len(points)), np.ones(len(points))] @ transform.T)[:, :3]


#: A layout gap between sewn torso pieces smaller than this is left as it is [m].
LAYOUT_GAP_MIN = 0.005


def _close_layout_gaps(panels: list, transforms: dict, stitches, file) -> tuple[list, list[tuple[str, float]]]:
    """Move wrapped torso panels up or down so that the pieces they are sewn to meet them.

    GarmentCode lays its pieces out apart, for its own simulator: a waistband's lower edge sits
    5-6 cm above the skirt top it is sewn to.  Placed as laid out, the seam springs then pull the
    light waistband down to the skirt, and the garment no longer hangs where the design puts
    it (a skirt's waist 6.7 cm below its placement on the average female body).  Per wrapped
    panel a vertical shift is solved (least squares over the stitches between wrapped panels:
    each stitch's two sides at the same mean height) with the panels at the top of the design
    (within 1 cm of its highest point, collars and hoods left out: where it hangs from) held
    still.  Returns the panels and (name, shift [m]) for each panel moved by more than
    :data:`LAYOUT_GAP_MIN`."""
    import dataclasses

    from .placement import hang_centre, hanging_heights

    # a trouser leg's v0 is a height too (placement._leg_frame)
    wrapped = [i for i, p in enumerate(panels) if p.placement.part == "torso" or p.placement.part.startswith("leg.")]
    if len(wrapped) < 2:
        return panels, []
    index = {panels[i].name: k for k, i in enumerate(wrapped)}
    by_name = {p.name: p for p in panels}
    centres = {panels[i].name: hang_centre(panels[i]) for i in wrapped}

    def heights(pname, edge) -> np.ndarray:
        """GarmentCode heights [m] of the points along a panel's edge, placed by its transform,
        as the panel hangs once wrapped (a sector's cut level: placement.hanging_heights)."""
        panel = by_name[pname]
        pts = panel.edges[edge].polyline()
        pts = np.c_[pts[:, 0], hanging_heights(panel, pts, centres[pname])]
        return _laid_out(pts, transforms[pname])[:, 1]

    rows, rhs = [], []
    for s, st in enumerate(stitches):
        (pa, ea), (pb, eb), _ = _stitch_sides(s, st, by_name, file)
        if pa == pb or pa not in index or pb not in index:
            continue
        row = np.zeros(len(wrapped))
        row[index[pa]], row[index[pb]] = 1.0, -1.0
        rows.append(row)
        rhs.append(heights(pb, eb).mean() - heights(pa, ea).mean())  # s_a - s_b = y_b - y_a
    if not rows:
        return panels, []
    tops = np.array([max(heights(panels[i].name, k).max() for k in range(len(panels[i].edges))) for i in wrapped])
    # a collar or a hood stands above the piece the garment hangs from: it is moved to meet it
    bearing = np.array([panels[i].label not in ("collar", "hood", "cuff") for i in wrapped])
    if not bearing.any():
        bearing[:] = True
    held = bearing & (tops >= tops[bearing].max() - 0.01)
    a = np.array(rows)
    # the held panels do not move; a faint pull to zero keeps pieces no stitch ties in place
    a = np.vstack([a, 1e3 * np.diag(held.astype(float))[held], 1e-3 * np.eye(len(wrapped))])
    b = np.concatenate([rhs, np.zeros(int(held.sum())), np.zeros(len(wrapped))])
    shift = np.linalg.lstsq(a, b, rcond=None)[0]
    out, moved = list(panels), []
    for k, i in enumerate(wrapped):
        if abs(shift[k]) > LAYOUT_GAP_MIN:
            p = panels[i]
            moved_to = dataclasses.replace(p.placement, v0=float(p.placement.v0 + shift[k]))
            out[i] = dataclasses.replace(p, placement=moved_to)
            transforms[p.name] = transforms[p.name].copy()
            transforms[p.name][1, 3] += shift[k]
            moved.append((p.name, float(shift[k])))
    return out, moved


def _seat_cuffs(panels: list, stitches, file) -> tuple[list, list[str]]:
    """Move each cuff wrapped round an arm along it so that it meets the sleeve it is sewn to.

    GarmentCode lays a sleeve's cuff out beyond the sleeve, along its own body's arm; a sleeve
    is placed by its cap (:func:`_sleeve_placement`), and a cuff left where GarmentCode put it
    was a flat pair of panels out past the forearm, pressed flat by the sewing (rand_s01057's
    long cuffs).  Both are wrapped with v running up the arm: the cuff's v0 is set so that the
    mean v of its sewn edge meets the sleeve's.  Returns the panels and the cuffs moved."""
    import dataclasses

    by_name = {p.name: p for p in panels}
    sides = [_stitch_sides(s, st, by_name, file)[:2] for s, st in enumerate(stitches)]
    out, moved = list(panels), []
    for i, cuff in enumerate(panels):
        if cuff.label != "cuff" or not cuff.placement.part.startswith("arm."):
            continue
        shifts = []
        for (pa, ea), (pb, eb) in sides:
            if cuff.name not in (pa, pb) or pa == pb:
                continue
            (ec, other, eo) = (ea, pb, eb) if pa == cuff.name else (eb, pa, ea)
            sleeve = by_name[other]
            if sleeve.label != "sleeve" or sleeve.placement.part != cuff.placement.part:
                continue
            v_sleeve = sleeve.placement.v0 + sleeve.edges[eo].polyline()[:, 1].mean()
            shifts.append(v_sleeve - cuff.edges[ec].polyline()[:, 1].mean())
        if shifts:
            out[i] = dataclasses.replace(cuff, placement=dataclasses.replace(cuff.placement, v0=float(np.mean(shifts))))
            moved.append(cuff.name)
    return out, moved


def _seat_inserts(panels: list, transforms: dict, stitches, file) -> tuple[list, list[str]]:
    """Move inserts sideways into the slits they are sewn into.

    A godet (a triangle sewn into a slit cut up from a skirt's hem) is laid out by GarmentCode
    beside the others in a row, far from its slit: a skirt's six front godets span 1.9 m of its
    layout, their slits 0.4 m.  Wrapped as laid out they stood out round the hem, away from the
    slits their sides close.  A wrapped torso panel sewn along two or more of its edges to one
    other wrapped panel on the same side (front or back), and to nothing else, is an insert: it
    is moved along x so that the mean of its sewn points meets the mean of the points they are
    sewn to, and wraps its host's ellipse (``Placement.host``: a flared skirt's ellipse is grown
    wider than the insert's own would be).  Returns the panels and the names of those moved."""
    import dataclasses

    by_name = {p.name: p for p in panels}
    sewn: dict[str, list] = {}
    for s, st in enumerate(stitches):
        (pa, ea), (pb, eb), _ = _stitch_sides(s, st, by_name, file)
        if pa != pb:
            sewn.setdefault(pa, []).append((ea, pb, eb))
            sewn.setdefault(pb, []).append((eb, pa, ea))

    def xs(pname, edge) -> np.ndarray:
        return _laid_out(by_name[pname].edges[edge].polyline(), transforms[pname])[:, 0]

    out, moved = list(panels), []
    for i, p in enumerate(panels):
        sides = sewn.get(p.name, [])
        hosts = {h for _, h, _ in sides}
        if p.placement.part != "torso" or len(hosts) != 1 or len(sides) < 2:
            continue
        host = by_name[next(iter(hosts))]
        if (host.placement.part != "torso" or host.placement.angle != p.placement.angle
                or abs(host.area) <= abs(p.area)):
            continue
        shift = float(np.mean(np.concatenate([xs(host.name, e) for _, _, e in sides]))
                      - np.mean(np.concatenate([xs(p.name, e) for e, _, _ in sides])))
        if abs(shift) <= LAYOUT_GAP_MIN:
            continue
        mirrored = transforms[p.name][0, 0] < 0
        placement = dataclasses.replace(p.placement, u0=float(p.placement.u0 + (shift if mirrored else -shift)),
                                        host=host.name)
        out[i] = dataclasses.replace(p, placement=placement)
        transforms[p.name] = transforms[p.name].copy()
        transforms[p.name][0, 3] += shift
        moved.append(p.name)
    return out, moved


def _stitch_sides(s, st, by_name, file):
    """The two (panel, edge index) sides of stitch ``s`` and its third entry (or None)."""
    where = f"stitch {s}"
    if not (isinstance(st, list) and len(st) in (2, 3)):
        raise FileFormatError(f"stitch is {str(st)[:60]}, not a list of two sides", file=file, element=where,
                              fix="give each stitch as [{\"panel\": P, \"edge\": E}, {\"panel\": P, \"edge\": E}]"
                              " (optionally followed by \"right_wrong\")")
    extra = st[2] if len(st) == 3 else None
    if extra not in (None, "right_wrong"):
        raise FileFormatError(f"unknown third entry {extra!r}", file=file, element=where,
                              fix="give \"right_wrong\" (right side sewn to wrong side) or nothing")
    sides = []
    for k, side in enumerate(st[:2]):
        pname = side.get("panel") if isinstance(side, dict) else None
        edge = side.get("edge") if isinstance(side, dict) else None
        if not isinstance(pname, str) or not _is_index(edge):
            raise FileFormatError(f"side {k} is {str(side)[:60]}, not {{panel, edge}}", file=file, element=where,
                                  fix="give each side as {\"panel\": name, \"edge\": index}")
        if pname not in by_name:
            raise FileFormatError(f"side {k} names panel {pname!r}, which the spec does not have", file=file,
                                  element=where, fix=f"use one of the panels: {', '.join(by_name)}")
        n = len(by_name[pname].edges)
        if not 0 <= edge < n:
            raise FileFormatError(f"side {k} names edge {edge} of panel {pname!r}, which has {n} edges",
                                  file=file, element=f"{where} (panel {pname!r} edge {edge})",
                                  fix=f"give an edge index from 0 to {n - 1}")
        sides.append((pname, edge))
    return sides[0], sides[1], extra


def garmentcode_to_pattern(spec: dict, *, body: Body | None = None, name: str = "garmentcode",
                           file: str | None = None, wrap: bool = True,
                           allow_no_stitches: bool = False) -> GarmentCodeImport:
    """Convert a parsed GarmentCode specification (see the module docstring).

    Args:
        spec: the JSON object (with ``pattern`` and ``properties``).
        body: the body the pattern will be placed on; the panels' translations are moved from
            GarmentCode's body to it (:func:`_height_on`).  None keeps GarmentCode's translations.
        name: the pattern's name.
        file: the file the spec came from, for messages.
        wrap: wrap unrotated front and back panels around the torso (as the library's are)
            instead of holding them flat where GarmentCode puts them; rotated panels (sleeves)
            keep GarmentCode's transform either way.
        allow_no_stitches: accept an explicit empty ``stitches`` list (loose panels, no seams);
            a spec with no ``stitches`` key is refused either way.

    Raises:
        FileFormatError, PatternError, SeamError, UnitsError (all :class:`BoltInputError`),
        naming the file, the panel, edge or stitch, and the fix.
    """
    f = file or "<garmentcode>"
    pattern = spec.get("pattern") if isinstance(spec, dict) else None
    panels_spec = pattern.get("panels") if isinstance(pattern, dict) else None
    if not isinstance(panels_spec, dict) or not panels_spec:
        raise FileFormatError("not a GarmentCode specification (no pattern.panels)", file=f,
                              fix="give a GarmentCode *_specification.json")
    props = spec.get("properties")
    if not isinstance(props, dict) or "units_in_meter" not in props:
        raise FileFormatError("missing: the units of the vertices are unknown (not guessed)", file=f,
                              element="properties.units_in_meter",
                              fix="add \"properties\": {\"units_in_meter\": 100, \"curvature_coords\": \"relative\"}"
                              " (100 for vertices in centimetres, as GarmentCode writes them)")
    units = props["units_in_meter"]
    if not (_is_number(units) and units > 0):
        raise FileFormatError(f"{units!r} is not a positive number", file=f,
                              element="properties.units_in_meter",
                              fix="give how many pattern units make a metre (100 for centimetres)")
    if props.get("curvature_coords", "relative") != "relative":
        raise FileFormatError(f"{props.get('curvature_coords')!r} is not supported", file=f,
                              element="properties.curvature_coords",
                              fix="export the pattern with relative curvature coordinates (GarmentCode's default)")
    if "stitches" not in pattern:
        raise FileFormatError("missing: the panels would make a garment with no seams", file=f,
                              element="pattern.stitches",
                              fix="give the spec's stitches (GarmentCode writes them in pattern.stitches); for "
                              "loose panels give \"stitches\": [] and import with allow_no_stitches=True")
    stitches = pattern["stitches"]
    if not isinstance(stitches, list):
        raise FileFormatError("not a list", file=f, element="pattern.stitches",
                              fix="give a list of [side, side] stitches")
    if not stitches and not allow_no_stitches:
        raise FileFormatError("empty: the panels would make a garment with no seams", file=f,
                              element="pattern.stitches",
                              fix="give the stitches, or import with allow_no_stitches=True for loose panels")
    scale = 1.0 / float(units)
    extras = _extras(spec, panels_spec, stitches, f)
    order = pattern.get("panel_order") or list(panels_spec)
    if not isinstance(order, list) or any(not isinstance(p, str) or p not in panels_spec for p in order):
        raise FileFormatError("names a panel that pattern.panels does not have", file=f,
                              element="pattern.panel_order", fix=f"list panels among: {', '.join(panels_spec)}")
    order = list(dict.fromkeys(order)) + [p for p in panels_spec if p not in order]
    verts = {pname: _vertices(pname, panels_spec[pname], scale, f) for pname in order}
    _check_size(verts, float(units), f)
    sxz, height = 1.0, (lambda y: y)
    if body is not None:
        sxz = max(1.0, float(body.measurements.get("bust", GC_BODY_BUST)) / GC_BODY_BUST)
        height = _height_on(body, panels_spec, verts, order, scale)
    result_panels, mirrored, transforms = [], [], {}
    for pname in order:
        ps = panels_spec[pname]
        edges = _edges(pname, ps, verts[pname], scale, f)
        rot = _rotation(ps.get("rotation", [0, 0, 0]))
        t = np.asarray(ps.get("translation", [0, 0, 0]), dtype=np.float64) * scale * np.array([sxz, 1.0, sxz])
        t[1] = height(t[1])
        grain = np.pi / 2 if extras is None else extras["panels"][pname]["grain_angle"]
        label = _label(pname, ps.get("label")) if extras is None else extras["panels"][pname]["label"]
        if wrap and label not in ("sleeve", "cuff") and _in_plane(rot):
            # turned in its own plane only (GarmentCode tilts a skirt tier's panel so): the turn
            # goes into the 2D frame, which leaves the panel upright for the torso wrap and its
            # 3D layout unchanged (R p + t = I (R p) + t).  A sleeve's cuff keeps GarmentCode's
            # placement by the arm.
            edges = [e.transformed(rot[:2, :2], np.zeros(2)) for e in edges]
            grain += math.atan2(rot[1, 0], rot[0, 0])
            rot = np.eye(3)
        flip = np.eye(3)
        # the orientation from the exact area of the outline, curves included: a circle skirt's
        # vertices alone can be collinear or wind against its arcs
        mirror = signed_area(edges) < 0
        if mirror:
            flip[0, 0] = -1.0
            edges = [e.transformed(_MIRROR_U, np.zeros(2)) for e in edges]
            grain = np.pi - grain  # the grain line mirrored with the frame
            mirrored.append(pname)
        matrix = np.eye(4)
        matrix[:3, :3] = rot @ flip
        matrix[:3, 3] = t
        transforms[pname] = matrix
        placement = Placement("rigid", matrix=tuple(tuple(float(x) for x in row) for row in matrix))
        if wrap and np.allclose(rot, np.eye(3), atol=1e-6):
            placement = _wrap_placement(edges, matrix, gc_translation=np.asarray(ps.get("translation", [0, 0, 0]),
                                                                               dtype=np.float64) * scale,
                                        mirrored=mirror, height=height,
                                        leg=body is not None and "pant" in pname.lower()) or placement
        elif wrap and body is not None and label in ("sleeve", "cuff"):
            # a sleeve's cuff is a tube round the arm too, moved to its sleeve's end below
            sleeve = _sleeve_placement(edges, matrix, body)
            if sleeve is not None:
                edges, placement, quarter_turns, shift = sleeve
                # the panel's 2D frame turned by quarter_turns × 90° and shifted (new = R old +
                # shift): the 3D panel is unchanged, old = Rᵀ (new − shift)
                back = np.eye(4)
                back[:2, :2] = _quarter_turn(quarter_turns).T
                back[:2, 3] = -_quarter_turn(quarter_turns).T @ shift
                transforms[pname] = matrix @ back
                grain += quarter_turns * np.pi / 2
        try:
            result_panels.append(PatternPanel(pname, label, edges, grain_angle=grain, placement=placement,
                                              fabric=None if extras is None else extras["panels"][pname]["fabric"]))
        except BoltInputError as err:
            raise err.with_file(f) from None
    notes = []
    if wrap and body is not None:
        result_panels, cuffed = _seat_cuffs(result_panels, stitches, f)
        if cuffed:
            notes.append(f"cuffs moved along the arm to the end of the sleeve they are sewn to: {', '.join(cuffed)}")
        result_panels, seated = _seat_inserts(result_panels, transforms, stitches, f)
        if seated:
            notes.append(f"inserts moved sideways into the slits they are sewn into: {', '.join(seated)}")
        result_panels, moved = _close_layout_gaps(result_panels, transforms, stitches, f)
        if moved:
            notes.append("panels moved up or down to meet the pieces they are sewn to: "
                         + ", ".join(f"{n} {d * 100:+.1f} cm" for n, d in moved))
    by_name = {p.name: p for p in result_panels}

    seams = []
    for s, st in enumerate(stitches):
        (pa, ea), (pb, eb), extra = _stitch_sides(s, st, by_name, f)
        reverse = extra != "right_wrong"  # GarmentCode's ``swap``: first side's end to second's start
        la, lb = by_name[pa].edges[ea].length, by_name[pb].edges[eb].length
        gathering = 1.0
        if extras is not None:  # as Bolt wrote it
            kept = extras["seams"][s]
            seams.append(PatternSeam(SeamSide(pa, f"e{ea}"), SeamSide(pb, f"e{eb}", reverse=kept["reverse"]),
                                     kept["gathering"], name=kept["name"]))
            continue
        if abs(la - lb) / max(la, lb) > SEAM_LENGTH_REL:
            gathering = la / lb
            notes.append(f"stitch {s} ({pa}:{ea} - {pb}:{eb}): sides {la * 100:.1f} and {lb * 100:.1f} cm, "
                         f"sewn with gathering ratio {gathering:.3f}")
        if extra == "right_wrong":
            notes.append(f"stitch {s} ({pa}:{ea} - {pb}:{eb}): right_wrong (right side to wrong side), "
                         "sewn as a plain seam")
        seams.append(PatternSeam(SeamSide(pa, f"e{ea}"), SeamSide(pb, f"e{eb}", reverse=reverse), gathering,
                                 name=f"stitch-{s}"))
    holds = _holds(panels_spec, order)
    if holds:
        kinds = sorted({h.kind for h in holds})
        notes.append(f"{len(holds)} edges held while sewing, by GarmentCode's edge labels: {', '.join(kinds)}")
    layer, fabric = 0, FABRICS["cotton-jersey"]
    if extras is not None:
        name, layer, fabric = extras["name"], extras["layer"], result_panels[0].fabric
        notes.append(f"Bolt's extras restored: name {name!r}, layer {layer}, labels, fabrics, grain and seams")
    try:
        out = Pattern(name, tuple(result_panels), tuple(seams), layer=layer, fabric=fabric,
                      description=f"GarmentCode pattern {name}", holds=holds)
    except BoltInputError as err:
        raise err.with_file(f) from None
    return GarmentCodeImport(out, mirrored, notes)


GC_HOLD_LABELS = {"lower_interface": "waist", "strapless_top": "underarm", "left_collar": "neck.L",
                  "right_collar": "neck.R"}
"""GarmentCode's edge labels that its simulator attaches to the body while a garment is sewn
(``attachment_label_names`` of its default simulation settings) → Bolt's :class:`Hold` kinds."""


def _holds(panels_spec: dict, order) -> tuple[Hold, ...]:
    """The :class:`Hold` of every edge GarmentCode labels as attached to the body."""
    return tuple(Hold(GC_HOLD_LABELS[e["label"]], pname, f"e{k}") for pname in order
                 for k, e in enumerate(panels_spec[pname]["edges"])
                 if isinstance(e, dict) and e.get("label") in GC_HOLD_LABELS)


def read_garmentcode(path, *, body: Body | None = None, wrap: bool = True,
                     allow_no_stitches: bool = False) -> GarmentCodeImport:
    """Read a GarmentCode ``*_specification.json`` (see :func:`garmentcode_to_pattern`)."""
    path = Path(path)
    try:
        spec = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise FileFormatError("file does not exist", file=str(path), fix="check the path") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise FileFormatError(f"not valid JSON: {err}", file=str(path), fix="give a GarmentCode specification") from err
    name = path.name.removesuffix(".json").removesuffix("_specification")
    return garmentcode_to_pattern(spec, body=body, name=name, file=str(path), wrap=wrap,
                                  allow_no_stitches=allow_no_stitches)
