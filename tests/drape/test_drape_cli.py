"""`bolt drape` end to end on small garments: files, pictures, report, exit codes."""

import json

from click.testing import CliRunner
from tests.conftest import torso_tube

from bolt.cli import main
from bolt.io import write_garment


def test_drape_command_writes_garments_pictures_and_report(tmp_path, female_body):
    g = torso_tube(female_body, nu=40, nv=10, name="top")
    write_garment(tmp_path / "top.bolt.json", g)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["drape", "--body", "female-average", "--garment", str(tmp_path / "top.bolt.json"),
                                    "--out", str(out), "--max-steps", "80"])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "report.json").read_text())
    (rep,) = report["garments"]
    assert rep["name"] == "top" and rep["penetration"]["count"] == 0
    assert (out / "top.bolt.json").is_file() and (out / "layer-0-top.png").stat().st_size > 1000


def test_drape_command_refuses_a_missing_garment(tmp_path):
    res = CliRunner().invoke(main, ["drape", "--body", "female-average", "--garment", str(tmp_path / "nope.bolt.json"),
                                    "--out", str(tmp_path / "o")])
    assert res.exit_code == 3
    assert "no such garment file" in res.output
