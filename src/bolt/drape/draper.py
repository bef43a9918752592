"""The progressive layered draper (paper Algorithm 1).

Garments are sorted by layer.  The collider starts as the body; each garment is simulated on its
own against the union field of the body and every garment draped before it (their detailed
meshes, frozen), then frozen and added to the collider for the next one.  A layer that starts
inside a lower one is pushed out because the lower garment's field is signed by the winding
number: the whole volume it wraps counts as inside.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..metrics import garment_report
from ..model import Body, BoltInputError, Garment
from ..model.mesh import edge_topology, vertex_normals
from .field import CollisionField, FieldConfig, floor_slab, outward_faces
from .solver import ClothConfig, ClothSolver, SimulationResult, contact_clearance, rest_model
from .untangle import UntangleConfig, untangle, untangle_and_settle


@dataclass(frozen=True)
class DrapeConfig:
    """Progressive-drape settings: the cloth solver's and the collision field's.

    Attributes:
        body_obstacles: also keep the body's vertices and edges off the cloth's faces (the field
            keeps the cloth's vertices out of the body; a convex body part can still poke between
            them).  On by default, by measurement on the demo (cloth triangles crossed by body
            triangles, trousers / t-shirt, off → on): obese-1 107 / 541 → 12 / 18, elderly
            0 / 80 → 0 / 0, female-slim 8 / 59 → 0 / 0, drape time 21.3 / 16.7 / 25.4 s →
            19.4 / 20.2 / 11.3 s.  (Anny bodies cross themselves at 660–720 triangle pairs, in
            the armpits and the groin: cloth there can be cut by two body sheets at once.)  The
            lower layers' vertices are always obstacles of the upper layers.
        floor: the ground the body stands on is a collider too (:func:`bolt.drape.field.floor_slab`),
            so that cloth longer than the body is tall rests on the floor instead of wrapping
            under the soles; the report's ``on_floor`` counts the cloth vertices that reach it.
        untangle: what settles a layer again when, draped, it intersects itself, a lower layer or
            (with ``body_obstacles``) the body (:func:`bolt.drape.untangle.untangle_and_settle`;
            ``rounds=0`` turns it off).  On the demo's child the t-shirt otherwise kept 8 cloth
            triangles crossed by the body and 1 vertex inside it.
        drift_steps: the drift check after each layer: this many more steps of its solver from
            its draped state, at rest, against the same colliders; its report's ``drift`` says
            how far the vertices moved (median, p99, max in mm).  The stopping rule ("settled":
            few vertices moving more than a few mm a step) is not equilibrium; the rest phase
            after it (``ClothConfig.rest_steps``; the report's ``simulation.at_rest``) steps on
            until the layer is at rest, and this says, independently, whether it is.  Measured
            only: the draped garment is the one before the check.  0 turns it off.
    """

    cloth: ClothConfig = ClothConfig()
    field: FieldConfig = FieldConfig()
    body_obstacles: bool = True
    floor: bool = True
    untangle: UntangleConfig = UntangleConfig()
    drift_steps: int = 30


@dataclass
class LayerResult:
    """One draped layer: the (detailed) garment, its simulation, its report, and the mesh that was
    simulated (the garment itself, or its proxy) at its final positions."""

    garment: Garment
    simulation: SimulationResult
    report: dict
    simulated: Garment | None = None
    restore_seconds: float = 0.0


@dataclass
class DrapeResult:
    """Draped garments in layer order, with one report per garment."""

    layers: list[LayerResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def garments(self) -> list[Garment]:
        return [layer.garment for layer in self.layers]

    def report(self) -> dict:
        return {
            "seconds": round(self.seconds, 3),
            "garments": [{"name": layer.garment.name, "layer": layer.garment.layer, **layer.report}
                         for layer in self.layers],
        }


def _untangle_pieces(draped: Garment, collider, body_field, frozen, config: DrapeConfig, device):
    """The restored decorative pieces (§6) untangled from their host, themselves and the layers
    under it, by moving the pieces alone (they are not simulated, so there is no settling).

    Where the proxy folded, the host's ridges poke through the pieces bound over them, and a
    piece can end under its host.  The pieces sit on top of their host, so the host joins the
    collider (signed by its winding number, like a lower layer): a piece vertex under it goes
    back out first, and none is moved into it."""
    deco = np.array([p.is_decorative for p in draped.panels])
    if not deco.any() or deco.all():
        return draped, None
    pieces, index = draped.select_panels(deco)
    host, _ = draped.select_panels(~deco)
    faces = outward_faces(host.vertices, host.triangles, host.triangle_panel, body_field)
    field = collider.union(CollisionField([(host.vertices, faces)], config.field, device=device))
    clearance = contact_clearance(pieces, config.cloth)
    distance, normal = field.query(pieces.vertices)
    start = pieces.vertices + np.clip(clearance - distance, 0.0, None)[:, None] * normal
    result = untangle(pieces, start, collider=field, clearance=clearance,
                      fixed=[(host.vertices, host.triangles)] + [(f.vertices, f.triangles) for f in frozen],
                      config=config.untangle, device=device)
    if not result.pairs_before and np.array_equal(start, pieces.vertices):
        return draped, None
    x = draped.vertices.copy()
    x[index] = result.positions
    return draped.with_vertices(x), {"pieces": True, "pushed_out": int((distance < clearance).sum()),
                                     **result.summary()}


def drift(garment: Garment, collider, cloth: ClothConfig, steps: int, *, obstacles=None, device=None) -> dict:
    """How far [mm] ``garment``'s vertices move in ``steps`` more steps of ``cloth``'s solver
    from rest against ``collider`` (and ``obstacles``), in the contact model a garment comes to
    rest in (:func:`~bolt.drape.solver.rest_model`): median, p99 and max, and
    the simulated time [s].  A garment at rest does not move; one still sliding, or chattering in
    a fold, does."""
    run = ClothSolver(garment, collider, rest_model(cloth), obstacles=obstacles, device=device).run(
        max_steps=steps, until=lambda _: False)
    moved = np.linalg.norm(run.positions - garment.vertices, axis=1)
    return {"drift_steps": steps, "drift_s": round(steps * cloth.dt, 2),
            "drift_median_mm": round(float(np.median(moved)) * 1000, 2),
            "drift_p99_mm": round(float(np.percentile(moved, 99)) * 1000, 2),
            "drift_max_mm": round(float(moved.max()) * 1000, 2)}


def layer_order(garments: list[Garment]) -> list[Garment]:
    """Garments sorted by layer number (stable: equal layers keep the given order)."""
    names = [g.name for g in garments]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise BoltInputError(f"two garments are named {dup!r}", element=f"garment {dup!r}",
                             fix="give each garment of an outfit its own name")
    return sorted(garments, key=lambda g: g.layer)


def drape(body: Body, garments: list[Garment], config: DrapeConfig = DrapeConfig(), *, device=None,
          progress=None, proxies: list | None = None) -> DrapeResult:
    """Drape ``garments`` on ``body`` layer by layer (Algorithm 1).

    Args:
        body: the collider every layer rests on.
        garments: the outfit; their vertices are the start states (e.g. transferred shapes).
        config: :class:`DrapeConfig`.
        progress: optional callable(garment, index, count, simulated) told before each layer
            starts (``simulated`` is the mesh that will be simulated: the garment or its proxy).
        proxies: optional, one per garment (in the order given): an object with
            ``proxy_of(garment)`` (the mesh to simulate) and ``restore(positions)`` (the detailed
            garment's positions from the simulated ones), e.g. :func:`bolt.proxy.make_proxy`.
            The restored, detailed garment is what freezes into the collider of the layers
            above (§6).

    Returns:
        :class:`DrapeResult` with per garment the metrics module's report (penetration into the
        body, self-intersections, intersections with each lower layer, seam gap, strain) and the
        simulation's steps, time and whether it settled.
    """
    t0 = time.perf_counter()
    garments = list(garments)
    proxy_of = {g.name: (proxies[k] if proxies is not None else None) for k, g in enumerate(garments)}
    order = layer_order(garments)
    body_field = CollisionField([(body.vertices, body.faces)], config.field, device=device)
    collider = body_field
    if config.floor:
        collider = collider.union(CollisionField([floor_slab(body.vertices)], config.field, device=device))
    result = DrapeResult()
    frozen: list[Garment] = []
    frozen_normals: list[np.ndarray] = []
    body_normals = vertex_normals(body.vertices, body.faces)
    body_edges = edge_topology(np.asarray(body.faces))[0] if config.body_obstacles else None
    for i, g in enumerate(order):
        px = proxy_of[g.name]
        simulated = g if px is None else px.proxy_of(g)
        if progress is not None:
            progress(g, i, len(order), simulated)
        first = [body.vertices] if config.body_obstacles else []
        first_n = [body_normals] if config.body_obstacles else []
        obstacles = None
        if first or frozen:
            obstacles = (np.concatenate(first + [f.vertices for f in frozen]),
                         np.concatenate(first_n + frozen_normals))
            if config.body_obstacles:  # the body's edges too (its vertices come first)
                obstacles += (body_edges,)
        sim = ClothSolver(simulated, collider, config.cloth, obstacles=obstacles, device=device).run()
        rounds, positions = [], sim.positions
        if config.cloth.self_collision:
            # crossed by the body (where its vertices and edges are obstacles) or by a lower layer
            under = [(body.vertices, body.faces)] if config.body_obstacles else []
            under += [(f.vertices, f.triangles) for f in frozen]
            sim, rounds, positions = untangle_and_settle(simulated, sim, collider, config.cloth, config.untangle,
                                                         obstacles=obstacles, fixed=under, device=device)
        t_restore = time.perf_counter()
        draped = g.with_vertices(positions if px is None else px.restore(positions))
        if px is not None and config.cloth.self_collision and config.untangle.rounds:
            draped, summary = _untangle_pieces(draped, collider, body_field, frozen, config, device)
            if summary is not None:
                rounds.append(summary)
        t_restore = time.perf_counter() - t_restore
        report = garment_report(draped, body, frozen, device=device)
        report["simulation"] = sim.summary()
        report["untangling"] = rounds
        if config.drift_steps:
            report["drift"] = drift(simulated.with_vertices(positions), collider, config.cloth, config.drift_steps,
                                    obstacles=obstacles, device=device)
        result.layers.append(LayerResult(draped, sim, report, simulated.with_vertices(positions), t_restore))
        frozen.append(draped)
        faces = outward_faces(draped.vertices, draped.triangles, draped.triangle_panel, body_field)
        frozen_normals.append(vertex_normals(draped.vertices, faces))
        collider = collider.union(CollisionField([(draped.vertices, faces)], config.field, device=device))
    result.seconds = time.perf_counter() - t0
    return result
