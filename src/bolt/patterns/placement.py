"""Placement: panels put in 3D around a body, from its skeleton joints and cross-sections.

Each panel is wrapped on a generalised cylinder around a body axis, as a tailor would hold it
up to the body before sewing:

- ``torso`` / ``neck``: a vertical elliptic cylinder around the body.  At each height the
  ellipse clears the body's cross-section there (the loop around the trunk above the crotch, the
  hull of both legs below it) by ``clearance``, and grows where the panel is wider than its
  share of the girth; beside the forearms and hands below the waist it grows no wider than the
  room left before them, and to the front and back instead.  Pattern u runs along the ellipse
  by arc length (the wrap is an isometry where the ellipse is not grown), pattern v is the
  height above the floor; a sector (a circle skirt's panel, :func:`hang_centre`) is wrapped by
  distance from its centre as depth and angle × radius as arc length, so that it hangs.  An
  insert (``Placement.host``: a godet) wraps its host's ellipse.
- ``arm.*`` / ``leg.*``: a circular tube around the limb's joint chain (wrist → elbow →
  shoulder, ankle → knee → hip), smoothed so that frames turn gently at the elbow; each row of
  the panel covers its share of the tube centred on the panel's angle (so that a front's and a
  back's sides meet whatever the panel's shape); for trousers the tube blends into the torso
  ellipse above the crotch.
- ``on-panel``: a piece sewn onto the face of another (pocket, strap) sits at
  ``attach_offset`` outside its host, at its host-frame position.
- ``rigid``: a given 4×4 transform (GarmentCode's panel translation and rotation).

Then every vertex is pushed out along its wrap direction until it is ``clearance`` outside the
body (a Warp ray walk per vertex), and the radii are smoothed (an upper envelope) so the panel
does not kink around what it clears.  Positions are checked with the winding-number test; a
vertex still inside is pushed further.

Panels wrapped independently overlap where their wraps meet (a sleeve's underarm and the torso
panel's side at the armpit, the two trouser fronts at the crotch, a collar on its host), so
then panels that cut each other are laid one over the other in a fixed order (sleeve over
torso panel, cuff over sleeve, band over its host, a later panel over an earlier one): the
upper panel's crossing triangles move ``layer_gap`` above the lower one along its normal,
smoothly spread over the upper panel, until no two panels intersect; clearing the body and
layering alternate a few times, since each can undo the other.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import warp as wp

from ..model import Body, Garment, PatternError
from . import kernels
from .pattern import Pattern, PatternPanel

#: Bolt's forward direction (+Z).
_FORWARD = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PlacementConfig:
    """Placement options.

    Attributes:
        clearance: smallest distance [m] between a placed vertex and the skin, along its wrap
            direction (default 2.5 cm: sewing closes quickly, nothing starts inside).
        attach_offset: how far [m] a piece sewn onto a panel's face sits outside it (its seam
            offset; default 4 mm).
        smoothing_iterations: Jacobi sweeps of the radius envelope (default 12).
        torso_gap: a body part met more than this [m] past the trunk along a torso ray is
            ignored (a hand beside the hips; default 6 cm).
        crotch_band: half-height [m] of the band where trouser legs blend into the torso
            (default 6 cm).
        limb_max_push: a limb-panel vertex whose ray must be pushed further than this [m] is
            left to the closest-point push instead (its ray went into the trunk; default 6 cm).
        layer_gap: where two panels cut each other, the distance [m] the upper one is laid
            above the lower one's surface (default 5 mm; it grows by a quarter each round a
            crossing persists).
        layer_max_step: the largest move [m] of a vertex in one layering round (default 6 cm).
        layer_rounds: rounds of intersection test and layering (default 12).
        max_fold_deg: neighbouring triangles folded more sharply than this [°] are smoothed
            (default 90°).
        device: Warp device for the ray walks; None = the default device.
    """

    clearance: float = 0.025
    attach_offset: float = 0.004
    smoothing_iterations: int = 12
    torso_gap: float = 0.06
    crotch_band: float = 0.06
    limb_max_push: float = 0.06
    layer_gap: float = 0.005
    layer_max_step: float = 0.06
    layer_rounds: int = 12
    max_fold_deg: float = 90.0
    device: str | None = None


# -- body geometry ---------------------------------------------------------------------------


def _section_loops(vertices, faces, height):
    """Cross-section points at y = height grouped by loop: list of [n, 2] (x, z) arrays."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from ..bodies import cross_section

    seg = cross_section(vertices, faces, height)
    if len(seg) == 0:
        return []
    ends = np.round(seg.reshape(-1, 2) / 1e-7).astype(np.int64)
    _, node = np.unique(ends, axis=0, return_inverse=True)
    node = node.reshape(-1, 2)
    n = node.max() + 1
    _, labels = connected_components(coo_matrix((np.ones(len(node)), (node[:, 0], node[:, 1])), shape=(n, n)),
                                     directed=False)
    lab = labels[node[:, 0]]
    return [seg[lab == k].reshape(-1, 2) for k in np.unique(lab)]


@dataclass(frozen=True)
class BodyEnvelope:
    """Per-height ellipse around the trunk (legs below the crotch, without arms and hands).

    Attributes:
        heights: sample heights [m], shape [n].
        half_width: half extent along x [m], shape [n].
        half_depth: half extent along z [m], shape [n].
        centre_z: ellipse centre z [m], shape [n].
        side_room: how far out [m] along x the trunk's wrap may reach at each height before it
            meets an arm or a hand hanging beside the trunk, opening up above the waist
            (:data:`_NO_ARM` where none hangs), shape [n].
    """

    heights: np.ndarray
    half_width: np.ndarray
    half_depth: np.ndarray
    centre_z: np.ndarray
    side_room: np.ndarray

    def at(self, y):
        y = np.asarray(y, dtype=np.float64)
        return (np.interp(y, self.heights, self.half_width), np.interp(y, self.heights, self.half_depth),
                np.interp(y, self.heights, self.centre_z))

    def room(self, y):
        """:attr:`side_room` at heights y [m]."""
        return np.interp(np.asarray(y, dtype=np.float64), self.heights, self.side_room)


