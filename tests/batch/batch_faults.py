"""Test-only job kind for the batch tests: jobs that succeed, raise, crash (SIGKILL) or hang.

Workers import it by name (``tests.batch.batch_faults:fault_job``), so the repository root must be on the
workers' ``sys.path``: spawned local workers inherit the driver's; a Ray cluster gets it by PYTHONPATH.

A job's behaviour is the first word of its body name:

    ok      write out.txt and return
    slow    sleep settings["sleep"] seconds, then as ok
    raise1  raise on the first attempt, then as ok         raise   raise every time
    crash1  SIGKILL itself on the first attempt, then ok   crash   SIGKILL itself every time
    hang1   sleep an hour on the first attempt, then ok    hang    sleep an hour every time
    bad     raise a BoltInputError (deterministic: not retried)

Every attempt appends a line ``<pid>`` to ``settings["marks"]/<job id>.attempts`` before doing
anything, so a test can count executions and find a worker's pid.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from bolt.batch import Job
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
    if mode == "raise" or (mode == "raise1" and first):
        raise RuntimeError(f"injected failure on attempt {attempt}")
    if mode == "bad":
        raise BoltInputError("injected bad input", element=f"body {spec['body']['name']!r}", fix="none: a test")
    if mode == "crash" or (mode == "crash1" and first):
        os.kill(os.getpid(), signal.SIGKILL)
    if mode == "hang" or (mode == "hang1" and first):
        time.sleep(3600)
    t0 = time.perf_counter()
    if mode == "slow":
        time.sleep(float(settings.get("sleep", 1.0)))
    (out_dir / "partial.txt").unlink()
    (out_dir / "out.txt").write_text(f"{spec['job_id']}\n")
    return {"metrics": {"attempt": attempt}, "times": {"work": time.perf_counter() - t0}, "files": ["out.txt"]}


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
