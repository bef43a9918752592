"""Sewing-pattern refit (paper §4.2): new 2D panels for a garment whose 3D shape has changed.

Given a garment draped on the source body (3D positions + its 2D pattern) and the same garment
transferred onto a target body (new 3D positions, same topology), find new 2D pattern
coordinates, per panel and in the same vertex order, that are the rest shape for the drape on
the target:

1. §4.2.1 per triangle, the unit warp/weft vectors of the pattern are bound to the triangle's
   edges (M = [p1 − p0, p2 − p0]⁻¹ in the grain basis) and carried into 3D: F_ref = E_src M.
2. §4.2.2 the same binding on the target, F_tgt = E_tgt M; polar decompositions F = R S; the
   strain swap F' = R_tgt S_ref keeps the source fit; F' is rebound to the target edges by the
   pseudo-inverse, B = (Eᵀ E)⁻¹ Eᵀ F'.
3. §4.2.3 eq. (5): E(x) = ½ Σ_t A_t |F_t(x) − I|² + ½ ε Σ_v |p_v − p0_v|², F_t(x) = P_t B_t the
   2D frame of the layout (in the grain basis, so the warp keeps its direction), A_t the
   triangle's area in the source pattern; a sparse quadratic, the same N×N matrix for the u and
   v coordinates. Its minimizer (one factorization) is ADMM's starting point.
4. §4.2.4 eq. (6): edge terms W_i on every outline vertex (its two outline neighbours must be a
   scaled copy of their rest layout) and along seam sides that run inside a panel, scales tied
   across sewn vertices, minimized with E by ADMM (Overby et al. 2017): the global step solves
   one sparse system factorized once for all iterations, the local steps run per group of tied
   terms in a Warp kernel. Two choices the paper leaves open: W_i is weighted by κ / h̄² (see
   ``RefitConfig.edge_weight``) and sewn vertices' terms by ``seam_weight``.
5. §4.2.5 tidy-up: outline and seam vertices pinned, the interior is the minimizer of the
   Dirichlet energy with the cotangent Laplacian of the original pattern (factorized once per
   source garment).

Sparse factorizations use SciPy's SuperLU (``scipy.sparse.linalg.splu``) in symmetric mode; the
systems are symmetric positive definite, so a Cholesky (CHOLMOD, not a dependency) would also do.

ADMM sign convention: the paper prints ``|D x − z − u|²`` with ``u ← u + D x − z``, which is
inconsistent; we use Overby's scaled form ``|D x − z + u|²`` with the same u-update.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import warp as wp

from ..model import (
    BoltInputError,
    DegenerateTriangleError,
    Garment,
    MeshError,
    NonFiniteError,
    TopologyMismatchError,
)
from ..model.garment import polyline_length
from ..model.mesh import connected_groups, triangle_areas
from ..model.tol import tol

#: Turning angle [rad] above which an outline vertex is a corner (it splits outline segments).
CORNER_ANGLE = np.deg2rad(15.0)


@dataclass(frozen=True)
class RefitConfig:
    """Options of the pattern refit (§4.2).

    Attributes:
        epsilon: weight ε of the positional penalty of eq. (5) [-]; the paper's 1e-8. It only
            fixes each panel's translation.
        edge_weight: κ [m], weight of the edge terms of eq. (6). W_i is multiplied by κ / h̄²
            (h̄ the mean rest length of outline edges) so that its weight does not change when
            the mesh is refined; κ is then the width of the band along the outline whose
            triangle energy weighs as much as the edge terms. 0 gives the quadratic-only refit.
        admm_rho: ADMM penalty ρ [-], relative to the edge stiffness (w_i = ρ k_i).
        admm_iterations: maximum ADMM iterations.
        admm_tolerance: stop when the relative change of the objective and the primal residual
            |D x − z| (relative to h̄) are both below this [-].
        tie_seam_scales: share the scale S_i of eq. (6) across sewn vertices (§4.2.4, last
            paragraph), which makes the two sides of a seam the same length.
        seam_weight: multiplier [-] of the edge terms of sewn vertices (not in the paper). The
            tie is soft: the seam-length mismatch left falls as 1/(κ · seam_weight).  16, by
            measurement: 4 left the demo t-shirt's over-arm seam 1.7 % apart on the child (the
            garment validator allows 1 %); 16 leaves 0.8 % there and 0.009 % on the refit
            benchmark's obese-2 torso (4: 0.037 %), at equal strain error and 2.4× the ADMM time.
        seam_tolerance: a seam whose sides still differ by more than this relative amount after
            the ADMM is evened: each side is scaled about its centroid to their mean length
            (not in the paper; the soft tie above makes no promise, the garment validator allows
            1 %) [-]; 0 turns it off.  The tidy-up then follows with the interior.
        tidy_up: run the Dirichlet tidy-up of interior vertices (§4.2.5).
        device: Warp device of the kernels; None = ``wp.get_device()``.
    """

    epsilon: float = 1e-8
    edge_weight: float = 2.0
    admm_rho: float = 0.25
    admm_iterations: int = 500
    admm_tolerance: float = 1e-6
    tie_seam_scales: bool = True
    seam_weight: float = 16.0
    seam_tolerance: float = 0.005
    tidy_up: bool = True
    device: str | None = None

    def __post_init__(self) -> None:
        checks = {
            "epsilon": self.epsilon > 0,
            "edge_weight": self.edge_weight >= 0,
            "admm_rho": self.admm_rho > 0,
            "admm_tolerance": self.admm_tolerance >= 0,
            "seam_weight": self.seam_weight > 0,
            "seam_tolerance": 0 <= self.seam_tolerance < 0.5,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and ok):
                raise BoltInputError(f"{name} = {value!r} is out of range", element="refit config",
                                     fix="see RefitConfig's documentation for the valid ranges")
        if not isinstance(self.admm_iterations, (int, np.integer)) or self.admm_iterations < 0:
            raise BoltInputError(f"admm_iterations = {self.admm_iterations!r} must be a non-negative integer",
                                 element="refit config", fix="give a count such as 500")


@dataclass(frozen=True, eq=False)
class RefitResult:
    """What :func:`refit_pattern` returns.

    Attributes:
        pattern: new 2D pattern coordinates [m], shape [V, 2], same vertex order and panels.
        source: the source garment.
        target_positions: the target 3D positions [m], [V, 3].
        pattern_quadratic: the minimizer of eq. (5) alone [m], [V, 2] (ADMM's start).
        pattern_admm: after ADMM, before the tidy-up [m], [V, 2].
        objective: ADMM objective E(x) + Σ W_i(D x) per iteration, starting at the quadratic
            solution [m²], shape [iterations + 1].
        primal_residual: |D x − z| per iteration [m], shape [iterations].
        timings: seconds per step (``frames``, ``assemble``, ``factorize``, ``quadratic``,
            ``admm``, ``tidy_up``, ``quality``, ``total``).
        quality: see :func:`pattern_quality`.
    """

    pattern: np.ndarray
    source: Garment
    target_positions: np.ndarray
    pattern_quadratic: np.ndarray
    pattern_admm: np.ndarray
    objective: np.ndarray
    primal_residual: np.ndarray
    timings: dict[str, float]
    quality: dict[str, float]

    @property
    def iterations(self) -> int:
        return len(self.primal_residual)

    @cached_property
    def garment(self) -> Garment:
        """The refit garment: the target 3D positions with the new pattern.

        Built (and validated) on first use. Raises SeamError when the refit left a seam's sides
        more than the model's tolerance apart, which the default configuration does not do
        (ties the scales across seams) but a quadratic-only or untied refit may.
        """
        return self.source.with_vertices(self.target_positions).with_pattern(self.pattern)


# -- pure array functions -------------------------------------------------------------------


def cotan_laplacian(points: np.ndarray, triangles: np.ndarray) -> sp.csr_matrix:
    """Cotangent Laplacian L (positive semi-definite: xᵀ L x = Σ_t ½ Σ_edges cot θ |Δx|²), [N, N]."""
    n = len(points)
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, o = triangles[:, (k + 1) % 3], triangles[:, (k + 2) % 3], triangles[:, k]
        a, b = points[i] - points[o], points[j] - points[o]
        cross = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        w = 0.5 * np.einsum("ij,ij->i", a, b) / cross
        rows += [i, j, i, j]
        cols += [j, i, i, j]
        vals += [-w, -w, w, w]
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def factorize(matrix: sp.spmatrix):
    """Sparse LU of a symmetric positive-definite matrix (SciPy SuperLU), with a symmetric
    minimum-degree ordering and diagonal pivots: on a 24k-vertex pattern Laplacian this is
    0.09 s against 2.4 s for SuperLU's default unsymmetric mode."""
    return spla.splu(sp.csc_matrix(matrix), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})


