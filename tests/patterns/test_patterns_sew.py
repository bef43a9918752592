"""Sewing library garments onto an Anny body (issue: garments, part 5) and `bolt sew`."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from bolt.cli import main
from bolt.io import read_garment
from bolt.metrics import mesh_intersections
from bolt.patterns import build_pattern
from bolt.patterns.sew import sew_pattern


@pytest.mark.parametrize("name", ["t-shirt", "skirt"])
def test_sewn_garment_is_closed_outside_the_body_and_untangled(name, female_body):
    pattern = build_pattern(name, female_body)
    sewn = sew_pattern(pattern, female_body, edge_length=0.03)
    g, rep = sewn.garment, sewn.report
    assert np.isfinite(g.vertices).all()
    assert rep["penetration"]["count"] == 0
    assert rep["self_intersections"] == 0
    assert rep["seam_gap_max_m"] <= 1e-3
    assert rep["sewing"]["gap_before_snap_m"] <= 1e-3  # closed by the simulation, not by the snap
    # the seams' 3D lengths follow the pattern: a sewn garment is not torn or crumpled
    assert 0.85 < rep["strain"]["warp_mean"] < 1.2 and 0.85 < rep["strain"]["weft_mean"] < 1.2


@pytest.mark.parametrize("body_name", ["female-average", "male-average"])
@pytest.mark.parametrize("name", ["t-shirt", "shirt", "trousers", "skirt", "dress", "jacket", "hi-vis-vest"])
def test_library_garment_sews_onto_the_average_bodies(name, body_name, request):
    """Part 9: every library garment, at the default edge length, on the average female and male
    bodies: nothing inside the body, no intersections, seams closed, settled.  The shirts and the
    female jacket need the untangling rounds (folds the closing phase leaves through the cloth)."""
    body = request.getfixturevalue("female_body" if body_name.startswith("female") else "male_body")
    sewn = sew_pattern(build_pattern(name, body), body)
    rep = sewn.report
    assert np.isfinite(sewn.garment.vertices).all()
    assert rep["penetration"]["count"] == 0
    g = sewn.garment
    assert rep["body_intersections"] == len(mesh_intersections(g.vertices, g.triangles, body.vertices, body.faces))
    assert rep["body_intersections"] == 0
    assert rep["seam_gap_max_m"] <= 1e-3
    assert rep["sewing"]["gap_before_snap_m"] <= 1e-3  # closed by the simulation, not by the snap
    assert rep["sewing"]["settling"]["settled"]
    assert rep["self_intersections"] == 0


def test_sew_command_lists_and_writes(tmp_path):
    runner = CliRunner()
    res = runner.invoke(main, ["sew", "--list"])
    assert res.exit_code == 0 and "hi-vis-vest" in res.output and "trousers" in res.output
    out = tmp_path / "skirt.bolt.json"
    res = runner.invoke(main, ["sew", "skirt", "--out", str(out), "--edge-length", "0.035"])
    assert res.exit_code == 0, res.output
    g = read_garment(out)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["garment"] == g.name and report["penetration"]["count"] == 0
    assert (tmp_path / "skirt.png").stat().st_size > 1000


def test_sew_command_refuses_an_unknown_pattern(tmp_path):
    res = CliRunner().invoke(main, ["sew", "ballgown", "--out", str(tmp_path / "x.bolt.json")])
    assert res.exit_code == 3
    assert "neither a library garment nor a file" in res.output
