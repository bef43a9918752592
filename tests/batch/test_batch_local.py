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

from bolt.batch import DONE, QUARANTINED, Job, JobStore, LocalExecutor, RetryPolicy, run_batch, write_report
from bolt.batch.cli import command

REPO = Path(__file__).resolve().parents[2]


def run_local(jobs, root, *, workers=2, timeout=None, policy=RetryPolicy(), **executor):
    with JobStore(root, policy) as store, LocalExecutor(workers, **executor) as pool:
        run_batch(jobs, store, pool, timeout=timeout, poll_seconds=0.05)
        return store.census(jobs), {j.job_id: store.status(j.job_id) for j in jobs}


def wait_for(condition, seconds=300.0):
    """Wait until ``condition()`` holds (generous: it returns as soon as it does); its last value."""
    deadline = time.monotonic() + seconds
    while not (value := condition()) and time.monotonic() < deadline:
        time.sleep(0.05)
    return value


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
    # each job waits for the other to be running (however slowly the workers start): one worker
    # running them in turn would leave the first alone until meet_seconds
    marks = tmp_path / "marks"
    jobs = fault_jobs(["meet-a", "meet-b"], marks, meet=2, meet_seconds=300)
    census, _ = run_local(jobs, tmp_path / "out", workers=2)
    assert census["done"] == 2
    assert [(marks / f"{j.job_id}.meet").read_text() for j in jobs] == ["met\n", "met\n"]
    assert attempts(marks, "meet-a") != attempts(marks, "meet-b")  # two processes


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
        if wait_for(lambda: attempts(marks, "hang1-a")):
            os.kill(attempts(marks, "hang1-a")[0], signal.SIGKILL)

    import threading

    killer = threading.Thread(target=kill_when_started)
    killer.start()
    census, statuses = run_local(jobs, tmp_path / "out", timeout=None)
    killer.join()
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["hang1-a"].attempts] == ["crash", "done"]


def test_a_hung_job_is_killed_at_the_timeout(tmp_path):
    # the retries start in freshly spawned workers: their start-up does not count toward the 1.5 s
    jobs = fault_jobs(["hang1-a", "hang-b", "ok-c"], tmp_path / "marks")
    census, statuses = run_local(jobs, tmp_path / "out", timeout=1.5)
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["hang1-a"].attempts] == ["timeout", "done"]
    assert statuses["hang-b"].state == QUARANTINED and "timed out" in statuses["hang-b"].reason
    assert "still running after 1.5 s" in statuses["hang-b"].reason
    assert all(a["seconds"] >= 1.5 for a in statuses["hang-b"].attempts)  # killed at the timeout, not before
    assert wait_dead(attempts(tmp_path / "marks", "hang-b")) == []  # the hung workers are gone


def test_the_timeout_counts_from_the_jobs_start_not_the_workers_start_up(tmp_path):
    # the job's module takes 4 s to import in each new worker (a slow start-up); the job itself is
    # instant: a 2 s timeout must not kill it
    from tests.batch.slow_start_job import IMPORT_SECONDS, TARGET

    jobs = [Job(j.job_id, TARGET, j.spec, body=j.body) for j in fault_jobs(["ok-a"], tmp_path / "marks")]
    census, statuses = run_local(jobs, tmp_path / "out", workers=1, timeout=IMPORT_SECONDS / 2)
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["ok-a"].attempts] == ["done"]
    assert statuses["ok-a"].attempts[0]["seconds"] >= IMPORT_SECONDS  # the attempt did include the start-up


def test_a_worker_that_never_starts_its_job_is_killed_at_the_startup_timeout(tmp_path):
    from tests.batch.slow_start_job import IMPORT_SECONDS, TARGET

    jobs = [Job(j.job_id, TARGET, j.spec, body=j.body) for j in fault_jobs(["ok-a"], tmp_path / "marks")]
    census, statuses = run_local(jobs, tmp_path / "out", workers=1, timeout=None,
                                 startup_timeout=IMPORT_SECONDS / 4)
    st = statuses["ok-a"]
    assert st.state == QUARANTINED and [a["outcome"] for a in st.attempts] == ["timeout", "timeout"]
    assert "had not started after 1 s" in st.reason and census["ok"]
    assert attempts(tmp_path / "marks", "ok-a") == []  # the job function never ran


