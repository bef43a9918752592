"""Sewing: pull the open seams of a placed garment shut, join them into seam groups, settle.

Phase 1 simulates every vertex on its own with springs between the two sides of each seam
(zero rest length, or the given offset for a piece sewn on top of another) until the largest gap
is below the tolerance.  Phase 2 snaps each seam group onto its sewn configuration and simulates
the garment with each seam group as one degree of freedom (§5.2.1) to static equilibrium.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from ..metrics import mesh_intersections
from ..model import Garment
from .field import CollisionField
from .solver import ClothConfig, ClothSolver, PlaneHolds, SimulationResult, contact_clearance
from .untangle import UntangleConfig, untangle, untangle_and_settle


@dataclass(frozen=True)
class SewConfig:
    """Sewing settings.

    Attributes:
        cloth: solver settings for both phases.  The sewn garment rests 2 mm further off the
            skin than a drape does (``contact_offset``), by measurement: without it the tight
            library garments on the average female body had up to 40 cloth triangles cut by
            the body's small features between cloth vertices (the bust apex); with it, none.
        gap_tolerance: the seams count as closed below this gap [m].
        sew_steps: step budget of phase 1 [-].
        sew_damping: velocity damping while sewing [-] (the paper's 90 % keeps the pull gentle).
        sew_friction_scale: friction while sewing, relative to the fabric's [-]: without it the
            seams pull the cloth round the body instead of gripping it (a capstan).
        sew_self_collision: cloth–cloth contact while the seams close: ``"off"`` (default),
            ``"panel"`` (each panel's folds against that panel only) or ``"all"`` (every pair,
            and the body's vertices kept off the cloth throughout, never let go).  Off by default,
            by measurement: on the library garments either scope stalls seams 0.2–1.5 cm open
            after 200 steps (panel corners held by their own contacts; a sleeve cap must slide
            past the armhole's cloth) and leaves more intersections, not fewer.  The settling
            phase has all contacts on.
        stall_steps: steps without the largest gap shrinking by 2 % before the seam springs are
            made four times stiffer [-] (a tight panel holds a seam open against weak springs).
        max_sew_stiffness: the springs' stiffness cap [N/m].
        closing_gravity: gravity while the seams close, relative to the cloth's [-].  With
            friction off while sewing, full gravity lets an open garment fall down the body
            before its seams hold it (a 20 cm skirt on a pole: 14 mm in 10 steps; on the
            GarmentCode corpus, skirts and pants 5-10 cm below their waist); with none the
            cloth does not hang and bunches where the seams pull, which the closing (no cloth
            contact) passes through itself.  Measured on the 40-design corpus at 3 cm on
            female-average (``benchmarks/corpus.py --sew closing_gravity=...``): 0 → 5 clean
            designs, 10 clean but for placement; 1 → 5 and 12; 0.3 → 6 and 13.  Off their
            placement: 21 designs at 0, 25 at 0.3 and at 1, but lower garments slide less at
            0.3 than at 1 (pants 01025 5.5 against 8.5 cm, skirt 01151 6.6 against 10.4).
        closing_obstacles: keep the body's vertices (``obstacles``) off the cloth's faces while
            the seams close, not only while the garment settles.  The collision field keeps the
            cloth's vertices out of the body, but the seam springs pull the faces between them
            across thin parts (arms, fingers, the bust apex at 3 cm edges), and the body then
            holds the cloth on the wrong side.  Where the body's vertices hold a seam more than
            ``release_gap`` open (the springs at their stiffest, the gap not shrinking for
            2 × ``stall_steps``), the rest of the step budget closes it without them.  Measured
            on the 40-design corpus at 3 cm (``benchmarks/corpus.py --sew
            closing_obstacles=...``): on female-average 6 designs clean on every gate without,
            15 with, the median sewing time 11.9 → 7.8 s.  Closing with them throughout, cloth
            triangles crossed by the body after closing fell in 30 of 40 designs and rose in 5
            (01057: 615 → 0; 01049: 171 → 0), self-intersections after closing fell in 25 and
            rose in 8.
        release_gap: the body's vertices are let go only when they hold a seam wider than this
            open [m]; a seam held less open (the cloth pressed on the bust apex) stays guarded
            for the rest of the budget and is snapped shut.  By measurement: rand_s01120 and
            rand_s01049, let go at 4 and 2 mm, ended with 17 and 35 cloth triangles crossed at
            the bust; kept, with none.
        untangle: what settles the garment again when the settled garment intersects itself
            (folds the closing phase passed through the cloth, which contact then holds):
            intersection contour minimization, then settling with contact on every edge.
    """

    cloth: ClothConfig = ClothConfig(contact_offset=0.002)
    gap_tolerance: float = 0.001
    sew_steps: int = 200
    sew_damping: float = 0.9
    sew_friction_scale: float = 0.0
    sew_self_collision: str = "off"
    stall_steps: int = 4
    max_sew_stiffness: float = 1.0e5
    closing_gravity: float = 0.3
    closing_obstacles: bool = True
    release_gap: float = 0.01
    untangle: UntangleConfig = UntangleConfig()

    def __post_init__(self) -> None:
        if self.sew_self_collision not in ("panel", "all", "off"):
            from ..model import BoltInputError

            raise BoltInputError(f"sew_self_collision {self.sew_self_collision!r} is not known",
                                 element="SewConfig", fix='use "panel", "all" or "off"')


@dataclass
class SewResult:
    garment: Garment
    closing: SimulationResult
    settling: SimulationResult
    gap_before_snap_m: float
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)
    untangling: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        untangle_s = sum(r["seconds"] for r in self.untangling)
        return {
            "closing": self.closing.summary(),
            "settling": self.settling.summary(),
            "untangling": self.untangling,
            "untangle_seconds": round(untangle_s, 3),
            "untangle_share": round(untangle_s / self.seconds, 3) if self.seconds > 0 else 0.0,
            "gap_before_snap_m": self.gap_before_snap_m,
            "seconds": round(self.seconds, 3),
            "notes": self.notes,
        }


def seam_pair_gaps(garment: Garment, positions: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    pairs = garment.seam_pairs
    if len(pairs) == 0:
        return np.zeros(0)
    d = positions[pairs[:, 0]] - positions[pairs[:, 1]]
    if offsets is not None:
        d = d - offsets
    return np.linalg.norm(d, axis=1)


def _seam_slices(garment: Garment):
    """Each seam with the slice of its pairs in ``garment.seam_pairs``."""
    start = 0
    for seam in garment.seams:
        yield seam, slice(start, start + len(seam.side_a))
        start += len(seam.side_a)


def _attachment_seams(garment: Garment) -> np.ndarray:
    """Per seam, whether it sews a piece onto a panel's face: any of its side-b vertices is
    inside the host, not on its outline."""
    edges, edge_faces, _ = garment.topology
    boundary = np.zeros(garment.vertex_count, dtype=bool)
    boundary[edges[edge_faces[:, 1] < 0].reshape(-1)] = True
    return np.array([not boundary[seam.side_b].all() for seam in garment.seams], dtype=bool)


def attachment_offsets(garment: Garment) -> np.ndarray:
    """Target x_a − x_b per seam pair: zero for outline-to-outline seams, the current offset for
    pieces sewn onto a panel's face (side b inside the host), which placement put at the right
    distance above the host."""
    pairs = garment.seam_pairs
    out = np.zeros((len(pairs), 3))
    for (_, sl), onto in zip(_seam_slices(garment), _attachment_seams(garment)):
        if onto:
            out[sl] = garment.vertices[pairs[sl, 0]] - garment.vertices[pairs[sl, 1]]
    return out


class HostFrameOffsets:
    """Attachment offsets that follow the host panel: a piece sewn onto a face keeps its height
    above the host along the host's current normal, and its placed sideways remainder.  A
    fixed world-space offset would, as the host wraps round the body while the seams close, put
    the piece's edge beside or beneath the host (a strap sewn through its panel)."""

    def __init__(self, garment: Garment, positions: np.ndarray, offsets: np.ndarray):
        self.triangles = garment.triangles
        self.hosts = garment.seam_pairs[:, 1] if len(garment.seam_pairs) else np.zeros(0, dtype=np.int64)
        self.offsets = np.asarray(offsets, dtype=np.float64)
        self.attached = np.linalg.norm(self.offsets, axis=1) > 0.0
        n = self._normals(positions)
        self.height = np.einsum("ij,ij->i", self.offsets, n)
        self.side = self.offsets - self.height[:, None] * n

    def _normals(self, positions: np.ndarray) -> np.ndarray:
        from ..model.mesh import vertex_normals

        return vertex_normals(np.asarray(positions, dtype=np.float64), self.triangles)[self.hosts]

    def __call__(self, positions: np.ndarray) -> np.ndarray:
        """The offsets for the garment at ``positions``."""
        if not self.attached.any():
            return self.offsets
        n = self._normals(positions)
        # the sideways part is kept in the plane normal to the current normal
        side = self.side - np.einsum("ij,ij->i", self.side, n)[:, None] * n
        out = self.height[:, None] * n + side
        return np.where(self.attached[:, None], out, 0.0)


def snap_seams(garment: Garment, positions: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Positions where every seam pair sits exactly at its offset (zero for plain seams), moving
    the sewn vertices as little as possible (least squares); other vertices are unchanged."""
    pairs = garment.seam_pairs
    out = np.array(positions, dtype=np.float64)
    if len(pairs) == 0:
        return out
    off = np.zeros((len(pairs), 3)) if offsets is None else np.asarray(offsets, dtype=np.float64)
    sewn = np.unique(pairs)
    index = -np.ones(garment.vertex_count, dtype=np.int64)
    index[sewn] = np.arange(len(sewn))
    k, n = len(pairs), len(sewn)
    w = 1e3  # constraint weight against the unit "stay where you are" term
    rows = np.concatenate([np.arange(k), np.arange(k), k + np.arange(n)])
    cols = np.concatenate([index[pairs[:, 0]], index[pairs[:, 1]], np.arange(n)])
    vals = np.concatenate([np.full(k, w), np.full(k, -w), np.ones(n)])
    A = sp.csr_matrix((vals, (rows, cols)), shape=(k + n, n))
    normal = (A.T @ A).tocsc()
    lu = spl.splu(normal)
    for axis in range(3):
        rhs = np.concatenate([w * off[:, axis], out[sewn, axis]])
        out[sewn, axis] = lu.solve(A.T @ rhs)
    return out


def sew(
    garment: Garment,
    collider: CollisionField | None,
    config: SewConfig = SewConfig(),
    *,
    offsets: np.ndarray | None = None,
    obstacles: np.ndarray | None = None,
    fixed: list[tuple[np.ndarray, np.ndarray]] = (),
    holds: PlaneHolds | None = None,
    device=None,
) -> SewResult:
    """Close the seams of ``garment`` (placed around the body, seams open) and settle it.

    Decorative pieces sewn onto a panel's face (pockets, straps: every seam of theirs an
    attachment) are carried by their host while the seams close: the garment's simulation proxy
    (§6, offsets in the host triangles' frames) is sewn, the pieces are restored on it, and the
    whole garment settles.  Closing them as free cloth lets the host's folds pass through them.

    Args:
        garment: placed panels with their seams; its vertices are the start state.
        collider: the body (and lower layers) as a :class:`CollisionField`.
        config: :class:`SewConfig`.
        offsets: target x_a − x_b per seam pair [n,3]; by default zero for plain seams and the
            placed offset for pieces sewn onto a face (:func:`attachment_offsets`), which then
            follows the host's normal as it turns (:class:`HostFrameOffsets`).
        obstacles: (points, outward normals) the cloth's faces must not pass through (the body's
            vertices and their normals).
        fixed: meshes (vertices, faces) the sewn cloth must not cross (the body): where the closed
            garment crosses one (a seam the body's vertices held open was closed without them and
            pulled the cloth through the body), or the settled one does (the bust's tip pressed
            through a tight bodice's triangle), the untangling moves the cloth back out with its
            own folds, and keeps it out while it settles.
        holds: vertices held to planes while the seams close and the garment first settles (a
            waistband at the waist's height: :class:`~bolt.drape.solver.PlaneHolds`); then
            let go, and the garment settles again on the body alone, so that what is returned
            hangs by itself.

    Returns:
        The sewn garment (seam groups coincide, or sit at their offsets) and both phases' stats.
    """
    t0 = time.perf_counter()
    notes = []
    carried = offsets is None and _carried_pieces(garment)
    if carried:
        from ..proxy import make_proxy

        proxy = make_proxy(garment, frame="local", device=device)
        closing, x, _, gap, released = _close(proxy.garment, collider, config, attachment_offsets(proxy.garment),
                                              obstacles, device, None if holds is None else holds.select(proxy.kept))
        x = proxy.restore(x, device=device)
        offsets = attachment_offsets(garment.with_vertices(x))
        gap = max(gap, float(seam_pair_gaps(garment, x, offsets).max(initial=0.0)))
        notes.append(f"{', '.join(proxy.removed_panels)} carried by their host panels while the seams closed")
    else:
        offsets = attachment_offsets(garment) if offsets is None else np.array(offsets, dtype=np.float64)
        closing, x, offsets, gap, released = _close(garment, collider, config, offsets, obstacles, device, holds)
    if released is not None:
        notes.append(f"the body's vertices held a seam {released[1] * 1000:.0f} mm open after {released[0]} "
                     "closing steps; closed without them")
    if gap >= config.gap_tolerance:
        notes.append(f"seams still {gap * 1000:.1f} mm open after {closing.steps} sewing steps; snapped shut")
    sewn = garment.with_vertices(snap_seams(garment, x, offsets))
    settle_cfg = config.cloth
    rounds = []
    all_fixed, fixed = list(fixed), []
    if config.cloth.self_collision:
        # the meshes the closing pulled the cloth through (checking every untangling step against a
        # body that no face crosses only costs time)
        fixed = _crossed(sewn.vertices, sewn.triangles, all_fixed, [], device)
    if config.cloth.self_collision and config.untangle.rounds:
        # what the closing phase passed through the cloth, before contact can hold it there
        first = untangle(sewn, collider=collider, clearance=contact_clearance(sewn, config.cloth), fixed=fixed,
                         config=config.untangle, device=device)
        if first.pairs_before:
            rounds.append({"sewn": True, **first.summary()})
            sewn = sewn.with_vertices(first.positions)
            settle_cfg = dataclasses.replace(settle_cfg, edge_contact=config.untangle.edge_contact)
    settling = ClothSolver(sewn, collider, settle_cfg, obstacles=obstacles, holds=holds, device=device).run()
    positions = settling.positions
    if holds is not None and len(holds.vertices):
        # let go: what is returned hangs on the body by itself
        settling.append(ClothSolver(sewn.with_vertices(positions), collider, settle_cfg, obstacles=obstacles,
                                    device=device).run())
        positions = settling.positions
        notes.append(f"{len(holds.vertices)} vertices held while the seams closed and the garment settled, "
                     "then let go")
    if config.cloth.self_collision:
        # and those the settling pressed through it: a tight bodice's triangle pierced by the
        # bust's tip, which the closing had left clear (rand_s01162 on female-average: 29 body
        # crossings at 3 cm, unseen by the untangling)
        fixed += _crossed(positions, sewn.triangles, all_fixed, fixed, device)
        settling, more, positions = untangle_and_settle(sewn, settling, collider, config.cloth, config.untangle,
                                                        obstacles=obstacles, fixed=fixed, device=device)
        rounds += more
        if more and more[-1]["pairs_after"]:
            what = "the garment with itself or with the body" if fixed else "the garment with itself"
            notes.append(f"{more[-1]['pairs_after']} intersecting triangle pairs ({what}) left after "
                         f"{len(more)} untangling rounds")
    return SewResult(
        garment=garment.with_vertices(positions), closing=closing, settling=settling,
        gap_before_snap_m=gap, seconds=time.perf_counter() - t0, notes=notes, untangling=rounds,
    )


def _crossed(x, triangles, meshes, known, device) -> list:
    """Those of ``meshes`` (vertices, faces) not already in ``known`` that the cloth (x,
    triangles) crosses."""
    return [(v, f) for v, f in meshes if not any(v is k for k, _ in known)
            and len(mesh_intersections(x, triangles, v, f, device=device))]


def _carried_pieces(garment: Garment) -> bool:
    """True when the garment has decorative panels and each is sewn onto faces only (every seam
    touching one is an attachment), so that its host can carry it."""
    deco = np.array([p.is_decorative for p in garment.panels])
    if not deco.any() or deco.all():
        return False
    on_deco = deco[garment.vertex_panel]
    return all(onto or not (on_deco[seam.side_a].any() or on_deco[seam.side_b].any())
               for seam, onto in zip(garment.seams, _attachment_seams(garment)))


def _close(garment, collider, config: SewConfig, offsets, obstacles, device, holds=None):
    """Phase 1: the seam springs pull the seams shut.  Returns the run, the positions, the
    offsets at those positions (attachments follow their host), the largest remaining gap [m]
    and, when the body's vertices were let go, (steps until then, gap then [m]) (else None).

    With ``config.closing_obstacles`` the body's vertices are kept off the cloth's faces while
    the seams close; when they hold a seam more than ``config.release_gap`` open (the springs at
    their stiffest and the gap not shrinking), the rest of the step budget closes it without
    them."""
    mode = config.sew_self_collision
    guarded = obstacles is not None and (mode == "all" or config.closing_obstacles)
    may_release = guarded and mode != "all"
    closing, x, now, gap = _closing_run(garment, garment.vertices, collider, config, offsets,
                                        obstacles if guarded else None, device, config.sew_steps,
                                        give_up=may_release, holds=holds)
    left = config.sew_steps - closing.steps
    if not may_release or gap < config.gap_tolerance or left <= 0:
        return closing, x, now, gap, None
    released = (closing.steps, gap)
    more, x, now, gap = _closing_run(garment, x, collider, config, offsets, None, device, left, give_up=False,
                                     holds=holds)
    closing.append(more)
    return closing, x, now, gap, released


def _closing_run(garment, start, collider, config: SewConfig, offsets, obstacles, device, steps: int, *,
                 give_up: bool, holds=None):
    """One closing simulation of the placed ``garment`` from positions ``start`` for at most
    ``steps`` steps (``holds``: :class:`~bolt.drape.solver.PlaneHolds` while it runs); with
    ``give_up`` it stops when the springs are at their stiffest and a gap over
    ``config.release_gap`` has not shrunk for 2 × ``stall_steps`` steps."""
    cloth = config.cloth
    mode = config.sew_self_collision
    closing_cfg = dataclasses.replace(cloth, damping=config.sew_damping, max_steps=steps, min_steps=1,
                                      friction_scale=config.sew_friction_scale,
                                      gravity=tuple(config.closing_gravity * g for g in cloth.gravity),
                                      self_collision=cloth.self_collision and mode != "off",
                                      self_collision_scope="panel" if mode == "panel" else cloth.self_collision_scope)
    solver = ClothSolver(garment.with_vertices(start), collider, closing_cfg, sew=True, sew_offsets=offsets,
                         obstacles=obstacles, holds=holds, device=device)
    tol = config.gap_tolerance
    state = {"best": np.inf, "since": 0}
    # attachments follow their host from where the garment was placed
    follow = HostFrameOffsets(garment, garment.vertices, offsets)

    def closed(s: ClothSolver) -> bool:
        x = s.positions()
        now = follow(x)
        if follow.attached.any():
            s.set_sew_offsets(now)
        # springs that a tight panel holds open are stiffened until the seam shuts
        gap = float(seam_pair_gaps(garment, x, now).max(initial=0.0))
        if gap < 0.98 * state["best"]:
            state["best"], state["since"] = gap, 0
        else:
            state["since"] += 1
        if state["since"] >= config.stall_steps and s._p.sew_k < config.max_sew_stiffness:
            s._p.sew_k = min(4.0 * s._p.sew_k, config.max_sew_stiffness)
            state["best"], state["since"] = gap, 0
        stuck = (give_up and s._p.sew_k >= config.max_sew_stiffness and state["since"] >= 2 * config.stall_steps
                 and gap > config.release_gap)
        return gap < tol or stuck

    closing = solver.run(until=closed)
    x = closing.positions
    offsets = follow(x)
    return closing, x, offsets, float(seam_pair_gaps(garment, x, offsets).max(initial=0.0))