#: :attr:`BodyEnvelope.side_room` where no arm or hand hangs beside the trunk [m].
_NO_ARM = 10.0
#: How fast [m/m] the side room opens up away from the heights of the forearms and hands: the
#: room changes smoothly, and a skirt's hem well below the fingertips is not held in (at the
#: trunk envelope's slope of 0.5, a ruffle at the knees of rand_s01019 was).
ROOM_SLOPE = 2.0


@functools.lru_cache(maxsize=16)
def body_envelope(body: Body, step: float = 0.01, window: float = 0.04, slope: float = 0.5) -> BodyEnvelope:
    """The trunk envelope of ``body``: at each height [m, every ``step``], the half width and
    half depth of the loop around the spine above the crotch, or of the legs' loops below it,
    turned into upper envelopes whose slope is at most ``slope`` [m/m]."""
    lm = body.landmarks
    v, f = body.vertices, body.faces
    crotch = float(lm["crotch"][1])
    x_lim = 2.2 * abs(float(lm["hip.L"][0]))
    top = float(v[:, 1].max())
    heights = np.arange(0.02, top - 0.01, step)
    hw, hd, cz = np.zeros_like(heights), np.zeros_like(heights), np.zeros_like(heights)
    room = np.full_like(heights, _NO_ARM)
    waist = float(lm["waist"][1]) if "waist" in lm else float(lm["pelvis"][1])
    spine = np.array([lm[k] for k in ("pelvis", "spine-mid", "chest", "neck", "head")])
    for i, h in enumerate(heights):
        loops = _section_loops(v, f, h)
        centre = np.array([np.interp(h, spine[:, 1], spine[:, 0]), np.interp(h, spine[:, 1], spine[:, 2])])
        chosen = []
        for pts in loops:
            if h > crotch:
                # order-free even-odd test on the loop's hull is enough to find the trunk
                from scipy.spatial import ConvexHull

                from .pattern import point_in_polygon

                if len(pts) >= 3:
                    hull = pts[ConvexHull(pts).vertices]
                    if point_in_polygon(centre[None], hull)[0]:
                        chosen.append(pts)
                        continue
                if h <= waist:  # a forearm or a hand
                    room[i] = min(room[i], np.abs(pts[:, 0]).min())
            elif abs(pts[:, 0].mean()) < x_lim:
                chosen.append(pts)
            else:
                room[i] = min(room[i], np.abs(pts[:, 0]).min())  # a hand beside a thigh
        if not chosen:
            continue
        pts = np.concatenate(chosen)
        hw[i] = np.abs(pts[:, 0]).max()
        lo, hi = pts[:, 1].min(), pts[:, 1].max()
        hd[i], cz[i] = 0.5 * (hi - lo), 0.5 * (hi + lo)
    ok = hw > 0
    heights, hw, hd, cz, room = heights[ok], hw[ok], hd[ok], cz[ok], room[ok]
    # upper envelopes of slope ≤ ``slope``: a(y) = max_k a_k − slope·|y − y_k|, so a wrap does not
    # jump where the arms join the trunk; the centre is averaged over ±window
    dist = np.abs(heights[:, None] - heights[None])
    hw = (hw[None] - slope * dist).max(axis=1)
    hd = (hd[None] - slope * dist).max(axis=1)
    weight = (dist <= window).astype(np.float64)
    cz = weight @ cz / weight.sum(axis=1)
    # a lower envelope: the room shrinks smoothly towards an arm; only the
    # forearms and hands below the waist count, and above it the room opens up (a bodice grows
    # under the arms into its sleeves' armholes, as it did before the arms were minded)
    room = (room[None] + ROOM_SLOPE * dist).min(axis=1)
    room = np.minimum(room + ROOM_SLOPE * np.maximum(0.0, heights - waist), _NO_ARM)
    return BodyEnvelope(heights, hw, hd, cz, room)


def _smooth_chain(points: np.ndarray, rounds: int = 3) -> np.ndarray:
    """Chaikin corner cutting of an open polyline, end points kept."""
    p = np.asarray(points, dtype=np.float64)
    for _ in range(rounds):
        q = 0.75 * p[:-1] + 0.25 * p[1:]
        r = 0.25 * p[:-1] + 0.75 * p[1:]
        mid = np.stack([q, r], axis=1).reshape(-1, 3)
        p = np.concatenate([p[:1], mid[1:-1], p[-1:]])
    return p


def limb_axis(body: Body, part: str) -> np.ndarray:
    """The smoothed joint chain of a limb from its distal end, extended 25 cm past the proximal
    joint, as a dense polyline [n, 3] [m]."""
    side = part.split(".")[1]
    lm = body.landmarks
    if part.startswith("arm"):
        chain = [lm[f"wrist.{side}"], lm[f"elbow.{side}"], lm[f"shoulder.{side}"]]
    else:
        chain = [lm[f"ankle.{side}"], lm[f"knee.{side}"], lm[f"hip.{side}"]]
    chain = np.array(chain, dtype=np.float64)
    ext = chain[-1] + 0.25 * (chain[-1] - chain[-2]) / np.linalg.norm(chain[-1] - chain[-2])
    # extend distally too, so that a cuff below the wrist has an axis
    pre = chain[0] + 0.15 * (chain[0] - chain[1]) / np.linalg.norm(chain[0] - chain[1])
    dense = _smooth_chain(np.concatenate([pre[None], chain, ext[None]]), rounds=4)
    return dense


