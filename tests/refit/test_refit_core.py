"""Sewing-pattern refit (§4.2): closed-form cases and the geometric facts the issue asks for."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from tests.conftest import box_corner_garment, grid_panel, tube_garment
from tests.refit.refit_garments import arched_tube_garment, bulge, pocket_garment

from bolt.model import FABRICS, BoltInputError, Garment, Panel
from bolt.transfer import RefitConfig, refit_pattern
from bolt.transfer.refit import PatternRefitter, cotan_laplacian, signed_areas

QUADRATIC_ONLY = RefitConfig(edge_weight=0.0, tidy_up=False)


def centred(garment: Garment, pattern: np.ndarray) -> np.ndarray:
    """Pattern minus each panel's centroid."""
    out = pattern.copy()
    for p in range(len(garment.panels)):
        m = garment.vertex_panel == p
        out[m] -= pattern[m].mean(0)
    return out


def flat_panel(grain_angle=0.0) -> Garment:
    uv, tris, _ = grid_panel(0.3, 0.2, 7, 5)
    xyz = np.stack([uv[:, 0], 1.0 + uv[:, 1], np.zeros(len(uv))], 1)
    return Garment(name="flat", vertices=xyz, pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                   panels=(Panel("p", "body", FABRICS["denim"], grain_angle),))


GARMENTS = {
    "tube": tube_garment,
    "arched": arched_tube_garment,
    "corner": box_corner_garment,
    "grain": lambda: flat_panel(0.4),
}


@pytest.mark.parametrize("name", sorted(GARMENTS))
def test_identity_refit_returns_the_source_pattern(name):
    g = GARMENTS[name]()
    r = refit_pattern(g, g.vertices)
    assert np.abs(r.pattern - g.pattern).max() < 1e-6
    assert np.isfinite(r.objective).all()


@pytest.mark.parametrize("name", ["tube", "arched", "grain"])
@pytest.mark.parametrize("s", [0.9, 1.15])
def test_uniform_scale_scales_the_pattern(name, s):
    g = GARMENTS[name]()
    r = refit_pattern(g, s * g.vertices)
    want = s * centred(g, g.pattern)
    err = np.abs(centred(g, r.pattern) - want).max()
    assert err < 0.005 * np.abs(want).max()
    assert r.quality["area_ratio"] == pytest.approx(s * s, rel=0.005)


def test_strain_swap_keeps_the_source_fit_under_a_scale():
    """A tight source (3D stretched 8 % along the height against its pattern) scaled by s: the
    refit pattern is s × the source pattern, so the target keeps the 8 % stretch (S_ref)."""
    g = tube_garment()
    tight = g.with_vertices(g.vertices * np.array([1.0, 1.08, 1.0]))
    r = refit_pattern(tight, 1.1 * tight.vertices)
    assert np.abs(centred(g, r.pattern) - 1.1 * centred(g, g.pattern)).max() < 1e-6
    assert r.quality["strain_error_max"] < 1e-6


def test_affine_stretch_of_a_flat_panel_is_reproduced_by_the_quadratic_refit():
    """Eq. (5) alone is exact for an affine map of a flat, unstrained panel (any grain angle)."""
    g = flat_panel(0.4)
    a = np.array([[1.2, 0.1], [0.0, 0.9]])
    target = g.vertices.copy()
    target[:, :2] = (g.vertices[:, :2] - [0, 1]) @ a.T + [0, 1]
    r = refit_pattern(g, target, QUADRATIC_ONLY)
    # the layout may rotate: compare the 2D metric (Gram matrix of edges) with the target's
    rel = centred(g, r.pattern)
    want = centred(g, g.pattern) @ a.T
    assert np.abs(rel @ rel.T - want @ want.T).max() < 1e-8


def test_frames_kernel_matches_polar_decomposition():
    """B of one triangle against scipy's polar decomposition: E_tgt B = R_tgt S_ref."""
    rng = np.random.default_rng(3)
    g = flat_panel()
    src = g.vertices + 0.01 * rng.standard_normal(g.vertices.shape)
    tgt = src @ scipy.linalg.expm(np.array([[0, 0.3, 0.1], [-0.3, 0, 0.2], [-0.1, -0.2, 0]])) * 1.2
    tgt[:, 0] *= 1.1
    source = g.with_vertices(src)
    bind, s_ref, _ = PatternRefitter(source).bind_frames(tgt)
    dm_inv, _ = source.rest_frames
    for t in (0, 7, 31):
        tri = g.triangles[t]
        es = np.stack([src[tri[1]] - src[tri[0]], src[tri[2]] - src[tri[0]]], 1)
        et = np.stack([tgt[tri[1]] - tgt[tri[0]], tgt[tri[2]] - tgt[tri[0]]], 1)
        _r_ref, sr = scipy.linalg.polar(es @ dm_inv[t], side="right")
        r_tgt, _ = scipy.linalg.polar(et @ dm_inv[t], side="right")
        assert np.allclose(s_ref[t], sr, atol=1e-12)
        assert np.allclose(et @ bind[t], r_tgt @ sr, atol=1e-12)  # F' lies in the triangle's plane


