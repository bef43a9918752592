"""The Ray backend on a real cluster started by this module (``ray start --head``, 2 CPUs, 127.0.0.1):
the same faults as the local executor, each ending with outputs + quarantined = inputs."""

import os
import signal
import socket
import subprocess
import tempfile
import threading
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

from bolt.batch import DONE, QUARANTINED, JobStore, RetryPolicy, run_batch
from bolt.batch.cli import command

ray = pytest.importorskip("ray")
REPO = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster():
    """A one-node Ray cluster for this module; its address.  Stopped (its process group killed) after."""
    import shutil
    import sys

    ray_bin = shutil.which("ray", path=str(Path(sys.executable).parent)) or "ray"
    temp = tempfile.mkdtemp(prefix="bolt-ray-", dir="/tmp")  # short: Ray's socket paths must fit 107 bytes
    port = _free_port()
    log = open(Path(temp) / "start.log", "w")
    head = subprocess.Popen(
        [ray_bin, "start", "--head", "--block", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
         "--num-gpus=0", "--disable-usage-stats", "--include-dashboard=false", f"--temp-dir={temp}"],
        stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        env={**os.environ, "PYTHONPATH": str(REPO), "RAY_USAGE_STATS_ENABLED": "0"})
    try:
        deadline = time.monotonic() + 600  # generous: a loaded machine starts Ray slowly
        while "Ray runtime started" not in (Path(temp) / "start.log").read_text():
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail("ray start failed:\n" + (Path(temp) / "start.log").read_text()[-3000:])
            time.sleep(0.2)
        yield f"127.0.0.1:{port}"
    finally:
        if ray.is_initialized():
            ray.shutdown()
        try:
            os.killpg(head.pid, signal.SIGTERM)  # the group ray start made: gcs, raylet, workers
            head.wait(3)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
        try:
            os.killpg(head.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        head.wait()
        log.close()
        shutil.rmtree(temp, ignore_errors=True)


def run_ray(jobs, root, address, *, timeout=None, policy=RetryPolicy(), **executor):
    from bolt.batch.ray_backend import RayExecutor

    with JobStore(root, policy) as store, RayExecutor(address, **executor) as executor:
        run_batch(jobs, store, executor, timeout=timeout, poll_seconds=0.05)
        return store.census(jobs), {j.job_id: store.status(j.job_id) for j in jobs}


def test_task_resources_ask_for_a_gpu_when_the_cluster_has_gpus():
    from bolt.batch.ray_backend import task_resources

    assert task_resources({"CPU": 64.0, "GPU": 8.0}) == ({"num_gpus": 1, "num_cpus": 1}, 8)
    assert task_resources({"CPU": 2.0}) == ({"num_cpus": 1}, 2)
    assert task_resources({"CPU": 2.0}, slots=5) == ({"num_cpus": 1}, 5)


def test_small_batch_completes_on_ray_and_a_rerun_skips_it(cluster, tmp_path):
    jobs = fault_jobs([f"ok-{i}" for i in range(4)], tmp_path / "marks")
    census, statuses = run_ray(jobs, tmp_path / "out", cluster)
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert census["done"] == 4 and all(s.attempts[0]["backend"] == "ray" for s in statuses.values())
    census, _ = run_ray(jobs, tmp_path / "out", cluster)
    assert census["done"] == 4
    assert all(len(attempts(tmp_path / "marks", j.job_id)) == 1 for j in jobs)


def test_ray_worker_killed_with_sigkill_mid_job_is_retried(cluster, tmp_path):
    marks = tmp_path / "marks"
    jobs = fault_jobs(["hang1-a", "crash1-b", "crash-c", "ok-d"], marks)

    def kill_when_started():  # SIGKILL from outside, while the job runs (it hangs: no hurry)
        deadline = time.monotonic() + 600
        while not attempts(marks, "hang1-a") and time.monotonic() < deadline:
            time.sleep(0.05)
        if attempts(marks, "hang1-a"):
            os.kill(attempts(marks, "hang1-a")[0], signal.SIGKILL)

    killer = threading.Thread(target=kill_when_started)
    killer.start()
    census, statuses = run_ray(jobs, tmp_path / "out", cluster, timeout=None)
    killer.join()
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["hang1-a"].attempts] == ["crash", "done"]
    assert [x["outcome"] for x in statuses["crash1-b"].attempts] == ["crash", "done"]
    assert statuses["crash-c"].state == QUARANTINED and statuses["crash-c"].crashes == 2
    assert "WorkerCrashedError" in statuses["crash-c"].reason