def _arc_param(polyline: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(polyline, axis=0), axis=1))])


def limb_distal_offset(body: Body, part: str) -> float:
    """Arc length [m] of the limb axis from its start to the distal joint (wrist or ankle)."""
    axis = limb_axis(body, part)
    side = part.split(".")[1]
    joint = body.landmarks[f"wrist.{side}" if part.startswith("arm") else f"ankle.{side}"]
    s = _arc_param(axis)
    return float(s[np.argmin(np.linalg.norm(axis - joint, axis=1))])


def limb_proximal_length(body: Body, part: str) -> float:
    """Arc length [m] of the limb axis from the distal joint to the proximal one."""
    axis = limb_axis(body, part)
    side = part.split(".")[1]
    joint = body.landmarks[f"shoulder.{side}" if part.startswith("arm") else f"hip.{side}"]
    s = _arc_param(axis)
    return float(s[np.argmin(np.linalg.norm(axis - joint, axis=1))]) - limb_distal_offset(body, part)


# -- panel geometry -------------------------------------------------------------------------


def _width_profile(panel: PatternPanel, v: np.ndarray):
    """(u_min, u_max) of the panel's outline at heights v [m] (horizontal chords)."""
    return _chords(panel.outline, v)


def _chords(poly: np.ndarray, v: np.ndarray, *, inside: bool = False):
    """(x_min, x_max) of the closed polygon ``poly`` [n, 2] along the lines y = v, sampled at 200
    levels from its lowest to its highest point, or strictly inside its extent (``inside``: an
    edge that lies along the top level only to rounding, such as a sector's waist arc in polar
    coordinates, has no defined crossing there; an exactly level edge is skipped)."""
    lo_y, hi_y = poly[:, 1].min(), poly[:, 1].max()
    levels = (lo_y + (hi_y - lo_y) * (np.arange(200) + 0.5) / 200 if inside
              else np.linspace(lo_y, hi_y, 200))
    a, b = poly, np.roll(poly, -1, axis=0)
    lo, hi = np.full(len(levels), np.nan), np.full(len(levels), np.nan)
    for k, y in enumerate(levels):
        cross = (a[:, 1] - y) * (b[:, 1] - y) <= 0
        cross &= a[:, 1] != b[:, 1]
        if not cross.any():
            continue
        t = (y - a[cross, 1]) / (b[cross, 1] - a[cross, 1])
        x = a[cross, 0] + t * (b[cross, 0] - a[cross, 0])
        lo[k], hi[k] = x.min(), x.max()
    ok = np.isfinite(lo)
    return np.interp(v, levels[ok], lo[ok]), np.interp(v, levels[ok], hi[ok])


def hang_centre(panel: PatternPanel, *, min_sweep_deg: float = 20.0, max_span_deg: float = 200.0):
    """The point a panel hangs from as a sector, or None: the common centre of the concave arcs
    along its top (a circle skirt's waist, cut round the point the skirt falls from).

    Such a panel is a piece of a flat annulus: its sides are radii, its hem an arc about the same
    point.  Wrapped with pattern v as the height, a half circle's sides would sit level with the
    waist and stick out from it as a flat disk (through the arms and hands hanging beside the
    hips); hung by distance from this centre, its sides hang down and its hem lies level."""
    def arcs(sign):
        out = []
        for e in panel.edges:
            if e.kind == "arc" and e.bulge * sign > 0 and 4 * np.degrees(np.arctan(abs(e.bulge))) >= min_sweep_deg:
                out.append((e, *e.circle()))
        return out

    # the cut along the top hangs below its centre (a neckline hangs too, but no hem runs round
    # its centre)
    tops = [(c, r) for e, c, r in arcs(-1) if c[1] > min(e.start[1], e.end[1])]
    hems = [(c, r) for e, c, r in arcs(+1) if c[1] > max(e.start[1], e.end[1]) - r]
    if not tops or not hems:
        return None
    c = np.mean([c for c, _ in tops], axis=0)
    # the cut's arcs share a centre; a hem may be cut about another (GarmentCode lengthens a
    # skirt's back by moving its hem's centre down), not far from it
    if (max(np.linalg.norm(q - c) for q, _ in tops) > 0.02
            or min(np.linalg.norm(q - c) / r for q, r in hems) > 0.35):
        return None
    radii = [r for _, r in tops]
    d = panel.outline - c
    phi = np.degrees(np.arctan2(d[:, 0], -d[:, 1]))
    if np.linalg.norm(d, axis=1).min() < 0.5 * min(radii) or np.ptp(phi) > max_span_deg:
        return None
    return c


def hanging_heights(panel: PatternPanel, points: np.ndarray, centre=None) -> np.ndarray:
    """Where ``points`` [n, 2] of the panel sit, as pattern v (the height above ``v0``), once it
    hangs: v itself, or for a sector (:func:`hang_centre`) the height of its cut's highest
    point as drawn less the distance beyond the cut's radius, so that the cut lies level where
    its top was drawn (a skirt that is the top of a design stays at the waist it was put at) and
    radii hang straight down.  The GarmentCode import aligns sewn pieces by these heights."""
    points = np.asarray(points, dtype=np.float64)
    centre = hang_centre(panel) if centre is None else centre
    if centre is None:
        return points[:, 1].copy()
    r = np.linalg.norm(panel.outline - centre, axis=1)
    cut = r < r.min() + 1e-4
    return panel.outline[cut, 1].max() - (np.linalg.norm(points - centre, axis=1) - r.min())