def test_cotan_laplacian_has_linear_precision():
    uv, tris, idx = grid_panel(0.3, 0.2, 6, 5)
    uv = uv + 0.004 * np.sin(7 * uv[:, ::-1])  # irregular but valid
    lap = cotan_laplacian(uv, tris)
    interior = [idx(i, j) for i in range(1, 5) for j in range(1, 4)]
    assert np.abs((lap @ uv)[interior]).max() < 1e-12
    assert np.abs(lap @ np.ones(len(uv))).max() < 1e-12


@pytest.fixture(scope="module", params=["tube", "arched", "corner"])
def deformed(request):
    g = GARMENTS[request.param]()
    if request.param == "corner":
        x = g.vertices
        target = x + 0.04 * np.stack([np.sin(4 * x[:, 1]), x[:, 0] * x[:, 2] * 10, np.cos(3 * x[:, 0]) - 1], 1)
    else:
        target = bulge(g.vertices)
    return g, target, refit_pattern(g, target), refit_pattern(g, target, QUADRATIC_ONLY)


def test_seam_sides_have_equal_length_after_refit(deformed):
    _g, _, r, _ = deformed
    assert r.quality["seam_mismatch_max"] < 0.01
    assert np.array_equal(r.garment.pattern, r.pattern)


def test_straight_edges_stay_straight_and_curves_keep_their_shape(deformed):
    g, _, r, quad = deformed
    assert r.quality["straight_deviation_max"] <= 1e-3
    assert r.quality["straight_deviation_max"] < 0.25 * quad.quality["straight_deviation_max"]
    # every outline vertex keeps its turning angle (direction and curvature of the outline)
    assert r.quality["turn_change_max"] < np.radians(0.5)
    assert r.quality["turn_change_max"] < 0.1 * quad.quality["turn_change_max"]
    if g.name == "arched-tube":
        # the neckline arc (~0.5 m) also keeps its overall shape up to a similarity within 1 %
        # of its length (the target grows more at the front), closer than the quadratic layout
        assert 0 < r.quality["curved_deviation_max"] < 0.005
        assert r.quality["curved_deviation_max"] < quad.quality["curved_deviation_max"]


def test_refit_has_no_inverted_triangles_and_is_finite(deformed):
    g, _, r, _ = deformed
    assert r.quality["inverted_triangles"] == 0
    assert (np.sign(signed_areas(r.pattern, g.triangles)) == np.sign(signed_areas(g.pattern, g.triangles))).all()
    for a in (r.pattern, r.pattern_admm, r.pattern_quadratic, r.objective, r.primal_residual):
        assert np.isfinite(a).all()
    assert all(np.isfinite(v) for v in r.quality.values())


def test_admm_objective_decreases(deformed):
    _, _, r, _ = deformed
    obj = r.objective
    assert r.iterations >= 2
    assert obj[-1] < 0.9 * obj[0]
    assert (np.diff(obj) <= 1e-9 * obj[0]).all()


@pytest.mark.parametrize("name", ["tube", "arched"])
def test_refit_grows_the_pattern_where_the_3d_garment_grew(name):
    g = GARMENTS[name]()
    r = refit_pattern(g, bulge(g.vertices))
    # bulge: +15 % girth at mid-height, more at the front, +10 % height ⇒ the area grows
    assert 1.1 < r.quality["area_ratio"] < 1.4
    front, back = (np.abs(signed_areas(r.pattern, g.triangles[g.triangle_panel == p])).sum() for p in (0, 1))
    assert front > 1.05 * back


def test_tying_scales_across_seams_equalizes_seam_lengths():
    g = arched_tube_garment()
    target = bulge(g.vertices)
    soft = RefitConfig(seam_tolerance=0.0)  # the tie alone, without the evening after it
    tied = refit_pattern(g, target, soft)
    untied = refit_pattern(g, target, dataclasses.replace(soft, tie_seam_scales=False))
    assert tied.quality["seam_mismatch_max"] < untied.quality["seam_mismatch_max"]


