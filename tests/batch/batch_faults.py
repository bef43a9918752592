"""Test-only job kind for the batch tests: jobs that succeed, raise, crash (SIGKILL) or hang.

Workers import it by name (``tests.batch.batch_faults:fault_job``), so the repository root must be on the
workers' ``sys.path``: spawned local workers inherit the driver's; a Ray cluster gets it by PYTHONPATH.

A job's behaviour is the first word of its body name:

    ok      write out.txt and return
    raise1  raise on the first attempt, then as ok         raise   raise every time
    crash1  SIGKILL itself on the first attempt, then ok   crash   SIGKILL itself every time
    hang1   sleep an hour on the first attempt, then ok    hang    sleep an hour every time
    bad     raise a BoltInputError (deterministic: not retried)
    meet    wait (up to settings["meet_seconds"], default 600 s) until settings["meet"] jobs of this
            kind are running at once, append "met" or "alone" to <job id>.meet, then as ok
    gate    wait until the file settings["marks"]/gate exists (up to an hour), then as ok
    ugly    as ok, but its result says the character failed its quality gates

``settings["fail"]`` (``"raise"``, ``"crash"`` or ``"hang"``) makes every job fail that way, whatever
its name, after it wrote its partial file (a re-run that fails, with the same names).

No behaviour depends on how fast the machine is: a test that needs jobs to overlap makes them wait
for each other (``meet``), one that needs a job still running holds it at a gate (``gate``).

Every attempt appends a line ``<pid>`` to ``settings["marks"]/<job id>.attempts`` before doing
anything, so a test can count executions and find a worker's pid.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from bolt.batch import DONE, QUARANTINED, Job
from bolt.model import BoltInputError

TARGET = "tests.batch.batch_faults:fault_job"


def fault_job(spec: dict, out_dir: Path) -> dict:
    settings = spec["settings"]
    marks = Path(settings["marks"])
    with open(marks / f"{spec['job_id']}.attempts", "a") as fh:
        fh.write(f"{os.getpid()}\n")
    attempt = len((marks / f"{spec['job_id']}.attempts").read_text().split())
    mode = spec["body"]["name"].split("-")[0]
    (out_dir / "partial.txt").write_text("an attempt in progress\n")  # must never be seen as an output
    first = attempt == 1
    fail = settings.get("fail")
    if fail == "raise":
        raise RuntimeError(f"injected failure on attempt {attempt}")
    if fail == "crash":
        os.kill(os.getpid(), signal.SIGKILL)
    if fail == "hang":
        time.sleep(3600)
    if mode == "raise" or (mode == "raise1" and first):
        raise RuntimeError(f"injected failure on attempt {attempt}")
    if mode == "bad":
        raise BoltInputError("injected bad input", element=f"body {spec['body']['name']!r}", fix="none: a test")
    if mode == "crash" or (mode == "crash1" and first):
        os.kill(os.getpid(), signal.SIGKILL)
    if mode == "hang" or (mode == "hang1" and first):
        time.sleep(3600)
    if mode == "meet":
        _meet(marks, spec["job_id"], int(settings.get("meet", 2)), float(settings.get("meet_seconds", 600)))
    if mode == "gate":
        deadline = time.monotonic() + 3600
        while not (marks / "gate").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
    t0 = time.perf_counter()
    (out_dir / "partial.txt").unlink()
    (out_dir / "out.txt").write_text(f"{spec['job_id']}\n")
    result = {"metrics": {"attempt": attempt}, "times": {"work": time.perf_counter() - t0}, "files": ["out.txt"]}
    if mode == "ugly":
        result["quality"] = {"passed": False, "attempts": 3, "failures": ["tee: self_intersections 4 > 0"]}
    elif mode == "ok":
        result["quality"] = {"passed": True, "attempts": 1, "failures": []}
    return result


def _meet(marks: Path, job_id: str, count: int, seconds: float) -> None:
    """Wait until ``count`` meet jobs run at once (each holds a ``.running`` file while it waits)."""
    running = marks / f"{job_id}.running"
    running.write_text(f"{os.getpid()}\n")
    deadline = time.monotonic() + seconds
    met = False
    while time.monotonic() < deadline:
        if len(list(marks.glob("*.running"))) + len(list(marks.glob("*.left"))) >= count:
            met = True
            break
        time.sleep(0.02)
    (marks / f"{job_id}.left").write_text("")  # it was there: a partner that looks later still counts it
    running.unlink()
    with open(marks / f"{job_id}.meet", "a") as fh:
        fh.write("met\n" if met else "alone\n")


def fault_jobs(names, marks: Path, **settings) -> list[Job]:
    """Jobs of the fault kind, one per name (the name says what it does)."""
    marks.mkdir(parents=True, exist_ok=True)
    settings = {"marks": str(marks), **settings}
    return [Job(n, TARGET, {"job_id": n, "body": {"name": n}, "outfit": None, "settings": settings}, body=n)
            for n in names]


def attempts(marks: Path, job_id: str) -> list[int]:
    """The pids of every attempt of ``job_id`` so far, in order."""
    path = marks / f"{job_id}.attempts"
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def alive(pid: int) -> bool:
    """True if process ``pid`` runs (a zombie waiting for its reaper does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def wait_dead(pids, seconds: float = 120.0) -> list[int]:
    """The pids still alive after up to ``seconds`` (generous: it returns as soon as they are dead)."""
    deadline = time.monotonic() + seconds
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [p for p in pids if alive(p)]


def assert_nothing_lost(root: Path, census: dict, statuses: dict) -> None:
    """outputs + quarantined = inputs; no temporaries; every output complete; no output for quarantined."""
    assert census["ok"], census
    assert census["done"] + census["quarantined"] == census["inputs"]
    assert sorted(p.name for p in (root / "jobs").iterdir()) == sorted(
        i for i, s in statuses.items() if s.state == DONE)
    for job_id, st in statuses.items():
        folder = root / "jobs" / job_id
        if st.state == DONE:
            assert sorted(os.listdir(folder)) == ["out.txt"]  # the attempt's partial file never shows
            assert (folder / "out.txt").read_text() == f"{job_id}\n"
        else:
            assert st.state == QUARANTINED and st.reason and not folder.exists()


def fault_manifest(tmp_path, names, timeout="null", **settings) -> Path:
    """A manifest of fault jobs (one per name) writing to out/ beside it (no timeout unless given)."""
    bodies = "\n".join(f"  - {{name: {n}, phenotype: {{}}}}" for n in names)
    settings = json.dumps({"marks": str(tmp_path / "marks"), **settings})
    (tmp_path / "marks").mkdir(exist_ok=True)
    path = tmp_path / "manifest.yaml"
    path.write_text(f"job: tests.batch.batch_faults:fault_job\noutput: out\ntimeout: {timeout}\nworkers: 2\n"
                    f"settings: {settings}\nbodies:\n{bodies}\n")
    return path


def done_jobs(root: Path) -> set[str]:
    """Ids of the jobs whose status file says done."""
    status = root / "status"
    files = status.glob("*.json") if status.exists() else []
    return {p.stem for p in files if json.loads(p.read_text())["state"] == DONE}


def kill_driver_mid_batch(manifest: Path, *args: str, after_done: int = 2, running=(), until=None,
                          env=None) -> set[str]:
    """Start ``bolt batch MANIFEST ARGS`` as a process, SIGKILL it once ``after_done`` jobs are done
    and every job of ``running`` has started (gate jobs: they are still running then), and
    ``until()`` (if given) holds.

    Returns the ids of the jobs done when it died.
    """
    repo = Path(__file__).resolve().parents[2]
    path = [str(repo)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path), **(env or {})}
    driver = subprocess.Popen([sys.executable, "-c", "from bolt.batch.cli import command; command()",
                               str(manifest), "--no-progress", *args], env=env, cwd=manifest.parent,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    root = manifest.parent / "out"
    marks = manifest.parent / "marks"
    deadline = time.monotonic() + 600

    def ready():
        return (len(done_jobs(root)) >= after_done and all(attempts(marks, j) for j in running)
                and (until is None or until()))

    try:
        while time.monotonic() < deadline and not ready() and driver.poll() is None:
            time.sleep(0.05)
    finally:
        driver.kill()
        driver.wait()
    return done_jobs(root)
