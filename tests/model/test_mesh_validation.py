"""Every mesh validator fed its bad input."""

import numpy as np
import pytest

from bolt.model import (
    Body,
    BoltInputError,
    DegenerateTriangleError,
    DuplicateFaceError,
    EmptyMeshError,
    IndexRangeError,
    NonFiniteError,
    NonManifoldError,
    UnitsError,
    mesh,
)

TETRA = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
TETRA_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def body(v=TETRA, f=TETRA_F, **kw):
    return Body(vertices=v, faces=f, **kw)


def test_a_valid_closed_tetrahedron_is_accepted():
    b = body()
    assert b.is_closed
    assert b.volume == pytest.approx(1 / 6)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_vertex_is_rejected_and_named(bad):
    v = TETRA.copy()
    v[2, 1] = bad
    with pytest.raises(NonFiniteError, match="vertex 2") as err:
        body(v, file="/data/body.obj")
    assert "/data/body.obj" in str(err.value)
    assert "Fix:" in str(err.value)


def test_degenerate_triangle_with_repeated_vertex_is_rejected():
    f = TETRA_F.copy()
    f[1] = (0, 0, 3)
    with pytest.raises(DegenerateTriangleError, match="face 1"):
        body(f=f)


def test_zero_area_triangle_is_rejected():
    v = np.vstack([TETRA, [[2, 0, 0]]])
    f = np.vstack([TETRA_F, [[0, 1, 4]]])  # collinear
    with pytest.raises(DegenerateTriangleError, match="zero 3D area"):
        body(v, f)


def test_duplicate_face_is_rejected_even_when_rotated_or_flipped():
    f = np.vstack([TETRA_F, [[2, 1, 0]]])
    with pytest.raises(DuplicateFaceError, match="faces \\[0, 4\\]"):
        body(f=f)


@pytest.mark.parametrize("index", [4, 99, -1])
def test_out_of_range_or_negative_index_is_rejected(index):
    f = TETRA_F.copy()
    f[3, 2] = index
    with pytest.raises(IndexRangeError, match="face 3"):
        body(f=f)


def test_non_manifold_edge_is_rejected():
    v = np.vstack([TETRA, [[1, 1, 1], [-1, -1, 0.5]]])
    f = np.vstack([TETRA_F, [[0, 1, 4]], [[1, 0, 5]]])  # edge (0,1) now in 4 faces
    with pytest.raises(NonManifoldError, match="edge \\[0, 1\\]"):
        body(v, f)


def test_empty_mesh_is_rejected():
    with pytest.raises(EmptyMeshError):
        body(np.zeros((0, 3)), np.zeros((0, 3), dtype=int))
    with pytest.raises(EmptyMeshError):
        body(TETRA, np.zeros((0, 3), dtype=int))


def test_body_in_centimetres_is_rejected_with_the_scale_to_apply():
    with pytest.raises(UnitsError, match="scale it by 0.01"):
        body(TETRA * 170.0)


def test_tiny_body_is_rejected_as_wrong_units():
    with pytest.raises(UnitsError):
        body(TETRA * 0.01)


def test_errors_are_value_errors_with_fields():
    with pytest.raises(BoltInputError) as err:
        body(TETRA * 170.0, file="x.obj")
    assert isinstance(err.value, ValueError)
    assert err.value.file == "x.obj" and err.value.fix


def test_edge_topology_and_boundary_loops_of_an_open_square():
    v = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    edges, edge_faces, face_edges = mesh.edge_topology(f)
    assert len(edges) == 5
    interior = (edge_faces[:, 1] >= 0).sum()
    assert interior == 1 and sorted(edge_faces[edge_faces[:, 1] >= 0][0]) == [0, 1]
    loops = mesh.boundary_loops(edges, edge_faces, f)
    assert len(loops) == 1 and list(loops[0]) == [0, 1, 2, 3]
    assert np.allclose(mesh.triangle_areas(v, f), 0.5)


def test_connected_groups_labels_by_smallest_member():
    labels = mesh.connected_groups(np.array([[3, 1], [1, 5], [7, 8]]), 10)
    assert labels.tolist() == [0, 1, 2, 1, 4, 1, 6, 7, 7, 9]