def test_seams_the_soft_tie_leaves_apart_are_evened_and_edges_stay_straight():
    """Without the tie the refit leaves the tube's side seams 2 % apart (the garment validator
    allows 1 %); evening scales both sides to their mean length and blends the outline edges
    that meet them, so that straight edges stay straight and the strain does not change."""
    g = arched_tube_garment()
    target = bulge(g.vertices)
    untied = dataclasses.replace(RefitConfig(), tie_seam_scales=False, seam_tolerance=0.0)
    apart = refit_pattern(g, target, untied)
    assert apart.quality["seam_mismatch_max"] > 0.01
    r = refit_pattern(g, target, dataclasses.replace(untied, seam_tolerance=0.005))
    assert r.quality["seams_evened"] >= 1
    assert r.quality["seam_mismatch_max"] <= 0.005
    assert r.quality["straight_deviation_max"] <= max(1.2 * apart.quality["straight_deviation_max"], 2e-4)
    assert r.quality["strain_error_max"] == pytest.approx(apart.quality["strain_error_max"], rel=0.02)
    assert r.quality["inverted_triangles"] == 0
    assert r.garment.seams  # building it validates every seam against the 1 % tolerance
    with pytest.raises(BoltInputError, match="seam_tolerance"):
        RefitConfig(seam_tolerance=-0.1)


def test_refitter_reuses_its_precomputation_for_several_targets():
    g = tube_garment()
    solver = PatternRefitter(g)
    a = solver.refit(1.1 * g.vertices)
    b = solver.refit(bulge(g.vertices))
    c = refit_pattern(g, bulge(g.vertices))
    assert a.quality["area_ratio"] == pytest.approx(1.21, rel=1e-6)
    assert np.array_equal(b.pattern, c.pattern)  # deterministic
    assert set(b.timings) >= {"frames", "assemble", "factorize", "quadratic", "admm", "tidy_up", "total"}


def test_pocket_sewn_inside_a_panel_keeps_its_seam_length():
    """Side b of the pocket seam runs through the front's interior: its chain gets edge terms
    tied to the pocket outline, and the tidy-up keeps it pinned."""
    g = pocket_garment()
    r = refit_pattern(g, bulge(g.vertices, y0=0.9, height=0.4))
    assert r.quality["seam_mismatch_max"] < 0.01
    assert r.quality["inverted_triangles"] == 0
    assert r.garment.seams[0].name == "pocket"  # validates: seam sides within tolerance
    ident = refit_pattern(g, g.vertices)
    assert np.abs(ident.pattern - g.pattern).max() < 1e-6


def test_gathered_seam_keeps_its_gathering_ratio():
    """Side a is 1.2 × side b in the pattern (gathering 1.2), gathered onto it in 3D (panel a
    compressed along the seam, sewn vertices coincide); tied scales keep the ratio."""
    from bolt.model import Seam

    ua, ta, ia = grid_panel(0.2, 0.3, 5, 7)
    ub, tb, ib = grid_panel(0.2, 0.25, 5, 7)
    ub = ub + [0.25, 0.0]
    pattern = np.concatenate([ua, ub])
    n = len(ua)
    xyz = np.column_stack([pattern[:, 0], 1.0 + pattern[:, 1], np.zeros(len(pattern))])
    xyz[:n, 1] = 1.0 + ua[:, 1] / 1.2
    xyz[n:, 0] -= 0.05
    seam = Seam(np.array([ia(4, j) for j in range(7)]), np.array([ib(0, j) for j in range(7)]) + n,
                gathering=1.2, name="gathered")
    g = Garment(name="gather", vertices=xyz, pattern=pattern, triangles=np.concatenate([ta, tb + n]),
                triangle_panel=np.repeat([0, 1], [len(ta), len(tb)]),
                panels=(Panel("a", "body", FABRICS["polyester"]), Panel("b", "body", FABRICS["polyester"])),
                seams=(seam,))
    x = g.vertices
    target = np.column_stack([x[:, 0] + 0.4 * x[:, 0] ** 2, 1.0 + (x[:, 1] - 1.0) * (1 + 0.5 * x[:, 0]),
                              0.05 * np.sin(6 * x[:, 0])])
    r = refit_pattern(g, target, RefitConfig(seam_tolerance=0.0))  # the tie alone, not evened after
    quad = refit_pattern(g, target, dataclasses.replace(QUADRATIC_ONLY, seam_tolerance=0.0))
    assert r.quality["seam_mismatch_max"] < 0.01
    assert r.quality["seam_mismatch_max"] < quad.quality["seam_mismatch_max"]
    assert r.garment.seams[0].gathering == 1.2  # the refit garment validates with its gathering
