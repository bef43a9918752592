"""The refit on a garment fitted around an Anny body, moved to another body (session bodies)."""

from __future__ import annotations

import numpy as np
from tests.refit.refit_garments import body_tube

from bolt.transfer import refit_pattern


def test_torso_tube_refit_from_average_to_obese_body(female_body, obese_body):
    g, target = body_tube(female_body, obese_body, 1200)
    r = refit_pattern(g, target)
    q = r.quality
    assert q["seam_mismatch_max"] < 0.01
    assert q["inverted_triangles"] == 0
    assert np.isfinite(r.pattern).all()
    assert r.objective[-1] < 0.1 * r.objective[0]
    assert (np.diff(r.objective) <= 1e-9 * r.objective[0]).all()
    # the obese body is larger everywhere the tube is: every panel grows, the straight top and
    # bottom edges stay straight within a few mm on this crumpled target
    assert q["area_ratio"] > 1.2
    assert q["straight_deviation_max"] < 3e-3
    assert r.garment.vertex_count == g.vertex_count  # builds and validates: seams within tolerance
