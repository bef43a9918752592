"""The cheap real job (``body``) through the local executor: real outputs, byte-identical re-runs."""

import json
import shutil

import numpy as np
import pytest
from PIL import Image

from bolt.batch import DONE, JobStore, LocalExecutor, load_manifest, run_batch, write_report
from bolt.io import read_body_glb


@pytest.fixture(scope="module")
def pool():
    with LocalExecutor(2) as executor:  # Anny loads once per worker; every test here reuses them
        yield executor


@pytest.fixture(scope="module")
def batch(tmp_path_factory, pool):
    root = tmp_path_factory.mktemp("body-batch")
    (root / "m.yaml").write_text("""
output: out
bodies:
  - child
  - {name: heavy-child, preset: child, phenotype: {weight: 1.0}}
settings: {png_height: 128}
""")
    m = load_manifest(root / "m.yaml")
    with JobStore(m.output) as store:
        run_batch(m.jobs(), store, pool, timeout=600)
        summary = write_report(m.jobs(), store, wall_seconds=1.0)
    return m, summary


def test_body_jobs_write_a_rigged_glb_measurements_and_a_picture(batch):
    m, summary = batch
    assert summary["census"]["ok"] and summary["census"]["done"] == 2
    out = m.output / "jobs"
    meas = {}
    for name in ("child", "heavy-child"):
        body = read_body_glb(out / name / "body.glb")
        assert body.vertex_count == 13718 and body.is_rigged and body.is_closed
        meas[name] = json.loads((out / name / "measurements.json").read_text())["measurements"]
        lo, hi = body.vertices.min(0), body.vertices.max(0)
        assert abs(meas[name]["height"] - (hi[1] - lo[1])) < 0.01  # the file's height is the mesh's
        image = np.asarray(Image.open(out / name / "body.png"))
        assert image.shape[0] == 128 and (image.sum(axis=2) < 3 * 250).mean() > 0.1  # a body, not a blank
    # same preset, more weight: heavier and wider, about as tall
    assert meas["heavy-child"]["mass"] > 1.04 * meas["child"]["mass"]
    assert meas["heavy-child"]["waist"] > meas["child"]["waist"]
    assert abs(meas["heavy-child"]["height"] - meas["child"]["height"]) < 0.05
    rows = (m.output / "report.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert {"metric.height", "metric.mass", "time.body", "time.write", "time.render"} <= set(header)
    child = dict(zip(header, rows[1].split(",")))
    assert float(child["metric.height"]) == pytest.approx(meas["child"]["height"])


def test_rerunning_a_finished_job_gives_byte_identical_outputs(batch, pool):
    m, _ = batch
    folder = m.output / "jobs" / "heavy-child"
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    (m.output / "status" / "heavy-child.json").unlink()  # forget it was done
    with JobStore(m.output) as store:
        ran = run_batch(m.jobs(), store, pool, timeout=600)
        assert [j.job_id for j in ran] == ["heavy-child"]
        assert store.status("heavy-child").state == DONE
    after = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert sorted(before) == ["body.glb", "body.png", "measurements.json"]
    assert before == after


def test_a_body_file_written_by_a_job_feeds_another_batch(batch, pool, tmp_path):
    m, _ = batch
    shutil.copy(m.output / "jobs" / "child" / "body.glb", tmp_path / "scan.glb")
    (tmp_path / "m.yaml").write_text("output: out\nbodies: [{file: scan.glb, name: scanned}]\nsettings: {png: false}\n")
    m2 = load_manifest(tmp_path / "m.yaml")
    with JobStore(m2.output) as store:
        run_batch(m2.jobs(), store, pool, timeout=600)
        st = store.status("scanned")
    assert st.state == DONE, st.reason
    a = json.loads((m.output / "jobs" / "child" / "measurements.json").read_text())["measurements"]
    b = json.loads((m2.output / "jobs" / "scanned" / "measurements.json").read_text())["measurements"]
    assert b["height"] == pytest.approx(a["height"], abs=1e-5)
    assert b["volume"] == pytest.approx(a["volume"], rel=1e-5)
    assert sorted(p.name for p in (m2.output / "jobs" / "scanned").iterdir()) == ["body.glb", "measurements.json"]
