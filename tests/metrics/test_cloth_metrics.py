"""Strain, seam and skin-weight metrics on closed-form cases."""

import numpy as np
import pytest

from bolt.metrics import (
    garment_report,
    seam_gaps,
    seam_length_mismatch,
    skin_weight_problems,
    skin_weight_report,
    strain_summary,
    triangle_strain,
)
from bolt.model import SkinWeightError, check_skin_weights, limit_influences


def test_a_tube_rolled_from_its_pattern_is_unstretched(tube):
    st = triangle_strain(tube)
    # chords of the cylinder are slightly shorter than the arcs of the pattern
    assert np.allclose(st["weft"], 1.0, atol=1e-12)
    assert np.all(st["warp"] <= 1.0) and np.all(st["warp"] > 0.995)
    assert np.abs(st["shear"]).max() < 1e-12


def test_uniform_scale_gives_uniform_stretch(tube):
    st = triangle_strain(tube, tube.vertices * 1.1)
    assert np.allclose(st["stretch_max"] / st["stretch_min"], 1.0, atol=5e-3)
    assert np.allclose(st["weft"], 1.1)


def test_anisotropic_stretch_is_split_into_warp_and_weft(tube):
    x = tube.vertices.copy()
    x[:, 1] = 0.9 + (x[:, 1] - 0.9) * 1.3  # stretch along the tube axis (the pattern's v = weft)
    st = triangle_strain(tube, x)
    assert np.allclose(st["weft"], 1.3)
    assert np.all(st["warp"] < 1.0001)
    assert np.allclose(st["stretch_max"], 1.3)
    s = strain_summary(tube, x)
    assert s["weft_mean"] == pytest.approx(1.3)


def test_seam_gaps_are_zero_when_sewn_and_measure_an_opening(tube):
    assert seam_gaps(tube).max() < 1e-12
    x = tube.vertices.copy()
    x[tube.vertex_panel == 1, 0] += 0.004
    gaps = seam_gaps(tube, x)
    assert gaps == pytest.approx(np.full(len(gaps), 0.004))


def test_seam_length_mismatch_in_the_pattern(tube):
    assert seam_length_mismatch(tube).max() < 1e-12
    uv = tube.pattern.copy()
    uv[tube.vertex_panel == 1, 1] *= 1.05
    m = seam_length_mismatch(tube, uv)
    assert m == pytest.approx([0.05 / 1.05] * 2)


def test_garment_report_of_a_tube_around_nothing(tube):
    r = garment_report(tube)
    assert r["self_intersections"] == 0
    assert r["seam_gap_max_m"] < 1e-12
    assert r["strain"]["weft_mean"] == pytest.approx(1.0)


def test_skin_weight_validator_names_each_problem():
    j = np.array([[0, 1], [0, 1], [2, 2], [0, 9], [0, 1]])
    w = np.array([[0.5, 0.5], [0.7, 0.7], [0.5, 0.5], [0.5, 0.5], [1.5, -0.5]])
    problems = dict(skin_weight_problems(j, w, joint_count=3))
    assert 0 not in problems
    assert "sum to 1.4" in problems[1]
    assert "twice" in problems[2]
    assert "outside 0..2" in problems[3]
    assert "negative" in problems[4]
    with pytest.raises(SkinWeightError, match="vertex 1"):
        check_skin_weights(j, w, vertex_count=5, joint_count=3)
    r = skin_weight_report(j, w, 3)
    assert not r["valid"] and r["invalid_vertices"] == 4


def test_nan_weights_and_too_many_influences_are_rejected():
    with pytest.raises(SkinWeightError, match="not finite"):
        check_skin_weights([[0]], [[np.nan]], vertex_count=1, joint_count=1)
    with pytest.raises(SkinWeightError, match="9 influences"):
        check_skin_weights(np.zeros((1, 9), int), np.full((1, 9), 1 / 9), vertex_count=1, joint_count=1)


def test_limit_influences_keeps_the_largest_and_renormalizes():
    j = np.array([[4, 3, 2, 1, 0]])
    w = np.array([[0.1, 0.4, 0.05, 0.3, 0.15]])
    jj, ww = limit_influences(j, w, 2)
    assert jj.tolist() == [[3, 1]]
    assert ww == pytest.approx(np.array([[0.4, 0.3]]) / 0.7)