def principal_stretches(points3d: np.ndarray, pattern: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Singular values of the 2D → 3D map of each triangle, shape [F, 2] (largest first)."""
    t = triangles
    ds = np.stack([points3d[t[:, 1]] - points3d[t[:, 0]], points3d[t[:, 2]] - points3d[t[:, 0]]], axis=2)
    dm = np.stack([pattern[t[:, 1]] - pattern[t[:, 0]], pattern[t[:, 2]] - pattern[t[:, 0]]], axis=2)
    return np.linalg.svd(ds @ np.linalg.inv(dm), compute_uv=False)


def signed_areas(pattern: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed 2D triangle areas [m²], shape [F] (positive = counter-clockwise)."""
    a, b, c = (pattern[triangles[:, k]] for k in range(3))
    u, v = b - a, c - a
    return 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])


def outline_segments(pattern: np.ndarray, loops: list[np.ndarray], breaks: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """Split outline loops into segments at corners and at ``breaks`` (e.g. seam ends).

    Returns (vertex indices, is_straight) per segment; a segment is straight when its rest
    points lie on their chord (within 1e-6 of its length). A loop without corners is one closed
    curved segment (its first vertex repeated at the end).
    """
    out = []
    for loop in loops:
        p = pattern[loop]
        a, b = np.roll(p, 1, axis=0) - p, np.roll(p, -1, axis=0) - p
        cosang = -np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        turn = np.arccos(np.clip(cosang, -1.0, 1.0))
        cut = np.flatnonzero((turn > CORNER_ANGLE) | breaks[loop])
        if len(cut) == 0:
            out.append((np.append(loop, loop[0]), False))
            continue
        n = len(loop)
        for s, c in enumerate(cut):
            end = cut[(s + 1) % len(cut)]
            span = (end - c) % n or n
            idx = loop[(c + np.arange(span + 1)) % n]
            out.append((idx, _chord_deviation(pattern[idx]) <= 1e-6 * max(_chord_length(pattern[idx]), 1e-12)))
    return out


def turning_angles(points: np.ndarray) -> np.ndarray:
    """Signed turning angle [rad] at each vertex of a closed polygon, shape [n]."""
    a = points - np.roll(points, 1, axis=0)
    b = np.roll(points, -1, axis=0) - points
    return np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b))


