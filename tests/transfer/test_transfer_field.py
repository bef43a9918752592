"""The displacement-field transfer (§4.1): closed-form cases, the obese transfer, the outer loop, bad input.

Coarse 4 cm cells keep the suite fast; the geometric facts checked do not depend on the cell size.
"""

from __future__ import annotations

import dataclasses
from itertools import pairwise

import numpy as np
import pytest
import warp as wp

from bolt.metrics import body_penetration
from bolt.model import Body
from bolt.model.errors import BoltInputError, TopologyMismatchError
from bolt.transfer import TransferConfig, transfer_garment
from bolt.transfer.field import GarmentOutsideBandError, _prolongation, naive_transfer

COARSE = TransferConfig(cell_size=0.04)
EXACT = TransferConfig(cell_size=0.04, cg_tol=1e-9)  # closed-form cases: solve the linear systems to round-off


def _signed_distance(body: Body, points: np.ndarray) -> np.ndarray:
    """Distance of points to the body surface [m], negative inside."""
    import igl

    d = igl.signed_distance(np.asarray(points, np.float64), np.asarray(body.vertices, np.float64),
                                  np.asarray(body.faces, np.int64))[0]
    return d


def _armpit_vertices(body: Body, garment) -> np.ndarray:
    """Garment vertices within 5 cm of the body's armpits (below the shoulder joints, on the torso side)."""
    sel = []
    for side in ("L", "R"):
        s = body.landmarks[f"shoulder.{side}"]
        centre = np.array([0.92 * s[0], s[1] - 0.085, s[2]])
        sel.append(np.flatnonzero(np.linalg.norm(garment.vertices - centre, axis=1) < 0.05))
    return np.concatenate(sel)


@pytest.fixture(scope="session")
def obese_result(female_body, obese_body, female_shell):
    return transfer_garment(female_body, obese_body, female_shell, TransferConfig(cell_size=0.04, outer_tol=5e-3))


@pytest.fixture(scope="session")
def obese_result_without_compression(female_body, obese_body, female_shell):
    return transfer_garment(female_body, obese_body, female_shell,
                            TransferConfig(cell_size=0.04, compression=False, outer_iterations=1))


def test_identity_transfer_moves_nothing(female_body, female_shell):
    result = transfer_garment(female_body, female_body, female_shell, COARSE)
    assert np.abs(result.vertices[0] - female_shell.vertices).max() < 1e-6
    assert result.converged and result.solves[0].cell_count > 0


def test_rigid_translation_is_reproduced(female_body, female_shell):
    t = np.array([0.03, -0.02, 0.05])
    result = transfer_garment(female_body, female_body.with_vertices(female_body.vertices + t), female_shell, EXACT)
    assert np.abs(result.vertices[0] - (female_shell.vertices + t)).max() < 1e-5
    assert np.abs(result.body_vertices - (female_body.vertices + t)).max() < 1e-5
    assert result.garments[0].vertices.shape == female_shell.vertices.shape


def test_uniform_scaling_scales_the_garment(female_body, female_shell):
    centre = female_body.landmarks["chest"]
    s = 1.04
    target = female_body.with_vertices(centre + s * (female_body.vertices - centre))
    expected = centre + s * (female_shell.vertices - centre)
    result = transfer_garment(female_body, target, female_shell, COARSE)
    error = np.linalg.norm(result.vertices[0] - expected, axis=1)
    moved = np.linalg.norm(expected - female_shell.vertices, axis=1)
    assert error.mean() < 1.5e-3 and error.max() < 3e-3
    assert error.mean() < 0.1 * moved.mean()


def test_several_garments_move_with_one_field(female_body, female_shell):
    t = np.array([0.0, 0.01, 0.0])
    other = female_shell.with_vertices(female_shell.vertices + 0.01 * _normals_like(female_shell))
    result = transfer_garment(female_body, female_body.with_vertices(female_body.vertices + t),
                              [female_shell, other], EXACT)
    assert len(result.garments) == 2
    for before, after in zip((female_shell, other), result.vertices):
        assert np.abs(after - before.vertices - t).max() < 1e-5


def _normals_like(garment) -> np.ndarray:
    v, f = garment.vertices, garment.triangles
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for c in range(3):
        np.add.at(n, f[:, c], fn)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def test_obese_transfer_leaves_no_vertex_inside_the_target(obese_body, female_shell, obese_result,
                                                           obese_result_without_compression, female_body):
    inside = body_penetration(obese_body.vertices, obese_body.faces, obese_result.vertices[0]).count
    naive = body_penetration(obese_body.vertices, obese_body.faces,
                             naive_transfer(female_body, obese_body, female_shell)).count
    without = body_penetration(obese_body.vertices, obese_body.faces,
                               obese_result_without_compression.vertices[0]).count
    assert inside == 0, (inside, without, naive)
    assert naive > 0  # the case is not trivial: keeping offsets pushes vertices into the body


