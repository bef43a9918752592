"""The job store: one output folder and one status file per job, so a batch resumes without loss
or duplication.

Layout under the output root::

    jobs/<job id>/         the job's outputs, swapped into place in one step when complete
    jobs/.tmp-<n>-<id>/    attempt n in progress: the job writes <id>/ in there (swept away when
                           a driver opens the store)
    status/<job id>.json   state, attempts (times, outcome, reason, host), the job's result and
                           the sha256 of every output file; written atomically (temp + rename)
    .batch.lock            held (flock) by the one driver working on this root

States: ``pending`` (no status yet), ``running`` (an attempt was started; if the driver died,
the next driver starts it again without counting it), ``failed`` (will be retried),
``done`` (outputs in ``jobs/<id>``, matching their checksums) and ``quarantined`` (given up, with
its reason).  A status file that cannot be read (truncated, garbage) means "state unknown": the
store warns, naming the file, and the job runs again.  A done job whose folder no longer matches
its checksums (a file deleted, modified or added) is *damaged*: the census says so, and a resume
runs the job again.

A job's folder is only ever replaced by a complete new one, in one step: a re-run that fails or
is killed leaves the earlier folder as it was (a quarantined job may so keep an earlier output;
the census counts it as ``kept``).  Only a damaged folder is removed when its job is planned again.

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
import logging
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
STATES = (PENDING, RUNNING, FAILED, DONE, QUARANTINED)
CRASH_OUTCOMES = ("crash", "timeout")

log = logging.getLogger("bolt.batch")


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
    checksums: dict[str, str] | None = None  # a done job's output files: relative path -> sha256

    @property
    def crashes(self) -> int:
        return sum(a["outcome"] in CRASH_OUTCOMES for a in self.attempts)

    @property
    def errors(self) -> int:
        return sum(a["outcome"] == "error" for a in self.attempts)

    def to_dict(self) -> dict:
        return {"job_id": self.job_id, "state": self.state, "spec_digest": self.spec_digest,
                "attempts": self.attempts, "interrupted": self.interrupted, "result": self.result,
                "reason": self.reason, "checksums": self.checksums}

    @classmethod
    def from_dict(cls, d, job_id: str) -> JobStatus:
        """The status a status file's JSON describes; ValueError if it is not a status of ``job_id``."""
        if not isinstance(d, dict):
            raise ValueError("not a JSON object")
        if d.get("job_id") != job_id:
            raise ValueError(f"it is the status of {d.get('job_id')!r}")
        if d.get("state") not in STATES:
            raise ValueError(f"unknown state {d.get('state')!r}")
        attempts = d.get("attempts", [])
        if not isinstance(attempts, list) or not all(
                isinstance(a, dict) and isinstance(a.get("outcome"), str) for a in attempts):
            raise ValueError("attempts is not a list of attempts")
        interrupted = d.get("interrupted", 0)
        if isinstance(interrupted, bool) or not isinstance(interrupted, int):
            raise ValueError("interrupted is not a count")
        result, reason, checksums = d.get("result"), d.get("reason"), d.get("checksums")
        if result is not None and not isinstance(result, dict):
            raise ValueError("result is not an object")
        if reason is not None and not isinstance(reason, str):
            raise ValueError("reason is not text")
        if checksums is not None and not (isinstance(checksums, dict) and all(
                isinstance(k, str) and isinstance(v, str) for k, v in checksums.items())):
            raise ValueError("checksums is not an object of file: sha256")
        digest = d.get("spec_digest", "")
        if not isinstance(digest, str):
            raise ValueError("spec_digest is not text")
        return cls(job_id, d["state"], digest, list(attempts), interrupted, result, reason, checksums)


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
        self.warnings: list[str] = []  # what this store found wrong (unreadable status, damaged folders)
        self._hashes: dict[str, tuple[tuple, str]] = {}  # path -> (stat signature, sha256)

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
        self._put_back_replaced_folders()
        for leftover in self.jobs_dir.glob(".tmp-*"):
            shutil.rmtree(leftover, ignore_errors=True)
        for leftover in self.jobs_dir.glob(".trash-*"):
            shutil.rmtree(leftover, ignore_errors=True)

    def _put_back_replaced_folders(self) -> None:
        """A worker killed between parking a job's old folder and renaming the new one into place
        (filesystems that cannot swap two folders in one step) left the old one parked: put it back."""
        from .worker import PREVIOUS

        parked = []
        for scratch in self.jobs_dir.glob(".tmp-*"):
            number, sep, job_id = scratch.name[len(".tmp-"):].partition("-")
            if sep and number.isdigit() and (scratch / PREVIOUS).is_dir():
                parked.append((job_id, scratch / PREVIOUS))
        for trash in self.jobs_dir.glob(".trash-*"):  # commit_dir without an attempt folder
            parts = trash.name[len(".trash-"):].rsplit("-", 2)
            if len(parts) == 3 and trash.is_dir():
                parked.append((parts[0], trash))
        for job_id, folder in parked:
            final = self.job_dir(job_id)
            if not final.exists():
                os.rename(folder, final)
                self._warn(f"put back {final}: the attempt that was replacing it died half-way")

    def close(self) -> None:
        if self._lock_fh is not None:
            fcntl.flock(self._lock_fh, fcntl.LOCK_UN)
            self._lock_fh.close()
            self._lock_fh = None

    # -- paths and status -------------------------------------------------------------------------
    def job_dir(self, job_id: str) -> Path:
        return self.jobs_dir / job_id

    def scratch_dir(self, job_id: str, attempt: int) -> Path:
        """Attempt ``attempt``'s private folder beside the job folders (swept away if it dies)."""
        return self.jobs_dir / f".tmp-{attempt}-{job_id}"

    def tmp_dir(self, job_id: str, attempt: int) -> Path:
        """The folder attempt ``attempt`` of ``job_id`` writes into, inside its scratch folder;
        swapped with ``jobs/<id>`` when the attempt succeeds."""
        return self.scratch_dir(job_id, attempt) / job_id

    def status_path(self, job_id: str) -> Path:
        return self.status_dir / f"{job_id}.json"

    def status(self, job_id: str) -> JobStatus:
        """The job's status; a status file that cannot be read gives a ``pending`` status (state
        unknown: the job runs again) and a warning naming the file."""
        path = self.status_path(job_id)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return JobStatus(job_id)
        try:
            return JobStatus.from_dict(json.loads(data.decode("utf-8")), job_id)
        except UnicodeDecodeError:
            problem = "not UTF-8 text"
        except json.JSONDecodeError as err:
            problem = f"not valid JSON: {err}"
        except ValueError as err:
            problem = str(err)
        self._warn(f"status file {path} is unreadable ({problem}): the state of job {job_id} is unknown, "
                   "so it runs again")
        return JobStatus(job_id)

    def _write(self, st: JobStatus) -> None:
        write_text_atomic(self.status_path(st.job_id), json.dumps(st.to_dict(), indent=1) + "\n")

    def _warn(self, message: str) -> None:
        if message not in self.warnings:
            self.warnings.append(message)
            log.warning(message)

    # -- checksums --------------------------------------------------------------------------------
    def _sha256(self, path: Path) -> str:
        from .worker import sha256_file

        s = path.stat()
        signature = (s.st_size, s.st_mtime_ns, s.st_ctime_ns, s.st_ino)
        cached = self._hashes.get(str(path))
        if cached is None or cached[0] != signature:
            cached = (signature, sha256_file(path))
            self._hashes[str(path)] = cached
        return cached[1]

    def damage(self, job_id: str, st: JobStatus | None = None) -> list[str]:
        """What is wrong with a done job's folder: ``[]`` if every file matches its checksum, else
        e.g. ``["body.glb missing", "body.png modified", "x.txt not written by the job"]``.
        (A status written before checksums were recorded only checks that the folder is there.)"""
        st = st or self.status(job_id)
        folder = self.job_dir(job_id)
        if not folder.is_dir():
            return ["the output folder is missing"]
        if st.checksums is None:
            return []
        found = {}
        for dirpath, _dirs, files in os.walk(folder):
            for name in files:
                found[(Path(dirpath) / name).relative_to(folder).as_posix()] = Path(dirpath) / name
        problems = []
        for rel, digest in st.checksums.items():
            path = found.pop(rel, None)
            if path is None:
                problems.append(f"{rel} missing")
            elif self._sha256(path) != digest:
                problems.append(f"{rel} modified")
        problems += [f"{rel} not written by the job" for rel in sorted(found)]
        return problems

    def _intact(self, job_id: str, st: JobStatus) -> bool:
        problems = self.damage(job_id, st)
        if problems:
            self._warn(f"output folder {self.job_dir(job_id)} of done job {job_id} is damaged "
                       f"({', '.join(problems)}), so it runs again")
        return not problems

    # -- resume -----------------------------------------------------------------------------------
    def plan(self, jobs: Iterable) -> list:
        """The jobs that still have to run, in order; tidies each job's state on the way.

        ``done`` jobs whose folder matches its checksums (and whose spec has not changed) are
        skipped; ``quarantined`` ones too (unless their spec changed).  An interrupted ``running``
        attempt is not counted against the job.  A job whose status file is unreadable runs
        again (its status is rewritten).  A damaged folder (see :meth:`damage`) is removed and its
        job runs again; any other folder of a job that runs again (its spec changed, its status
        was lost, a driver died between the rename and the status write) stays until a new
        attempt succeeds and replaces it.
        """
        todo = []
        for job in jobs:
            if self.is_finished(job):
                continue
            st = self.status(job.job_id)
            digest = spec_digest(job.spec)
            if st.state == DONE and self.damage(job.job_id, st):
                self._remove(self.job_dir(job.job_id))
            if st.state != PENDING and st.spec_digest != digest:
                st = JobStatus(job.job_id)  # the manifest entry changed: start over
            if st.state == RUNNING:
                st.interrupted += 1
            st.state = PENDING if not st.attempts else FAILED
            st.spec_digest = digest
            st.result = st.checksums = None
            self._write(st)
            todo.append(job)
        return todo

    def is_finished(self, job) -> bool:
        """True if ``job`` needs no more work, for this spec: done (its folder intact) or quarantined."""
        st = self.status(job.job_id)
        if st.spec_digest != spec_digest(job.spec):
            return False
        return (st.state == DONE and self._intact(job.job_id, st)) or st.state == QUARANTINED

    def _remove(self, folder: Path) -> None:
        if folder.exists():
            trash = self.jobs_dir / f".tmp-removed-{folder.name}-{os.getpid()}-{time.monotonic_ns()}"  # swept
            os.rename(folder, trash)
            shutil.rmtree(trash, ignore_errors=True)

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
            shutil.rmtree(self.scratch_dir(job_id, attempt["attempt"]), ignore_errors=True)
        if outcome == "done":
            st.state, st.result, st.reason = DONE, event.get("result") or {}, None
            st.checksums = event.get("checksums")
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

        Returns ``{"inputs", "done", "quarantined", "other", "folders", "kept", "damaged", "stray",
        "ok"}``: ``done`` counts done jobs whose folder matches its checksums, ``damaged`` maps
        each other done job to what is wrong with its folder (see :meth:`damage`); ``folders``
        counts output folders of these jobs, ``kept`` the quarantined jobs among them that keep an
        earlier output (a re-run failed; the folder was not touched), ``stray`` folders under
        ``jobs/`` that belong to none (or are leftover temporaries); ``ok`` is the invariant:
        every job done or quarantined, one intact folder per done job, nothing else.
        """
        ids = [j.job_id for j in jobs]
        statuses = {i: self.status(i) for i in ids}
        damaged = {}
        for i, st in statuses.items():
            if st.state == DONE and (problems := self.damage(i, st)):
                damaged[i] = problems
        done = sum(st.state == DONE and i not in damaged for i, st in statuses.items())
        quarantined = sum(st.state == QUARANTINED for st in statuses.values())
        folders = sum(self.job_dir(i).is_dir() for i in ids)
        kept = sorted(i for i, st in statuses.items() if st.state == QUARANTINED and self.job_dir(i).is_dir())
        known = set(ids)
        stray = sorted(p.name for p in self.jobs_dir.iterdir() if p.name not in known) if self.jobs_dir.exists() else []
        ok = (done + quarantined == len(ids) and not damaged and folders == done + len(kept)
              and not stray)
        return {"inputs": len(ids), "done": done, "quarantined": quarantined,
                "other": len(ids) - done - quarantined - len(damaged), "folders": folders, "kept": kept,
                "damaged": damaged, "stray": stray, "ok": ok}