def _chord_length(p: np.ndarray) -> float:
    return float(np.linalg.norm(p[-1] - p[0]))


def _chord_deviation(p: np.ndarray) -> float:
    """Largest distance of the points from the chord p[0]–p[-1] [m]."""
    d = p[-1] - p[0]
    length = np.linalg.norm(d)
    if length == 0:
        return float(np.linalg.norm(p - p[0], axis=1).max())
    rel = p - p[0]
    return float(np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max() / length)


def _similarity_deviation(source: np.ndarray, target: np.ndarray) -> float:
    """Largest distance between ``target`` and the best similarity transform of ``source`` [m]."""
    a, b = source - source.mean(0), target - target.mean(0)
    za, zb = a[:, 0] + 1j * a[:, 1], b[:, 0] + 1j * b[:, 1]
    s = np.vdot(za, zb) / max(np.vdot(za, za).real, 1e-300)  # rotation + scale as one complex number
    return float(np.abs(s * za - zb).max())


def pattern_quality(source: Garment, target_positions: np.ndarray, pattern: np.ndarray,
                    segments: list[tuple[np.ndarray, bool]] | None = None) -> dict[str, float]:
    """Quality of a refit pattern against the source garment.

    Returns:
        seam_mismatch_max: largest relative 2D length difference of a seam's sides [-].
        straight_deviation_max: largest distance of a vertex of a straight outline segment
            from its chord [m].
        curved_deviation_max: largest distance of a curved outline segment from the best
            similarity transform of its rest shape [m].
        turn_change_max: largest change of the turning angle at an outline vertex [rad]
            (direction and curvature of the outline, which eq. (6) keeps).
        inverted_triangles: triangles whose 2D orientation flipped.
        strain_error_mean, strain_error_max: area-weighted mean / max over triangles of the
            largest |σ_refit − σ_source| of the principal stretches of the 2D → 3D map, the
            refit pattern on the target against the source pattern on the source [-].
        shape_distortion_mean: area-weighted mean over triangles of σ_max/σ_min − 1 of the 2D
            map source pattern → refit pattern (0 = every triangle a scaled, rotated copy of its
            original shape, what the tidy-up of §4.2.5 aims at) [-].
        area_ratio: total pattern area over the source's [-].

    The strain error compares each triangle with itself; the tidy-up deliberately trades it
    for smooth interiors (a cut piece of homogeneous cloth has no per-triangle rest strain), so
    read it next to ``shape_distortion_mean``.
    """
    from ..metrics.cloth import seam_length_mismatch

    if segments is None:
        segments = outline_segments(source.pattern, source.boundary_loops, _seam_ends(source))
    straight = [_chord_deviation(pattern[idx]) for idx, ok in segments if ok]
    curved = [_similarity_deviation(source.pattern[idx], pattern[idx]) for idx, ok in segments if not ok]
    tris = source.triangles
    s_src = principal_stretches(source.vertices, source.pattern, tris)
    s_new = principal_stretches(target_positions, pattern, tris)
    err = np.abs(s_new - s_src).max(axis=1)
    s_shape = principal_stretches(np.column_stack([pattern, np.zeros(len(pattern))]), source.pattern, tris)
    area = triangle_areas(source.pattern, tris)
    mismatch = seam_length_mismatch(source, pattern)
    flipped = np.sign(signed_areas(pattern, tris)) != np.sign(signed_areas(source.pattern, tris))
    return {
        "seam_mismatch_max": float(mismatch.max()) if len(mismatch) else 0.0,
        "straight_deviation_max": max(straight, default=0.0),
        "curved_deviation_max": max(curved, default=0.0),
        "turn_change_max": max((float(np.abs(turning_angles(pattern[lp]) - turning_angles(source.pattern[lp])).max())
                                for lp in source.boundary_loops), default=0.0),
        "inverted_triangles": int(flipped.sum()),
        "strain_error_mean": float(area @ err / area.sum()),
        "strain_error_max": float(err.max()),
        "shape_distortion_mean": float(area @ (s_shape[:, 0] / s_shape[:, 1] - 1.0) / area.sum()),
        "area_ratio": float(np.abs(signed_areas(pattern, tris)).sum() / area.sum()),
    }


