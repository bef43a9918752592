"""Bad inputs the corpus found accepted or refused too slowly, each fed to its validator: a typed
error naming the file, the element and the fix, and exit code 3 through ``bolt info``.

Cases: inside-out and inconsistently wound bodies (with the explicit ``flip_inverted`` repair),
folded sewing patterns, units (centimetres, millimetres, inches; a body lying along Z), a large
OBJ of vertices only, files too large to be a body or a garment, and ``bolt body``'s summary of
the skin influences it wrote.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from tests.test_bad_input_corpus import TETRA, TETRA_F, _obj, garment_json

from bolt.cli import EXIT_INPUT, _summary, main
from bolt.io import load_asset, read_garment
from bolt.model import (
    EmptyMeshError,
    FileFormatError,
    FoldedPatternError,
    OrientationError,
    PatternError,
    UnitsError,
    tol,
)

# a closed, outward-wound double pyramid standing 1.7 m tall on y = 0 (8 faces)
OCTA = "v 0 0 0\nv 0 1.7 0\nv 0.3 0.85 0\nv 0 0.85 0.3\nv -0.3 0.85 0\nv 0 0.85 -0.3\n"
OCTA_FACES = [(2, 4, 3), (2, 5, 4), (2, 6, 5), (2, 3, 6), (1, 3, 4), (1, 4, 5), (1, 5, 6), (1, 6, 3)]


def _faces(faces) -> str:
    return "".join(f"f {a} {b} {c}\n" for a, b, c in faces)


def _flipped(faces_text: str) -> str:
    out = []
    for line in faces_text.splitlines():
        _, a, b, c = line.split()
        out.append(f"f {a} {c} {b}\n")
    return "".join(out)


def assert_refused(path, error, *parts):
    """The typed error naming the file, its parts and a fix; exit code 3 and one line from ``bolt info``."""
    with pytest.raises(error) as err:
        load_asset(path)
    text = str(err.value)
    assert str(path) in text and "Fix:" in text, text
    for part in parts:
        assert part in text, text
    result = CliRunner().invoke(main, ["info", str(path)])
    assert result.exit_code == EXIT_INPUT, result.output
    assert parts[0] in result.output and result.output.count("\n") == 1, result.output
    return err.value


# -- 1. winding ---------------------------------------------------------------------------------


def test_the_test_bodies_are_outward():
    from bolt.model import Body

    for text, faces in ((TETRA, TETRA_F), (OCTA, _faces(OCTA_FACES))):
        v = np.array([[float(x) for x in line.split()[1:]] for line in text.splitlines()])
        f = np.array([[int(x) - 1 for x in line.split()[1:]] for line in faces.splitlines()])
        assert Body(vertices=v, faces=f).is_closed


def test_an_inside_out_body_is_refused(tmp_path):
    path = _obj(tmp_path, TETRA + _flipped(TETRA_F))
    err = assert_refused(path, OrientationError, "inside out", "negative signed volume", "face 0", "flip_inverted=True")
    assert "flip the faces" in err.fix


def test_an_inside_out_body_is_flipped_only_when_asked_and_the_repair_is_recorded(tmp_path):
    path = _obj(tmp_path, OCTA + _flipped(_faces(OCTA_FACES)), name="inverted.obj")
    body = load_asset(path, flip_inverted=True)
    good = load_asset(_obj(tmp_path, OCTA + _faces(OCTA_FACES), name="good.obj"))
    assert np.array_equal(np.sort(body.faces, axis=1), np.sort(good.faces, axis=1))
    from bolt.model import mesh

    assert mesh.signed_volume(body.vertices, body.faces) > 0
    (repair,) = body.provenance["repairs"]
    assert repair["repair"] == "flip_inverted" and repair["faces"] == 8 and repair["signed_volume_before"] < 0
    assert "inside out" in _summary(body) and "repaired on loading" in _summary(body)
    assert "repairs" not in good.provenance
    # the repaired body stays repaired (and unflagged) when it moves
    moved = body.with_vertices(body.vertices * 1.01)
    assert np.array_equal(moved.faces, body.faces) and len(moved.provenance["repairs"]) == 1


def test_an_inside_out_rigged_glb_is_refused_and_flipped_on_request(tmp_path, obese_body):
    from bolt.io import SkinnedMesh, write_glb

    b = obese_body
    path = tmp_path / "inverted.glb"
    write_glb(path, b.skeleton, [SkinnedMesh(b.name, b.vertices, b.faces[:, ::-1], b.skin_joints, b.skin_weights)])
    assert_refused(path, OrientationError, "inside out", "flip_inverted=True")
    body = load_asset(path, flip_inverted=True)
    assert body.is_rigged and body.provenance["repairs"][0]["faces"] == len(b.faces)
    assert np.array_equal(np.sort(body.faces, axis=1), np.sort(b.faces, axis=1))


def test_a_body_with_one_face_wound_against_its_neighbours_is_refused_naming_it(tmp_path):
    faces = list(OCTA_FACES)
    a, b, c = faces[5]
    faces[5] = (a, c, b)
    path = _obj(tmp_path, OCTA + _faces(faces))
    assert_refused(path, OrientationError, "wound against its neighbours", "face 5", "1 of 8 faces")
    with pytest.raises(OrientationError, match="face 5"):
        load_asset(path, flip_inverted=True)  # the opt-in flips whole inside-out surfaces only


# -- 2. folded patterns --------------------------------------------------------------------------


def _fold(d):
    """Push interior vertex 58 of the front panel 1.5 grid cells to the right: two triangles flip."""
    uv = np.array(d["pattern"])
    du, dv = uv[1, 0] - uv[0, 0], uv[13, 1] - uv[0, 1]
    uv[13 * 4 + 6] += (1.5 * du, 0.3 * dv)
    d["pattern"] = uv.tolist()


def test_a_pattern_that_folds_over_itself_is_refused_naming_the_panel_and_a_triangle(tmp_path):
    path = garment_json(tmp_path, _fold)
    err = assert_refused(path, FoldedPatternError, "folds over itself", "panel 'front'", "triangle 85",
                         "2 of 192 triangles")
    assert isinstance(err, PatternError)


def test_a_wholly_mirrored_panel_is_not_a_fold(tmp_path):
    def mirror_back(d):
        uv = np.array(d["pattern"])
        uv[13 * 9:, 0] *= -1.0  # every triangle of 'back' turns clockwise
        d["pattern"] = uv.tolist()

    garment = read_garment(garment_json(tmp_path, mirror_back))
    assert [p.name for p in garment.panels] == ["front", "back"]


# -- 3. units -------------------------------------------------------------------------------------


def _scaled(factor_3d, factor_2d=1.0, panel=None):
    def edit(d):
        v, uv = np.array(d["vertices"]), np.array(d["pattern"])
        d["vertices"] = (v * factor_3d).tolist()
        rows = slice(None) if panel is None else slice(panel * 13 * 9, (panel + 1) * 13 * 9)
        uv[rows] *= factor_2d
        d["pattern"] = uv.tolist()

    return edit


@pytest.mark.parametrize("height, unit, factor", [
    (170.0, "centimetres", "scale it by 0.01 (giving a 1.70 m tall body)"),
    (1700.0, "millimetres", "scale it by 0.001 (giving a 1.70 m tall body)"),
    (67.0, "inches", "scale it by 0.0254 (giving a 1.70 m tall body)"),
])
def test_a_body_in_other_units_gets_the_factor_its_height_needs(tmp_path, height, unit, factor):
    text = OCTA.replace("1.7", repr(height)).replace("0.85", repr(height / 2)).replace("0.3", repr(height * 0.3 / 1.7))
    err = assert_refused(_obj(tmp_path, text + _faces(OCTA_FACES)), UnitsError, f"{height:g} units tall", unit, factor)
    assert err.fix.startswith(f"the mesh looks like {unit}: {factor}"), err.fix


def test_a_body_lying_along_z_is_refused(tmp_path):
    text = "v 0 0 0\nv 0.5 0 0\nv 0 0.5 0\nv 0 0 1.7\n"  # TETRA with its height along +Z
    assert_refused(_obj(tmp_path, text + TETRA_F), UnitsError, "lies along Z", "rotated")


def test_a_garment_in_millimetres_gets_the_millimetre_factor(tmp_path):
    assert_refused(garment_json(tmp_path, _scaled(1000.0, 1000.0)), UnitsError, "units in 3D", "millimetres",
                   "scale it by 0.001")


def test_a_pattern_in_centimetres_is_refused_even_when_its_3d_is_in_metres(tmp_path):
    assert_refused(garment_json(tmp_path, _scaled(1.0, 100.0)), UnitsError, "pattern spans", "centimetres",
                   "0.01")


def test_one_panel_in_centimetres_is_refused_naming_it(tmp_path):
    # the front panel 20x too big: 9.4 x 8 m, a layout under the whole-pattern limit
    err = assert_refused(garment_json(tmp_path, _scaled(1.0, 20.0, panel=0)), UnitsError, "panel is", "panel 'front'",
                         "centimetres")
    assert err.element == "panel 'front'"


def test_a_big_garment_in_centimetres_is_refused_before_its_topology_is_built(tmp_path, monkeypatch):
    """170 m tall, 100k triangles: the size check runs before edges or seams are computed (no
    wall-clock bound: building the topology fails the test)."""
    from tests.conftest import grid_panel

    import bolt.model.mesh as mesh
    from bolt.model import FABRICS, Garment, Panel

    def no_topology(*args, **kwargs):
        raise AssertionError("the topology was built before the size check")

    monkeypatch.setattr(mesh, "edge_topology", no_topology)
    uv, tris, _ = grid_panel(60.0, 170.0, 225, 225)
    xyz = np.column_stack([uv[:, 0], uv[:, 1], np.zeros(len(uv))])
    with pytest.raises(UnitsError, match="centimetres") as err:
        Garment(name="big", vertices=xyz, pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                panels=(Panel("p", "body", FABRICS["denim"]),), file="big.bolt.json")
    assert "180.3 units in 3D" in str(err.value)


# -- 4. large OBJ without faces, file-size cap ------------------------------------------------------


def test_a_large_obj_of_vertices_only_is_refused_without_parsing_it(tmp_path, monkeypatch):
    """Refused by the byte scan: the parser (which builds the vertex arrays) never starts, so
    no wall-clock bound is needed (a 200 MB file took 303 s and 7.1 GB before, 1.8 s now)."""
    import bolt.io.obj as obj

    def no_parse(*args, **kwargs):
        raise AssertionError("the OBJ was parsed before it was refused")

    monkeypatch.setattr(obj, "ObjData", no_parse)
    path = tmp_path / "points.obj"
    line = b"v 0.318480843660727 1.382559406640463 0.273826673183316\n"
    path.write_bytes(b"# a point cloud\n" + line * (20 * 2**20 // len(line)))  # 20 MiB
    err = assert_refused(path, EmptyMeshError, "no faces", "no 'f' line", "point cloud")
    assert f"about {20 * 2**20 // len(line)} vertex lines" in str(err)


@pytest.mark.parametrize("name", ["huge.obj", "huge.bolt.json", "huge.glb"])
def test_a_file_too_large_for_a_body_or_garment_is_refused_before_reading(tmp_path, name):
    path = tmp_path / name
    with open(path, "wb") as fh:
        fh.truncate(tol.max_mesh_file_bytes + 1)  # sparse: nothing is written
    assert_refused(path, FileFormatError, "MiB", "file size", "decimate")


def test_the_native_reader_applies_the_same_cap(tmp_path):
    path = tmp_path / "huge.bolt.json"
    with open(path, "wb") as fh:
        fh.truncate(tol.max_mesh_file_bytes + 1)
    with pytest.raises(FileFormatError, match="up to 128 MiB"):
        read_garment(path)


# -- 5. bolt body's summary --------------------------------------------------------------------------


def test_the_summary_states_the_influences_written(obese_body):
    assert obese_body.skin_weights.shape[1] == 8
    four = _summary(obese_body, influences_written=4)
    assert "4 influences per vertex written" in four and "up to 8" in four and "kept and renormalized" in four
    assert "not written" in _summary(obese_body, influences_written=0)
    assert "8 influences per vertex" in _summary(obese_body)


def test_bolt_body_says_it_wrote_four_influences(tmp_path):
    out = tmp_path / "b.glb"
    result = CliRunner().invoke(main, ["body", "child", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "4 influences per vertex written" in result.output, result.output
    from bolt.io import read_body_glb

    assert read_body_glb(out).skin_weights.shape[1] == 4
    info = CliRunner().invoke(main, ["info", str(out)])
    assert info.exit_code == 0 and "4 influences per vertex" in info.output, info.output


def test_the_size_cap_and_the_fold_rule_are_documented():
    from pathlib import Path

    doc = (Path(__file__).parents[1] / "docs" / "garment-format.md").read_text()
    assert f"{tol.max_mesh_file_bytes // 2**20} MiB" in doc and "folds over itself" in doc
