"""Skin weights from the body to a garment by searching along the cloth normals (paper §7).

For each garment vertex the body point that lends it its weights is found along the vertex's
smoothed normal, in both directions (see :func:`bolt.rig.kernels.transfer_weights_kernel`); the
body's weights are interpolated there (barycentric), smoothed over the garment surface, made
identical across every seam group, cut to the largest 4 (or 8) influences and renormalized.
Where the normal search finds nothing the closest body point is used (the paper's proximal
fallback) or, on request, the weights are inpainted by a Laplace solve with the matched
vertices as boundary values (Abdrashitov et al. 2023).

Everything is computed on the garment's *seam-collapsed graph*: the vertices of one seam group
are one node (position = mean, normal = sum of the members'), so sewn vertices get identical
weights by construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import warp as wp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from ..model import Body, BoltInputError, Garment, SkinWeightError
from ..model.mesh import vertex_normals
from . import kernels

#: per-vertex ``RigResult.source`` codes
SOURCE_NORMAL, SOURCE_CLOSEST, SOURCE_INPAINTED = 0, 1, 2
METHODS = ("normal", "closest")


@dataclass(frozen=True)
class RigConfig:
    """Options of the weight transfer (units in brackets).

    Attributes:
        method: ``"normal"`` — search along the cloth normals (§7, Fig. 7b); ``"closest"`` — the
            closest body point for every vertex (the straightforward method of Fig. 7a, kept as
            the baseline).
        max_influences: influences kept per vertex, 4 or 8, renormalized to sum one.
        search_distance: how far [m] the normal search looks in each direction; 0.12 m covers a
            loose sleeve or skirt over its body part.
        normal_smoothing_iterations: umbrella-smoothing steps on the garment normals before the
            search (the paper's normal smoothing).
        weight_smoothing_iterations: umbrella-smoothing steps on the transferred weights.
        smoothing_alpha: step of both smoothings, in (0, 1] [-].
        max_body_distance: a garment vertex farther than this [m] from the body is an input
            error (wrong units, wrong body, or the garment is not draped on it).
        inpaint: solve the weights of vertices the normal search missed by a Laplace equation
            with the matched vertices as boundary values, instead of the closest-point fallback.
    """

    method: str = "normal"
    max_influences: int = 4
    search_distance: float = 0.12
    normal_smoothing_iterations: int = 4
    weight_smoothing_iterations: int = 2
    smoothing_alpha: float = 0.5
    max_body_distance: float = 0.5
    inpaint: bool = False

    def __post_init__(self) -> None:
        def bad(field: str, problem: str, fix: str):
            raise BoltInputError(problem, element=f"RigConfig.{field}", fix=fix)

        if self.method not in METHODS:
            bad("method", f"unknown method {self.method!r}", f"use one of {', '.join(METHODS)}")
        if self.max_influences not in (4, 8):
            bad("max_influences", f"{self.max_influences} influences", "use 4 (glTF's default) or 8")
        for name in ("search_distance", "max_body_distance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                bad(name, f"{name} = {value!r} must be a positive distance in metres", "give e.g. 0.12")
        for name in ("normal_smoothing_iterations", "weight_smoothing_iterations"):
            value = getattr(self, name)
            if not (isinstance(value, (int, np.integer)) and value >= 0):
                bad(name, f"{name} = {value!r} must be a non-negative integer", "give e.g. 2")
        if not (np.isfinite(self.smoothing_alpha) and 0 < self.smoothing_alpha <= 1):
            bad("smoothing_alpha", f"smoothing_alpha = {self.smoothing_alpha!r} must lie in (0, 1]", "give e.g. 0.5")


@dataclass(frozen=True, eq=False)
class RigResult:
    """Skin weights of one garment on the body's skeleton.

    Attributes:
        joints: joint index per vertex and influence, shape [V, k], k = 4 or 8.
        weights: weights, shape [V, k], sorted decreasing, rows sum to one.
        source: how each vertex was matched, shape [V]: 0 normal search, 1 closest-point
            fallback (or the closest-point method), 2 inpainted.
        body_points: the body point each vertex took its weights from [m], shape [V, 3]
            (for inpainted vertices: their closest body point).
        distance: distance [m] from the vertex to that point (along the ray for a normal hit).
        method: the config's method.
        flipped_components: garment pieces whose normals were reversed to face away from the body.
    """

    joints: np.ndarray
    weights: np.ndarray
    source: np.ndarray
    body_points: np.ndarray
    distance: np.ndarray
    method: str
    flipped_components: int = 0

    @property
    def normal_count(self) -> int:
        """Vertices matched along their normal."""
        return int((self.source == SOURCE_NORMAL).sum())

    @property
    def fallback_count(self) -> int:
        """Vertices matched by the closest-point fallback."""
        return int((self.source == SOURCE_CLOSEST).sum())

    @property
    def inpainted_count(self) -> int:
        return int((self.source == SOURCE_INPAINTED).sum())

    def dense(self, joint_count: int) -> np.ndarray:
        """The weights as a dense matrix [V, joint_count]."""
        return dense_weights(self.joints, self.weights, joint_count)

    def summary(self) -> dict:
        return {
            "method": self.method, "vertices": len(self.source), "matched_by_normal": self.normal_count,
            "matched_by_fallback": self.fallback_count, "inpainted": self.inpainted_count,
            "influences": int(self.joints.shape[1]), "flipped_components": self.flipped_components,
            "distance_max_m": float(self.distance.max()) if len(self.distance) else 0.0,
        }


def dense_weights(joints: np.ndarray, weights: np.ndarray, joint_count: int) -> np.ndarray:
    """Sparse influences [V, k] as a dense weight matrix [V, joint_count]."""
    out = np.zeros((len(joints), joint_count))
    np.add.at(out, (np.arange(len(joints))[:, None], np.asarray(joints)), np.asarray(weights))
    return out


def top_influences(dense: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` largest entries of each row of ``dense`` [n, J], renormalized.

    Returns (joints [n, count] int64, weights [n, count]) sorted by decreasing weight; unused
    slots hold joint 0 with weight 0.
    """
    dense = np.clip(np.asarray(dense, np.float64), 0.0, None)
    count = min(count, dense.shape[1])
    part = np.argpartition(-dense, count - 1, axis=1)[:, :count]
    w = np.take_along_axis(dense, part, axis=1)
    order = np.argsort(-w, axis=1, kind="stable")
    j = np.take_along_axis(part, order, axis=1)
    w = np.take_along_axis(w, order, axis=1)
    w = w / w.sum(axis=1, keepdims=True)
    return np.where(w > 0, j, 0).astype(np.int64), w


@dataclass(frozen=True, eq=False)
class GarmentGraph:
    """The garment with each seam group collapsed to one node.

    Attributes:
        node_of: node of each garment vertex, shape [V].
        positions: node positions [m] (mean of the members), shape [n, 3].
        normals: unit node normals (area-weighted, summed over members), shape [n, 3].
        offsets, neighbors: the node adjacency in CSR form (undirected mesh edges, no loops).
    """

    node_of: np.ndarray
    positions: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    neighbors: np.ndarray

    @property
    def node_count(self) -> int:
        return len(self.positions)

    @cached_property
    def adjacency(self) -> sp.csr_matrix:
        n = self.node_count
        data = np.ones(len(self.neighbors))
        return sp.csr_matrix((data, self.neighbors, self.offsets), shape=(n, n))

    @classmethod
    def of(cls, garment: Garment) -> GarmentGraph:
        _, node_of = np.unique(garment.seam_group_of, return_inverse=True)
        n = int(node_of.max()) + 1
        counts = np.bincount(node_of, minlength=n).astype(np.float64)
        positions = np.stack([np.bincount(node_of, garment.vertices[:, a], n) for a in range(3)], 1) / counts[:, None]
        vn = vertex_normals(garment.vertices, garment.triangles)
        normals = np.stack([np.bincount(node_of, vn[:, a], n) for a in range(3)], 1)
        edges = node_of[garment.topology[0]]
        edges = edges[edges[:, 0] != edges[:, 1]]
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        both = np.concatenate([edges, edges[:, ::-1]])
        adj = sp.csr_matrix((np.ones(len(both)), (both[:, 0], both[:, 1])), shape=(n, n))
        adj.sort_indices()
        return cls(node_of=node_of, positions=positions, normals=_unit(normals), offsets=adj.indptr.astype(np.int32),
                   neighbors=adj.indices.astype(np.int32))


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return v / np.where(length > 0, length, 1.0)


def smooth_rows(values: np.ndarray, graph: GarmentGraph, iterations: int, alpha: float, device) -> np.ndarray:
    """``iterations`` umbrella-smoothing steps of per-node rows ``values`` [n, c] on ``graph``."""
    if iterations == 0:
        return np.asarray(values)
    a = wp.array(np.asarray(values, np.float32), dtype=float, device=device)
    b = wp.empty_like(a)
    offsets = wp.array(graph.offsets, dtype=wp.int32, device=device)
    neighbors = wp.array(graph.neighbors, dtype=wp.int32, device=device)
    for _ in range(iterations):
        wp.launch(kernels.smooth_rows_kernel, dim=a.shape, inputs=[a, offsets, neighbors, float(alpha)], outputs=[b],
                  device=device)
        a, b = b, a
    return a.numpy().astype(np.float64)


def _body_mesh(body: Body, device) -> tuple[wp.Mesh, wp.array, wp.array]:
    points = wp.array(body.vertices.astype(np.float32), dtype=wp.vec3, device=device)
    faces = wp.array(body.faces.astype(np.int32).reshape(-1), dtype=wp.int32, device=device)
    return wp.Mesh(points=points, indices=faces), points, faces


def _check_inputs(garment: Garment, body: Body) -> None:
    if not isinstance(garment, Garment):
        raise BoltInputError(f"expected a Garment, got {type(garment).__name__}", fix="read the garment with bolt.io")
    if not isinstance(body, Body):
        raise BoltInputError(f"expected a Body, got {type(body).__name__}", fix="make the body with bolt.bodies")
    if not body.is_rigged:
        raise SkinWeightError("the body has no rig to transfer", file=body.file, element=f"body {body.name!r}",
                              fix="use a rigged body (a bolt.bodies preset or a skinned GLB)")


def _inpaint(dense: np.ndarray, known: np.ndarray, graph: GarmentGraph) -> tuple[np.ndarray, np.ndarray]:
    """Harmonic weights on unknown nodes: L_uu X_u = A_uk X_k (uniform graph Laplacian).

    Returns (rows, solved mask). Unknown nodes in a piece of garment with no known node keep
    their rows and are not in the mask.
    """
    adj = graph.adjacency
    _, comp = connected_components(adj, directed=False)
    has_known = np.bincount(comp, known.astype(np.int64), comp.max() + 1) > 0
    unknown = ~known & has_known[comp]
    if not unknown.any():
        return dense, unknown
    lap = sp.diags(np.asarray(adj.sum(axis=1)).ravel()) - adj
    lu = splu(sp.csc_matrix(lap[unknown][:, unknown]))
    out = dense.copy()
    cols = np.flatnonzero(dense[known].any(axis=0))  # joints that can reach the unknowns; the rest stay 0
    out[np.ix_(unknown, np.arange(dense.shape[1]))] = 0.0
    out[np.ix_(unknown, cols)] = lu.solve(np.asarray(adj[unknown][:, known] @ dense[np.ix_(known, cols)]))
    return out, unknown


def transfer_weights(garment: Garment, body: Body, config: RigConfig = RigConfig(), *, device=None) -> RigResult:
    """Skin weights for every garment vertex from the body's rig (§7).

    Args:
        garment: the garment draped on ``body`` (same frame, metres).
        body: a rigged body (skeleton + skin weights).
        config: see :class:`RigConfig`.
        device: Warp device; None = ``wp.get_device()``.

    Returns:
        :class:`RigResult` with joints/weights [V, k] on ``body.skeleton``.

    Raises:
        SkinWeightError: the body has no rig. BoltInputError: a garment vertex lies farther
            than ``config.max_body_distance`` from the body.
    """
    _check_inputs(garment, body)
    device = wp.get_device(device)
    graph = GarmentGraph.of(garment)
    mesh, body_points, body_faces = _body_mesh(body, device)
    points = wp.array(graph.positions.astype(np.float32), dtype=wp.vec3, device=device)

    # orient each garment piece's normals away from the body (majority vote), then smooth them
    outward = wp.empty(graph.node_count, dtype=wp.vec3, device=device)
    wp.launch(kernels.outward_offset_kernel, dim=graph.node_count, inputs=[mesh.id, points], outputs=[outward],
              device=device)
    outward = outward.numpy().astype(np.float64)
    distance = np.linalg.norm(outward, axis=1)
    far = distance > config.max_body_distance
    if far.any():
        node = int(np.argmax(distance))
        vertex = int(np.flatnonzero(graph.node_of == node)[0])
        raise BoltInputError(
            f"{int(far.sum())} garment vertices lie more than {config.max_body_distance:g} m from the body "
            f"(farthest {distance[node]:.2f} m)", file=garment.file, element=f"garment {garment.name!r} vertex {vertex}",
            fix="rig the garment on the body it was draped on, in metres (a garment in centimetres is 100x too big)",
        )
    _, comp = connected_components(graph.adjacency, directed=False)
    votes = np.bincount(comp, np.einsum("ij,ij->i", graph.normals, outward), comp.max() + 1)
    flip = votes < 0
    normals = graph.normals * np.where(flip[comp], -1.0, 1.0)[:, None]
    normals = _unit(smooth_rows(normals, graph, config.normal_smoothing_iterations, config.smoothing_alpha, device))

    joint_count = body.skeleton.joint_count
    dense = wp.zeros((graph.node_count, joint_count), dtype=float, device=device)
    source = wp.empty(graph.node_count, dtype=wp.int32, device=device)
    hit_points = wp.empty(graph.node_count, dtype=wp.vec3, device=device)
    hit_distance = wp.empty(graph.node_count, dtype=float, device=device)
    wp.launch(kernels.transfer_weights_kernel, dim=graph.node_count,
              inputs=[mesh.id, body_points, body_faces,
                      wp.array(body.skin_joints.astype(np.int32), dtype=wp.int32, device=device),
                      wp.array(body.skin_weights.astype(np.float32), dtype=float, device=device),
                      points, wp.array(normals.astype(np.float32), dtype=wp.vec3, device=device),
                      float(config.search_distance), int(config.method == "normal")],
              outputs=[dense, source, hit_points, hit_distance], device=device)
    node_weights = dense.numpy().astype(np.float64)
    node_source = source.numpy().astype(np.int8)
    if config.inpaint and config.method == "normal":
        node_weights, solved = _inpaint(node_weights, node_source == SOURCE_NORMAL, graph)
        node_source = np.where(solved, SOURCE_INPAINTED, node_source).astype(np.int8)
    node_weights = smooth_rows(node_weights, graph, config.weight_smoothing_iterations, config.smoothing_alpha, device)
    joints, weights = top_influences(node_weights, config.max_influences)
    if joints.shape[1] < config.max_influences:  # a skeleton with fewer joints than influences
        pad = config.max_influences - joints.shape[1]
        joints, weights = np.pad(joints, ((0, 0), (0, pad))), np.pad(weights, ((0, 0), (0, pad)))
    nodes = graph.node_of
    return RigResult(joints=joints[nodes], weights=weights[nodes], source=node_source[nodes],
                     body_points=hit_points.numpy().astype(np.float64)[nodes],
                     distance=hit_distance.numpy().astype(np.float64)[nodes], method=config.method,
                     flipped_components=int(flip.sum()))