def test_compression_term_pushes_the_armpits_out(female_body, obese_body, female_shell, obese_result,
                                                 obese_result_without_compression):
    idx = _armpit_vertices(female_body, female_shell)
    assert len(idx) > 10
    with_term = _signed_distance(obese_body, obese_result.vertices[0][idx])
    without = _signed_distance(obese_body, obese_result_without_compression.vertices[0][idx])
    assert with_term.min() > 0.0
    assert with_term.mean() > without.mean() + 1e-3, (with_term.mean(), without.mean())
    assert obese_result.solves[0].compressed_cells > 0


def test_outer_loop_converges(obese_result):
    solves = obese_result.solves
    assert obese_result.converged
    assert len(solves) >= 2  # the first solve alone does not reach 5 mm at 4 cm cells
    gaps = [s.discrepancy for s in solves]
    assert all(b < a for a, b in pairwise(gaps))
    assert gaps[-1] <= 5e-3
    for s in solves:  # the damped fixed-point iterations never increase the energy
        assert all(b <= a + 1e-12 * abs(a) for a, b in pairwise(s.energies))
    assert obese_result.summary()["outer_iterations"] == len(solves)


def test_prolongation_interpolates_linear_fields():
    rng = np.random.default_rng(1)
    coords = np.unique(rng.integers(-6, 6, size=(300, 3)), axis=0)
    p, coarse = _prolongation(coords, wp.get_device("cpu"))
    f = lambda c: (c * np.array([0.3, -1.0, 2.0])).sum(1) + 0.5
    fine = wp.zeros(len(coords), dtype=wp.vec3d)
    import warp.sparse as wps

    wps.bsr_mv(p, wp.array(np.repeat(f(2.0 * coarse)[:, None], 3, 1), dtype=wp.vec3d), fine)
    assert np.allclose(fine.numpy()[:, 0], f(coords.astype(float)))


def test_topology_mismatch_is_rejected(female_body, female_shell):
    box = np.array([[x, y, z] for x in (-0.2, 0.2) for y in (0.0, 1.7) for z in (-0.1, 0.1)])
    faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                      [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    with pytest.raises(TopologyMismatchError, match="different topology"):
        transfer_garment(female_body, Body(vertices=box, faces=faces, name="box"), female_shell, COARSE)


def test_garment_outside_the_band_is_rejected(female_body, female_shell):
    far = female_shell.with_vertices(female_shell.vertices + np.array([0.0, 0.0, 0.6]))
    with pytest.raises(GarmentOutsideBandError, match="vertex") as err:
        transfer_garment(female_body, female_body, far, COARSE)
    assert "band_max" in str(err.value) and err.value.element.startswith("garment 'shell' vertex")


def test_non_garment_input_is_rejected(female_body):
    with pytest.raises(BoltInputError, match="Garment"):
        transfer_garment(female_body, female_body, [], COARSE)


@pytest.mark.parametrize("change", [{"cell_size": 0.0}, {"compliance": -1.0}, {"outer_iterations": 0},
                                    {"preconditioner": "ilu"}, {"outer_quantile": 1.5}, {"band_max": 0.05}])
def test_bad_config_is_rejected(change):
    with pytest.raises(BoltInputError, match="TransferConfig|band_max|must"):
        TransferConfig(**change)


def test_multigrid_and_jacobi_preconditioners_give_the_same_field(female_body, obese_body, female_shell):
    # eq. (1), the linear pressure formulation: one linear solve, to round-off with either preconditioner
    config = TransferConfig(cell_size=0.04, unilateral=False, outer_iterations=1, cg_tol=1e-9, cg_max_iterations=3000)
    jacobi = transfer_garment(female_body, obese_body, female_shell, config)
    multigrid = transfer_garment(female_body, obese_body, female_shell,
                                 dataclasses.replace(config, preconditioner="multigrid"))
    assert np.abs(jacobi.vertices[0] - multigrid.vertices[0]).max() < 1e-5
    assert multigrid.solves[0].cg_iterations[0] < jacobi.solves[0].cg_iterations[0]


def test_garment_inside_the_source_body_is_carried_along(female_body, make_shell):
    sunk = make_shell(female_body, offset=-0.006, name="sunk")  # every vertex 6 mm under the skin
    assert body_penetration(female_body.vertices, female_body.faces, sunk.vertices).percent > 90
    t = np.array([0.02, 0.0, -0.03])
    result = transfer_garment(female_body, female_body.with_vertices(female_body.vertices + t), sunk, EXACT)
    assert result.solves[0].band_inside > 0.006
    assert np.abs(result.vertices[0] - (sunk.vertices + t)).max() < 1e-5
