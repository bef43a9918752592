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


def test_an_inside_out_body_is_refused_unless_flipping_is_asked_for():
    from bolt.model import OrientationError

    with pytest.raises(OrientationError, match="inside out") as err:
        body(f=TETRA_F[:, ::-1], file="in.obj")
    assert "flip_inverted=True" in err.value.fix and err.value.element.startswith("face 0")
    b = body(f=TETRA_F[:, ::-1], flip_inverted=True, provenance={"model": "test"})
    assert mesh.signed_volume(b.vertices, b.faces) == pytest.approx(1 / 6)
    assert b.provenance["model"] == "test" and b.provenance["repairs"][0]["faces"] == 4
    assert "repairs" not in body(flip_inverted=True).provenance  # nothing to repair, nothing recorded


def test_one_inside_out_closed_part_is_refused_and_an_open_part_is_not_judged():
    from bolt.model import OrientationError

    v = np.vstack([TETRA, TETRA + [0.9, 0, 0]])
    f = np.vstack([TETRA_F, TETRA_F[:, ::-1] + 4])
    with pytest.raises(OrientationError, match="1 closed part\\(s\\) of the mesh \\(4 of 8 faces\\)") as err:
        body(v, f)
    assert err.value.element.startswith("face 4")
    fixed = body(v, f, flip_inverted=True)
    assert np.array_equal(fixed.faces[:4], TETRA_F) and fixed.provenance["repairs"][0]["faces"] == 4
    body(f=TETRA_F[1:, ::-1])  # open: no volume to judge its winding by


def test_a_face_wound_against_its_neighbours_is_named():
    from bolt.model import OrientationError

    f = TETRA_F.copy()
    f[2] = f[2, ::-1]
    with pytest.raises(OrientationError, match="1 of 4 faces turn the other way") as err:
        body(f=f)
    assert err.value.element == "face 2 [2, 3, 0]"
    same = mesh.same_direction_edges(f, *mesh.edge_topology(f))
    assert same.sum() == 3


def test_units_hints_follow_the_measured_height():
    for scale, hint in ((1000.0, "scale it by 0.001"), (1 / 0.0254, "inches: scale it by 0.0254")):
        with pytest.raises(UnitsError, match=hint):
            body(TETRA * 1.7 * scale)
