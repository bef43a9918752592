"""The job store: one output folder and one status file per job, so a batch resumes without loss
or duplication.

Layout under the output root::

    jobs/<job id>/         the job's outputs, moved into place by one rename when complete
    jobs/.tmp-*            an attempt in progress (swept away when a driver opens the store)
    status/<job id>.json   state, attempts (times, outcome, reason, host), the job's result
    .batch.lock            held (flock) by the one driver working on this root

States: ``pending`` (no status yet), ``running`` (an attempt was started; if the driver died,
the next driver starts it again without counting it), ``failed`` (will be retried),
``done`` (outputs in ``jobs/<id>``) and ``quarantined`` (given up, with its reason).

Policy (:class:`RetryPolicy`): an exception is retried up to ``retries`` times; a crash (the
worker process died) or a timeout (the worker was killed) counts as a crash, and a job that
crashed ``max_crashes`` times is quarantined at once; a :class:`~bolt.model.BoltInputError`
is deterministic and quarantines the job on the first attempt.  Invariant, always, once a batch
has run to its end: ``done + quarantined == inputs``.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Self

from ..io import write_text_atomic
from ..model import BoltInputError

PENDING, RUNNING, FAILED, DONE, QUARANTINED = "pending", "running", "failed", "done", "quarantined"
CRASH_OUTCOMES = ("crash", "timeout")


@dataclass(frozen=True)
class RetryPolicy:
    """When to try a job again.

    Attributes:
        retries: attempts after the first one for a job that raised (default 2).
        max_crashes: crashes (worker died, or killed at the timeout) that quarantine a job (default 2).
    """

    retries: int = 2
    max_crashes: int = 2


def spec_digest(spec: dict) -> str:
    """A digest of a job's spec: a changed manifest entry makes a finished job run again."""
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]


@dataclass
class JobStatus:
    """A job's status file."""

    job_id: str
    state: str = PENDING
    spec_digest: str = ""
    attempts: list[dict] = field(default_factory=list)
    interrupted: int = 0
    result: dict | None = None
    reason: str | None = None

    @property
    def crashes(self) -> int:
        return sum(a["outcome"] in CRASH_OUTCOMES for a in self.attempts)

    @property
    def errors(self) -> int:
        return sum(a["outcome"] == "error" for a in self.attempts)

    def to_dict(self) -> dict:
        return {"job_id": self.job_id, "state": self.state, "spec_digest": self.spec_digest,
                "attempts": self.attempts, "interrupted": self.interrupted, "result": self.result,
                "reason": self.reason}