def _ellipse_wrap(a, b, theta_c, s):
    """Angles θ on ellipses (a cos θ, b sin θ) reached from θ_c by arc length -s (clockwise
    for s > 0), vectorised over rows; a, b, theta_c, s shape [n]."""
    tau = np.linspace(-np.pi, np.pi, 721)
    th = theta_c[:, None] - tau[None]
    speed = np.sqrt((a[:, None] * np.sin(th)) ** 2 + (b[:, None] * np.cos(th)) ** 2)
    dt = tau[1] - tau[0]
    cum = np.concatenate([np.zeros((len(a), 1)), np.cumsum(0.5 * (speed[:, 1:] + speed[:, :-1]) * dt, axis=1)],
                         axis=1)
    mid = cum[:, 360:361]
    arc = cum - mid  # arc length from θ_c, increasing with τ (clockwise)
    idx = np.clip((arc < s[:, None]).sum(axis=1), 1, len(tau) - 1)
    rows = np.arange(len(a))
    s0, s1 = arc[rows, idx - 1], arc[rows, idx]
    w = np.clip((s - s0) / np.maximum(s1 - s0, 1e-12), 0.0, 1.0)
    t = tau[idx - 1] + w * dt
    return theta_c - t


def _perimeter(a, b):
    h = ((a - b) / (a + b)) ** 2
    return np.pi * (a + b) * (1 + 3 * h / (10 + np.sqrt(4 - 3 * h)))


def _torso_frame(panel, uv, body, env, cfg, share, host=None):
    pl = panel.placement
    centre = hang_centre(panel)
    if centre is None:
        # pattern v is the height, u the arc length round the ellipse from the centre line
        y = pl.v0 + uv[:, 1]
        along = uv[:, 0] - pl.u0
        if host is None:
            lo, hi = _width_profile(panel, uv[:, 1])
        else:  # an insert wraps its host's ellipse, so that it meets the slit it is sewn into
            lo, hi = _width_profile(host, y - host.placement.v0)
            share = host.placement.girth_share
    else:
        # a sector hangs from its centre: distance from it is depth, angle times radius the arc
        # length round the ellipse from the centre line's angle
        d = uv - centre
        rho = np.linalg.norm(d, axis=1)
        phi = np.arctan2(d[:, 0], -d[:, 1])
        o = panel.outline - centre
        polar = np.stack([np.arctan2(o[:, 0], -o[:, 1]), -np.linalg.norm(o, axis=1)], axis=1)
        phi_c = np.arctan2(pl.u0 - centre[0], centre[1] - panel.outline[:, 1].min())
        y = pl.v0 + hanging_heights(panel, uv, centre)
        along = (phi - phi_c) * rho
        lo, hi = _chords(polar, -rho, inside=True)
        lo, hi = lo * rho, hi * rho
    a, b, cz = env.at(y)
    a, b = a + cfg.clearance + pl.clearance, b + cfg.clearance + pl.clearance
    # a band that goes all round (share 1) is wrapped so that its ends almost meet (its ellipse
    # may shrink: the push below keeps it clear of the skin); a front or back only grows where
    # it is wider than its share of the girth
    if share >= 1.0:
        scale = (hi - lo) / (_perimeter(a, b) * 0.98)
        a, b = a * scale, b * scale
    else:
        scale = np.maximum(1.0, (hi - lo) / (share * _perimeter(a, b) * 0.96))
        a, b = _grow_inside_arms(a, b, scale, env.room(y) - cfg.clearance - pl.clearance)
    theta = _ellipse_wrap(a, b, np.full(len(uv), np.radians(pl.angle)), along)
    origin = np.stack([np.zeros_like(y), y, cz], axis=1)
    p = np.stack([a * np.cos(theta), np.zeros_like(y), b * np.sin(theta)], axis=1)
    return origin, p


def _grow_inside_arms(a, b, scale, room):
    """The ellipse (a, b) grown by ``scale`` to the same perimeter but at most ``room`` wide
    along x (never narrower than it was): a flared skirt grows to the front and back between the
    hands that hang beside it, not out through them."""
    a2, b2 = a * scale, b * scale
    over = a2 > np.maximum(room, a)
    if not over.any():
        return a2, b2
    target = _perimeter(a2[over], b2[over])
    cap = np.maximum(room[over], a[over])
    lo, hi = b2[over], b2[over] + target
    for _ in range(50):  # the perimeter grows with b: bisection
        mid = 0.5 * (lo + hi)
        small = _perimeter(cap, mid) < target
        lo, hi = np.where(small, mid, lo), np.where(small, hi, mid)
    a2, b2 = a2.copy(), b2.copy()
    a2[over], b2[over] = cap, 0.5 * (lo + hi)
    return a2, b2


def _limb_frames(body, part, s):
    """Axis points and (e1, e2) frames at arc lengths s along the limb axis."""
    axis = limb_axis(body, part)
    arc = _arc_param(axis)
    s = np.clip(s, 0.0, arc[-1])
    pts = np.stack([np.interp(s, arc, axis[:, k]) for k in range(3)], axis=1)
    tangent = np.gradient(axis, arc, axis=0)
    tan = np.stack([np.interp(s, arc, tangent[:, k]) for k in range(3)], axis=1)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True)
    e2 = _FORWARD[None] - (tan @ _FORWARD)[:, None] * tan
    e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
    e1 = np.cross(tan, e2)
    return pts, e1, e2, tan


