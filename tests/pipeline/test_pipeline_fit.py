"""``bolt fit`` end to end at low resolution, and its failure path."""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pytest
from click.testing import CliRunner

from bolt.io import read_garment, read_glb, write_garment
from bolt.pipeline.cli import fit_command
from bolt.pipeline.outfit import OutfitEntry, OutfitSpec, write_outfit

FAST = ["--cell-size", "0.04", "--max-steps", "40", "--render-height", "96"]


@pytest.fixture(scope="module")
def small_outfit(tmp_path_factory, female_body):
    """A t-shirt (layer 0) and the hi-vis vest (layer 1, with straps and pockets) sewn on
    female-average at 4 cm edges, written with their outfit file."""
    from bolt.patterns import build_pattern
    from bolt.patterns.sew import sew_pattern

    folder = tmp_path_factory.mktemp("outfit")
    entries = []
    for name, layer in (("t-shirt", 0), ("hi-vis-vest", 1)):
        sewn = sew_pattern(build_pattern(name, female_body), female_body, edge_length=0.04)
        write_garment(folder / f"{name}.bolt.json", dataclasses.replace(sewn.garment, file=None))
        entries.append(OutfitEntry(f"{name}.bolt.json", layer=layer))
    write_outfit(folder / "outfit.yaml", OutfitSpec(name="small", garments=tuple(entries)))
    return folder


def _fit(args):
    return CliRunner().invoke(fit_command, args, catch_exceptions=False)


def test_fit_writes_a_rigged_character_with_patterns_renders_and_report(small_outfit, tmp_path):
    out = tmp_path / "char"
    res = _fit(["--source", "female-average", "--outfit", str(small_outfit / "outfit.yaml"),
                "--target", "female-slim", "--out", str(out), *FAST])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "ok"
    assert list(report["stages"]) == ["validate", "proxy", "transfer", "refit", "drape", "restore", "rig",
                                      "export"]
    assert all(s["seconds"] >= 0 and isinstance(s["warnings"], list) for s in report["stages"].values())
    # the default quality (standard, 1.5 cm cloth), the cell given, and the 4 cm garments named
    assert report["resolution"]["quality"] == "standard" and report["resolution"]["cell_size_m"] == 0.04
    assert set(report["resolution"]["coarser_garments"]) == {"t-shirt", "hi-vis-vest"}
    assert sum("coarser than standard" in w for w in report["stages"]["validate"]["warnings"]) == 2
    # each layer's drift check (1 s more of its drape from where it stopped)
    assert all(report["garments"][g]["drape"]["drift"]["drift_s"] == 1.0 for g in ("t-shirt", "hi-vis-vest"))
    # the GLB holds the body and both garments on one skeleton, at the draped garments' sizes
    scene = read_glb(out / "character.glb")
    sizes = sorted(len(m.vertices) for m in scene.meshes)
    tee = read_garment(out / "garments" / "t-shirt.bolt.json")
    vest = read_garment(out / "garments" / "hi-vis-vest.bolt.json")
    assert sorted([tee.vertex_count, vest.vertex_count]) == sizes[:2]
    assert (out / "character.usda").is_file()
    for g in ("t-shirt", "hi-vis-vest"):
        for ext in ("json", "svg", "dxf"):
            assert (out / "patterns" / f"{g}.pattern.{ext}").stat().st_size > 0
        m = report["garments"][g]["drape"]
        assert m["penetration"]["percent"] < 2.0  # draped on the target, not inside it
        assert m["seam_gap_max_m"] < 0.02
        assert {"stretch_max_p95", "warp_mean"} <= set(m["strain_vs_source"])
    assert "t-shirt" in report["garments"]["hi-vis-vest"]["drape"]["lower_layer_intersections"]
    # the t-shirt has no decorative panels: what was simulated is the whole garment
    tee_m = report["garments"]["t-shirt"]["drape"]
    assert tee_m["self_intersections_proxy"] == tee_m["self_intersections"]
    for view in ("front", "side", "back"):
        assert (out / f"render-{view}.png").stat().st_size > 0
    # the vest's straps and pockets were dropped for the simulation and restored onto the drape
    px = report["garments"]["hi-vis-vest"]["proxy"]
    assert px["removed_vertices"] > 0 and set(px["removed_panels"]) >= {"pocket.L", "pocket.R"}
    assert report["garments"]["t-shirt"]["proxy"]["removed_vertices"] == 0
    deco = np.array([p.is_decorative for p in vest.panels])[vest.vertex_panel]
    assert deco.sum() == px["removed_vertices"]
    # a restored strap vertex lies within its bind offset of the draped vest surface.  (Not the
    # pockets: at these 4 cm edges the sewn vest's right pocket already crosses the front at 27
    # triangle pairs, and untangling it lifts it up to 3.5 cm off the front; a known defect.)
    import igl

    structural = ~np.array([p.is_decorative for p in vest.panels])[vest.triangle_panel]
    straps = np.array([p.name.startswith("strap") for p in vest.panels])[vest.vertex_panel]
    assert straps.any()
    d2, _, _ = igl.point_mesh_squared_distance(vest.vertices[straps], vest.vertices, vest.triangles[structural])
    assert np.sqrt(d2).max() <= px["offset_max_m"] + 1e-4
    # the body was the slim target, and the garments moved onto it
    src = read_garment(small_outfit / "t-shirt.bolt.json")
    assert np.abs(tee.vertices - src.vertices).max() > 0.005


