"""The parametric garment library: patterns drafted from a body's measurements.

Every garment is drafted in metres from ``body.measurements`` (bust, waist, hips, shoulder
width, arm length) and the heights of ``body.landmarks`` (shoulders, bust, waist, hips, crotch,
knees, ankles), the way a tailor drafts a block: a torso block (front and back with armholes,
shoulders and neckline), sleeves whose cap length is solved to match the armhole, trouser legs
with a rise, bands (collar, cuffs, waistband) whose edges are made from the lengths they are
sewn to.  Options are keyword arguments with the defaults below; lengths in metres.

    build_pattern("t-shirt", body, ease=0.10)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from ..model import FABRICS, Body, PatternError
from .pattern import (
    Edge,
    Pattern,
    PatternPanel,
    PatternSeam,
    Placement,
    SeamSide,
    cubic,
    line,
)

#: the vest's cloth: polyester in fluorescent yellow (EN ISO 20471 asks for a fluorescent colour)
HI_VIS = replace(FABRICS["polyester"], color="#d7ef1e")

# -- helpers ---------------------------------------------------------------------------------


def _swap_side(name: str) -> str:
    if name.endswith(".L"):
        return name[:-2] + ".R"
    if name.endswith(".R"):
        return name[:-2] + ".L"
    return name


def mirror_edges(edges, *, rename: bool = True) -> list[Edge]:
    """The outline mirrored across u = 0, still counter-clockwise; .L/.R edge names swapped."""
    m = np.diag([-1.0, 1.0])
    out = []
    for e in reversed(edges):
        r = e.transformed(m, np.zeros(2)).reversed()
        out.append(Edge(_swap_side(e.name) if rename else e.name, r.start, r.end, r.kind, r.controls, r.bulge))
    return out


def _sew(a_panel, a_edge, b_panel, b_edge, name, *, reverse=True, gathering=1.0) -> PatternSeam:
    return PatternSeam(SeamSide(a_panel, a_edge), SeamSide(b_panel, b_edge, reverse=reverse), gathering, name)


def _m(body: Body, key: str) -> float:
    try:
        return float(body.measurements[key])
    except KeyError:
        raise PatternError(f"body has no measurement {key!r}", element=f"body {body.name!r}",
                           fix="build the body with bolt.bodies, which measures it") from None


def _y(body: Body, key: str) -> float:
    try:
        return float(body.landmarks[key][1])
    except KeyError:
        raise PatternError(f"body has no landmark {key!r}", element=f"body {body.name!r}",
                           fix="build the body with bolt.bodies, which adds landmarks") from None


# -- torso block -----------------------------------------------------------------------------


@dataclass(frozen=True)
class TorsoBlock:
    """Dimensions of a front/back torso panel [m] (v = 0 at the hem; u = 0 on the centre line)."""

    y_hem: float
    hem_half: float          # half width at the hem
    chest_half: float        # half width at the armhole bottom
    v_armhole: float         # armhole bottom above the hem
    shoulder_u: float        # shoulder tip
    v_shoulder: float
    neck_u: float            # neck side point
    v_neck: float
    neck_depth_front: float
    neck_depth_back: float
    waist_half: float | None = None   # fitted waist (dress); None: straight side
    v_waist: float = 0.0
    hip_half: float | None = None
    v_hip: float = 0.0


def torso_block(body: Body, *, ease: float, hem_y: float, neck_depth_front: float = 0.07,
                neck_depth_back: float = 0.02, armhole_drop: float = 0.0, extra_shoulder: float = 0.0) -> TorsoBlock:
    """A torso block for ``body`` with ``ease`` [m] added to the larger of bust and hip girths."""
    bust, hips = _m(body, "bust"), _m(body, "hips")
    sw = _m(body, "shoulder_width")
    y_sh = _y(body, "shoulder.L")
    y_neck = _y(body, "neck")
    y_ah = y_sh - 0.46 * sw - armhole_drop
    hem_girth = max(bust, hips if hem_y < _y(body, "waist") else bust) + ease
    chest = bust + ease
    shoulder_u = 0.5 * sw + 0.04 + extra_shoulder
    return TorsoBlock(
        y_hem=hem_y, hem_half=max(hem_girth, chest) / 4.0, chest_half=chest / 4.0, v_armhole=y_ah - hem_y,
        shoulder_u=min(shoulder_u, chest / 4.0 - 0.01), v_shoulder=y_sh + 0.035 - hem_y,
        neck_u=0.26 * sw, v_neck=y_neck - 0.01 - hem_y,
        neck_depth_front=neck_depth_front, neck_depth_back=neck_depth_back,
    )


_SIDE_NAMES = {1: ["side"], 2: ["side-low", "side"], 3: ["side-low", "side-mid", "side"]}


def torso_panel(name: str, block: TorsoBlock, *, front: bool, label: str, fabric=None,
                clearance: float = 0.0) -> PatternPanel:
    """A front (u → the character's left) or back (u → the character's right) torso panel."""
    b = block
    plus = "L" if front else "R"
    depth = b.neck_depth_front if front else b.neck_depth_back
    xa, va = b.chest_half, b.v_armhole
    xt, vt = b.shoulder_u, b.v_shoulder
    xn, vn = b.neck_u, b.v_neck
    # the side of the panel at +u, from the hem up to the armhole bottom
    side = [(b.hem_half, 0.0)]
    if b.hip_half is not None:
        side.append((b.hip_half, b.v_hip))
    if b.waist_half is not None:
        side.append((b.waist_half, b.v_waist))
    side.append((xa, va))
    edges = [line("hem", (-b.hem_half, 0.0), (b.hem_half, 0.0))]
    names = _SIDE_NAMES[len(side) - 1]
    for k in range(len(side) - 1):
        edges.append(line(f"{names[k]}.{plus}", side[k], side[k + 1]))
    dv = vt - va
    # the armhole scoops in from the underarm point and rises straight to the shoulder tip
    edges.append(cubic(f"armhole.{plus}", (xa, va), (xt + 0.2 * (xa - xt), va),
                       (xt - 0.01, va + 0.4 * dv), (xt, vt)))
    edges.append(line(f"shoulder.{plus}", (xt, vt), (xn, vn)))
    edges.append(cubic(f"neck.{plus}", (xn, vn), (xn, vn - 0.6 * depth), (0.45 * xn, vn - depth), (0.0, vn - depth)))
    right_half = edges[1:]
    left_half = mirror_edges(right_half)
    edges = edges[:1] + right_half + left_half
    return PatternPanel(name, label, edges, fabric=fabric,
                        placement=Placement("torso", angle=90.0 if front else -90.0, v0=b.y_hem, clearance=clearance))


def _torso_seams(front: str, back: str, block: TorsoBlock) -> list[PatternSeam]:
    seams = []
    sides = _SIDE_NAMES[1 + (block.waist_half is not None) + (block.hip_half is not None)]
    for s in ("L", "R"):
        for name in sides:
            seams.append(_sew(front, f"{name}.{s}", back, f"{name}.{s}", f"{name}-{s}"))
        seams.append(_sew(front, f"shoulder.{s}", back, f"shoulder.{s}", f"shoulder-{s}"))
    return seams


# -- sleeves and bands ---------------------------------------------------------------------


def sleeve_half(name: str, *, top_on_plus: bool, width_cap: float, width_hem: float, length: float,
                cap_length: float, part: str, front: bool, v0: float, fabric=None, clearance=0.0) -> PatternPanel:
    """Half a sleeve (front or back of the arm), cap solved so its length is ``cap_length``.

    The over-arm edge ``top`` runs along the arm's top, ``under`` along its underside; the cap
    rises from the underarm corner to the top corner at v = ``length``.
    """
    def cap(height, half_width):
        return cubic("cap", (half_width, length), (0.1 * half_width, length),
                     (-0.7 * half_width, length - height * 0.9), (-half_width, length - height))

    hw_c, hw_h = width_cap / 2, width_hem / 2
    lo, hi = 1e-3, 0.7 * length
    if cap(hi, hw_c).length < cap_length:
        # a short sleeve cannot rise that high: widen it until the cap reaches at 70 % height
        if cap(hi, cap_length).length < cap_length:
            raise PatternError(f"cannot draft a sleeve cap {cap_length * 100:.1f} cm long on a "
                               f"{length * 100:.1f} cm long sleeve", element=f"panel {name!r}",
                               fix="give a longer sleeve")
        hw_c = brentq(lambda w: cap(hi, w).length - cap_length, hw_c, cap_length, xtol=1e-12)
        hw_h = max(hw_h, hw_c * width_hem / width_cap)
    if cap(lo, hw_c).length > cap_length:
        raise PatternError(f"cannot draft a sleeve cap {cap_length * 100:.1f} cm long on a "
                           f"{2 * hw_c * 100:.1f} cm wide sleeve", element=f"panel {name!r}",
                           fix="use a smaller sleeve ease or a larger armhole")
    height = brentq(lambda h: cap(h, hw_c).length - cap_length, lo, hi, xtol=1e-12)
    c = cap(height, hw_c)
    edges = [
        line("hem", (-hw_h, 0.0), (hw_h, 0.0)),
        line("top", (hw_h, 0.0), (hw_c, length)),
        c,
        line("under", (-hw_c, length - height), (-hw_h, 0.0)),
    ]
    if not top_on_plus:
        edges = mirror_edges(edges, rename=False)
    return PatternPanel(name, "sleeve", edges, fabric=fabric,
                        placement=Placement(part, angle=90.0 if front else -90.0, v0=v0, clearance=clearance))


def band(name: str, label: str, bottom: list[tuple[str, float]], height: float, *, part: str, v0: float,
         angle: float, fabric=None, clearance=0.0) -> PatternPanel:
    """A rectangular band whose bottom edge is split into named pieces of given lengths [m], in
    u order; its ends ``end.a`` (at +u) and ``end.b`` (at -u) are sewn together to close it."""
    total = sum(length for _, length in bottom)
    u = -total / 2
    edges = []
    for piece, length in bottom:
        edges.append(line(piece, (u, 0.0), (u + length, 0.0)))
        u += length
    edges += [line("end.a", (total / 2, 0.0), (total / 2, height)),
              line("top", (total / 2, height), (-total / 2, height)),
              line("end.b", (-total / 2, height), (-total / 2, 0.0))]
    return PatternPanel(name, label, edges, grain_angle=0.0, fabric=fabric,
                        placement=Placement(part, angle=angle, v0=v0, clearance=clearance, girth_share=1.0))


def _add_sleeves(panels, seams, body, front, back, *, length: float, ease: float, hem_ease: float,
                 cuff_height: float = 0.0, fabric=None, clearance=0.0):
    """Sleeves for both arms, sewn to the armholes; cuffs when ``cuff_height`` > 0.

    ``length`` is the sleeve's length from the shoulder joint down the arm [m]."""
    from .placement import limb_proximal_length

    bust = _m(body, "bust")
    arm_girth = 0.33 * bust + ease
    wrist_girth = 0.10 * bust + 0.08
    hem_girth = max(arm_girth - (arm_girth - wrist_girth - hem_ease) * min(1.0, length / _m(body, "arm_length")),
                    wrist_girth + hem_ease)
    fp, bp = next(p for p in panels if p.name == front), next(p for p in panels if p.name == back)
    for s in ("L", "R"):
        part = f"arm.{s}"
        reach = limb_proximal_length(body, part)
        v0 = reach - length - 0.02  # the cap top 2 cm down the arm from the shoulder joint
        for face, host in (("front", fp), ("back", bp)):
            cap_length = host.edge(f"armhole.{s}").length
            top_on_plus = (s == "L") == (face == "front")
            name = f"sleeve-{face}.{s}"
            panels.append(sleeve_half(name, top_on_plus=top_on_plus, width_cap=min(arm_girth / 2, 0.85 * cap_length),
                                      width_hem=hem_girth / 2, length=length, cap_length=cap_length, part=part,
                                      front=face == "front", v0=v0, fabric=fabric, clearance=clearance))
            seams.append(_sew(name, "cap", host.name, f"armhole.{s}", f"armhole-{face}-{s}"))
        seams.append(_sew(f"sleeve-front.{s}", "top", f"sleeve-back.{s}", "top", f"overarm-{s}"))
        seams.append(_sew(f"sleeve-front.{s}", "under", f"sleeve-back.{s}", "under", f"underarm-{s}"))
        if cuff_height > 0:
            w = hem_girth / 2
            cuff = band(f"cuff.{s}", "cuff", [("top-front", w), ("top-back", w)], cuff_height, part=part,
                        v0=v0 - cuff_height, angle=0.0, fabric=fabric, clearance=clearance)
            # the band's bottom edge is sewn to the sleeve: flip it so its "bottom" is at the top
            panels.append(_flip_band(cuff))
            seams.append(_sew(f"sleeve-front.{s}", "hem", cuff.name, "top-front", f"cuff-front-{s}"))
            seams.append(_sew(f"sleeve-back.{s}", "hem", cuff.name, "top-back", f"cuff-back-{s}"))
            seams.append(_sew(cuff.name, "end.a", cuff.name, "end.b", f"cuff-close-{s}"))