def _limb_frame(panel, uv, body, cfg, share):
    pl = panel.placement
    s = limb_distal_offset(body, pl.part) + pl.v0 + uv[:, 1]
    pts, e1, e2, _ = _limb_frames(body, pl.part, s)
    # the tube follows the panel's width down the limb; above its widest row (a sleeve cap,
    # which narrows to its top) it keeps that width
    levels = np.linspace(uv[:, 1].min(), uv[:, 1].max(), 100)
    lo, hi = _width_profile(panel, levels)
    widest = levels[np.argmax(hi - lo)]
    lo, hi = _width_profile(panel, np.minimum(uv[:, 1], widest))
    # the panel wraps its share of a tube as wide as itself; the layer's clearance is a smallest
    # radius, not added to it (added, it would open each seam by π × the clearance)
    radius = np.maximum((hi - lo) / (2 * np.pi * share), 0.03 + pl.clearance)
    # each row is centred on the panel's angle, so that its sides lie where the other panel's
    # do (at ± π × share from it), as a trouser leg's (_leg_frame).  Wrapped round a fixed
    # centre line instead, a sleeve drawn with a straight overarm side and a slanted underarm
    # one (GarmentCode's balloon sleeves, whose underarm seam runs round the arm to a narrow
    # wrist) had its wrist end wrapped past the top of the arm to the back, and the front's and
    # the back's underarm sides were placed on either side of the arm (rand_s01057: the seam
    # held 9 cm open by it).  The cap, above the widest row, keeps that row's centre.
    theta = np.radians(pl.angle) - (uv[:, 0] - 0.5 * (lo + hi)) / radius
    p = radius[:, None] * (np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2)
    return pts, p


def _leg_frame(panel, uv, body, env, cfg, share):
    """Trouser panels: a tube around the leg below the crotch, the torso ellipse above it.

    Below the crotch, the fraction f ∈ [0, 1] of the panel's width at each height maps to the
    angle π(1 − f) (front) or −πf (back) around the leg; above it, u wraps the torso ellipse by
    arc length from the centre line u = ``placement.u0`` (front or back centre).
    """
    pl = panel.placement
    front = np.sin(np.radians(pl.angle)) > 0
    y = pl.v0 + uv[:, 1]
    lo, hi = _width_profile(panel, uv[:, 1])
    f = np.clip((uv[:, 0] - lo) / np.maximum(hi - lo, 1e-9), 0.0, 1.0)
    # leg: axis point at height y
    axis = limb_axis(body, pl.part)
    order = np.argsort(axis[:, 1])
    c = np.stack([np.interp(y, axis[order, 1], axis[order, k]) for k in range(3)], axis=1)
    radius = (hi - lo) / (2 * np.pi * share) + pl.clearance
    theta = np.pi * (1 - f) if front else -np.pi * f
    _, e1, e2, _ = _limb_frames(body, pl.part, np.full(len(y), limb_distal_offset(body, pl.part)))
    leg_p = radius[:, None] * (np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2)
    # above the crotch: the torso ellipse by arc length from the centre line (u = u0)
    a, b, cz = env.at(y)
    a, b = a + cfg.clearance + pl.clearance, b + cfg.clearance + pl.clearance
    scale = np.maximum(1.0, (hi - lo) / (0.25 * _perimeter(a, b) * 0.96))
    a, b = a * scale, b * scale
    phi = _ellipse_wrap(a, b, np.full(len(y), np.pi / 2 if front else -np.pi / 2), uv[:, 0] - pl.u0)
    torso_o = np.stack([np.zeros_like(y), y, cz], axis=1)
    torso_p = np.stack([a * np.cos(phi), np.zeros_like(y), b * np.sin(phi)], axis=1)
    crotch = float(body.landmarks["crotch"][1])
    w = np.clip((y - (crotch - cfg.crotch_band)) / (2 * cfg.crotch_band), 0.0, 1.0)
    w = w * w * (3 - 2 * w)
    origin = (1 - w)[:, None] * c + w[:, None] * torso_o
    point = (1 - w)[:, None] * (c + leg_p) + w[:, None] * (torso_o + torso_p)
    return origin, point - origin, cfg.torso_gap * w


def _rigid_frame(panel, uv, reach: float = 0.5):
    """A flat panel at its given 3D transform; it is pushed along its outward normal
    n = sign(det A)·A·e_z (A the transform's linear part), from ``reach`` behind it."""
    m = np.asarray(panel.placement.matrix, dtype=np.float64)
    p = (np.concatenate([uv, np.zeros((len(uv), 1)), np.ones((len(uv), 1))], axis=1) @ m.T)[:, :3]
    a = m[:3, :3]
    n = np.sign(np.linalg.det(a)) * a[:, 2]
    n = n / np.linalg.norm(n)
    origin = p - reach * n
    return origin, np.tile(reach * n, (len(p), 1))


# -- the placement --------------------------------------------------------------------------


