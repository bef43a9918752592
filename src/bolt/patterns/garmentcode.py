"""GarmentCode's ``specification.json`` → a Bolt :class:`Pattern`.

GarmentCode (Korosteleva & Sorkine-Hornung 2023) writes a pattern as panels of 2D vertices in
centimetres (``properties.units_in_meter: 100``), edges over vertex indices with optional
``curvature``, and ``stitches`` pairing (panel, edge) with (panel, edge).  The conversions:

- units: cm → m (``units_in_meter``);
- curvature, ``relative`` coordinates: a control point (t, k) sits at ``start + t·e + k·e⊥``
  with e = end − start and e⊥ = (−e_y, e_x); ``quadratic`` has one, ``cubic`` two;
  ``circle`` carries (radius, large_arc, right) and becomes an arc of bulge −2·c_y, where
  c_y = (r ∓ √(r² − d²/4))/d is GarmentCode's relative sagitta (negated when ``right``);
- outlines: GarmentCode lists each loop counter-clockwise as seen from outside the body, so
  the back panels are clockwise in their own 2D frame; Bolt wants counter-clockwise 2D
  outlines, so those panels' 2D frame is mirrored (u → −u) and their 3D transform composed
  with the same mirror: the rest shape and the 3D panel are unchanged;
- placement: ``translation`` (cm) and ``rotation`` (XYZ Euler, degrees) place each flat panel
  around a Y-up body facing +Z, as in Bolt; the translation is scaled from GarmentCode's body
  (172 cm; bust 99.8 cm) to the target body's height and girth, then :func:`place` pushes it
  clear of the skin.  By default (``wrap=True``) unrotated front and back panels are wrapped
  around the torso instead (centre line where GarmentCode's x = 0 falls, height from the
  translation), which brings their seams much closer together than flat panels;
- stitches → seams: each stitch runs its sides in the direction that brings the 3D end points
  together (a dart's two edges meet at their shared apex).  GarmentCode has no gathering
  ratio: a stitch whose sides differ by more than 1 % gets the ratio of their lengths, and
  the import reports it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import FABRICS, PANEL_LABELS, Body, BoltInputError, FileFormatError
from .pattern import (
    SEAM_LENGTH_REL,
    Edge,
    Pattern,
    PatternPanel,
    PatternSeam,
    Placement,
    SeamSide,
)

#: GarmentCode's reference body (assets/bodies/mean_all): height and bust [m].
GC_BODY_HEIGHT = 1.7199
GC_BODY_BUST = 0.998407


@dataclass
class GarmentCodeImport:
    """A converted pattern and what the conversion did.

    Attributes:
        pattern: the Bolt pattern.
        mirrored: panels whose 2D frame was mirrored to run counter-clockwise.
        notes: one line per conversion worth reporting (gathering ratios set, ...).
    """

    pattern: Pattern
    mirrored: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _label(name: str, label) -> str:
    if isinstance(label, str) and label in PANEL_LABELS:
        return label
    n = name.lower()
    for key, value in (("sleeve", "sleeve"), ("cuff", "cuff"), ("collar", "collar"), ("hood", "hood"),
                       ("wb", "waistband"), ("waist", "waistband"), ("skirt", "skirt"), ("pant", "leg"),
                       ("ftorso", "front"), ("front", "front"), ("btorso", "back"), ("back", "back")):
        if key in n:
            return value
    return "body"


def _rotation(euler_deg) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", np.asarray(euler_deg, dtype=np.float64), degrees=True).as_matrix()


def _edges(panel_name, spec, scale, file) -> list[Edge]:
    verts = np.asarray(spec["vertices"], dtype=np.float64) * scale
    edges = []
    for k, e in enumerate(spec["edges"]):
        where = f"panel {panel_name!r} edge {k}"
        try:
            i, j = (int(x) for x in e["endpoints"])
            start, end = verts[i], verts[j]
        except (KeyError, IndexError, TypeError, ValueError) as err:
            raise FileFormatError(f"bad edge end points: {err}", file=file, element=where,
                                  fix="give 'endpoints': [i, j] into the panel's vertices") from err
        curv = e.get("curvature")
        name = f"e{k}"
        if curv is None:
            edges.append(Edge(name, start, end))
            continue
        kind = curv.get("type")
        params = curv.get("params", [])
        d = end - start
        perp = np.array([-d[1], d[0]])
        if kind in ("quadratic", "cubic"):
            controls = np.array([start + c[0] * d + c[1] * perp for c in params], dtype=np.float64)
            edges.append(Edge(name, start, end, kind, controls))
        elif kind == "circle":
            radius, large_arc, right = float(params[0]) * scale, bool(params[1]), bool(params[2])
            chord = float(np.linalg.norm(d))
            centre = np.sqrt(max(radius**2 - chord**2 / 4, 0.0))
            cy = (radius + centre if large_arc else radius - centre) / chord
            cy = -cy if right else cy
            edges.append(Edge(name, start, end, "arc", bulge=-2.0 * cy))
        else:
            raise FileFormatError(f"unknown curvature type {kind!r}", file=file, element=where,
                                  fix="use quadratic, cubic or circle")
    return edges


def _wrap_placement(edges, matrix, *, gc_translation, mirrored: bool, height_scale: float) -> Placement | None:
    """A torso wrap for an unrotated panel in front of or behind the body: its centre line is
    where GarmentCode's x = 0 falls in the panel (u0), its v = 0 at the scaled translation
    height.  A panel reaching the centre line from one side is half a front or back (a quarter
    of the girth); one straddling it, a whole front or back."""
    tx, ty, tz = gc_translation
    if abs(tz) < 1e-3:
        return None
    xs = np.concatenate([e.polyline()[:, 0] for e in edges])
    world_x = (-xs if mirrored else xs) + tx
    straddles = world_x.min() < -0.02 and world_x.max() > 0.02
    return Placement("torso", angle=90.0 if tz > 0 else -90.0, v0=float(ty * height_scale),
                     u0=float(tx if mirrored else -tx), girth_share=0.5 if straddles else 0.25)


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


def garmentcode_to_pattern(spec: dict, *, body: Body | None = None, name: str = "garmentcode",
                           file: str | None = None, wrap: bool = True) -> GarmentCodeImport:
    """Convert a parsed GarmentCode specification (see the module docstring).

    Args:
        spec: the JSON object (with ``pattern`` and ``properties``).
        body: the body the pattern will be placed on; the panels' translations are scaled from
            GarmentCode's body to it.  None keeps GarmentCode's translations.
        name: the pattern's name.
        wrap: wrap unrotated front and back panels around the torso (as the library's are)
            instead of holding them flat where GarmentCode puts them; rotated panels (sleeves)
            keep GarmentCode's transform either way.
    """
    f = file or "<garmentcode>"
    try:
        props = spec.get("properties", {})
        pattern = spec["pattern"]
        panels_spec = pattern["panels"]
        stitches = pattern.get("stitches", [])
    except (AttributeError, KeyError, TypeError) as err:
        raise FileFormatError("not a GarmentCode specification (no pattern.panels)", file=f,
                              fix="give a GarmentCode *_specification.json") from err
    if props.get("curvature_coords", "relative") != "relative":
        raise FileFormatError(f"curvature_coords {props.get('curvature_coords')!r} is not supported", file=f,
                              fix="export the pattern with relative curvature coordinates (GarmentCode's default)")
    scale = 1.0 / float(props.get("units_in_meter", 100))
    sy, sxz = 1.0, 1.0
    if body is not None:
        sy = float(body.measurements.get("height", GC_BODY_HEIGHT)) / GC_BODY_HEIGHT
        sxz = max(1.0, float(body.measurements.get("bust", GC_BODY_BUST)) / GC_BODY_BUST)
    order = pattern.get("panel_order") or list(panels_spec)
    result_panels, mirrored, transforms, vertex_index = [], [], {}, {}
    for pname in order:
        ps = panels_spec[pname]
        edges = _edges(pname, ps, scale, f)
        verts = np.array([e.start for e in edges])
        area = 0.5 * float(verts[:, 0] @ np.roll(verts[:, 1], -1) - verts[:, 1] @ np.roll(verts[:, 0], -1))
        rot = _rotation(ps.get("rotation", [0, 0, 0]))
        t = np.asarray(ps.get("translation", [0, 0, 0]), dtype=np.float64) * scale * np.array([sxz, sy, sxz])
        flip = np.eye(3)
        if area < 0:
            flip[0, 0] = -1.0
            m2 = np.diag([-1.0, 1.0])
            edges = [Edge(e.name, e.start @ m2, e.end @ m2, e.kind, e.controls @ m2 if len(e.controls) else e.controls,
                          -e.bulge) for e in edges]
            mirrored.append(pname)
        matrix = np.eye(4)
        matrix[:3, :3] = rot @ flip
        matrix[:3, 3] = t
        transforms[pname] = matrix
        vertex_index[pname] = [tuple(int(x) for x in e["endpoints"]) for e in ps["edges"]]
        placement = Placement("rigid", matrix=tuple(tuple(float(x) for x in row) for row in matrix))
        grain = np.pi / 2
        if wrap and np.allclose(rot, np.eye(3), atol=1e-6):
            placement = _wrap_placement(edges, matrix, gc_translation=np.asarray(ps.get("translation", [0, 0, 0]),
                                                                               dtype=np.float64) * scale,
                                        mirrored=area < 0, height_scale=sy) or placement
        elif wrap and body is not None and _label(pname, ps.get("label")) == "sleeve":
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
            result_panels.append(PatternPanel(pname, _label(pname, ps.get("label")), edges, grain_angle=grain,
                                              placement=placement))
        except BoltInputError as err:
            raise err.with_file(f) from None
    by_name = {p.name: p for p in result_panels}

    def ends3d(pname, k):
        e = by_name[pname].edges[k]
        p = np.array([[*e.start, 0.0, 1.0], [*e.end, 0.0, 1.0]]) @ transforms[pname].T
        return p[:, :3]

    seams, notes = [], []
    for s, st in enumerate(stitches):
        try:
            (pa, ea), (pb, eb) = ((side["panel"], int(side["edge"])) for side in st[:2])
            _ = by_name[pa].edges[ea], by_name[pb].edges[eb]  # the edges exist
        except (KeyError, IndexError, TypeError, ValueError) as err:
            raise FileFormatError(f"bad stitch: {err}", file=f, element=f"stitch {s}",
                                  fix="give two {panel, edge} sides naming existing panels and edges") from err
        if pa == pb and set(vertex_index[pa][ea]) & set(vertex_index[pb][eb]):
            a_ends, b_ends = vertex_index[pa][ea], vertex_index[pb][eb]
            reverse = a_ends[1] == b_ends[0] or a_ends[0] == b_ends[1]
        else:
            a3, b3 = ends3d(pa, ea), ends3d(pb, eb)
            same = np.linalg.norm(a3 - b3, axis=1).sum()
            crossed = np.linalg.norm(a3 - b3[::-1], axis=1).sum()
            reverse = crossed < same
        la, lb = by_name[pa].edges[ea].length, by_name[pb].edges[eb].length
        gathering = 1.0
        if abs(la - lb) / max(la, lb) > SEAM_LENGTH_REL:
            gathering = la / lb
            notes.append(f"stitch {s} ({pa}:{ea} - {pb}:{eb}): sides {la * 100:.1f} and {lb * 100:.1f} cm, "
                         f"sewn with gathering ratio {gathering:.3f}")
        seams.append(PatternSeam(SeamSide(pa, f"e{ea}"), SeamSide(pb, f"e{eb}", reverse=reverse), gathering,
                                 name=f"stitch-{s}"))
    try:
        out = Pattern(name, tuple(result_panels), tuple(seams), layer=0, fabric=FABRICS["cotton-jersey"],
                      description=f"GarmentCode pattern {name}")
    except BoltInputError as err:
        raise err.with_file(f) from None
    return GarmentCodeImport(out, mirrored, notes)


def read_garmentcode(path, *, body: Body | None = None, wrap: bool = True) -> GarmentCodeImport:
    """Read a GarmentCode ``*_specification.json`` (see :func:`garmentcode_to_pattern`)."""
    path = Path(path)
    try:
        spec = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise FileFormatError("file does not exist", file=str(path), fix="check the path") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise FileFormatError(f"not valid JSON: {err}", file=str(path), fix="give a GarmentCode specification") from err
    name = path.name.removesuffix(".json").removesuffix("_specification")
    return garmentcode_to_pattern(spec, body=body, name=name, file=str(path), wrap=wrap)