def _flip_band(panel: PatternPanel) -> PatternPanel:
    """Rotate a band by 180° in its plane (its split edge on top), shifted back to v ≥ 0."""
    height = max(e.start[1] for e in panel.edges)
    m = -np.eye(2)
    edges = [e.transformed(m, np.array([0.0, height])) for e in panel.edges]
    pl = panel.placement
    return PatternPanel(panel.name, panel.label, edges, panel.grain_angle + np.pi, panel.fabric,
                        Placement(pl.part, angle=pl.angle + 180.0, v0=pl.v0, clearance=pl.clearance,
                                  girth_share=pl.girth_share))


def _add_collar(panels, seams, front: PatternPanel, back: PatternPanel, *, height: float, v0: float, fabric=None,
                clearance=0.0):
    pieces = [("back.R", back.edge("neck.R").length), ("front.R", front.edge("neck.R").length),
              ("front.L", front.edge("neck.L").length), ("back.L", back.edge("neck.L").length)]
    collar = band("collar", "collar", pieces, height, part="neck", v0=v0, angle=90.0, fabric=fabric,
                  clearance=clearance)
    panels.append(collar)
    for piece, panel, edge in (("front.L", front, "neck.L"), ("front.R", front, "neck.R"),
                               ("back.L", back, "neck.L"), ("back.R", back, "neck.R")):
        seams.append(_sew("collar", piece, panel.name, edge, f"collar-{piece}"))
    seams.append(_sew("collar", "end.a", "collar", "end.b", "collar-close"))


