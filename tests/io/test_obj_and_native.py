"""OBJ and the native garment file: exact round trips, strict parsing."""

import json

import numpy as np
import pytest
from tests.conftest import box_corner_garment

from bolt.io import (
    load_asset,
    read_body_obj,
    read_garment,
    read_garment_obj,
    write_body_obj,
    write_garment,
    write_garment_obj,
)
from bolt.model import FileFormatError, NonFiniteError, PatternError


def assert_same_garment(a, b):
    assert a.name == b.name and a.layer == b.layer
    for key in ("vertices", "pattern", "triangles", "triangle_panel"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert a.panels == b.panels
    assert len(a.seams) == len(b.seams)
    for s, t in zip(a.seams, b.seams):
        assert np.array_equal(s.side_a, t.side_a) and np.array_equal(s.side_b, t.side_b)
        assert s.gathering == t.gathering and s.name == t.name


def test_native_garment_round_trip_is_bit_exact(tmp_path, tube):
    rng = np.random.default_rng(1)
    noisy = tube.with_vertices(tube.vertices + rng.normal(0, 1e-3, tube.vertices.shape) * 1 / 3)
    path = tmp_path / "tube.bolt.json"
    write_garment(path, noisy)
    assert_same_garment(read_garment(path), noisy)
    corner = box_corner_garment()
    write_garment(path, corner)
    back = read_garment(path)
    assert_same_garment(back, corner)
    assert sorted(map(len, back.seam_groups)) == sorted(map(len, corner.seam_groups))


def test_native_file_rejects_other_versions_and_truncation(tmp_path, tube):
    path = tmp_path / "g.bolt.json"
    write_garment(path, tube)
    text = path.read_text()
    (tmp_path / "cut.json").write_text(text[: len(text) // 2])
    with pytest.raises(FileFormatError, match="invalid JSON") as err:
        read_garment(tmp_path / "cut.json")
    assert "cut.json" in str(err.value)
    d = json.loads(text)
    d["version"] = 99
    (tmp_path / "v99.json").write_text(json.dumps(d))
    with pytest.raises(FileFormatError, match="version 99"):
        read_garment(tmp_path / "v99.json")


def test_native_file_with_nan_is_rejected(tmp_path, tube):
    path = tmp_path / "g.bolt.json"
    write_garment(path, tube)
    d = json.loads(path.read_text())
    d["vertices"][5][1] = float("nan")
    (tmp_path / "nan.json").write_text(json.dumps(d))  # Python writes NaN as a bare token
    with pytest.raises(FileFormatError, match="NaN"):
        read_garment(tmp_path / "nan.json")


def test_garment_obj_round_trip_keeps_pattern_and_panels(tmp_path, tube):
    path = tmp_path / "tube.obj"
    write_garment_obj(path, tube)
    back = read_garment_obj(path, name="tube")
    assert np.array_equal(back.vertices, tube.vertices)
    assert np.array_equal(back.pattern, tube.pattern)
    assert [p.name for p in back.panels] == ["front", "back"]
    assert set(map(tuple, np.sort(back.triangles, 1))) == set(map(tuple, np.sort(tube.triangles, 1)))


def _demo_vest():
    from importlib.resources import files

    return read_garment(files("bolt.data") / "demo-hi-vis-vest.bolt.json")


def test_garment_obj_with_sidecar_gives_the_same_garment_back(tmp_path):
    """Name, layer, labels, fabrics, grain and every seam survive OBJ; triangles come back grouped
    by panel (the OBJ's order), so they are compared as a set per panel."""
    from bolt.io.obj import sidecar_path

    vest = _demo_vest()
    assert vest.layer > 0 and len(vest.seams) > 0 and len({p.label for p in vest.panels}) > 1
    path = tmp_path / "vest.obj"
    write_garment_obj(path, vest)
    assert sidecar_path(path).is_file()
    back = read_garment_obj(path)
    assert back.name == vest.name and back.layer == vest.layer
    assert back.panels == vest.panels
    assert np.array_equal(back.vertices, vest.vertices) and np.array_equal(back.pattern, vest.pattern)
    for i in range(len(vest.panels)):
        a = {tuple(t) for t in vest.triangles[vest.triangle_panel == i]}
        assert a == {tuple(t) for t in back.triangles[back.triangle_panel == i]}
    assert len(back.seams) == len(vest.seams)
    for s, t in zip(vest.seams, back.seams):
        assert np.array_equal(s.side_a, t.side_a) and np.array_equal(s.side_b, t.side_b)
        assert s.gathering == t.gathering and s.name == t.name
    assert "usemtl" in path.read_text()  # the panel labels as materials, for DCC tools


def test_moved_vertices_keep_the_sidecar_but_changed_faces_are_refused(tmp_path):
    vest = _demo_vest()
    path = tmp_path / "vest.obj"
    write_garment_obj(path, vest)
    lines = path.read_text().splitlines()
    v = next(i for i, line in enumerate(lines) if line.startswith("v "))
    lines[v] = "v 0.5 1.5 0.25"  # a vertex moved in a DCC tool: still the same garment
    path.write_text("\n".join(lines) + "\n")
    assert len(read_garment_obj(path).seams) == len(vest.seams)
    f = [i for i, line in enumerate(lines) if line.startswith("f ")]
    lines[f[0]], lines[f[-1]] = lines[f[-1]], lines[f[0]]  # faces moved between panels
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match="not those its sidecar was written for"):
        read_garment_obj(path)


def test_a_file_that_is_not_a_sidecar_is_refused_by_name(tmp_path):
    from bolt.io.obj import sidecar_path

    path = tmp_path / "vest.obj"
    write_garment_obj(path, _demo_vest())
    sidecar_path(path).write_text('{"format": "something-else"}')
    with pytest.raises(FileFormatError, match="not a bolt-garment-obj-sidecar"):
        read_garment_obj(path)
    sidecar_path(path).write_text("{truncated")
    with pytest.raises(FileFormatError, match="not valid JSON"):
        read_garment_obj(path)


def test_body_obj_round_trip_is_exact(tmp_path, female_body):
    path = tmp_path / "b.obj"
    write_body_obj(path, female_body)
    back = read_body_obj(path)
    assert np.array_equal(back.vertices, female_body.vertices)
    assert np.array_equal(back.faces, female_body.faces)


def test_obj_parser_keeps_nan_vertices_for_the_validator(tmp_path):
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(NonFiniteError, match="vertex 1"):
        read_body_obj(tmp_path / "nan.obj")


def test_welded_obj_garment_is_refused_not_merged(tmp_path):
    (tmp_path / "w.obj").write_text(
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0.1 0.1 0\nvt 0 0\nvt 0.1 0\nvt 0 0.1\nvt 0.1 0.1\nvt 0.5 0.5\n"
        "f 1/1 2/2 3/3\nf 2/5 4/4 3/3\n")
    with pytest.raises(PatternError, match="several pattern coordinates"):
        read_garment_obj(tmp_path / "w.obj")


def test_quads_are_refused_rather_than_triangulated(tmp_path):
    (tmp_path / "q.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    with pytest.raises(FileFormatError, match="triangles only"):
        load_asset(tmp_path / "q.obj")


def test_atomic_outputs_get_the_umask_mode_not_0600(tmp_path):
    import os
    import stat

    from bolt.io import write_text_atomic

    old = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "a.txt", "hello")
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "a.txt").st_mode) == 0o644


