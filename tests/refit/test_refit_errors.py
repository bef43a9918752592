"""Bad input to the refit gets a typed error that names the element and the fix."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.conftest import tube_garment

from bolt.model import (
    BoltInputError,
    DegenerateTriangleError,
    MeshError,
    NonFiniteError,
    PatternError,
    TopologyMismatchError,
)
from bolt.transfer import RefitConfig, refit_pattern
from bolt.transfer.refit import check_same_garment


@pytest.fixture
def tube():
    return tube_garment()


@pytest.mark.parametrize("shape", [(10,), (234, 2), (234, 3, 1)])
def test_target_positions_of_the_wrong_shape_are_rejected(tube, shape):
    with pytest.raises(MeshError, match="expected") as err:
        refit_pattern(tube, np.zeros(shape))
    assert err.value.fix


def test_target_with_another_vertex_count_is_a_topology_mismatch(tube):
    with pytest.raises(TopologyMismatchError, match="target positions for a garment of"):
        refit_pattern(tube, tube.vertices[:-3])


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_target_positions_are_rejected(tube, bad):
    x = tube.vertices.copy()
    x[17, 1] = bad
    with pytest.raises(NonFiniteError) as err:
        refit_pattern(tube, x)
    assert err.value.element == "vertex 17"


def test_target_with_a_collapsed_triangle_is_rejected(tube):
    x = tube.vertices.copy()
    a, b, c = tube.triangles[5]
    x[c] = 0.5 * (x[a] + x[b])  # the triangle becomes a segment
    with pytest.raises(DegenerateTriangleError, match="zero area on the target") as err:
        refit_pattern(tube, x)
    assert "face" in err.value.element


def test_transferred_garment_of_another_mesh_is_rejected(tube):
    other = tube_garment(nu=11)
    with pytest.raises(TopologyMismatchError, match="in another shape"):
        check_same_garment(tube, other)
    check_same_garment(tube, tube.with_vertices(1.1 * tube.vertices))  # same mesh: fine


@pytest.mark.parametrize("field,value", [("epsilon", 0.0), ("epsilon", float("nan")), ("edge_weight", -1.0),
                                         ("admm_rho", 0.0), ("admm_iterations", -1), ("admm_iterations", 2.5),
                                         ("admm_tolerance", -1e-3), ("seam_weight", 0.0)])
def test_bad_config_values_are_rejected(field, value):
    with pytest.raises(BoltInputError, match=field):
        dataclasses.replace(RefitConfig(), **{field: value})


def test_bad_source_pattern_for_export_is_rejected(tube):
    from bolt.io.pattern_export import pattern_svg

    with pytest.raises(PatternError, match="source pattern"):
        pattern_svg(tube, tube.pattern[:-1])