# -- garments ---------------------------------------------------------------------------------


def _layer_clearance(layer: int) -> float:
    return 0.02 * layer


def t_shirt(body: Body, *, ease: float = 0.10, length: float = 0.0, sleeve_length: float = 0.20) -> Pattern:
    """T-shirt: front, back and short sleeves.  ``length`` lowers (or raises, < 0) the hem [m]."""
    hem = _y(body, "hips") + 0.02 - length
    block = torso_block(body, ease=ease, hem_y=hem)
    panels = [torso_panel("front", block, front=True, label="front"),
              torso_panel("back", block, front=False, label="back")]
    seams = _torso_seams("front", "back", block)
    _add_sleeves(panels, seams, body, "front", "back", length=sleeve_length, ease=0.06, hem_ease=0.06)
    return Pattern("t-shirt", tuple(panels), tuple(seams), layer=0, fabric=FABRICS["cotton-jersey"],
                   description=GARMENTS["t-shirt"].description)


def shirt(body: Body, *, ease: float = 0.14, length: float = 0.0, cuff_height: float = 0.06,
          collar_height: float = 0.035) -> Pattern:
    """Long-sleeve shirt with a stand collar and cuffs."""
    layer = 1
    c = _layer_clearance(layer)
    hem = _y(body, "crotch") + 0.04 - length
    block = torso_block(body, ease=ease, hem_y=hem, neck_depth_front=0.06, neck_depth_back=0.02)
    front = torso_panel("front", block, front=True, label="front", clearance=c)
    back = torso_panel("back", block, front=False, label="back", clearance=c)
    panels, seams = [front, back], _torso_seams("front", "back", block)
    sleeve = _m(body, "arm_length") + 0.03 - cuff_height
    _add_sleeves(panels, seams, body, "front", "back", length=sleeve, ease=0.08, hem_ease=0.08,
                 cuff_height=cuff_height, clearance=c)
    _add_collar(panels, seams, front, back, height=collar_height, v0=block.y_hem + block.v_neck - 0.005, clearance=c)
    return Pattern("shirt", tuple(panels), tuple(seams), layer=layer, fabric=FABRICS["cotton-poplin"],
                   description=GARMENTS["shirt"].description)


