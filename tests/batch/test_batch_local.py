"""The local executor under faults: every case ends with outputs + quarantined = inputs, nothing twice."""

import json
import os
import signal
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from tests.batch.batch_faults import (
    assert_nothing_lost,
    attempts,
    fault_jobs,
    fault_manifest,
    kill_driver_mid_batch,
    wait_dead,
)

from bolt.batch import DONE, QUARANTINED, JobStore, LocalExecutor, RetryPolicy, run_batch, write_report
from bolt.batch.cli import command

REPO = Path(__file__).resolve().parents[2]


def run_local(jobs, root, *, workers=2, timeout=None, policy=RetryPolicy()):
    with JobStore(root, policy) as store, LocalExecutor(workers) as pool:
        run_batch(jobs, store, pool, timeout=timeout, poll_seconds=0.05)
        return store.census(jobs), {j.job_id: store.status(j.job_id) for j in jobs}


def test_small_batch_completes_once_per_job_and_writes_the_report(tmp_path):
    jobs = fault_jobs([f"ok-{i}" for i in range(5)], tmp_path / "marks")
    census, statuses = run_local(jobs, tmp_path / "out")
    assert census["done"] == 5
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert all(len(attempts(tmp_path / "marks", j.job_id)) == 1 for j in jobs)
    pids = {attempts(tmp_path / "marks", j.job_id)[0] for j in jobs}
    assert 1 <= len(pids) <= 2  # two long-lived workers share the five jobs
    with JobStore(tmp_path / "out") as store:
        summary = write_report(jobs, store, wall_seconds=1.0, backend="local", workers=2)
    rows = (tmp_path / "out" / "report.csv").read_text().splitlines()
    assert len(rows) == 6 and rows[0].startswith("job_id,body,outfit,state")
    assert "metric.attempt" in rows[0] and "time.work" in rows[0]
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["census"]["ok"] and len(report["jobs"]) == 5 == summary["census"]["done"]


def test_two_workers_run_two_jobs_at_once(tmp_path):
    marks = tmp_path / "marks"
    jobs = fault_jobs([f"slow-{i}" for i in range(4)], marks, sleep=0.8)
    census, _ = run_local(jobs, tmp_path / "out", workers=2)
    assert census["done"] == 4
    lines = [line for j in jobs for line in (marks / f"{j.job_id}.times").read_text().splitlines()]
    spans = [tuple(map(float, line.split())) for line in lines]
    overlaps = [min(a[2], b[2]) - max(a[1], b[1]) for i, a in enumerate(spans) for b in spans[i + 1:] if a[0] != b[0]]
    assert len({s[0] for s in spans}) == 2 and max(overlaps) > 0.6  # two processes, sleeping side by side


def test_rerun_skips_finished_jobs(tmp_path):
    jobs = fault_jobs(["ok-a", "ok-b"], tmp_path / "marks")
    run_local(jobs, tmp_path / "out")
    census, statuses = run_local(jobs, tmp_path / "out")
    assert census["done"] == 2
    assert [len(attempts(tmp_path / "marks", j.job_id)) for j in jobs] == [1, 1]
    changed = fault_jobs(["ok-a", "ok-b"], tmp_path / "marks", extra="changed settings")
    census, statuses = run_local(changed, tmp_path / "out")  # a changed spec makes a done job run again
    assert census["ok"] and [len(attempts(tmp_path / "marks", j.job_id)) for j in jobs] == [2, 2]


def test_a_job_that_raises_is_retried_and_one_that_always_raises_is_quarantined(tmp_path):
    jobs = fault_jobs(["raise1-a", "raise-b", "bad-c"], tmp_path / "marks")
    census, statuses = run_local(jobs, tmp_path / "out", policy=RetryPolicy(retries=2))
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert statuses["raise1-a"].state == DONE and len(statuses["raise1-a"].attempts) == 2
    assert statuses["raise-b"].state == QUARANTINED and len(attempts(tmp_path / "marks", "raise-b")) == 3
    assert "injected failure on attempt 3" in statuses["raise-b"].reason
    # bad input is deterministic: quarantined at the first attempt, with the fix in the reason
    assert statuses["bad-c"].state == QUARANTINED and len(statuses["bad-c"].attempts) == 1
    assert statuses["bad-c"].reason.startswith("bad input") and "Fix:" in statuses["bad-c"].reason