def test_ray_job_that_raises_is_retried_then_quarantined(cluster, tmp_path):
    jobs = fault_jobs(["raise1-a", "raise-b", "bad-c"], tmp_path / "marks")
    census, statuses = run_ray(jobs, tmp_path / "out", cluster, policy=RetryPolicy(retries=1))
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert statuses["raise1-a"].state == DONE and len(statuses["raise1-a"].attempts) == 2
    assert statuses["raise-b"].state == QUARANTINED and len(attempts(tmp_path / "marks", "raise-b")) == 2
    assert statuses["bad-c"].state == QUARANTINED and len(statuses["bad-c"].attempts) == 1


def test_ray_job_that_hangs_is_killed_at_the_timeout(cluster, tmp_path):
    # the retries start in fresh Ray workers (the hung ones were killed): their start-up does not
    # count toward the 3 s, only the job's own run does
    jobs = fault_jobs(["hang1-a", "hang-b"], tmp_path / "marks")
    census, statuses = run_ray(jobs, tmp_path / "out", cluster, timeout=3)
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["hang1-a"].attempts] == ["timeout", "done"]
    assert statuses["hang-b"].state == QUARANTINED and "still running after 3 s" in statuses["hang-b"].reason
    assert all(a["seconds"] >= 3 for a in statuses["hang-b"].attempts)
    hung = attempts(tmp_path / "marks", "hang-b") + attempts(tmp_path / "marks", "hang1-a")[:1]
    assert wait_dead(hung) == []  # the cancelled tasks' worker processes were killed


def test_ray_timeout_counts_from_the_jobs_start_not_the_workers_start_up(cluster, tmp_path):
    # the job's module takes 4 s to import in a Ray worker; the job is instant: a 2 s timeout holds
    from tests.batch.slow_start_job import IMPORT_SECONDS, TARGET

    from bolt.batch import Job

    jobs = [Job(j.job_id, TARGET, j.spec, body=j.body) for j in fault_jobs(["ok-a"], tmp_path / "marks")]
    census, statuses = run_ray(jobs, tmp_path / "out", cluster, timeout=IMPORT_SECONDS / 2)
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert [x["outcome"] for x in statuses["ok-a"].attempts] == ["done"]
    assert statuses["ok-a"].attempts[0]["seconds"] >= IMPORT_SECONDS


def test_ray_driver_killed_and_resumed_loses_nothing(cluster, tmp_path):
    # two quick jobs finish; the driver is killed while two gate jobs are held running (two wait)
    names = ["ok-0", "ok-1", "gate-2", "gate-3", "gate-4", "gate-5"]
    manifest = fault_manifest(tmp_path, names)
    finished_before = kill_driver_mid_batch(manifest, "--ray", cluster, after_done=2, running=["gate-2", "gate-3"])
    assert finished_before == {"ok-0", "ok-1"}
    first_driver_pids = {p for n in names for p in attempts(tmp_path / "marks", n)}
    assert wait_dead(first_driver_pids) == []  # Ray killed the dead driver's tasks
    (tmp_path / "marks" / "gate").write_text("")
    result = CliRunner().invoke(command, [str(manifest), "--no-progress", "--ray", cluster])
    assert result.exit_code == 0, result.output
    assert "2 already finished" in result.output
    with JobStore(tmp_path / "out") as store:
        jobs = fault_jobs(names, tmp_path / "marks")
        census = store.census(jobs)
        statuses = {j.job_id: store.status(j.job_id) for j in jobs}
    assert_nothing_lost(tmp_path / "out", census, statuses)
    assert all(statuses[n].state == DONE for n in names)
    for n in finished_before:
        assert len(attempts(tmp_path / "marks", n)) == 1


def test_ray_body_job_rerun_gives_byte_identical_outputs(cluster, tmp_path):
    from bolt.batch import load_manifest
    from bolt.batch.ray_backend import RayExecutor

    (tmp_path / "m.yaml").write_text("output: out\nbodies: [child]\nsettings: {png_height: 96}\n")
    m = load_manifest(tmp_path / "m.yaml")
    folder = m.output / "jobs" / "child"
    with JobStore(m.output) as store, RayExecutor(cluster) as executor:
        run_batch(m.jobs(), store, executor, timeout=600)
        assert store.status("child").state == DONE, store.status("child").reason
        before = {p.name: p.read_bytes() for p in folder.iterdir()}
        store.status_path("child").unlink()  # forget it was done: the same worker runs it again
        assert [j.job_id for j in run_batch(m.jobs(), store, executor, timeout=600)] == ["child"]
        after = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert sorted(before) == ["body.glb", "body.png", "measurements.json"] and before == after