def jacket(body: Body, *, ease: float = 0.26, length: float = 0.0, collar_height: float = 0.06) -> Pattern:
    """Jacket cut large enough to go over a shirt or a t-shirt: body, long sleeves, collar."""
    layer = 2
    c = _layer_clearance(layer)
    hem = _y(body, "crotch") + 0.02 - length
    block = torso_block(body, ease=ease, hem_y=hem, neck_depth_front=0.07, neck_depth_back=0.025,
                        armhole_drop=0.03, extra_shoulder=0.015)
    front = torso_panel("front", block, front=True, label="front", clearance=c)
    back = torso_panel("back", block, front=False, label="back", clearance=c)
    panels, seams = [front, back], _torso_seams("front", "back", block)
    _add_sleeves(panels, seams, body, "front", "back", length=_m(body, "arm_length") + 0.04, ease=0.14,
                 hem_ease=0.12, clearance=c)
    _add_collar(panels, seams, front, back, height=collar_height, v0=block.y_hem + block.v_neck - 0.005, clearance=c)
    return Pattern("jacket", tuple(panels), tuple(seams), layer=layer, fabric=FABRICS["fleece"],
                   description=GARMENTS["jacket"].description)


def dress(body: Body, *, ease: float = 0.08, length: float = 0.0, flare: float = 0.35) -> Pattern:
    """Sleeveless A-line dress: fitted to the waist, flared below the hips to the knee.

    ``flare`` is the widening of each half-panel per metre below the hips [m/m]."""
    bust, waist, hips = _m(body, "bust"), _m(body, "waist"), _m(body, "hips")
    y_hips, y_waist = _y(body, "hips"), _y(body, "waist")
    hem = _y(body, "knee.L") - 0.02 - length
    block = torso_block(body, ease=ease, hem_y=hem, neck_depth_front=0.09, neck_depth_back=0.04, armhole_drop=0.01)
    hip_half = (hips + ease) / 4
    waist_half = max((waist + ease + 0.04) / 4, 0.5 * (hip_half + (bust + ease) / 4) - 0.04)
    block = TorsoBlock(**{**vars(block), "hem_half": hip_half + flare * (y_hips - hem), "hip_half": hip_half,
                          "v_hip": y_hips - hem, "waist_half": waist_half, "v_waist": y_waist - hem})
    panels = [torso_panel("front", block, front=True, label="front"),
              torso_panel("back", block, front=False, label="back")]
    return Pattern("dress", tuple(panels), tuple(_torso_seams("front", "back", block)), layer=0,
                   fabric=FABRICS["polyester"], description=GARMENTS["dress"].description)