def _earlier_result(out):
    """A folder as an earlier successful fit leaves it (a report.json and a character)."""
    out.mkdir()
    (out / "report.json").write_text('{"status": "ok"}')
    (out / "character.glb").write_bytes(b"the earlier character")
    return {p.name: p.read_bytes() for p in out.iterdir()}


def test_bad_input_keeps_the_earlier_character_and_reports_beside_it(small_outfit, tmp_path):
    """A garment 1 m away from its source body fails the transfer: the command exits 3 with one
    line, OUT.failed/report.json says why, and the character an earlier run left in OUT is
    untouched."""
    g = read_garment(small_outfit / "t-shirt.bolt.json")
    write_garment(tmp_path / "far.bolt.json", g.with_vertices(g.vertices + np.array([1.0, 0.0, 0.0])))
    write_outfit(tmp_path / "o.yaml", OutfitSpec(name="far", garments=(OutfitEntry("far.bolt.json"),)))
    out = tmp_path / "char"
    before = _earlier_result(out)
    res = _fit(["--source", "female-average", "--outfit", str(tmp_path / "o.yaml"), "--target", "child",
                "--out", str(out), *FAST])
    assert res.exit_code == 3
    lines = [ln for ln in res.output.splitlines() if ln.startswith("bolt: error")]
    assert len(lines) == 1 and "stage transfer failed" in lines[0] and "char.failed/report.json" in lines[0]
    report = json.loads((tmp_path / "char.failed" / "report.json").read_text())
    assert report["status"] == "failed" and report["failed_stage"] == "transfer"
    assert report["stages"]["transfer"]["error"]["input_error"]
    assert report["stages"]["validate"]["seconds"] >= 0
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("char")) == ["char", "char.failed"]


def test_an_output_folder_bolt_did_not_write_is_refused_before_any_work(small_outfit, tmp_path):
    out = tmp_path / "home"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    res = _fit(["--source", "female-average", "--outfit", str(small_outfit / "outfit.yaml"),
                "--target", "child", "--out", str(out), *FAST])
    assert res.exit_code == 3 and "did not write" in res.output
    assert [p.name for p in out.iterdir()] == ["thesis.tex"] and not (tmp_path / "home.failed").exists()


def test_unreadable_outfit_is_reported_before_any_stage(tmp_path):
    (tmp_path / "o.yaml").write_text("garments:\n  - file: missing.bolt.json\n")
    out = tmp_path / "char"
    res = _fit(["--source", "female-average", "--outfit", str(tmp_path / "o.yaml"), "--target", "child",
                "--out", str(out)])
    assert res.exit_code == 3 and "no such garment file" in res.output
    report = json.loads((tmp_path / "char.failed" / "report.json").read_text())
    assert report["failed_stage"] == "validate" and not out.exists()


def test_a_target_anny_cannot_be_registered_to_is_refused_by_validate(small_outfit, female_body, tmp_path):
    """A target of another topology than Anny is registered (bolt.bodies.register) before the
    fit; one it refuses (here two people in one mesh) fails the validate stage with the reason."""
    from bolt.io import write_body_obj
    from bolt.model import Body

    two = Body(name="two", vertices=np.concatenate([female_body.vertices, female_body.vertices + [1.0, 0.0, 0.0]]),
               faces=np.concatenate([female_body.faces, female_body.faces + female_body.vertex_count]))
    write_body_obj(tmp_path / "two.obj", two)
    out = tmp_path / "char"
    res = _fit(["--source", "female-average", "--outfit", str(small_outfit / "outfit.yaml"),
                "--target", str(tmp_path / "two.obj"), "--out", str(out), *FAST])
    assert res.exit_code == 3
    report = json.loads((tmp_path / "char.failed" / "report.json").read_text())
    assert report["failed_stage"] == "validate"
    assert "more than one person" in report["stages"]["validate"]["error"]["message"]


