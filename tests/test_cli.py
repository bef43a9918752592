"""The `bolt` command end to end (in process, through click)."""

import json

import numpy as np
from click.testing import CliRunner
from tests.validators import assert_gltf_clean

from bolt.bodies import PRESETS
from bolt.cli import EXIT_INPUT, EXIT_USAGE, main
from bolt.io import read_body_glb, write_garment


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_help_lists_the_commands_and_exit_codes():
    r = run("--help")
    assert r.exit_code == 0
    for word in ("body", "info", "demo", "convert", "Exit codes"):
        assert word in r.output
    codes = r.output[r.output.index("Exit codes"):]
    for text in ("0 ok", "1 internal error", "2 usage error", "3 bad input", "4 output not written",
                 "5 batch finished with quarantined jobs", "6 quality gates failed"):
        assert text in " ".join(codes.split()), text


def test_body_list_names_every_preset():
    r = run("body", "--list")
    assert r.exit_code == 0
    for name in PRESETS:
        assert name in r.output
    for name in ("female-average", "male-average", "obese-1", "obese-2", "obese-3", "child", "elderly", "pregnant"):
        assert name in PRESETS


def test_body_writes_a_valid_rigged_glb_and_png(tmp_path):
    out, png = tmp_path / "x.glb", tmp_path / "x.png"
    r = run("body", "obese-2", "--out", str(out), "--png", str(png))
    assert r.exit_code == 0, r.output
    assert "bmi" in r.output
    assert_gltf_clean(out)
    b = read_body_glb(out)
    assert b.skeleton.joint_count == 104
    assert png.read_bytes()[:4] == b"\x89PNG"
    # the GLB read back renders as the same body as the one it was made from
    from PIL import Image

    again = tmp_path / "again.png"
    assert run("info", str(out), "--png", str(again)).exit_code == 0
    a = np.asarray(Image.open(png)).astype(int)
    b2 = np.asarray(Image.open(again)).astype(int)
    assert a.shape == b2.shape and np.abs(a - b2).max() <= 2
    assert (a.sum(axis=2) < 700).mean() > 0.1  # the body covers a good part of the frame


def test_body_from_phenotype_values(tmp_path):
    out = tmp_path / "p.obj"
    r = run("body", "--phenotype", "gender=0", "--phenotype", "weight=0.9", "--out", str(out))
    assert r.exit_code == 0, r.output
    assert out.exists()


def test_bad_preset_or_value_is_exit_3_and_writes_nothing(tmp_path):
    out = tmp_path / "x.glb"
    r = run("body", "obese-9", "--out", str(out))
    assert r.exit_code == EXIT_INPUT and "obese-1" in r.output
    r = run("body", "child", "--phenotype", "weight=3", "--out", str(out))
    assert r.exit_code == EXIT_INPUT and "outside [0, 1]" in r.output
    r = run("body", "child", "--phenotype", "weight", "--out", str(out))
    assert r.exit_code == EXIT_USAGE
    assert not out.exists()


def test_info_summarizes_a_garment_and_a_body(tmp_path, tube):
    path = tmp_path / "tube.bolt.json"
    write_garment(path, tube)
    r = run("info", str(path))
    assert r.exit_code == 0 and "valid" in r.output and "2 seams" in r.output
    r = run("info", str(path), "--json")
    d = json.loads(r.output)
    assert d["kind"] == "garment" and d["seam_groups"] == 18
    glb = tmp_path / "b.glb"
    run("body", "child", "--out", str(glb))
    r = run("info", str(glb), "--json")
    assert json.loads(r.output)["joints"] == 104


def test_info_on_a_missing_file_is_an_input_error(tmp_path):
    r = run("info", str(tmp_path / "nope.glb"))
    assert r.exit_code == EXIT_INPUT and "no such file" in r.output


def test_convert_garment_to_obj_and_back_loses_nothing(tmp_path):
    """native -> OBJ (+ sidecar) -> native: the same garment file, seams, labels, fabrics, layer
    and name included (faces come back grouped by panel, so they are compared per panel)."""
    from importlib.resources import files

    from bolt.io import read_garment
    from bolt.io.garment_file import garment_to_dict

    src = files("bolt.data") / "demo-hi-vis-vest.bolt.json"
    r = run("convert", str(src), "--out", str(tmp_path / "v.obj"))
    assert r.exit_code == 0, r.output
    assert "bolt-sidecar.json" in r.output
    r = run("convert", str(tmp_path / "v.obj"), "--out", str(tmp_path / "v.bolt.json"))
    assert r.exit_code == 0, r.output
    a, b = garment_to_dict(read_garment(src)), garment_to_dict(read_garment(tmp_path / "v.bolt.json"))
    for key in ("name", "layer", "fabrics", "panels", "seams", "vertices", "pattern"):
        assert a[key] == b[key], key
    per_panel = [sorted(map(tuple, np.array(d["triangles"])[np.array(d["triangle_panel"]) == i].tolist()))
                 for d in (a, b) for i in range(len(a["panels"]))]
    n = len(a["panels"])
    assert per_panel[:n] == per_panel[n:]
    r = run("info", str(tmp_path / "v.obj"))
    assert r.exit_code == 0 and f"{len(a['seams'])} seams" in r.output