def hi_vis_vest(body: Body, *, ease: float = 0.24, length: float = 0.0, strap_width: float = 0.0,
                pocket_size: float = 0.0) -> Pattern:
    """High-visibility vest: sleeveless body with a V neck, two reflective straps around it and
    two patch pockets below them, all sewn onto the faces of the front and back (the paper's
    Fig. 6).  ``strap_width`` and ``pocket_size`` default (0) to 3 % and 7.5 % of the height."""
    layer = 3
    c = _layer_clearance(layer)
    height = _m(body, "height")
    strap_width = strap_width or 0.03 * height
    pocket_size = pocket_size or 0.075 * height
    hem = _y(body, "hips") - length
    block = torso_block(body, ease=ease, hem_y=hem, neck_depth_front=0.095 * height, neck_depth_back=0.03,
                        armhole_drop=0.05)
    front = torso_panel("front", block, front=True, label="front", clearance=c)
    back = torso_panel("back", block, front=False, label="back", clearance=c)
    panels, seams = [front, back], _torso_seams("front", "back", block)
    v_pocket = 0.03
    low = v_pocket + 1.1 * pocket_size + 0.02
    v_bottom = block.v_neck - block.neck_depth_front
    straps = (low, low + strap_width + 0.5 * (v_bottom - (low + 2 * strap_width)))
    tape = FABRICS["reflective-tape"]
    for host in (front, back):
        for k, v in enumerate(straps):
            lo, hi = _chord(host, v), _chord(host, v + strap_width)
            half = min(-lo[0], lo[1], -hi[0], hi[1]) - 0.015
            name = f"strap-{host.name}-{k}"
            edges = [line("bottom", (-half, 0.0), (half, 0.0)), line("end.a", (half, 0.0), (half, strap_width)),
                     line("top", (half, strap_width), (-half, strap_width)),
                     line("end.b", (-half, strap_width), (-half, 0.0))]
            panels.append(PatternPanel(name, "strap", edges, grain_angle=0.0, fabric=tape,
                                       placement=Placement("on-panel", host=host.name, host_offset=(0.0, v, 0.0))))
            bottom = np.array([(-half, v), (half, v)])
            top = np.array([(half, v + strap_width), (-half, v + strap_width)])
            seams.append(PatternSeam(SeamSide(name, "bottom"), SeamSide(host.name, path=bottom), name=f"{name}-bottom"))
            seams.append(PatternSeam(SeamSide(name, "top"), SeamSide(host.name, path=top), name=f"{name}-top"))
    # patch pockets below the lower strap, left and right of the front opening line
    w, h = pocket_size, pocket_size * 1.1
    v_top = v_pocket + h
    for s, sign in (("L", 1.0), ("R", -1.0)):
        cu = sign * min(0.5 * block.hem_half, block.chest_half - w / 2 - 0.04)
        name = f"pocket.{s}"
        sewn = cubic("sewn", (-w / 2, h), (-w / 2, -h / 3), (w / 2, -h / 3), (w / 2, h))
        edges = [sewn, line("top", (w / 2, h), (-w / 2, h))]
        dv = v_top - h
        panels.append(PatternPanel(name, "pocket", edges, placement=Placement("on-panel", host="front",
                                                                              host_offset=(cu, dv, 0.0))))
        path = sewn.points_at_fractions(np.linspace(0.0, 1.0, 97)) + np.array([cu, dv])
        seams.append(PatternSeam(SeamSide(name, "sewn"), SeamSide("front", path=path), name=f"{name}-sewn"))
    return Pattern("hi-vis-vest", tuple(panels), tuple(seams), layer=layer, fabric=HI_VIS,
                   description=GARMENTS["hi-vis-vest"].description)