def _foreign_rig(truth, mesh):
    """``mesh`` (``truth`` as another topology) rigged with ``truth``'s skin (each vertex takes
    its nearest truth vertex's weights), its joints renamed and re-ordered as another tool would
    have them, its non-manifold spot split."""
    from scipy.spatial import cKDTree

    from bolt.model import Body, Skeleton

    v, f = mesh
    birth = cKDTree(truth.vertices).query(v)[1]
    sk = truth.skeleton
    depth = np.zeros(sk.joint_count, dtype=int)
    for j, p in enumerate(sk.parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    order = np.lexsort((-np.arange(sk.joint_count), depth))  # breadth first, siblings reversed
    new_index = np.empty_like(order)
    new_index[order] = np.arange(len(order))
    parents = np.array([-1 if sk.parents[j] < 0 else new_index[sk.parents[j]] for j in order])
    skeleton = Skeleton(joint_names=tuple(f"rig:{sk.joint_names[j]}" for j in order), parents=parents,
                        bind_matrices=sk.bind_matrices[order])
    return Body(vertices=v, faces=f, skeleton=skeleton, skin_joints=new_index[truth.skin_joints[birth]],
                skin_weights=truth.skin_weights[birth], name="scan", split_nonmanifold=True)


def test_a_target_of_another_topology_with_its_own_rig_is_dressed_clean_and_keeps_its_rig(
        small_outfit, foreign_truth, foreign_mesh, tmp_path):
    """#17: a rigged GLB of another topology (another tool's joint names and order, a man where
    the outfit was sewn on a woman) as the target: registered, transferred onto through its
    reference, draped against its own mesh, rigged from its own skin; every gate passes and the
    character keeps its skeleton.  (The mesh is the registration tests' one: after them, its
    registration comes from the suite's cache.)"""
    from bolt.io import read_body_glb, write_body_glb

    target = _foreign_rig(foreign_truth, foreign_mesh)
    write_body_glb(tmp_path / "scan.glb", target)
    out = tmp_path / "char"
    res = _fit(["--source", "female-average", "--outfit", str(small_outfit / "outfit.yaml"),
                "--target", str(tmp_path / "scan.glb"), "--out", str(out), *FAST])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "report.json").read_text())
    assert report["quality"]["passed"]
    fit = report["registration"]["target"]["given_to_registered"]["body"]
    assert fit["mean"] <= 0.003 and fit["p99"] <= 0.015
    for entry in report["garments"].values():
        assert entry["gates"]["passed"] and entry["openings"]  # judged where the source put them
    character = read_body_glb(out / "character.glb")
    assert character.vertex_count == target.vertex_count
    assert character.skeleton.joint_names == target.skeleton.joint_names


def test_garments_from_different_source_bodies_are_each_transferred_from_their_own(small_outfit, tmp_path):
    """A vest sewn on male-average and a t-shirt sewn on female-average, in one outfit: two field
    solves, each garment ends on the target."""
    from bolt.bodies import make_preset
    from bolt.patterns import build_pattern
    from bolt.patterns.sew import sew_pattern

    male = make_preset("male-average")
    sewn = sew_pattern(build_pattern("hi-vis-vest", male), male, edge_length=0.05)
    write_garment(tmp_path / "vest-m.bolt.json", dataclasses.replace(sewn.garment, file=None))
    tee = read_garment(small_outfit / "t-shirt.bolt.json")
    write_garment(tmp_path / "tee.bolt.json", tee)
    write_outfit(tmp_path / "mixed.yaml", OutfitSpec(name="mixed", source="female-average", garments=(
        OutfitEntry("tee.bolt.json", layer=0), OutfitEntry("vest-m.bolt.json", layer=1, source="male-average"))))
    out = tmp_path / "char"
    res = _fit(["--outfit", str(tmp_path / "mixed.yaml"), "--target", "female-slim", "--out", str(out),
                "--max-steps", "10", "--cell-size", "0.05", "--render-height", "64"])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "report.json").read_text())
    fields = report["stages"]["transfer"]["fields"]
    assert fields["female-average"]["garments"] == ["t-shirt"]
    assert fields["male-average"]["garments"] == ["hi-vis-vest"]
    assert report["sources"] == {"t-shirt": "female-average", "hi-vis-vest": "male-average"}
    # the male vest moved onto the slimmer woman: its girth shrank
    vest = read_garment(out / "garments" / "hi-vis-vest.bolt.json")
    width = lambda v: np.ptp(v[:, 0])  # noqa: E731
    assert width(vest.vertices) < width(sewn.garment.vertices) - 0.02