def test_convert_through_dcc_obj_and_usd_loses_no_seam(tmp_path):
    """native -> DCC USD -> DCC OBJ -> native: seams (13 on the trousers, not the 11 the welded
    mesh alone gives), labels, fabrics, layer and name come back; only points move (welding)."""
    from importlib.resources import files

    from bolt.io import read_garment
    from bolt.io.garment_file import garment_metadata

    src = files("bolt.data") / "demo-trousers.bolt.json"
    steps = [(str(src), "t.usdc"), ("t.usdc", "t.obj"), ("t.obj", "t.bolt.json")]
    for a, b in steps:
        r = run("convert", a if a == str(src) else str(tmp_path / a), "--out", str(tmp_path / b), "--dcc")
        assert r.exit_code == 0, r.output
    original, back = read_garment(src), read_garment(tmp_path / "t.bolt.json")
    assert garment_metadata(back) == garment_metadata(original) and len(back.seams) == 13
    assert np.array_equal(back.triangles, original.triangles)
    assert np.abs(back.pattern - original.pattern).max() < 1e-6


def test_convert_refuses_to_drop_a_rig_unless_told(tmp_path):
    glb = tmp_path / "b.glb"
    assert run("body", "female-slim", "--out", str(glb)).exit_code == 0
    out = tmp_path / "b.obj"
    r = run("convert", str(glb), "--out", str(out))
    assert r.exit_code == EXIT_INPUT and "skeleton" in r.output and "--mesh-only" in r.output
    assert not out.exists()
    r = run("convert", str(glb), "--out", str(out), "--mesh-only")
    assert r.exit_code == 0, r.output
    assert out.is_file()




def test_info_on_a_character_lists_every_garment_and_renders_it_dressed(tmp_path, female_body):
    """A character GLB or USD: the body and each garment (vertices, triangles, influences,
    materials), and --png draws the garments on the body (before, a naked body)."""
    from PIL import Image
    from tests.conftest import tube_garment

    from bolt.io.glb import write_character_glb
    from bolt.io.usd import write_character_usd
    from bolt.rig import transfer_weights

    garments = [tube_garment(radius=0.19, height=0.3, nu=17, nv=9, y0=1.0, name="top"),
                tube_garment(radius=0.21, height=0.2, nu=17, nv=7, y0=0.95, name="over-top", layer=1)]
    rigs = [transfer_weights(g, female_body) for g in garments]
    from bolt.io import write_body_glb

    body_glb, naked = tmp_path / "body.glb", tmp_path / "naked.png"
    write_body_glb(body_glb, female_body)
    assert run("info", str(body_glb), "--png", str(naked)).exit_code == 0
    for name in ("c.glb", "c.usda"):
        path = tmp_path / name
        (write_character_glb if name.endswith(".glb") else write_character_usd)(path, female_body, garments, rigs)
        r = run("info", str(path), "--json")
        assert r.exit_code == 0, r.output
        d = json.loads(r.output)
        assert d["kind"] == "character" and d["body"]["vertices"] == female_body.vertex_count
        assert d["joints"] == female_body.skeleton.joint_count
        assert [g["vertices"] for g in d["garments"]] == [g.vertex_count for g in garments]
        assert [g["triangles"] for g in d["garments"]] == [len(g.triangles) for g in garments]
        assert all(1 <= g["influences"] <= 4 and g["materials"] for g in d["garments"])
        assert [g["layer"] for g in d["garments"]] == [g.layer for g in garments]   # kept in extras / customData
        png = tmp_path / f"{name}.png"
        r = run("info", str(path), "--png", str(png))
        assert r.exit_code == 0 and "2 garments" in r.output
        dressed = np.asarray(Image.open(png).convert("RGB")).astype(int)
        bare = np.asarray(Image.open(naked).convert("RGB")).astype(int)
        assert dressed.shape == bare.shape
        assert (np.abs(dressed - bare).sum(axis=2) > 60).mean() > 0.01  # the garments show