def test_driver_killed_and_resumed_loses_nothing_and_repeats_only_interrupted_jobs(tmp_path):
    # two quick jobs finish; the driver is killed while two gate jobs are held running (two wait)
    names = ["ok-0", "ok-1", "gate-2", "gate-3", "gate-4", "gate-5"]
    manifest = fault_manifest(tmp_path, names)
    finished_before = kill_driver_mid_batch(manifest, after_done=2, running=["gate-2", "gate-3"])
    assert finished_before == {"ok-0", "ok-1"}
    assert wait_dead([p for n in names for p in attempts(tmp_path / "marks", n)]) == []  # died with the driver
    assert sorted(p.name for p in (tmp_path / "out" / "jobs").iterdir() if not p.name.startswith(".")) == [
        "ok-0", "ok-1"]  # the interrupted ones left no folder in place

    (tmp_path / "marks" / "gate").write_text("")
    result = CliRunner().invoke(command, [str(manifest), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "2 already finished" in result.output and "4 jobs finished in this run" in result.output
    with JobStore(tmp_path / "out") as store:
        jobs = fault_jobs(names, tmp_path / "marks")
        census = store.census(jobs)
        statuses = {j.job_id: store.status(j.job_id) for j in jobs}
    assert_nothing_lost(tmp_path / "out", census, statuses)
    for n in finished_before:  # finished jobs were not run again
        assert len(attempts(tmp_path / "marks", n)) == 1
    assert all(statuses[n].state == DONE for n in names)
    assert statuses["gate-2"].interrupted == statuses["gate-3"].interrupted == 1  # running when the driver died
    assert statuses["gate-2"].attempts[0]["outcome"] == "done"  # an interruption is no failed attempt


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


def test_characters_that_fail_their_quality_gates_are_counted_failed_and_exit_6(tmp_path):
    """A job that ran but made a character failing its gates is done (not retried: the fit's
    own ladder retried it), listed as failed in the report with the pass rate, and the batch
    exits 6."""
    import csv
    import json

    manifest = fault_manifest(tmp_path, ["ok-a", "ugly-b", "ok-c"])
    result = CliRunner().invoke(command, [str(manifest), "--no-progress"])
    assert result.exit_code == 6, result.output
    assert "quality gates: 2 of 3 done jobs passed (67 %); failed: ugly-b" in result.output
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["quality"] == {"judged": 3, "passed": 2, "failed": ["ugly-b"], "pass_rate": 2 / 3}
    rows = {r["job_id"]: r for r in csv.DictReader((tmp_path / "out" / "report.csv").open())}
    assert rows["ugly-b"]["quality"] == "FAIL" and "self_intersections" in rows["ugly-b"]["quality_failures"]
    assert rows["ok-a"]["quality"] == "pass"
    assert len(attempts(tmp_path / "marks", "ugly-b")) == 1


def test_cli_help_documents_every_exit_code():
    result = CliRunner().invoke(command, ["--help"])
    assert result.exit_code == 0
    text = result.output
    assert "Exit codes:" in text
    lines = {line.split()[0]: line for line in text.splitlines()[text.splitlines().index("  Exit codes:") + 1:]
             if line.strip()[:1].isdigit()}
    assert sorted(lines) == ["0", "1", "2", "3", "4", "5", "6"]
    assert "quality gates" in lines["6"]
    assert "quarantined" in lines["5"] and "bad manifest" in lines["3"]


def test_two_drivers_cannot_share_an_output_root(tmp_path):
    from bolt.model import BoltInputError

    with JobStore(tmp_path / "out"):
        with pytest.raises(BoltInputError, match="another bolt batch"):
            JobStore(tmp_path / "out").open()
