"""Sewing library garments onto an Anny body (issue: garments, part 5) and `bolt sew`."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from bolt.cli import main
from bolt.io import read_garment
from bolt.metrics import mesh_intersections
from bolt.model import UnitsError
from bolt.patterns import Pattern, PatternPanel, PatternSeam, Placement, SeamSide, build_pattern, line, read_pattern
from bolt.patterns.pattern_file import pattern_to_dict
from bolt.patterns.sew import drift_check, sew_pattern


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


# Each library garment on one of the two average bodies (both bodies covered), so that the suite
# stays within its time: the whole garment x body matrix, at any edge length, is
# ``benchmarks/sew.py``.  The harder body for each garment where one is known: the shirts and the
# female jacket need the untangling rounds (folds the closing phase leaves through the cloth).
LIBRARY_ON_BODIES = [("t-shirt", "male-average"), ("shirt", "female-average"), ("trousers", "female-average"),
                     ("skirt", "male-average"), ("dress", "male-average"), ("jacket", "female-average"),
                     ("hi-vis-vest", "female-average")]


def test_the_library_sewing_test_covers_every_garment_and_both_bodies():
    from bolt.patterns import list_garments

    assert sorted(name for name, _ in LIBRARY_ON_BODIES) == sorted(name for name, _ in list_garments())
    assert {body for _, body in LIBRARY_ON_BODIES} == {"female-average", "male-average"}


@pytest.mark.parametrize(("name", "body_name"), LIBRARY_ON_BODIES)
def test_library_garment_sews_onto_the_average_bodies(name, body_name, request):
    """Part 9: every library garment, at the default edge length, on an average body: nothing
    inside the body, no intersections, seams closed, settled."""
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


def test_sew_command_lists_and_writes(tmp_path, female_body):
    runner = CliRunner()
    res = runner.invoke(main, ["sew", "--list"])
    assert res.exit_code == 0 and "hi-vis-vest" in res.output and "trousers" in res.output
    out = tmp_path / "skirt.bolt.json"
    res = runner.invoke(main, ["sew", "skirt", "--out", str(out), "--edge-length", "0.035"])
    assert res.exit_code == 0, res.output
    g = read_garment(out)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["garment"] == g.name and report["penetration"]["count"] == 0
    assert report["edge_length_m"] == 0.035 and abs(report["median_edge_m"] / 0.035 - 1) < 0.1  # over --quality
    # the drift check: 1 s more of the settling moves most of the sewn skirt by under 1 mm (the
    # median); the same skirt let go 5 cm higher is seen moving, all of it.  Not the p99: the
    # "settled" rule stops before rest (docs/quality.md, *Not at rest*), and how far the last
    # percent still creeps depends on the CPU's rounding: p99 0.6 mm on one machine, 5.6 mm on
    # another (a back panel 6-12 cm off the body swinging in at 0.2 mm per step)
    sewn_drift = report["drift"]
    assert sewn_drift["drift_s"] == 1.0 and sewn_drift["drift_median_mm"] <= 1.0, sewn_drift
    lifted = drift_check(g.with_vertices(g.vertices + [0.0, 0.05, 0.0]), female_body)
    assert lifted["drift_median_mm"] > max(2.0, 4.0 * sewn_drift["drift_median_mm"]), (lifted, sewn_drift)
    assert lifted["drift_p99_mm"] > sewn_drift["drift_p99_mm"], (lifted, sewn_drift)
    assert (tmp_path / "skirt.png").stat().st_size > 1000
    res = runner.invoke(main, ["sew", "skirt", "--out", str(out), "--quality", "ultra"])
    assert res.exit_code == 2 and "draft" in res.output  # the choices


def test_sew_command_refuses_an_unknown_pattern(tmp_path):
    res = CliRunner().invoke(main, ["sew", "ballgown", "--out", str(tmp_path / "x.bolt.json")])
    assert res.exit_code == 3
    assert "neither a library garment nor a file" in res.output


CORPUS = Path(__file__).resolve().parent.parent / "data" / "garmentcode" / "corpus"


def _rect(name, label, w, h):
    return PatternPanel(name, label, [line("b", (0, 0), (w, 0)), line("r", (w, 0), (w, h)),
                                      line("t", (w, h), (0, h)), line("l", (0, h), (0, 0))],
                        placement=Placement("torso", angle=90.0 if label == "front" else -90.0, v0=1.0))


def _tube_dict(scale=1.0) -> dict:
    """A two-panel tube as a bolt-pattern dictionary, its coordinates multiplied by ``scale``."""
    pattern = Pattern("tube", (_rect("front", "front", 0.5, 0.4), _rect("back", "back", 0.5, 0.4)),
                      (PatternSeam(SeamSide("front", "r"), SeamSide("back", "l", reverse=True)),
                       PatternSeam(SeamSide("back", "r"), SeamSide("front", "l", reverse=True))))
    d = pattern_to_dict(pattern)
    for panel in d["panels"]:
        for e in panel["edges"]:
            e["start"], e["end"] = [x * scale for x in e["start"]], [x * scale for x in e["end"]]
    return d


@pytest.mark.parametrize(("scale", "parts"), [
    (100.0, ("panel 'front'", "panel is 50 m × 40 m", "larger than 3 m", "looks like centimetres",
             "scale it by 0.01", "50 cm wide", "the file stores metres")),
    (1000.0, ("panel 'front'", "500 m", "looks like millimetres", "scale it by 0.001")),
    (0.01, ("the whole pattern is tiny", "'front'", "0.5 cm across", "smaller than 2 cm", "scale its coordinates by 100")),
])
def test_a_pattern_file_not_in_metres_is_refused_with_the_panel_size_and_the_fix(tmp_path, scale, parts):
    path = tmp_path / "tube.pattern.json"
    path.write_text(json.dumps(_tube_dict(scale)))
    with pytest.raises(UnitsError) as err:
        read_pattern(path)
    message = str(err.value)
    assert str(path) in message
    for part in parts:
        assert part in message, (part, message)
    assert read_pattern(_write(tmp_path / "ok.pattern.json", _tube_dict())).name == "tube"


def _write(path, data) -> Path:
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def _no_body_builds(monkeypatch):
    """Make any body build fail loudly: the refusals below must come before one."""
    import bolt.bodies
    import bolt.cli_args

    def built(*args, **kwargs):
        raise AssertionError("a body was built")

    monkeypatch.setattr(bolt.cli_args, "load_body", built)
    monkeypatch.setattr(bolt.bodies, "make_preset", built)


def _broken_inputs(tmp_path) -> dict:
    spec = json.loads((CORPUS / "rand_s01023" / "rand_s01023_specification.json").read_text())
    del spec["properties"]["units_in_meter"]
    return {
        "garmentcode without units": ([str(_write(tmp_path / "a_specification.json", spec))], "units_in_meter"),
        "pattern in centimetres": ([str(_write(tmp_path / "cm.pattern.json", _tube_dict(100.0)))],
                                   "looks like centimetres"),
        "not JSON": ([str(_write(tmp_path / "x.json", "{nope"))], "not JSON"),
        "unknown library option": (["skirt", "--option", "flounce=2"], "unknown option 'flounce'"),
        "unknown body": ([str(_write(tmp_path / "ok.pattern.json", _tube_dict())), "--body", "giant"],
                         "unknown body preset 'giant'"),
        "missing body file": (["skirt", "--body", str(tmp_path / "nobody.glb")], "no such body file"),
        "edge length": (["skirt", "--edge-length", "0"], "edge length 0.0 m is out of range"),
    }


@pytest.mark.parametrize("case", ["garmentcode without units", "pattern in centimetres", "not JSON",
                                  "unknown library option", "unknown body", "missing body file", "edge length"])
def test_sew_command_refuses_bad_input_before_building_the_body(tmp_path, monkeypatch, case):
    _no_body_builds(monkeypatch)
    args, expected = _broken_inputs(tmp_path)[case]
    res = CliRunner().invoke(main, ["sew", *args, "--out", str(tmp_path / "g.bolt.json")])
    assert res.exit_code == 3, (res.output, res.exception)
    assert expected in res.output
    assert not (tmp_path / "g.bolt.json").exists()


@pytest.mark.parametrize("pattern", ["garmentcode", "pattern file", "library"])
def test_sew_command_builds_the_body_only_after_the_checks_pass(tmp_path, monkeypatch, pattern):
    # the guard of the test above is live: good input reaches the body build
    _no_body_builds(monkeypatch)
    arg = {"garmentcode": str(CORPUS / "rand_s01023" / "rand_s01023_specification.json"),
           "pattern file": str(_write(tmp_path / "ok.pattern.json", _tube_dict())), "library": "skirt"}[pattern]
    res = CliRunner().invoke(main, ["sew", arg, "--out", str(tmp_path / "g.bolt.json")])
    assert isinstance(res.exception, AssertionError) and "a body was built" in str(res.exception)


def test_a_sewn_garment_that_fails_its_gates_is_kept_apart_and_exits_6(tmp_path, monkeypatch):
    """The sewing's result is judged (here a stand-in result with 18 self-intersections, the
    count a GarmentCode design once shipped with exit 0): it goes to NAME.failed.bolt.json with
    report.failed.json, exit 6, and an earlier good garment at --out is left as it was."""
    from tests.conftest import tube_garment

    import bolt.patterns.sew as sew

    clean = {"penetration": {"count": 0, "max_depth_m": 0.0}, "body_intersections": 0, "self_intersections": 0,
             "seam_gap_max_m": 0.0002, "sewing": {"untangling": []}}
    reports = iter([clean, {**clean, "self_intersections": 18}, {**clean, "self_intersections": 18}])
    monkeypatch.setattr(sew, "sew_pattern", lambda *a, **k: sew.SewnGarment(tube_garment(), next(reports)))
    spec = str(_write(tmp_path / "ok.pattern.json", _tube_dict()))
    out = tmp_path / "tube.bolt.json"
    args = ["sew", spec, "--out", str(out)]
    assert CliRunner().invoke(main, args).exit_code == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.name != "ok.pattern.json"}
    assert set(before) == {"tube.bolt.json", "tube.png", "report.json"}
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 6, res.output
    errors = [ln for ln in res.output.splitlines() if ln.startswith("bolt: error")]
    assert errors == ["bolt: error: quality gates failed: tube: self_intersections 18 > 0 (written to "
                      "tube.failed.bolt.json, tube.bolt.json left as it was)"]
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.name in before} == before
    report = json.loads((tmp_path / "report.failed.json").read_text())
    assert report["quality"] == {"judged": True, "passed": False, "failures": ["tube: self_intersections 18 > 0"]}
    assert read_garment(tmp_path / "tube.failed.bolt.json").vertex_count == tube_garment().vertex_count
    assert (tmp_path / "tube.failed.png").is_file()
    # reported, not judged
    res = CliRunner().invoke(main, [*args, "--no-gates"])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "report.json").read_text())["quality"]["judged"] is False