def _chord(panel: PatternPanel, v: float) -> tuple[float, float]:
    from .placement import _width_profile

    lo, hi = _width_profile(panel, np.array([v]))
    return float(lo[0]), float(hi[0])


def _waist_girth(body: Body, rise: float) -> tuple[float, float]:
    """(height [m], girth [m]) of a waistline ``rise`` of the way from the hips to the waist."""
    y_h, y_w = _y(body, "hips"), _y(body, "waist")
    hips, waist = _m(body, "hips"), _m(body, "waist")
    return y_h + rise * (y_w - y_h), hips + rise * (waist - hips)


def _skirt_like_waistband(panels, seams, pieces, y, height, fabric=None, clearance=0.0):
    wb = band("waistband", "waistband", pieces, height, part="torso", v0=y, angle=90.0, fabric=fabric,
              clearance=clearance)
    panels.append(wb)
    seams.append(_sew("waistband", "end.a", "waistband", "end.b", "waistband-close"))
    return wb


def trousers(body: Body, *, ease: float = 0.08, length: float = 0.0, rise: float = 0.55,
             waistband_height: float = 0.04) -> Pattern:
    """Trousers: four leg panels (front/back × left/right) with a rise, and a waistband.

    ``rise`` places the waistline between the hips (0) and the natural waist (1)."""
    hips = _m(body, "hips")
    y_top, g_top = _waist_girth(body, rise)
    y_hips, y_crotch = _y(body, "hips"), _y(body, "crotch")
    hem = _y(body, "ankle.L") + 0.03 + length
    v_top, v_hip, v_crotch = y_top - hem, y_hips - hem, y_crotch - hem - 0.015
    side_dx = (hips - g_top) / 16  # half of each panel's waist reduction is taken at the side seam
    front_lengths = [0.0, 0.0]  # inseam, outseam of the front, set by the first front panel

    def leg(name, *, back: bool, mirrored: bool, side: str):
        hip_w = (hips + ease) / 4 + (0.01 if back else -0.01)
        waist_w = (g_top + ease) / 4 + (0.01 if back else -0.01)
        ext = (0.07 if back else 0.045) * hips
        hem_w = 0.17 * hips + 0.05 - 0.01
        uc = 0.5 * (hip_w - ext)
        inner, outer = uc - hem_w / 2, uc + hem_w / 2
        if back:
            # the back's hem corners are set so that its inseam and outseam are exactly as long
            # as the front's (which they are sewn to)
            inner = -ext + np.sqrt(front_lengths[0] ** 2 - v_crotch**2)
            outer = hip_w - np.sqrt(front_lengths[1] ** 2 - v_hip**2)
        top_in = hip_w - side_dx - waist_w + (0.02 if back else 0.0)
        v_back = 0.02 if back else 0.0  # the back rises higher at the centre
        edges = [
            line("hem", (inner, 0.0), (outer, 0.0)),
            line("outseam", (outer, 0.0), (hip_w, v_hip)),
            line("hip", (hip_w, v_hip), (hip_w - side_dx, v_top)),
            line("waist", (hip_w - side_dx, v_top), (top_in, v_top + v_back)),
            cubic("rise", (top_in, v_top + v_back), (0.0, v_crotch + 0.5 * (v_top - v_crotch)),
                  (-0.1 * ext, v_crotch + 0.02), (-ext, v_crotch)),
            line("inseam", (-ext, v_crotch), (inner, 0.0)),
        ]
        if not back:
            front_lengths[:] = [edges[5].length, edges[1].length]
        if mirrored:
            edges = mirror_edges(edges, rename=False)
        u0 = -top_in if mirrored else top_in  # the centre line at the waist
        return PatternPanel(name, "leg", edges, placement=Placement(f"leg.{side}", angle=-90.0 if back else 90.0,
                                                                     v0=hem, u0=u0))

    panels = [leg("front.L", back=False, mirrored=False, side="L"), leg("front.R", back=False, mirrored=True, side="R"),
              leg("back.L", back=True, mirrored=True, side="L"), leg("back.R", back=True, mirrored=False, side="R")]
    seams = [_sew("front.L", "rise", "front.R", "rise", "centre-front"),
             _sew("back.L", "rise", "back.R", "rise", "centre-back")]
    for s in ("L", "R"):
        for e in ("outseam", "hip", "inseam"):
            seams.append(_sew(f"front.{s}", e, f"back.{s}", e, f"{e}-{s}"))
    pieces = [(f"{k}", next(p for p in panels if p.name == k).edge("waist").length)
              for k in ("back.R", "front.R", "front.L", "back.L")]
    _skirt_like_waistband(panels, seams, pieces, y_top, waistband_height)
    for k, _ in pieces:
        seams.append(_sew("waistband", k, k, "waist", f"waistband-{k}"))
    return Pattern("trousers", tuple(panels), tuple(seams), layer=0, fabric=FABRICS["denim"],
                   description=GARMENTS["trousers"].description)


