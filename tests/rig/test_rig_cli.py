"""``bolt rig``: GLB + USD + report.json + pictures from a body and garment files; bad input exits 3."""

import json

import pytest
from click.testing import CliRunner
from tests.rig.arm_sleeves import arm_sleeve
from tests.validators import assert_gltf_clean

from bolt.io import write_body_glb, write_body_obj, write_garment, write_garment_obj
from bolt.io.usd import usd_compliance_problems
from bolt.rig.cli import command


@pytest.fixture(scope="module")
def files(tmp_path_factory, female_body):
    d = tmp_path_factory.mktemp("rig-inputs")
    write_garment(d / "inner.bolt.json", arm_sleeve(female_body, 0.01, start=0.3, end=0.9, name="inner"))
    write_garment(d / "outer.bolt.json", arm_sleeve(female_body, 0.02, start=0.3, end=0.9, name="outer", layer=1))
    write_garment_obj(d / "outer.obj", arm_sleeve(female_body, 0.02, start=0.3, end=0.9, name="outer", layer=1))
    write_body_glb(d / "body.glb", female_body, max_influences=8)
    write_body_obj(d / "bare.obj", female_body)
    return d


def run(*args):
    return CliRunner().invoke(command, [str(a) for a in args], catch_exceptions=False)


def test_rig_writes_glb_usd_report_and_pictures(tmp_path, files):
    out = tmp_path / "character.glb"
    r = run("--body", "female-average", "--garment", files / "inner.bolt.json", "--garment", files / "outer.bolt.json",
            "--out", out, "--panel-colors")
    assert r.exit_code == 0, r.output
    assert "inner: 462 vertices, 462 matched by normal, 0 by closest-point fallback" in r.output
    assert_gltf_clean(out)
    assert usd_compliance_problems(tmp_path / "character.usda") == []
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["garments"]["inner"]["matched_by_normal"] + report["garments"]["inner"]["matched_by_fallback"] == 462
    assert set(report["poses"]) == {"bind", "arms-down-40", "walk"}
    assert report["poses"]["walk"]["layer_intersections"] == {"inner/outer": 0}
    for image in report["files"]["images"]:
        assert (tmp_path / image["file"]).stat().st_size > 1000
    assert report["files"]["images"][0]["joints"][0].startswith("upperarm")


def test_rig_reads_a_body_glb_and_a_garment_obj_and_writes_usdc(tmp_path, files):
    out = tmp_path / "c.glb"
    r = run("--body", files / "body.glb", "--garment", files / "outer.obj", "--out", out, "--usd", "usdc",
            "--influences", "8", "--method", "closest", "--no-pictures")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "c.usdc").is_file() and not list(tmp_path.glob("*.png"))
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["method"] == "closest" and report["influences"] == 8
    assert report["garments"]["outer"]["matched_by_fallback"] == 462
    assert assert_gltf_clean(out)["info"]["maxInfluences"] == 8


@pytest.mark.parametrize("body,garments,message", [
    ("no-such-preset", ["inner.bolt.json"], "unknown body preset 'no-such-preset'"),
    ("female-average", ["body.glb"], "holds a body, not a garment"),
    ("bare.obj", ["inner.bolt.json"], "no rig"),
    ("inner.bolt.json", ["inner.bolt.json"], "holds a garment, not a body"),
    ("female-average", ["inner.bolt.json", "inner.bolt.json"], "garment name 'inner' is used twice"),
    ("female-average", ["missing.bolt.json"], "missing.bolt.json"),
])
def test_bad_input_exits_3_with_a_message(tmp_path, files, body, garments, message):
    body_arg = files / body if (files / body).exists() or body.endswith(".obj") else body
    args = ["--body", body_arg]
    for g in garments:
        args += ["--garment", files / g]
    r = CliRunner().invoke(command, [str(a) for a in args + ["--out", tmp_path / "c.glb"]])
    assert r.exit_code == 3, r.output
    assert message in r.output
    assert not (tmp_path / "c.glb").exists()


def test_out_must_be_a_glb(tmp_path, files):
    r = CliRunner().invoke(command, ["--body", "female-average", "--garment", str(files / "inner.bolt.json"),
                                     "--out", str(tmp_path / "c.fbx")])
    assert r.exit_code == 2 and "--out must end in .glb" in r.output
