"""Untangling: remove cloth–cloth intersections that contact can no longer undo.

Penalty contact keeps apart cloth that is apart: it pushes each pair to the side it was found on.
A fold that has already passed through the cloth (left by a phase run without cloth–cloth contact,
or crossed by a step's edges between vertices) is held there by the same rule.  Two methods undo
it without knowing beforehand which side is right, a small step at a time until no triangle pair
intersects (pairs found by the exact predicates of :mod:`bolt.metrics`):

- **Global intersection analysis** (Baraff, Witkin & Kass 2003): the edges that pierce a triangle
  are cut from the mesh graph.  Where an intersection contour closes round part of the cloth, the
  cut separates it, and the smaller part (the pocket that went through) moves as one towards the
  side of the pierced triangles its cut edges lead to.
- **Intersection contour minimization** (Volino & Magnenat-Thalmann 2006) for the rest (contours
  that end in the cloth or at a seam, folds smaller than a triangle): every vertex moves down the
  gradient of the total length of the intersection contour, which shrinks and vanishes.

Seam groups move as one, so seams stay closed, and a moved vertex never goes closer to the body
than its contact clearance.  The cloth then settles again with contact on every edge
(``edge_contact="all"``), so that the folds it resolved do not fold back through between vertices.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import warp as wp
from scipy.sparse import csgraph

from ..metrics.geometry import StaticMesh
from ..model import BoltInputError, Garment
from . import untangle_kernels
from .field import CollisionField
from .solver import ClothSolver, come_to_rest, contact_clearance


@dataclass(frozen=True)
class UntangleConfig:
    """Untangling settings.

    Attributes:
        step: the largest move of a vertex per iteration [m]; small, so that a move does not
            carry the cloth through a third sheet.
        max_iterations: iterations per round before giving up on the pairs left [-].
        rounds: untangle–settle rounds while intersections remain after settling (0: off) [-].
        edge_contact: the solver's edge contact while settling after a round.
        separation: once no pair is left, the last moves go on (while they make no new pair)
            for this distance [m], so that the settling starts from a gap its contact sees
            (default 0: off).  Until now they were zero on the CPU (the positions were a view
            of the kernel's output, which the next iteration overwrote) and every measurement
            was made without them.  Working, 2 mm on the GarmentCode corpus (1.5 cm,
            female-average) kept the rest phase of 3 more designs (29 of 40 at rest) with the
            same 33 clean, but two fits at 5 cm edges then failed their tests (a vest's waist
            3.1 cm from its place; a vest 1.7 cm narrower on a slimmer body, not 2 cm), so it
            stays off until it is measured on the fits too.

    The rounds stop early when a round and its settling leave at least as many pairs as the
    round started with: what is left is a knot the moves do not undo, and more rounds only cost
    time (on the GarmentCode corpus at 3 cm failing designs spent 70-85 % of their sewing time
    untangling; the sewing report gives the share, ``untangle_share``).  The pair count is no
    measure of progress within a round: a pocket moving out keeps its pairs until it is out.
    """

    step: float = 0.0005
    max_iterations: int = 200
    rounds: int = 3
    edge_contact: str = "all"
    separation: float = 0.0

    def __post_init__(self) -> None:
        if not self.step > 0.0:
            raise BoltInputError(f"untangle step {self.step!r} must be > 0", element="UntangleConfig.step",
                                 fix="give a positive length in metres, e.g. 0.0005")
        if self.max_iterations < 1 or self.rounds < 0:
            raise BoltInputError("untangle max_iterations must be >= 1 and rounds >= 0", element="UntangleConfig",
                                 fix="use e.g. max_iterations=200, rounds=3")


@dataclass
class UntangleResult:
    """Positions after contour minimization and what it took.

    Attributes:
        positions: [V, 3].
        pairs_before: intersecting triangle pairs at the start (self and against ``fixed``).
        pairs_after: pairs left when it stopped.
        iterations: iterations run.
        seconds: wall time.
    """

    positions: np.ndarray
    pairs_before: int
    pairs_after: int
    iterations: int
    seconds: float

    def summary(self) -> dict:
        return {"pairs_before": self.pairs_before, "pairs_after": self.pairs_after, "iterations": self.iterations,
                "seconds": round(self.seconds, 3)}


def untangle(
    garment: Garment,
    positions: np.ndarray | None = None,
    *,
    collider: CollisionField | None = None,
    clearance: np.ndarray | float = 0.0,
    fixed: list[tuple[np.ndarray, np.ndarray]] = (),
    config: UntangleConfig = UntangleConfig(),
    device=None,
) -> UntangleResult:
    """Move ``garment`` (at ``positions``, default its own vertices) until it intersects neither
    itself nor any of the ``fixed`` meshes (vertices, faces), which do not move.

    Seam groups move as one, so seams stay closed.  A moved vertex that comes closer to
    ``collider`` than its ``clearance`` (per vertex or one value [m]) is pushed back out.
    """
    t0 = time.perf_counter()
    device = wp.get_device(device)
    x = np.array(garment.vertices if positions is None else positions, dtype=np.float64)
    if x.shape != (garment.vertex_count, 3) or not np.isfinite(x).all():
        raise BoltInputError(f"untangle positions must be finite and of shape ({garment.vertex_count}, 3)",
                             element="positions", fix="pass the garment's simulated positions")
    tri = np.asarray(garment.triangles, dtype=np.int32)
    group = np.asarray(garment.seam_group_of, dtype=np.int32)
    V = len(x)
    arr = lambda a, dtype: wp.array(a, dtype=dtype, device=device)
    w_tri, w_group = arr(tri, wp.vec3i), arr(group, int)
    fixed = [StaticMesh(v, f, device=device) for v, f in fixed]  # their BVHs built once
    w_fixed = [(f.tp, f.tt, f.tg) for f in fixed]
    move = wp.zeros(V, dtype=wp.vec3d, device=device)  # per seam group, indexed by its smallest vertex
    grad = wp.zeros(V, dtype=wp.vec3d, device=device)
    clear = np.broadcast_to(np.asarray(clearance, np.float32), (V,)).copy()
    y = wp.zeros(V, dtype=wp.vec3d, device=device)
    moved = wp.zeros(V, dtype=int, device=device)
    step = wp.float64(config.step)

    mine = StaticMesh(x, tri, group=group, device=device)  # its BVH refit as it moves
    own, others = _intersections(x, mine, fixed)
    before = len(own) + sum(len(o) for o in others)
    left, iterations = before, 0
    graph = _Graph(garment)
    while left and iterations < config.max_iterations:
        w_x = arr(x, wp.vec3d)
        found = []  # per set of pairs: (pairs, mesh b's arrays, whether b moves, its crossings)
        for pairs, (bx, bt, bg), b_moves in [(own, (w_x, w_tri, w_group), 1)] + [
                (p, f, 0) for p, f in zip(others, w_fixed)]:
            if not len(pairs):
                continue
            w_pairs = arr(pairs.astype(np.int32), wp.vec2i)
            edge = wp.zeros(6 * len(pairs), dtype=wp.vec3i, device=device)
            edge_normal = wp.zeros(6 * len(pairs), dtype=wp.vec3d, device=device)
            point = wp.zeros(6 * len(pairs), dtype=wp.vec3d, device=device)
            wp.launch(untangle_kernels.crossings_kernel, dim=len(pairs), device=device,
                      inputs=[w_pairs, w_x, w_tri, w_group, bx, bt, bg, b_moves], outputs=[edge, edge_normal, point])
            found.append((w_pairs, bx, bt, bg, b_moves, edge, edge_normal, point))
        region_move, fallback = graph.pocket_moves(
            x, [(edge.numpy(), edge_normal.numpy(), b_moves) for *_, b_moves, edge, edge_normal, _ in found],
            config.step)
        move.assign(region_move)
        grad.zero_()
        for (w_pairs, bx, bt, bg, b_moves, edge, _, point), active in zip(found, fallback):
            wp.launch(untangle_kernels.icm_kernel, dim=w_pairs.shape[0], device=device,
                      inputs=[w_pairs, w_x, w_tri, w_group, bx, bt, bg, b_moves, arr(active.astype(np.int32), int),
                              edge, point],
                      outputs=[grad, grad])
        wp.launch(untangle_kernels.icm_apply_kernel, dim=V, device=device, inputs=[w_x, w_group, move, grad, step],
                  outputs=[y, moved])
        new = y.numpy().copy()  # on the CPU numpy() is a view of y, which the next iteration writes
        if collider is not None:
            # only the vertices that moved can have come too close: the field is queried at those
            # (querying all of them was a third of the untangling's time)
            mv = np.flatnonzero(moved.numpy())
            if len(mv):
                distance, normal = collider.query(new[mv])
                gap = clear[mv] - distance.astype(np.float32)  # in float32, as the field gives it
                out = gap > 0
                new[mv[out]] += normal[out] * gap[out].astype(np.float64)[:, None]
        last, x = new - x, new
        iterations += 1
        # only the triangles of the few vertices that moved are queried again
        own, others = _intersections(x, mine, fixed, previous=(own, others), moved=(last != 0).any(axis=1))
        left = len(own) + sum(len(o) for o in others)
    if before and not left:
        # the last moves part the sheets only just: carry them on so that the cloth settles
        # from a gap contact can see, as long as no new pair appears
        for _ in range(int(np.ceil(config.separation / config.step))):
            ahead = x + last
            own, others = _intersections(ahead, mine, fixed)
            if len(own) or any(len(o) for o in others):
                break
            if collider is not None:
                going = np.linalg.norm(last, axis=1) > 0
                d, _ = collider.query(ahead[going])
                if (d < np.broadcast_to(clearance, (V,))[going]).any():
                    break
            x = ahead
    return UntangleResult(x, before, left, iterations, time.perf_counter() - t0)


def _intersections(x, mine, fixed, previous=None, moved=None):
    """Intersecting triangle pairs of the garment at ``x`` with itself (``mine``: its
    :class:`bolt.metrics.geometry.StaticMesh`, refit to ``x``), and with each of the ``fixed``
    meshes; incremental from the ``previous`` (own, others) where only the vertices ``moved``
    (a mask) changed since."""
    if previous is None:
        return mine.refit(x).self_intersections(), [f.intersections(x, mine.faces) for f in fixed]
    own, others = previous
    own = mine.refit(x).self_intersections(previous=own, moved=moved)
    return own, [f.intersections(x, mine.faces, previous=o, moved=moved) for f, o in zip(fixed, others)]


class _Graph:
    """The garment's mesh graph over seam groups, for finding the pockets the intersection
    contours cut off (Baraff, Witkin & Kass 2003, global intersection analysis)."""

    def __init__(self, garment: Garment):
        self.group = np.asarray(garment.seam_group_of, dtype=np.int64)
        edges = self.group[garment.topology[0]]
        edges = edges[edges[:, 0] != edges[:, 1]]
        self.edges = np.unique(np.sort(edges, axis=1), axis=0)
        self.nodes = np.unique(self.group)
        self.n = len(self.group)

    def pocket_moves(self, x, crossings, step: float):
        """Moves of the pockets, and per set of pairs whether contour minimization must handle
        each pair.  ``crossings``: per set of pairs, :func:`bolt.drape.untangle_kernels.crossings_kernel`'s
        edge records [6n, 3] and normals [6n, 3], and whether mesh b is the garment itself.

        Each crossing edge of the garment (an edge through a triangle of an intersecting pair) is
        cut from the graph.  Where a cut edge's ends fall in different components, the contour
        closes round one of them: the smaller, the pocket that went through, moves as one towards
        the far side of the triangles its cut edges pierce.  Pairs with no such edge (a contour
        that ends in the cloth, or a fold smaller than a triangle) are left to contour
        minimization (:func:`bolt.drape.untangle_kernels.icm_kernel`)."""
        records = []  # per set: the garment's crossing edges (others -1), normals
        for e, n, b_is_garment in crossings:
            e = e.astype(np.int64)
            keep = (e[:, 2] == 0) | ((e[:, 2] == 1) & bool(b_is_garment))
            records.append((np.where(keep[:, None], e, -1), n))
        cut_rows = [e[e[:, 2] >= 0] for e, _ in records]
        cut = np.concatenate([r[:, :2] for r in cut_rows]) if cut_rows else np.zeros((0, 2), np.int64)
        cut = np.unique(np.sort(self.group[cut], axis=1), axis=0) if len(cut) else cut.reshape(0, 2)
        move = np.zeros((self.n, 3))
        fallback = [np.ones(len(e) // 6, bool) for e, _ in records]
        if not len(cut):
            return move, fallback
        keys = self.edges[:, 0] * self.n + self.edges[:, 1]
        kept = self.edges[~np.isin(keys, cut[:, 0] * self.n + cut[:, 1])]
        graph = sp.coo_matrix((np.ones(len(kept)), (kept[:, 0], kept[:, 1])), shape=(self.n, self.n))
        _, label = csgraph.connected_components(graph, directed=False)
        size = np.bincount(label[self.nodes], minlength=label.max() + 1)
        votes = np.zeros((label.max() + 1, 3))
        for (e, n), pairs_fallback in zip(records, fallback):
            hit = np.flatnonzero(e[:, 2] >= 0)
            if not len(hit):
                continue
            u, w = self.group[e[hit, 0]], self.group[e[hit, 1]]
            cu, cw = label[u], label[w]
            separating = cu != cw
            pairs_fallback[np.unique(hit[separating] // 6)] = False
            hit, u, w, cu, cw = hit[separating], u[separating], w[separating], cu[separating], cw[separating]
            # from u's side of the pierced triangle towards w's side
            towards_w = n[hit] * np.sign(np.einsum("ij,ij->i", n[hit], x[w] - x[u]))[:, None]
            np.add.at(votes, cu[size[cu] <= size[cw]], towards_w[size[cu] <= size[cw]])
            np.add.at(votes, cw[size[cw] <= size[cu]], -towards_w[size[cw] <= size[cu]])
        length = np.linalg.norm(votes, axis=1)
        pocket = length > 0
        direction = np.where(pocket[:, None], votes / np.maximum(length, 1e-30)[:, None], 0.0)
        on = pocket[label[self.nodes]]
        move[self.nodes[on]] = step * direction[label[self.nodes[on]]]
        return move, fallback


def untangle_and_settle(garment: Garment, settled, collider: CollisionField, cloth, config: UntangleConfig, *,
                        obstacles=None, fixed: list[tuple[np.ndarray, np.ndarray]] = (), device=None):
    """Rounds of :func:`untangle` and a settling run from its result while ``settled`` (a
    :class:`~bolt.drape.solver.SimulationResult`) leaves the garment intersecting itself or one of
    the ``fixed`` meshes (vertices, faces: the layers under it).

    When the last round's settling folds the cloth through again (a fold between near
    neighbours, which contact leaves out), a last untangling without settling follows: its
    moves are a few steps long.

    Then the rest phase (:func:`~bolt.drape.solver.come_to_rest`, unless ``cloth.rest_steps`` is
    0) steps the garment on until it is at rest; its result is kept where it intersects no more
    than before (else the run's ``at_rest`` is False).

    Returns the last settling run (the rest phase appended), one summary per round (empty when
    nothing intersected) and the final positions."""
    static = [StaticMesh(v, f, device=device) for v, f in fixed]
    mine = StaticMesh(settled.positions, garment.triangles, group=garment.seam_group_of, device=device)

    def pairs(x) -> int:
        own, others = _intersections(x, mine, static)
        return len(own) + sum(len(o) for o in others)

    rounds = []
    settle_cfg = dataclasses.replace(cloth, edge_contact=config.edge_contact)
    clearance = contact_clearance(garment, cloth)
    known = None  # the intersecting pairs at the positions returned, where a round counted them
    for _ in range(config.rounds):
        result = untangle(garment, settled.positions, collider=collider, clearance=clearance, fixed=fixed,
                          config=config, device=device)
        if result.pairs_before == 0:
            known = 0
            break
        settled = ClothSolver(garment.with_vertices(result.positions), collider, settle_cfg, obstacles=obstacles,
                              device=device).run()
        known = after = pairs(settled.positions)
        rounds.append({**result.summary(), "settling_steps": settled.steps, "pairs_after_settling": after})
        if after == 0 or after >= result.pairs_before:  # done, or a round that gains nothing
            break
    positions = settled.positions
    if rounds and rounds[-1]["pairs_after_settling"]:
        last = untangle(garment, positions, collider=collider, clearance=clearance, fixed=fixed, config=config,
                        device=device)
        rounds.append({"settled": False, **last.summary()})
        positions, known = last.positions, last.pairs_after
    if cloth.rest_steps:
        # the rest phase (the settling stops at a few mm a step); kept only where it leaves no
        # more intersecting pairs than it found
        rest = come_to_rest(garment.with_vertices(positions), collider, cloth, obstacles=obstacles, device=device)
        before = pairs(positions) if known is None else known
        if pairs(rest.positions) <= before:
            settled.append(rest, rest=True)
            positions = rest.positions
        else:
            settled.at_rest = False
    return settled, rounds, positions
