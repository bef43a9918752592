"""``bolt refit`` through click's test runner."""

from __future__ import annotations

import json

import ezdxf
import numpy as np
from click.testing import CliRunner
from tests.conftest import tube_garment
from tests.refit.refit_garments import bulge

from bolt.io import read_garment, write_garment
from bolt.transfer.refit_cli import command


def test_refit_command_writes_the_refit_garment_and_patterns(tmp_path):
    g = tube_garment()
    write_garment(tmp_path / "src.bolt.json", g)
    write_garment(tmp_path / "tgt.bolt.json", g.with_vertices(bulge(g.vertices)))
    out = tmp_path / "out"
    res = CliRunner().invoke(command, ["--source-garment", str(tmp_path / "src.bolt.json"),
                                       "--transferred", str(tmp_path / "tgt.bolt.json"), "--out", str(out)])
    assert res.exit_code == 0, res.output
    refit = read_garment(out / "tube.refit.bolt.json")
    assert np.allclose(refit.vertices, bulge(g.vertices))
    assert not np.allclose(refit.pattern, g.pattern)
    report = json.loads((out / "refit-report.json").read_text())
    assert report["quality"]["seam_mismatch_max"] < 0.01
    assert report["objective"]["end"] < report["objective"]["start"]
    assert not ezdxf.readfile(out / "tube.pattern.dxf").audit().has_errors
    for suffix in ("json", "svg", "png"):
        assert (out / f"tube.pattern.{suffix}").stat().st_size > 0
    # the refit pattern back as GarmentCode, its seams and labels kept
    from bolt.patterns import read_garmentcode

    assert report["files"]["garmentcode"] == "tube_specification.json"
    back = read_garmentcode(out / "tube_specification.json", wrap=False).pattern
    assert [s.name for s in back.seams] == [s.name for s in g.seams]
    assert [(p.name, p.label) for p in back.panels] == [(p.name, p.label) for p in g.panels]


def test_refit_command_rejects_a_transferred_garment_of_another_mesh(tmp_path):
    write_garment(tmp_path / "src.bolt.json", tube_garment())
    write_garment(tmp_path / "tgt.bolt.json", tube_garment(nu=11))
    res = CliRunner().invoke(command, ["--source-garment", str(tmp_path / "src.bolt.json"),
                                       "--transferred", str(tmp_path / "tgt.bolt.json"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 3
    assert "in another shape" in res.output and "Fix:" in res.output
    assert not (tmp_path / "o").exists()


def test_refit_command_reports_a_missing_file_as_bad_input(tmp_path):
    res = CliRunner().invoke(command, ["--source-garment", str(tmp_path / "nope.bolt.json"),
                                       "--transferred", str(tmp_path / "nope.bolt.json"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 3 and "no such file" in res.output