def test_internal_failure_of_a_stage_exits_1_with_the_traceback_in_the_report(small_outfit, tmp_path,
                                                                              monkeypatch):
    from bolt.pipeline import fit

    def broken(self, report, tell):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(fit._State, "run_proxy", broken)
    out = tmp_path / "char"
    before = _earlier_result(out)
    res = _fit(["--source", "female-average", "--outfit", str(small_outfit / "outfit.yaml"),
                "--target", "female-slim", "--out", str(out), *FAST])
    assert res.exit_code == 1
    failed = tmp_path / "char.failed"
    assert [ln for ln in res.output.splitlines() if ln.startswith("bolt: error")] == [
        f"bolt: error: stage proxy failed: solver exploded (details in {failed / 'report.json'})"]
    report = json.loads((failed / "report.json").read_text())
    err = report["stages"]["proxy"]["error"]
    assert report["failed_stage"] == "proxy" and not err["input_error"] and "RuntimeError" in err["traceback"]
    assert "transfer" not in report["stages"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_character_that_fails_a_gate_is_retried_then_kept_apart_and_exits_6(small_outfit, tmp_path,
                                                                                monkeypatch):
    """Gates no drape can meet (openings exactly in place, no extra stretch at all): the fit
    tries the first rung of its ladder, skips the one that mends none of those gates, writes
    the character to OUT.failed with every attempt in its report, exits 6, and leaves the earlier
    character in OUT; a later good fit replaces both."""
    from bolt.metrics.gates import QualityGates
    from bolt.pipeline import fit

    strict = QualityGates(opening_shift=0.0, stretch_excess=0.0)
    ladder = (fit.RetryStep("contact only", steps_scale=1.5, fixes=fit.CONTACT_GATES),
              fit.RetryStep("all", steps_scale=1.25))
    original = fit.FitConfig
    monkeypatch.setattr(fit, "FitConfig", functools.partial(original, gates=strict, retry=ladder))
    out = tmp_path / "char"
    before = _earlier_result(out)
    args = ["--source", "female-average", "--outfit", str(small_outfit / "outfit.yaml"), "--target", "female-slim",
            "--out", str(out), *FAST]
    res = _fit(args)
    assert res.exit_code == 6, res.output
    lines = [ln for ln in res.output.splitlines() if ln.startswith("bolt: error")]
    assert len(lines) == 1 and "quality gates failed after 2 attempts" in lines[0] and "opening_shift" in lines[0]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    failed = tmp_path / "char.failed"
    report = json.loads((failed / "report.json").read_text())
    assert report["status"] == "failed" and report["failed_stage"] == "gates"
    assert [(a["attempt"], a["rung"]) for a in report["attempts"]] == [(1, "as configured"), (None, "contact only"),
                                                                        (2, "all")]
    assert report["attempts"][2]["settings"]["max_steps"] == 50  # 40 x 1.25
    assert report["quality"] == {"passed": False, "attempts": 2, "failures": report["quality"]["failures"]}
    assert all(not a["passed"] for a in report["attempts"] if a["attempt"])
    for name, g in report["garments"].items():
        assert not g["gates"]["passed"] and g["openings"], name
    assert (failed / "character.glb").stat().st_size > 1000  # the character is there to look at
    # the same fit, reported but not judged (--no-gates), replaces the earlier result and the failed one
    monkeypatch.setattr(fit, "FitConfig", original)
    res = _fit(args + ["--no-gates"])
    assert res.exit_code == 0, res.output
    assert json.loads((out / "report.json").read_text())["status"] == "ok" and not failed.exists()



def test_a_refit_that_folds_a_valid_pattern_is_bolts_failure_not_bad_input(small_outfit, tmp_path, monkeypatch):
    """The garment validator refuses the refit's pattern (a fold): the user's input was valid, so
    the fit exits 1 (internal error, with the cause in the report), not 3."""
    import bolt.transfer as transfer
    from bolt.model import FoldedPatternError

    class Folded:
        iterations, quality = 1, {}

        @property
        def garment(self):
            raise FoldedPatternError("2 of 192 triangles turn the other way", element="panel 'front' triangle 85")

    monkeypatch.setattr(transfer, "refit_pattern", lambda *a, **k: Folded())
    out = tmp_path / "char"
    res = _fit(["--source", "female-average", "--outfit", str(small_outfit / "outfit.yaml"), "--target", "female-slim",
                "--out", str(out), *FAST])
    assert res.exit_code == 1, res.output
    assert "stage refit failed: the refit of garment 't-shirt' made an invalid pattern" in res.output
    report = json.loads((tmp_path / "char.failed" / "report.json").read_text())
    err = report["stages"]["refit"]["error"]
    assert err["type"] == "RefitFailedError" and not err["input_error"] and not out.exists()