class JobStore:
    """The output root of one batch.  Use as a context manager: it holds the root's lock.

    Args:
        root: the output folder.
        policy: the retry policy.
    """

    def __init__(self, root: str | os.PathLike, policy: RetryPolicy = RetryPolicy()) -> None:
        self.root = Path(root).resolve()
        self.policy = policy
        self.jobs_dir = self.root / "jobs"
        self.status_dir = self.root / "status"
        self._lock_fh = None

    # -- lifetime -------------------------------------------------------------------------------
    def __enter__(self) -> Self:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def open(self) -> None:
        """Take the root's lock and sweep away what killed attempts left behind."""
        self.jobs_dir.mkdir(parents=True, exist_ok=True)
        self.status_dir.mkdir(parents=True, exist_ok=True)
        fh = open(self.root / ".batch.lock", "a+")  # noqa: SIM115  (held until close())
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            raise BoltInputError("another bolt batch is working on this output folder", file=str(self.root),
                                 fix="wait for it to finish, or give another --out") from None
        self._lock_fh = fh
        for leftover in self.jobs_dir.glob(".tmp-*"):
            shutil.rmtree(leftover, ignore_errors=True)
        for leftover in self.jobs_dir.glob(".trash-*"):
            shutil.rmtree(leftover, ignore_errors=True)

    def close(self) -> None:
        if self._lock_fh is not None:
            fcntl.flock(self._lock_fh, fcntl.LOCK_UN)
            self._lock_fh.close()
            self._lock_fh = None

    # -- paths and status -------------------------------------------------------------------------
    def job_dir(self, job_id: str) -> Path:
        return self.jobs_dir / job_id

    def tmp_dir(self, job_id: str, attempt: int) -> Path:
        """The private folder attempt ``attempt`` of ``job_id`` writes into before its rename."""
        return self.jobs_dir / f".tmp-{attempt}-{job_id}"

    def status_path(self, job_id: str) -> Path:
        return self.status_dir / f"{job_id}.json"

    def status(self, job_id: str) -> JobStatus:
        path = self.status_path(job_id)
        if not path.is_file():
            return JobStatus(job_id)
        d = json.loads(path.read_text())
        return JobStatus(d["job_id"], d["state"], d.get("spec_digest", ""), list(d.get("attempts", [])),
                         int(d.get("interrupted", 0)), d.get("result"), d.get("reason"))

    def _write(self, st: JobStatus) -> None:
        write_text_atomic(self.status_path(st.job_id), json.dumps(st.to_dict(), indent=1) + "\n")

    # -- resume -----------------------------------------------------------------------------------
    def plan(self, jobs: Iterable) -> list:
        """The jobs that still have to run, in order; tidies each job's state on the way.

        ``done`` jobs whose folder is there (and whose spec has not changed) are skipped;
        ``quarantined`` ones too (unless their spec changed).  An interrupted ``running``
        attempt is not counted against the job.  A folder without a ``done`` status (a driver
        killed between the rename and the status write) is removed and the job runs again.
        """
        todo = []
        for job in jobs:
            if self.is_finished(job):
                continue
            st = self.status(job.job_id)
            digest = spec_digest(job.spec)
            if st.state != PENDING and st.spec_digest != digest:
                st = JobStatus(job.job_id)  # the manifest entry changed: start over
            if st.state == RUNNING:
                st.interrupted += 1
            if self.job_dir(job.job_id).exists():
                shutil.rmtree(self.job_dir(job.job_id))
            st.state = PENDING if not st.attempts else FAILED
            st.spec_digest = digest
            st.result = None
            self._write(st)
            todo.append(job)
        return todo

    def is_finished(self, job) -> bool:
        """True if ``job`` needs no more work: done (folder present) or quarantined, for this spec."""
        st = self.status(job.job_id)
        if st.spec_digest != spec_digest(job.spec):
            return False
        return (st.state == DONE and self.job_dir(job.job_id).is_dir()) or st.state == QUARANTINED

    def requeue_quarantined(self, jobs: Iterable) -> int:
        """Give quarantined jobs a fresh start (their attempts are forgotten).  Returns how many."""
        count = 0
        for job in jobs:
            st = self.status(job.job_id)
            if st.state == QUARANTINED:
                self._write(JobStatus(job.job_id, PENDING, spec_digest(job.spec)))
                count += 1
        return count

    # -- attempts ---------------------------------------------------------------------------------
    def start(self, job, backend: str) -> int:
        """Mark ``job`` running; returns the attempt number (1-based, across runs)."""
        st = self.status(job.job_id)
        st.state = RUNNING
        st.spec_digest = spec_digest(job.spec)
        self._write(st)
        return len(st.attempts) + 1

    def finish(self, job_id: str, event: dict, *, backend: str, started: float) -> JobStatus:
        """Record one attempt's outcome and decide: done, failed (retry) or quarantined.

        ``event``: ``{"outcome": "done"|"error"|"crash"|"timeout", "result"?, "error"?, "input_error"?,
        "seconds"?, "host"?, "pid"?}``; ``started``: the attempt's start (time.time()).
        """
        st = self.status(job_id)
        outcome = event["outcome"]
        attempt = {"attempt": len(st.attempts) + 1, "outcome": outcome, "backend": backend,
                   "started": started, "seconds": round(time.time() - started, 4),
                   "job_seconds": event.get("seconds"), "cpu_seconds": event.get("cpu_seconds"),
                   "host": event.get("host"), "pid": event.get("pid")}
        if outcome != "done":
            attempt["reason"] = event.get("error") or outcome
        st.attempts.append(attempt)
        if outcome != "done":  # a killed worker leaves its attempt's folder behind
            shutil.rmtree(self.tmp_dir(job_id, attempt["attempt"]), ignore_errors=True)
        if outcome == "done":
            st.state, st.result, st.reason = DONE, event.get("result") or {}, None
        else:
            st.reason = attempt["reason"]
            if event.get("input_error"):
                st.state = QUARANTINED
                st.reason = f"bad input (not retried): {st.reason}"
            elif st.crashes >= self.policy.max_crashes:
                st.state = QUARANTINED
                st.reason = f"crashed {st.crashes} times; last: {st.reason}"
            elif st.errors > self.policy.retries:
                st.state = QUARANTINED
                st.reason = f"failed {len(st.attempts)} attempts; last: {st.reason}"
            else:
                st.state = FAILED
        self._write(st)
        return st

    # -- accounting -------------------------------------------------------------------------------
    def census(self, jobs: Iterable) -> dict:
        """Count the jobs by state and check the invariant outputs + quarantined = inputs.

        Returns ``{"inputs", "done", "quarantined", "other", "folders", "stray", "ok"}``: ``folders``
        counts output folders of these jobs, ``stray`` folders under ``jobs/`` that belong to none
        (or are leftover temporaries); ``ok`` is the invariant.
        """
        ids = [j.job_id for j in jobs]
        states = [self.status(i).state for i in ids]
        done = sum(s == DONE and self.job_dir(i).is_dir() for s, i in zip(states, ids))
        quarantined = sum(s == QUARANTINED for s in states)
        folders = sum(self.job_dir(i).is_dir() for i in ids)
        known = set(ids)
        stray = sorted(p.name for p in self.jobs_dir.iterdir() if p.name not in known) if self.jobs_dir.exists() else []
        ok = done + quarantined == len(ids) and folders == done and not stray
        return {"inputs": len(ids), "done": done, "quarantined": quarantined,
                "other": len(ids) - done - quarantined, "folders": folders, "stray": stray, "ok": ok}
