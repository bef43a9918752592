"""The bad-input corpus: every malformed asset gets its typed error, exit code 3, and nothing is written.

The files are generated here from valid ones, so each case differs from a good file by one defect.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from tests.conftest import tube_garment

from bolt.cli import EXIT_INPUT, main
from bolt.io import load_asset, write_body_glb, write_body_obj, write_garment, write_garment_obj
from bolt.model import (
    DegenerateTriangleError,
    DuplicateFaceError,
    EmptyMeshError,
    FileFormatError,
    IndexRangeError,
    NonFiniteError,
    NonManifoldError,
    PatternError,
    SeamError,
    UnitsError,
)

TETRA = "v 0 0 0\nv 0.5 0 0\nv 0 1.7 0\nv 0 0 0.5\n"
TETRA_F = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def garment_json(tmp_path, edit) -> str:
    path = tmp_path / "src.bolt.json"
    write_garment(path, tube_garment())
    d = json.loads(path.read_text())
    edit(d)
    out = tmp_path / "bad.bolt.json"
    out.write_text(json.dumps(d))
    return str(out)


def _obj(tmp_path, text, name="bad.obj"):
    (tmp_path / name).write_text(text)
    return str(tmp_path / name)


def case_nan_vertex(t):
    return _obj(t, TETRA.replace("v 0.5 0 0", "v 0.5 nan 0") + TETRA_F), NonFiniteError, "vertex 1"


def case_inf_vertex(t):
    return _obj(t, TETRA.replace("v 0.5 0 0", "v 0.5 inf 0") + TETRA_F), NonFiniteError, "non-finite"


def case_degenerate_triangle(t):
    return _obj(t, TETRA + TETRA_F.replace("f 1 2 4", "f 1 2 2")), DegenerateTriangleError, "face 1"


def case_duplicate_face(t):
    return _obj(t, TETRA + TETRA_F + "f 3 2 1\n"), DuplicateFaceError, "same vertices"


def case_index_out_of_range(t):
    return _obj(t, TETRA + TETRA_F.replace("f 2 3 4", "f 2 3 5")), FileFormatError, "only 4 are defined"


def case_negative_index(t):
    # OBJ's -1 means "the last vertex"; -9 does not exist
    return _obj(t, TETRA + TETRA_F.replace("f 2 3 4", "f 2 3 -9")), FileFormatError, "refers to vertex -9"


def case_non_manifold_edge(t):
    extra = "v 0.2 0.2 0.2\nv -0.2 -0.1 0.3\n"
    return _obj(t, TETRA + extra + TETRA_F + "f 1 2 5\nf 2 1 6\n"), NonManifoldError, "shared by 4 faces"


def case_empty_mesh(t):
    return _obj(t, "# nothing\n"), EmptyMeshError, "no faces"


def case_truncated_obj(t):
    text = TETRA + TETRA_F
    return _obj(t, text[: text.rindex("f 2 3") + 5]), FileFormatError, "face has 2 corners"


def case_truncated_glb(t, body):
    path = t / "body.glb"
    write_body_glb(path, body)
    data = path.read_bytes()
    (t / "bad.glb").write_bytes(data[: len(data) // 3])
    return str(t / "bad.glb"), FileFormatError, "truncated"


def case_truncated_json(t):
    path = t / "g.bolt.json"
    write_garment(path, tube_garment())
    text = path.read_text()
    (t / "bad.json").write_text(text[:-200])
    return str(t / "bad.json"), FileFormatError, "invalid JSON"


def case_garment_without_pattern(t):
    text = TETRA + TETRA_F
    return _obj(t, text.replace("v 0 1.7 0", "v 0 0.5 0").replace("f", "f") + "vt 0 0\n"), PatternError, "no pattern"


def case_garment_json_without_pattern(t):
    return garment_json(t, lambda d: d.update(pattern=None)), PatternError, "no pattern coordinates"


def case_seam_on_interior_vertex(t):
    def edit(d):
        d["seams"][0]["side_a"][4] = 13 * 4 + 6

    return garment_json(t, edit), SeamError, "inside its panel"


def case_seam_sides_of_different_counts(t):
    def edit(d):
        d["seams"][1]["side_b"] = d["seams"][1]["side_b"][:-1]

    return garment_json(t, edit), SeamError, "side a has 9 vertices and side b 8"


def case_garment_in_centimetres(t):
    def edit(d):
        d["vertices"] = (np.array(d["vertices"]) * 100).tolist()
        d["pattern"] = (np.array(d["pattern"]) * 100).tolist()

    return garment_json(t, edit), UnitsError, "centimetres"


def case_body_in_centimetres(t):
    return _obj(t, TETRA.replace("1.7", "170") + TETRA_F), UnitsError, "centimetres"


def case_face_index_in_json_out_of_range(t):
    def edit(d):
        d["triangles"][3][1] = 100000

    return garment_json(t, edit), IndexRangeError, "face 3"


CASES = [v for k, v in sorted(globals().items()) if k.startswith("case_")]


@pytest.mark.parametrize("case", CASES, ids=[c.__name__[5:] for c in CASES])
def test_bad_input_gets_a_typed_error_and_nothing_is_written(tmp_path, case, obese_body):
    args = (tmp_path, obese_body) if case.__code__.co_argcount == 2 else (tmp_path,)
    path, error, text = case(*args)
    with pytest.raises(error, match=text) as err:
        load_asset(path)
    assert path in str(err.value) and "Fix:" in str(err.value)

    runner = CliRunner()
    result = runner.invoke(main, ["info", path])
    assert result.exit_code == EXIT_INPUT, result.output
    assert text.split()[0] in result.output and result.output.count("\n") == 1  # one line

    out = tmp_path / "converted.bolt.json" if not path.endswith(".glb") else tmp_path / "converted.obj"
    result = runner.invoke(main, ["convert", path, "--out", str(out)])
    assert result.exit_code == EXIT_INPUT
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left behind


def test_target_body_with_other_topology_is_an_input_error(obese_body, tmp_path):
    from bolt.model import TopologyMismatchError, check_same_topology

    write_body_obj(tmp_path / "other.obj", obese_body)
    text = (tmp_path / "other.obj").read_text()
    lines = [l for l in text.splitlines() if not l.startswith("f ")]
    faces = [l for l in text.splitlines() if l.startswith("f ")]
    (tmp_path / "cut.obj").write_text("\n".join(lines + faces[:-3]) + "\n")
    target = load_asset(tmp_path / "cut.obj")  # a valid, open body
    with pytest.raises(TopologyMismatchError, match="different topology") as err:
        check_same_topology(obese_body, target)
    assert "cut.obj" in str(err.value)


def test_a_failed_write_leaves_the_previous_file_untouched(tmp_path, tube):
    path = tmp_path / "g.obj"
    write_garment_obj(path, tube)
    before = path.read_bytes()

    class Boom(Exception):
        pass

    import bolt.io.obj as obj

    original = obj.write_text_atomic

    def failing(p, text):
        from bolt.io.atomic import atomic_path

        with atomic_path(p) as tmp:
            tmp.write_text(text[:10])
            raise Boom

    obj.write_text_atomic = failing
    try:
        with pytest.raises(Boom):
            write_garment_obj(path, tube)
    finally:
        obj.write_text_atomic = original
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["g.obj"]
