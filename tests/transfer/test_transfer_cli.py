"""`bolt transfer`: garments, pictures and report; bad input exits 3."""

import json

from click.testing import CliRunner
from tests.conftest import torso_tube

from bolt.cli import main
from bolt.io import write_garment


def test_transfer_command(tmp_path, female_body):
    g = torso_tube(female_body, nu=36, nv=8, name="band")
    write_garment(tmp_path / "band.bolt.json", g)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["transfer", "--source", "female-average", "--target", "obese-2", "--garment",
                                    str(tmp_path / "band.bolt.json"), "--out", str(out), "--cell-size", "0.04"])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "report.json").read_text())
    assert report["garments"][0]["penetration_on_target"]["count"] == 0
    assert report["field"]["outer_iterations"] >= 1
    assert (out / "band.bolt.json").is_file() and (out / "band-before-after.png").stat().st_size > 1000


def test_transfer_command_refuses_a_garment_file_that_is_a_body(tmp_path):
    from bolt.bodies import make_preset
    from bolt.io import write_body_obj

    write_body_obj(tmp_path / "b.obj", make_preset("female-average"))
    res = CliRunner().invoke(main, ["transfer", "--source", "female-average", "--target", "obese-2", "--garment",
                                    str(tmp_path / "b.obj"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 3, res.output