def test_a_worker_killed_mid_job_is_replaced_and_the_job_retried(tmp_path):
    jobs = fault_jobs(["crash1-a", "ok-b", "crash-c"], tmp_path / "marks")
    census, statuses = run_local(jobs, tmp_path / "out")
    assert_nothing_lost(tmp_path / "out", census, statuses)
    a = statuses["crash1-a"]
    assert a.state == DONE and [x["outcome"] for x in a.attempts] == ["crash", "done"]
    assert "SIGKILL" in a.attempts[0]["reason"]
    c = statuses["crash-c"]
    assert c.state == QUARANTINED and c.crashes == 2 and "crashed 2 times" in c.reason


def test_a_worker_killed_from_outside_is_a_crash(tmp_path):
    marks = tmp_path / "marks"
    jobs = fault_jobs(["hang1-a"], marks)

    def kill_when_started():
        for _ in range(200):
            if attempts(marks, "hang1-a"):
                os.kill(attempts(marks, "hang1-a")[0], signal.SIGKILL)
                return
            time.sleep(0.05)

    import threading

    killer = threading.Thread(target=kill_when_started)
    killer.start()
    census, statuses = run_local(jobs, tmp_path / "out", timeout=60)
    killer.join()
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["hang1-a"].attempts] == ["crash", "done"]


def test_a_hung_job_is_killed_at_the_timeout(tmp_path):
    jobs = fault_jobs(["hang1-a", "hang-b", "ok-c"], tmp_path / "marks")
    t0 = time.perf_counter()
    census, statuses = run_local(jobs, tmp_path / "out", timeout=1.5)
    assert time.perf_counter() - t0 < 30
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["hang1-a"].attempts] == ["timeout", "done"]
    assert statuses["hang-b"].state == QUARANTINED and "timed out" in statuses["hang-b"].reason
    assert wait_dead(attempts(tmp_path / "marks", "hang-b")) == []  # the hung workers are gone


def test_driver_killed_and_resumed_loses_nothing_and_repeats_only_interrupted_jobs(tmp_path):
    names = [f"slow-{i}" for i in range(6)]
    manifest = fault_manifest(tmp_path, names, sleep=1.0)
    finished_before = kill_driver_mid_batch(manifest)
    assert 2 <= len(finished_before) < 6, "the driver should be killed mid-batch"
    assert wait_dead([p for n in names for p in attempts(tmp_path / "marks", n)]) == []  # died with the driver

    result = CliRunner().invoke(command, [str(manifest), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert f"{len(finished_before)} already finished" in result.output
    assert f"{6 - len(finished_before)} jobs finished in this run" in result.output
    with JobStore(tmp_path / "out") as store:
        jobs = fault_jobs(names, tmp_path / "marks", sleep=1.0)
        census = store.census(jobs)
        statuses = {j.job_id: store.status(j.job_id) for j in jobs}
    assert_nothing_lost(tmp_path / "out", census, statuses)
    for n in finished_before:  # finished jobs were not run again
        assert len(attempts(tmp_path / "marks", n)) == 1
    assert all(statuses[n].state == DONE for n in names)
    assert sum(statuses[n].interrupted for n in names) >= 1  # the ones running when the driver died


def test_cli_exit_codes_and_summary(tmp_path):
    manifest = fault_manifest(tmp_path, ["ok-a", "bad-b"])
    result = CliRunner().invoke(command, [str(manifest), "--no-progress"])
    assert result.exit_code == 5, result.output
    assert "quarantined bad-b: bad input" in result.output
    assert "outputs + quarantined = inputs: yes" in result.output
    result = CliRunner().invoke(command, [str(manifest), "--no-progress"])  # quarantined stays so
    assert result.exit_code == 5 and len(attempts(tmp_path / "marks", "bad-b")) == 1
    result = CliRunner().invoke(command, [str(manifest), "--no-progress", "--requeue-quarantined"])
    assert result.exit_code == 5 and "1 already finished" in result.output
    assert len(attempts(tmp_path / "marks", "bad-b")) == 2 and len(attempts(tmp_path / "marks", "ok-a")) == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text("bodies: [{preset: nobody}]\noutput: out\n")
    result = CliRunner().invoke(command, [str(bad)])
    assert result.exit_code == 3 and "unknown body preset 'nobody'" in result.output
    result = CliRunner().invoke(command, [str(tmp_path / "none.yaml")])
    assert result.exit_code == 3 and "no such manifest file" in result.output


def test_two_drivers_cannot_share_an_output_root(tmp_path):
    from bolt.model import BoltInputError

    with JobStore(tmp_path / "out"):
        with pytest.raises(BoltInputError, match="another bolt batch"):
            JobStore(tmp_path / "out").open()