def skirt(body: Body, *, ease: float = 0.06, length: float = 0.0, rise: float = 0.45,
          waistband_height: float = 0.04) -> Pattern:
    """Straight skirt to just above the knee: front, back and a waistband."""
    hips = _m(body, "hips")
    y_top, g_top = _waist_girth(body, rise)
    y_hips = _y(body, "hips")
    hem = _y(body, "knee.L") + 0.06 - length
    panels = []
    for face in ("front", "back"):
        hip_w = (hips + ease) / 4
        top_w = (g_top + ease) / 4
        edges = [line("hem", (-hip_w, 0.0), (hip_w, 0.0))]
        right = [line("side-low.X", (hip_w, 0.0), (hip_w, y_hips - hem)),
                 line("side.X", (hip_w, y_hips - hem), (top_w, y_top - hem)),
                 line("waist.X", (top_w, y_top - hem), (0.0, y_top - hem))]
        plus = "L" if face == "front" else "R"
        right = [Edge(e.name.replace("X", plus), e.start, e.end) for e in right]
        edges += right + mirror_edges(right)
        panels.append(PatternPanel(face, "skirt", edges, placement=Placement("torso", angle=90.0 if face == "front"
                                                                             else -90.0, v0=hem)))
    seams = []
    for s in ("L", "R"):
        for e in ("side-low", "side"):
            seams.append(_sew("front", f"{e}.{s}", "back", f"{e}.{s}", f"{e}-{s}"))
    f, b = panels
    pieces = [("back.R", b.edge("waist.R").length), ("front.R", f.edge("waist.R").length),
              ("front.L", f.edge("waist.L").length), ("back.L", b.edge("waist.L").length)]
    _skirt_like_waistband(panels, seams, pieces, y_top, waistband_height)
    for piece, panel, edge in (("back.R", "back", "waist.R"), ("front.R", "front", "waist.R"),
                               ("front.L", "front", "waist.L"), ("back.L", "back", "waist.L")):
        seams.append(_sew("waistband", piece, panel, edge, f"waistband-{piece}"))
    return Pattern("skirt", tuple(panels), tuple(seams), layer=0, fabric=FABRICS["cotton-poplin"],
                   description=GARMENTS["skirt"].description)


