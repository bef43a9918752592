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
    side = path.with_suffix(".bolt-sidecar.json")
    side_before = side.read_bytes()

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
    assert path.read_bytes() == before and side.read_bytes() == side_before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.bolt-sidecar.json", "g.obj"]


# -- re-runs that fail keep the earlier result ---------------------------------------------------
#
# Each case is a `bolt fit` (or `bolt rig`, `bolt drape`) re-run into a folder that holds an
# earlier character; each must exit with its code and one line, build no body (the cheap checks
# come first: files exist and parse, presets are named right), and leave the folder as it was.


def _good_outfit(t):
    write_garment(t / "tube.bolt.json", tube_garment())
    (t / "outfit.yaml").write_text("name: o\nsource: female-average\ngarments:\n  - file: tube.bolt.json\n")
    return str(t / "outfit.yaml")


def rerun_missing_garment_file(t):
    (t / "outfit.yaml").write_text("name: o\nsource: female-average\ngarments:\n  - file: missing.bolt.json\n")
    return ["--outfit", str(t / "outfit.yaml"), "--target", "child"], EXIT_INPUT, "no such garment file"


def rerun_bad_yaml(t):
    (t / "outfit.yaml").write_text("name: o\ngarments: [tube.bolt.json\n")
    return ["--outfit", str(t / "outfit.yaml"), "--target", "child"], EXIT_INPUT, "outfit.yaml"


def rerun_unknown_target_preset(t):
    return ["--outfit", _good_outfit(t), "--target", "obeese-1"], EXIT_INPUT, "unknown body preset 'obeese-1'"


def rerun_unknown_source_preset(t):
    _good_outfit(t)
    (t / "outfit.yaml").write_text("name: o\nsource: femal-average\ngarments:\n  - file: tube.bolt.json\n")
    return ["--outfit", str(t / "outfit.yaml"), "--target", "child"], EXIT_INPUT, "unknown body preset"


def rerun_missing_target_file(t):
    return ["--outfit", _good_outfit(t), "--target", str(t / "nobody.glb")], EXIT_INPUT, "no such body file"


def rerun_nan_garment(t):
    _good_outfit(t)
    d = json.loads((t / "tube.bolt.json").read_text())
    d["vertices"][3][1] = float("nan")
    (t / "tube.bolt.json").write_text(json.dumps(d))
    return ["--outfit", str(t / "outfit.yaml"), "--target", "child"], EXIT_INPUT, "non-finite"


def rerun_body_in_millimetres(t):
    path = _obj(t, TETRA.replace("1.7", "1700").replace("0.5", "500") + TETRA_F, name="mm.obj")
    return ["--outfit", _good_outfit(t), "--target", path], EXIT_INPUT, "0.001"


def rerun_render_height_zero(t):
    return ["--outfit", _good_outfit(t), "--target", "child", "--render-height", "0"], 2, "render-height"


def rerun_negative_cell_size(t):
    return ["--outfit", _good_outfit(t), "--target", "child", "--cell-size", "-0.02"], 2, "cell-size"


RERUNS = [v for k, v in sorted(globals().items()) if k.startswith("rerun_")]


@pytest.fixture
def no_body_built(monkeypatch):
    """Building a body from the model fails the test: a refusal must come before it."""
    import bolt.bodies.anny_adapter as adapter

    def refuse(*args, **kwargs):
        raise AssertionError("a body was built before the input was refused")

    monkeypatch.setattr(adapter, "make_body", refuse)


def _earlier_character(out):
    out.mkdir()
    (out / "report.json").write_text('{"status": "ok"}')
    (out / "character.glb").write_bytes(b"glTF the earlier character")
    (out / "character.usda").write_text("#usda 1.0\n")
    return {p.name: p.read_bytes() for p in out.iterdir()}


@pytest.mark.parametrize("case", RERUNS, ids=[c.__name__[6:] for c in RERUNS])
def test_a_failing_fit_rerun_keeps_the_earlier_character(tmp_path, case, no_body_built):
    from bolt.pipeline.cli import fit_command

    args, code, text = case(tmp_path)
    out = tmp_path / "char"
    before = _earlier_character(out)
    result = CliRunner().invoke(fit_command, [*args, "--out", str(out)])
    assert result.exit_code == code, result.output
    errors = [ln for ln in result.output.splitlines() if "error" in ln.lower()]
    assert len(errors) == 1 and text in errors[0], result.output
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    if code == EXIT_INPUT:  # the refusal is reported beside the character, in OUT.failed/
        report = json.loads((tmp_path / "char.failed" / "report.json").read_text())
        assert report["status"] == "failed" and report["failed_stage"] == "validate"


def test_rig_and_drape_read_the_garments_before_building_a_body(tmp_path, no_body_built):
    missing = str(tmp_path / "missing.bolt.json")
    for args in (["rig", "--body", "female-average", "--garment", missing, "--out", str(tmp_path / "c.glb")],
                 ["drape", "--body", "female-average", "--garment", missing, "--out", str(tmp_path / "d")]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == EXIT_INPUT, result.output
        assert "no such garment file" in result.output and result.output.count("\n") == 1
    assert not (tmp_path / "c.glb").exists() and not (tmp_path / "d").exists()


def test_drape_refuses_an_output_folder_it_did_not_write(tmp_path, no_body_built):
    write_garment(tmp_path / "tube.bolt.json", tube_garment())
    home = tmp_path / "home"
    home.mkdir()
    (home / "notes.txt").write_text("mine")
    result = CliRunner().invoke(main, ["drape", "--body", "female-average", "--garment",
                                       str(tmp_path / "tube.bolt.json"), "--out", str(home)])
    assert result.exit_code == EXIT_INPUT and "did not write" in result.output
    assert [p.name for p in home.iterdir()] == ["notes.txt"]