def test_obj_faces_are_found_with_any_line_ending_or_leading_blanks(tmp_path):
    from bolt.io import read_obj_data

    text = "v 0 0 0\nv 0.5 0 0\nv 0 1.7 0\nv 0 0 0.5\n  f 1 3 2\n\tf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    for name, newline in (("lf.obj", "\n"), ("crlf.obj", "\r\n"), ("cr.obj", "\r")):
        (tmp_path / name).write_bytes(text.replace("\n", newline).encode())
        body = read_body_obj(tmp_path / name)
        assert body.is_closed and len(body.faces) == 4, name
    data = read_obj_data(tmp_path / "lf.obj")
    assert len(data.v) == 4 and data.v[2] == [0.0, 1.7, 0.0] and np.array(data.faces).shape == (4, 3)
    assert list(data.v)[1] == [0.5, 0.0, 0.0] and not data.vt


def test_obj_without_faces_is_refused_by_the_body_reader_but_parsed_on_request(tmp_path):
    from bolt.io import read_obj_data
    from bolt.model import EmptyMeshError

    (tmp_path / "p.obj").write_text("# inf is not a face\nv 0 0 0\nv 1 1 1\nvn 0 1 0\n")
    with pytest.raises(EmptyMeshError, match="about 2 vertex lines"):
        read_body_obj(tmp_path / "p.obj")
    assert len(read_obj_data(tmp_path / "p.obj").v) == 2  # the raw parser (used by the DCC importer) keeps it