# -- registry ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class GarmentType:
    """A library garment: its builder, one-line description, default layer and fabric."""

    name: str
    description: str
    build: Callable[..., Pattern]
    layer: int
    fabric: str


GARMENTS: dict[str, GarmentType] = {
    g.name: g
    for g in (
        GarmentType("t-shirt", "short-sleeve t-shirt, cotton jersey, layer 0", t_shirt, 0, "cotton-jersey"),
        GarmentType("shirt", "long-sleeve shirt with stand collar and cuffs, poplin, layer 1", shirt, 1,
                    "cotton-poplin"),
        GarmentType("trousers", "trousers with waistband, denim, layer 0", trousers, 0, "denim"),
        GarmentType("skirt", "straight skirt with waistband, to above the knee, poplin, layer 0", skirt, 0,
                    "cotton-poplin"),
        GarmentType("dress", "sleeveless A-line dress to the knee, polyester, layer 0", dress, 0, "polyester"),
        GarmentType("jacket", "loose jacket with long sleeves and collar, fleece, layer 2 (goes over shirts)",
                    jacket, 2, "fleece"),
        GarmentType("hi-vis-vest", "high-visibility vest with reflective straps and patch pockets sewn on, "
                    "polyester, layer 3", hi_vis_vest, 3, "polyester"),
    )
}


def garment_names() -> list[str]:
    """Names of the library garments."""
    return list(GARMENTS)


def list_garments() -> list[tuple[str, str]]:
    """(name, description) of every library garment, for ``bolt sew --list``."""
    return [(g.name, g.description) for g in GARMENTS.values()]


def build_pattern(name: str, body: Body, **options) -> Pattern:
    """Draft the library garment ``name`` for ``body``.

    Args:
        name: one of :func:`garment_names`.
        body: a body with measurements and landmarks (from :mod:`bolt.bodies`).
        **options: the garment's keyword options (ease, length, ...), lengths in metres.
    """
    check_options(name, options)
    return GARMENTS[name].build(body, **options)


def check_options(name: str, options: dict) -> None:
    """The checks of :func:`build_pattern` that need no body: ``name`` is a library garment and
    every option is one of its keyword options, with a finite number."""
    if name not in GARMENTS:
        raise PatternError(f"unknown garment {name!r}", element="library",
                           fix=f"use one of {', '.join(GARMENTS)}")
    import inspect

    allowed = [p for p in inspect.signature(GARMENTS[name].build).parameters if p != "body"]
    for key, value in options.items():
        if key not in allowed:
            raise PatternError(f"unknown option {key!r} for {name!r}", element=f"garment {name!r}",
                               fix=f"use {', '.join(allowed)}")
        if not (isinstance(value, (int, float)) and np.isfinite(value)):
            raise PatternError(f"option {key}={value!r} is not a number", element=f"garment {name!r}",
                               fix="give lengths in metres")