def _seam_ends(garment: Garment) -> np.ndarray:
    ends = np.zeros(garment.vertex_count, dtype=bool)
    for s in garment.seams:
        ends[[s.side_a[0], s.side_a[-1], s.side_b[0], s.side_b[-1]]] = True
    return ends


# -- validation -----------------------------------------------------------------------------


def check_target_positions(source: Garment, target_positions, *, file: str | None = None) -> np.ndarray:
    """The target positions as a float64 [V, 3] array, or a typed error naming the fix."""
    x = np.asarray(target_positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise MeshError(f"target positions have shape {x.shape}, expected ({source.vertex_count}, 3)", file=file,
                        element=f"garment {source.name!r}", fix="give one 3D position [m] per garment vertex")
    if len(x) != source.vertex_count:
        raise TopologyMismatchError(
            f"{len(x)} target positions for a garment of {source.vertex_count} vertices", file=file,
            element=f"garment {source.name!r}",
            fix="refit needs the same garment mesh in both shapes: transfer the source garment, do not re-mesh it",
        )
    bad = ~np.isfinite(x).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise NonFiniteError(f"target position is not finite {x[i].tolist()} ({int(bad.sum())} such vertices)",
                             file=file, element=f"vertex {i}", fix="fix the transfer that produced the positions")
    area = triangle_areas(x, source.triangles)
    bad = area <= tol.min_triangle_area
    if bad.any():
        t = int(np.flatnonzero(bad)[0])
        raise DegenerateTriangleError(
            f"triangle collapses to zero area on the target ({int(bad.sum())} such triangles)", file=file,
            element=f"face {t} {source.triangles[t].tolist()}",
            fix="the transferred garment is crushed there: check the transfer, or smooth the target positions",
        )
    return x


def check_same_garment(source: Garment, transferred: Garment, *, file: str | None = None) -> None:
    """Raise TopologyMismatchError unless ``transferred`` is ``source`` in another shape."""
    same = (source.vertex_count == transferred.vertex_count
            and source.triangles.shape == transferred.triangles.shape
            and np.array_equal(source.triangles, transferred.triangles)
            and np.array_equal(source.triangle_panel, transferred.triangle_panel))
    if not same:
        raise TopologyMismatchError(
            f"garment {transferred.name!r} ({transferred.vertex_count} vertices, {len(transferred.triangles)} "
            f"triangles) is not garment {source.name!r} ({source.vertex_count} vertices, "
            f"{len(source.triangles)} triangles) in another shape", file=file,
            element=f"garment {transferred.name!r}",
            fix="pass the output of the 3D transfer of the source garment (same vertices, triangles and panels)",
        )


# -- the solver -----------------------------------------------------------------------------


class PatternRefitter:
    """Refits one source garment's pattern to any number of target shapes.

    What does not depend on the target is built once: the outline edge terms and their seam
    groups, the edge operator D, the tidy-up's Laplacian factorization and the outline segments.
    """

    def __init__(self, source: Garment, config: RefitConfig = RefitConfig()) -> None:
        if not isinstance(source, Garment):
            raise TypeError(f"source must be a Garment, got {type(source).__name__}")
        self.source = source
        self.config = config
        self.device = wp.get_device(config.device)
        self._build_edge_terms()

    # -- target-independent parts ---------------------------------------------------------

    def _build_edge_terms(self) -> None:
        g = self.source
        p0 = g.pattern
        verts, prev, nxt = [], [], []
        for loop in g.boundary_loops:
            verts.append(loop)
            prev.append(np.roll(loop, 1))
            nxt.append(np.roll(loop, -1))
        # a seam side inside its panel (a pocket's placement line) gets edge terms along the
        # chain too, so that its scale can be tied to the outline it is sewn to; a chain end
        # uses its one neighbour for both vectors
        edges, edge_faces = g.edge_adjacency
        on_outline = np.zeros(g.vertex_count, dtype=bool)
        on_outline[edges[edge_faces[:, 1] < 0].reshape(-1)] = True
        for seam in g.seams:
            chain = seam.side_b
            if on_outline[chain].all():
                continue
            verts.append(chain)
            prev.append(np.concatenate([chain[1:2], chain[:-1]]))
            nxt.append(np.concatenate([chain[1:], chain[-2:-1]]))
        self.term_vertex = np.concatenate(verts) if verts else np.zeros(0, np.int64)
        self.term_prev = np.concatenate(prev) if prev else np.zeros(0, np.int64)
        self.term_next = np.concatenate(nxt) if nxt else np.zeros(0, np.int64)
        t = len(self.term_vertex)
        self.rest0 = p0[self.term_prev] - p0[self.term_vertex]
        self.rest1 = p0[self.term_next] - p0[self.term_vertex]
        lengths = 0.5 * (np.linalg.norm(self.rest0, axis=1) + np.linalg.norm(self.rest1, axis=1))
        self.mean_edge = float(lengths.mean()) if t else 1.0
        sewn = np.isin(self.term_vertex, g.seam_pairs.reshape(-1))
        self.stiffness = (self.config.edge_weight * lengths / self.mean_edge**2
                          * np.where(sewn, self.config.seam_weight, 1.0))
        # groups of terms that share a scale: the terms of vertices sewn together
        pairs = []
        if self.config.tie_seam_scales and t:
            terms_of = {}
            for i, v in enumerate(self.term_vertex):
                terms_of.setdefault(int(v), []).append(i)
            for a, b in g.seam_pairs:
                ta, tb = terms_of.get(int(a)), terms_of.get(int(b))
                if ta and tb:
                    pairs += [(ta[0], x) for x in ta[1:] + tb]
        labels = connected_groups(np.array(pairs, dtype=np.int64).reshape(-1, 2), t)
        order = np.argsort(labels, kind="stable")
        _, starts = np.unique(labels[order], return_index=True)
        self.group_terms = order.astype(np.int32)
        self.group_start = np.append(starts, t).astype(np.int32)
        # D: two rows per term, (x_prev − x_i) and (x_next − x_i)
        rows = np.repeat(np.arange(2 * t), 2)
        cols = np.stack([self.term_prev, self.term_vertex, self.term_next, self.term_vertex], axis=1).reshape(-1)
        vals = np.tile([1.0, -1.0], 2 * t)
        self.D = sp.csr_matrix((vals, (rows, cols)), shape=(2 * t, g.vertex_count))
        self.row_weight = self.config.admm_rho * np.repeat(self.stiffness, 2)

    @cached_property
    def segments(self) -> list[tuple[np.ndarray, bool]]:
        return outline_segments(self.source.pattern, self.source.boundary_loops, _seam_ends(self.source))

    def _even_seams(self, x: np.ndarray, passes: int = 8) -> tuple[np.ndarray, int]:
        """Scale both sides of every seam still more than ``seam_tolerance`` apart about their
        centroids to their mean length (the gathering ratio kept).  The outline segments whose
        ends that moves follow by a linear blend along their arc length, so that a straight
        edge stays straight.  A corner shared by two seams moves with each, so this repeats
        until none is over (at most ``passes`` times).  Returns the pattern and how many seams
        were evened."""
        tol_rel = self.config.seam_tolerance
        seams = self.source.seams
        if tol_rel <= 0 or not seams:
            return x, 0
        x = x.copy()
        evened = set()
        for _ in range(passes):
            before = x.copy()
            for k, seam in enumerate(seams):
                la = polyline_length(x, seam.side_a)
                lb = seam.gathering * polyline_length(x, seam.side_b)
                if abs(la - lb) <= tol_rel * max(la, lb):
                    continue
                evened.add(k)
                mean = 0.5 * (la + lb)
                for side, length in ((seam.side_a, la), (seam.side_b, lb)):
                    centre = x[side].mean(axis=0)
                    x[side] = centre + (x[side] - centre) * (mean / length)
            moved = (x != before).any(axis=1)
            if not moved.any():
                break
            for chain, _straight in self.segments:
                inner = chain[1:-1]
                if not len(inner) or moved[inner].any() or not (moved[chain[0]] or moved[chain[-1]]):
                    continue
                arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(before[chain], axis=0), axis=1))])
                t = (arc / max(arc[-1], 1e-30))[1:-1, None]
                x[inner] = before[inner] + (1.0 - t) * (x[chain[0]] - before[chain[0]]) + t * (
                    x[chain[-1]] - before[chain[-1]])
        return x, len(evened)

    @cached_property
    def _tidy(self):
        """(free vertices, pinned vertices, L_fp, factorization of L_ff) of §4.2.5."""
        g = self.source
        pinned = np.zeros(g.vertex_count, dtype=bool)
        pinned[self.term_vertex] = True
        pinned[g.seam_pairs.reshape(-1)] = True
        free = np.flatnonzero(~pinned)
        fixed = np.flatnonzero(pinned)
        if len(free) == 0:
            return free, fixed, None, None
        lap = cotan_laplacian(g.pattern, g.triangles).tocsr()
        lu = factorize(lap[free][:, free])
        return free, fixed, lap[free][:, fixed], lu

    # -- per target ---------------------------------------------------------------------------

    def bind_frames(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """§4.2.1–4.2.2 per triangle: (B [F,2,2], S_ref [F,2,2], S_tgt [F,2,2]) in the grain basis."""
        g = self.source
        dm_inv, _ = g.rest_frames
        dev = self.device
        n = len(g.triangles)
        bind = wp.empty(n, dtype=wp.mat22d, device=dev)
        s_ref = wp.empty(n, dtype=wp.mat22d, device=dev)
        s_tgt = wp.empty(n, dtype=wp.mat22d, device=dev)
        wp.launch(
            refit_kernels().refit_frames_kernel, dim=n,
            inputs=[wp.array(g.vertices, dtype=wp.vec3d, device=dev), wp.array(target, dtype=wp.vec3d, device=dev),
                    wp.array(g.triangles.astype(np.int32), dtype=wp.vec3i, device=dev),
                    wp.array(np.ascontiguousarray(dm_inv), dtype=wp.mat22d, device=dev)],
            outputs=[bind, s_ref, s_tgt], device=dev,
        )
        return bind.numpy(), s_ref.numpy(), s_tgt.numpy()

    def _quadratic(self, bind: np.ndarray):
        """Eq. (5) as ½|G x_k − r_k|² + ½ε|x_k − p0_k|² per coordinate k: (G, r [2F, 2])."""
        g = self.source
        tris = g.triangles
        _, area = g.rest_frames
        c = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
        cb = np.einsum("ak,tkj->taj", c, bind) * np.sqrt(area)[:, None, None]  # [F, 3 corners, 2]
        n = len(tris)
        rows = (2 * np.arange(n)[:, None, None] + np.arange(2)[None, None, :]).repeat(3, axis=1)
        cols = np.broadcast_to(tris[:, :, None], (n, 3, 2))
        gop = sp.csr_matrix((cb.reshape(-1), (rows.reshape(-1), cols.reshape(-1))), shape=(2 * n, g.vertex_count))
        angle = np.array([p.grain_angle for p in g.panels])[g.triangle_panel]
        cos, sin = np.cos(angle), np.sin(angle)
        # P B = G_grain: row u of G is (cos, −sin), row v is (sin, cos)
        r = np.empty((2 * n, 2))
        sa = np.sqrt(area)
        r[0::2, 0], r[1::2, 0] = sa * cos, -sa * sin
        r[0::2, 1], r[1::2, 1] = sa * sin, sa * cos
        return gop, r

    def refit(self, target_positions) -> RefitResult:
        """Refit the source pattern to ``target_positions`` [m], shape [V, 3]."""
        cfg = self.config
        g = self.source
        timings = {}
        t_start = time.perf_counter()
        target = check_target_positions(g, target_positions, file=g.file)
        p0 = g.pattern

        t0 = time.perf_counter()
        bind, _, _ = self.bind_frames(target)
        timings["frames"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        gop, r = self._quadratic(bind)
        eps = cfg.epsilon
        kq = (gop.T @ gop + eps * sp.identity(g.vertex_count)).tocsc()
        b_e = gop.T @ r + eps * p0
        use_admm = cfg.edge_weight > 0 and cfg.admm_iterations > 0 and len(self.term_vertex) > 0
        if use_admm:
            dtw = (self.D.T @ sp.diags(self.row_weight)).tocsr()
            a_admm = (kq + dtw @ self.D).tocsc()
        timings["assemble"] = time.perf_counter() - t0

        def energy_e(x):
            res = gop @ x - r
            return 0.5 * float((res * res).sum()) + 0.5 * eps * float(((x - p0) ** 2).sum())

        t0 = time.perf_counter()
        lu_q = factorize(kq)
        lu_a = factorize(a_admm) if use_admm else None
        timings["factorize"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        x = lu_q.solve(b_e)
        x_quad = x.copy()
        timings["quadratic"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        objective, residual = [], []
        if use_admm:
            x, objective, residual = self._admm(x, lu_a, b_e, dtw, energy_e)
        else:
            objective = [energy_e(x)]
        x_admm = x.copy()
        timings["admm"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        x, evened = self._even_seams(x)
        timings["even_seams"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        if cfg.tidy_up:
            free, fixed, l_fp, lu = self._tidy
            if len(free):
                x = x.copy()
                x[free] = lu.solve(-(l_fp @ x[fixed]))
        timings["tidy_up"] = time.perf_counter() - t0

        t0 = time.perf_counter()
        quality = pattern_quality(g, target, x, self.segments)
        quality["seams_evened"] = evened
        timings["quality"] = time.perf_counter() - t0
        x.setflags(write=False)
        timings["total"] = time.perf_counter() - t_start
        return RefitResult(
            pattern=x, source=g, target_positions=target, pattern_quadratic=x_quad, pattern_admm=x_admm,
            objective=np.array(objective), primal_residual=np.array(residual), timings=timings, quality=quality,
        )

    def _admm(self, x, lu, b_e, dtw, energy_e):
        """Overby et al. 2017, scaled form: x ← argmin E + Σ w/2 |D x − z + u|²; z, u per group."""
        cfg = self.config
        dev = self.device
        t = len(self.term_vertex)
        kern = refit_kernels().edge_local_step_kernel
        as_i32 = lambda a: wp.array(np.ascontiguousarray(a, dtype=np.int32), dtype=wp.int32, device=dev)
        static = [as_i32(self.term_vertex), as_i32(self.term_prev), as_i32(self.term_next),
                  wp.array(self.rest0, dtype=wp.vec2d, device=dev), wp.array(self.rest1, dtype=wp.vec2d, device=dev),
                  wp.array(self.stiffness, dtype=wp.float64, device=dev), as_i32(self.group_start),
                  as_i32(self.group_terms), wp.float64(cfg.admm_rho)]
        groups = len(self.group_start) - 1
        z0, z1 = (wp.zeros(t, dtype=wp.vec2d, device=dev) for _ in range(2))
        u0, u1 = (wp.zeros(t, dtype=wp.vec2d, device=dev) for _ in range(2))
        scale = wp.zeros(groups, dtype=wp.float64, device=dev)
        energy = wp.zeros(groups, dtype=wp.float64, device=dev)
        x_wp = wp.array(x, dtype=wp.vec2d, device=dev)

        def local_step():
            wp.launch(kern, dim=groups, inputs=[x_wp, *static], outputs=[z0, z1, u0, u1, scale, energy], device=dev)

        # start: z = D x0 with u = 0 gives the first local step's projection of D x0
        local_step()
        objective = [energy_e(x) + float(energy.numpy().sum())]
        residual = []
        # objectives below this are round-off (an identity refit has E = 0) [m²]
        f_floor = 1e-12 * float(triangle_areas(self.source.pattern, self.source.triangles).sum())
        zu = np.empty((2 * t, 2))
        for _ in range(cfg.admm_iterations):
            z0n, z1n, u0n, u1n = z0.numpy(), z1.numpy(), u0.numpy().copy(), u1.numpy().copy()
            zu[0::2], zu[1::2] = z0n - u0n, z1n - u1n
            x = lu.solve(b_e + dtw @ zu)
            x_wp.assign(wp.array(x, dtype=wp.vec2d, device=dev))
            local_step()
            # primal residual |D x − z| after the z-update: the change of u
            du = np.concatenate([u0.numpy() - u0n, u1.numpy() - u1n])
            residual.append(float(np.sqrt((du * du).sum())))
            objective.append(energy_e(x) + float(energy.numpy().sum()))
            change = abs(objective[-2] - objective[-1]) / max(abs(objective[-1]), f_floor)
            if change < cfg.admm_tolerance and residual[-1] / np.sqrt(t) < cfg.admm_tolerance * self.mean_edge:
                break
        return x, objective, residual


def refit_kernels():
    """The kernel module, imported on first use (Warp compiles it then)."""
    from . import refit_kernels as k

    return k


def refit_pattern(source_garment: Garment, target_positions: np.ndarray,
                  config: RefitConfig = RefitConfig()) -> RefitResult:
    """Refit ``source_garment``'s 2D pattern to the garment's new 3D shape (paper §4.2).

    Args:
        source_garment: the garment as draped on the source body, with its pattern [m].
        target_positions: the same garment's vertices on the target body [m], shape [V, 3].
        config: options.

    Returns:
        A :class:`RefitResult`; ``result.pattern`` [V, 2] is the rest shape for the drape.

    Raises:
        MeshError: wrong shape. TopologyMismatchError: another vertex count. NonFiniteError:
        NaN/Inf positions. DegenerateTriangleError: a triangle collapsed on the target.
    """
    return PatternRefitter(source_garment, config).refit(target_positions)


__all__ = [
    "PatternRefitter",
    "RefitConfig",
    "RefitResult",
    "check_same_garment",
    "check_target_positions",
    "cotan_laplacian",
    "outline_segments",
    "pattern_quality",
    "refit_pattern",
]