def _vertex_neighbours(garment: Garment):
    from scipy.sparse import coo_matrix

    edges = garment.topology[0]
    n = garment.vertex_count
    adj = coo_matrix((np.ones(2 * len(edges)), (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                     shape=(n, n)).tocsr()
    deg = np.asarray(adj.sum(axis=1)).reshape(-1)
    return adj, np.maximum(deg, 1)


def _body_mesh(body: Body, device):
    return wp.Mesh(points=wp.array(body.vertices.astype(np.float32), dtype=wp.vec3, device=device),
                   indices=wp.array(body.faces.astype(np.int32).reshape(-1), dtype=wp.int32, device=device),
                   support_winding_number=True)


def _clear_radius(mesh, origins, dirs, gaps, device) -> np.ndarray:
    out = wp.zeros(len(origins), dtype=float, device=device)
    wp.launch(kernels.clear_radius_kernel, dim=len(origins),
              inputs=[mesh.id, wp.array(origins.astype(np.float32), dtype=wp.vec3, device=device),
                      wp.array(dirs.astype(np.float32), dtype=wp.vec3, device=device),
                      wp.array(gaps.astype(np.float32), dtype=float, device=device), 2.0],
              outputs=[out], device=device)
    return out.numpy().astype(np.float64)


def place(garment: Garment, pattern: Pattern, info, body: Body, *, config: PlacementConfig | None = None) -> Garment:
    """Put the garment's panels in 3D around ``body`` (see the module docstring).

    Args:
        garment: the meshed pattern (from :func:`bolt.patterns.mesh_pattern`).
        pattern: the pattern it was meshed from (its panels carry their :class:`Placement`).
        info: the :class:`bolt.patterns.MeshInfo` of the meshing.
        body: the body to dress; needs the landmarks of :mod:`bolt.bodies` (crotch, hips,
            shoulders, elbows, wrists, knees, ankles, spine).
        config: placement options.

    Returns:
        The same garment with vertices [m] around the body: every vertex at least
        ``config.clearance`` outside the skin along its wrap direction.
    """
    cfg = config or PlacementConfig()
    device = wp.get_device(cfg.device)
    need = ("crotch", "pelvis", "chest", "neck", "hip.L", "hip.R")
    missing = [k for k in need if k not in body.landmarks]
    if missing:
        raise PatternError(f"body has no landmark {missing[0]!r}", element=f"body {body.name!r}",
                           fix="build the body with bolt.bodies (make_body / make_preset), which adds landmarks")
    env = body_envelope(body)
    n = garment.vertex_count
    origin = np.zeros((n, 3))
    radial = np.zeros((n, 3))
    gaps = np.zeros(n)
    max_push = np.full(n, np.inf)
    wrapped = np.zeros(n, dtype=bool)
    attached = []
    for panel in pattern.panels:
        pl = panel.placement
        idx = info.panel_vertices[panel.name]
        uv = info.local_pattern(garment, panel.name)
        if pl is None:
            raise PatternError("panel has no placement", element=f"panel {panel.name!r}",
                               fix="give the panel a Placement (part, angle, v0) to put it around a body")
        share = pl.girth_share
        if pl.part in ("torso", "neck"):
            host = pattern.panel(pl.host) if pl.host is not None else None
            o, p = _torso_frame(panel, uv, body, env, cfg, share, host=host)
            g = cfg.torso_gap
        elif pl.part.startswith("arm"):
            o, p = _limb_frame(panel, uv, body, cfg, share)
            g = 0.0
            # a ray from the limb axis that leaves the body far out went through the trunk (an
            # arm fused with the torso near the shoulder): do not follow it
            max_push[idx] = cfg.limb_max_push
        elif pl.part.startswith("leg"):
            o, p, g = _leg_frame(panel, uv, body, env, cfg, share)
        elif pl.part == "rigid":
            o, p = _rigid_frame(panel, uv)
            g = 2.0  # a flat panel clears every body part its rays meet (a hand in front of a sleeve)
        else:
            attached.append(panel)
            continue
        origin[idx], radial[idx], gaps[idx], wrapped[idx] = o, p, g, True
    r0 = np.linalg.norm(radial, axis=1)
    dirs = np.where(wrapped[:, None], radial / np.maximum(r0, 1e-12)[:, None], 0.0)
    mesh = _body_mesh(body, device)
    clear = np.zeros(n)
    w = np.flatnonzero(wrapped)
    clear[w] = _clear_radius(mesh, origin[w], dirs[w], gaps[w], device)
    # the push needed beyond the wrap, smoothed as an upper envelope so the panel does not kink
    need = np.maximum(0.0, np.where(clear > 0, clear + cfg.clearance, 0.0) - r0)
    need[need > max_push] = 0.0
    adj, deg = _vertex_neighbours(garment)
    radius = r0 + _smooth_push(need, adj, deg, cfg)
    positions = origin + radius[:, None] * dirs
    positions = _push_out(positions, w, mesh, cfg, device)
    for _ in range(6):  # laying panels apart and clearing the body again can undo each other
        before = positions.copy()
        positions = _separate_layers(positions, dirs, wrapped, garment, pattern, adj, deg, cfg, device)
        positions = _smooth_creases(positions, garment, adj, deg, cfg)
        positions = _clear_intersections(positions, garment, body, mesh, cfg, device)
        positions = _push_out(positions, w, mesh, cfg, device)
        if np.array_equal(before, positions):
            break
    if attached:
        positions = _place_attached(attached, pattern, info, garment, positions, cfg)
    everything = np.arange(n)
    for _ in range(3):
        positions = _clear_intersections(positions, garment, body, mesh, cfg, device)
        positions = _push_out(positions, everything, mesh, cfg, device)
    for _ in range(3):
        collapsed = _collapsed_vertices(positions, garment)
        if not collapsed.any():
            break
        positions = _push_out(_smooth_around(positions, collapsed, adj, deg), everything, mesh, cfg, device)
    return garment.with_vertices(positions)


def _collapsed_vertices(positions, garment: Garment, ratio: float = 0.01) -> np.ndarray:
    """Vertices of triangles the placement squashed below ``ratio`` of their pattern area (three
    neighbours pushed onto one skin point: rand_s01093's hood on the average female body, a
    triangle of 7e-13 m²), which the garment would refuse as degenerate."""
    from ..model.mesh import triangle_areas

    tri = np.asarray(garment.triangles)
    small = triangle_areas(positions, tri) < ratio * triangle_areas(garment.pattern, tri)
    mask = np.zeros(garment.vertex_count, dtype=bool)
    mask[tri[small].reshape(-1)] = True
    return mask


def crease_vertices(positions: np.ndarray, garment: Garment, max_fold_deg: float) -> np.ndarray:
    """Vertices of the interior edges whose two triangles fold by more than ``max_fold_deg``
    (0° flat, 180° folded flat onto each other), as a mask [V]."""
    edges, edge_faces, _ = garment.topology
    inner = edge_faces[:, 1] >= 0
    t = garment.triangles
    n = np.cross(positions[t[:, 1]] - positions[t[:, 0]], positions[t[:, 2]] - positions[t[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
    cos = np.einsum("ij,ij->i", n[edge_faces[inner, 0]], n[edge_faces[inner, 1]])
    out = np.zeros(len(positions), dtype=bool)
    out[edges[inner][cos < np.cos(np.radians(max_fold_deg))].reshape(-1)] = True
    return out


def _smooth_creases(positions, garment, adj, deg, cfg, rounds: int = 8):
    """Sharp creases (the body push moves neighbours to different skin points: a sleeve cap
    pushed out of the armpit) are smoothed by Laplacian sweeps two rings around them; a crease
    is a seed the sewing simulation folds through itself from."""
    for _ in range(rounds):
        sharp = crease_vertices(positions, garment, cfg.max_fold_deg)
        if not sharp.any():
            break
        positions = _smooth_around(positions, sharp, adj, deg)
    return positions


def _smooth_push(need, adj, deg, cfg):
    """The push [m] per vertex that covers ``need`` two rings wide (a triangle beside a hit
    must clear it too), smoothed as an upper envelope so the panel does not kink."""
    for _ in range(2):
        need = np.maximum(need, np.asarray(adj.multiply(need[None, :]).max(axis=1).todense()).reshape(-1))
    push = need.copy()
    for _ in range(cfg.smoothing_iterations):
        push = np.maximum(need, 0.5 * push + 0.5 * (adj @ push) / deg)
    return push


#: Which panel is laid over which where two overlap: the higher rank goes outside (a sleeve
#: over the torso panel at the armhole, a cuff over its sleeve, a collar or waistband over its
#: host); equal ranks go in pattern order, the later panel outside.
_LAYER_RANK = {"sleeve": 1, "hood": 1, "cuff": 2, "collar": 2, "waistband": 2, "trim": 2}


def _separate_layers(positions, dirs, wrapped, garment, pattern, adj, deg, cfg, device):
    """Panels that cut each other are laid one over the other; folds are smoothed out.

    Each round finds the intersecting triangle pairs of the wrapped panels.  Of a pair from two
    panels, the triangle of the panel of higher (rank, pattern index) is the upper one: its
    corners move along the lower triangle's normal n (oriented outward, like the wrap
    directions) until they are ``gap`` above the lower triangle's plane.  Along n is out over a
    sheet lying along the panel (a torso panel wrapped over the arm near the armpit, under the
    sleeve) and off a wall the panel pokes through (a sleeve's underarm through the torso
    panel's side): both end the crossing.  The moves spread over the upper panel by Jacobi
    sweeps with the moved corners held, so the panel shifts smoothly instead of kinking.  A
    pair within one panel (a fold the body push made) is smoothed by Laplacian sweeps two
    rings around it.  The moves are small numpy work over the intersecting pairs (a few
    hundred at most); the intersection test is the metrics module's Warp kernel.
    """
    from ..metrics import self_intersections
    from ..model.mesh import vertex_normals

    positions = positions.copy()
    rank = [(_LAYER_RANK.get(p.label, 0), k) for k, p in enumerate(pattern.panels)]
    tris = np.flatnonzero(wrapped[garment.triangles].all(axis=1))
    faces, tri_panel = garment.triangles[tris], garment.triangle_panel[tris]
    for k in range(cfg.layer_rounds):
        gap = cfg.layer_gap * (1.0 + 0.25 * k)  # a pair that persists is laid further apart
        # pairs that share a seam group are left out (``sewn=False``): the seams are still open
        # here, so such a pair is two panels' ends that the sewing will join (laying one over
        # the other pushed it into folds that the smoothing then shrank to nothing:
        # rand_s01025's pants on male-average, 15 triangles of ~1e-16 m²)
        hits = self_intersections(positions, faces, vertex_group=garment.seam_group_of, sewn=False, device=device)
        if len(hits) == 0:
            break
        normals = vertex_normals(positions, faces)
        normals *= np.where((normals * dirs).sum(axis=1) < 0, -1.0, 1.0)[:, None]
        need = np.zeros_like(positions)
        folded = np.zeros(len(positions), dtype=bool)
        for i, j in hits:
            a, b = int(tri_panel[i]), int(tri_panel[j])
            if a == b:  # a panel folded onto itself: smoothed below
                folded[faces[i]] = folded[faces[j]] = True
                continue
            t, lo = (i, j) if rank[a] > rank[b] else (j, i)
            # the upper triangle moves along the lower one's normal until its lowest corner is
            # ``gap`` above that plane: out over a sheet lying along the panel, off a wall it
            # pokes through
            n = normals[faces[lo]].sum(axis=0)
            if np.linalg.norm(n) < 1e-12:
                continue
            n /= np.linalg.norm(n)
            corners = faces[t]
            h = (positions[corners] - positions[faces[lo]].mean(axis=0)) @ n
            move = np.tile(min(max(gap - h.min(), 0.0), cfg.layer_max_step) * n, (3, 1))  # shifted whole
            bigger = np.linalg.norm(move, axis=1) > np.linalg.norm(need[corners], axis=1)
            need[corners[bigger]] = move[bigger]
        fixed = np.linalg.norm(need, axis=1) > 0
        disp = need.copy()
        for _ in range(cfg.smoothing_iterations):
            disp = 0.5 * disp + 0.5 * (adj @ disp) / deg[:, None]
            disp[fixed] = need[fixed]
        positions += disp
        if folded.any():
            positions = _smooth_around(positions, folded, adj, deg)
    return positions


def _smooth_around(positions, mask, adj, deg):
    """``positions`` smoothed by Laplacian sweeps two rings around the ``mask`` vertices (a fold
    or a crease), the rest unchanged."""
    positions = positions.copy()
    mask = mask.copy()
    for _ in range(2):
        mask |= np.asarray(adj @ mask.astype(np.float64)).reshape(-1) > 0
    for _ in range(4):
        positions[mask] = 0.5 * positions[mask] + 0.5 * (adj @ positions)[mask] / deg[mask, None]
    return positions


def _push_out(positions, idx, mesh, cfg, device, *, min_distance: float = 0.0, rounds: int = 5):
    """Vertices ``idx`` still inside the body (between two limbs, say), or nearer than
    ``min_distance``, go to their closest skin point plus the clearance along its normal (the
    clearance halved each round, down to 1 mm)."""
    for k in range(rounds):
        pts = wp.array(positions[idx].astype(np.float32), dtype=wp.vec3, device=device)
        out = wp.zeros_like(pts)
        moved = wp.zeros(len(idx), dtype=wp.int32, device=device)
        # halve the clearance each round: a point squeezed between two limbs fits the gap
        clearance = max(cfg.clearance * 0.5**k, 0.001)
        wp.launch(kernels.push_out_kernel, dim=len(idx), inputs=[mesh.id, pts, clearance, min_distance],
                  outputs=[out, moved], device=device)
        flags = moved.numpy().astype(bool)
        if not flags.any():
            break
        positions[idx[flags]] = out.numpy()[flags]
    return positions


def _clear_intersections(positions, garment, body, mesh, cfg, device, rounds: int = 4):
    """Triangles that still cut the body (across a thin part between two clear vertices): their
    vertices are moved out along the skin normal, a little further each round."""
    from ..metrics import mesh_intersections

    for k in range(rounds):
        hits = mesh_intersections(positions, garment.triangles, body.vertices, body.faces, device=device)
        if len(hits) == 0:
            break
        idx = np.unique(garment.triangles[hits[:, 0]])
        step = PlacementConfig(clearance=cfg.clearance * (1.0 + 0.5 * (k + 1)))
        positions = _push_out(positions, idx, mesh, step, device, min_distance=step.clearance, rounds=1)
    return positions


def _barycentric_lookup(points: np.ndarray, uv: np.ndarray, tris: np.ndarray):
    """For 2D ``points`` [n, 2]: the triangle of (uv, tris) containing each and its barycentric
    weights [n, 3]; a point outside every triangle takes the nearest one's clamped weights."""
    a, b, c = uv[tris[:, 0]], uv[tris[:, 1]], uv[tris[:, 2]]
    v0, v1 = b - a, c - a
    det = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    q = points[:, None, :] - a[None]
    w1 = (q[..., 0] * v1[None, :, 1] - q[..., 1] * v1[None, :, 0]) / det[None]
    w2 = (v0[None, :, 0] * q[..., 1] - v0[None, :, 1] * q[..., 0]) / det[None]
    w0 = 1.0 - w1 - w2
    worst = np.minimum(np.minimum(w0, w1), w2)  # ≥ 0 inside
    best = np.argmax(worst, axis=1)
    rows = np.arange(len(points))
    w = np.clip(np.stack([w0[rows, best], w1[rows, best], w2[rows, best]], axis=1), 0.0, None)
    return best, w / w.sum(axis=1, keepdims=True)


def _place_attached(panels, pattern, info, garment, positions, cfg):
    """Pieces sewn onto a host's face: at the host's surface point under them, offset outward
    along the host's normal by ``attach_offset`` (+ their own clearance)."""
    from ..model.mesh import vertex_normals

    positions = positions.copy()
    normals = vertex_normals(positions, garment.triangles)
    by_host: dict[str, list] = {}
    for panel in panels:
        by_host.setdefault(panel.placement.host, []).append(panel)
    for host_name, pieces in by_host.items():
        host = pattern.panel(host_name)
        if host.placement is None or host.placement.part == "on-panel":
            raise PatternError(f"host panel {host.name!r} is not placed around the body",
                               element=f"panel {pieces[0].name!r}",
                               fix="sew pieces onto panels that are themselves placed around the body")
        k = [p.name for p in pattern.panels].index(host_name)
        tris = garment.triangles[garment.triangle_panel == k]
        huv = garment.pattern - info.panel_offset[host_name]  # host frame for the host's vertices
        for panel in pieces:
            pl = panel.placement
            du, dv, ang = pl.host_offset
            c, s = np.cos(np.radians(ang)), np.sin(np.radians(ang))
            in_host = info.local_pattern(garment, panel.name) @ np.array([[c, s], [-s, c]]) + np.array([du, dv])
            tri, w = _barycentric_lookup(in_host, huv, tris)
            corners = tris[tri]
            base = np.einsum("nk,nkd->nd", w, positions[corners])
            n = np.einsum("nk,nkd->nd", w, normals[corners])
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            positions[info.panel_vertices[panel.name]] = base + (cfg.attach_offset + pl.clearance) * n
    return positions
