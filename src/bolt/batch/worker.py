"""What runs inside a worker process (local or Ray): one attempt of one job, committed atomically.

:func:`execute` never raises for a job's own failure: it returns an outcome dict, so both
backends report exceptions the same way.  A crash (the process dies) or a hang (killed at the
timeout) is seen by the backend instead, and leaves at most the attempt's ``.tmp-*`` folder,
which the store sweeps away: the job's final folder is only ever replaced, in one atomic swap,
by a complete new one.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import time
import traceback
from pathlib import Path

from ..io.atomic import replace_folder as commit_dir

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def single_thread_env() -> None:
    """One compute thread per worker: Warp's CPU kernels are single-threaded, and so must torch be
    when there is a process per core (otherwise N processes fight over N cores with N² threads)."""
    for var in THREAD_VARS:
        os.environ[var] = "1"


def quiet_warp() -> None:
    """Keep Warp's banner and module-load lines out of a worker's output (a job that uses Warp calls it)."""
    import logging

    import warp as wp

    wp.config.log_level = logging.WARNING
    wp.config.verbose = False


#: where :func:`commit_dir` parks the folder it replaces when the filesystem cannot swap two
#: folders in one step; a store opening the root puts it back if the new one never arrived.
PREVIOUS = "previous"


def file_checksums(folder: str | os.PathLike) -> dict[str, str]:
    """``{relative path (with /): sha256 hex}`` of every file under ``folder`` (links to
    folders are not followed); the record a finished job's folder is checked against."""
    folder = Path(folder)
    out = {}
    for dirpath, _dirs, files in os.walk(folder):
        for name in files:
            path = Path(dirpath) / name
            out[path.relative_to(folder).as_posix()] = sha256_file(path)
    return dict(sorted(out.items()))


def sha256_file(path: str | os.PathLike) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()


def execute(task: dict, on_start=None) -> dict:
    """Run one attempt of a job and commit its folder.

    Args:
        task: ``{"job_id", "target", "spec", "job_dir", "tmp_dir", "scratch_dir"?, "attempt"}``
            (job_dir: the final output folder; scratch_dir: this attempt's private folder beside
            it, swept away by the store if the attempt dies; tmp_dir: where the job writes, inside
            scratch_dir, renamed to job_dir on success.  All absolute, on a filesystem the worker
            shares with the driver).
        on_start: called (no arguments) once the job function is imported, just before it is
            called: the attempt's timeout counts from there, not from the worker's start-up.

    Returns:
        ``{"outcome": "done", "result": {...}, "checksums": {file: sha256}, "seconds", "cpu_seconds",
        "host", "pid"}`` or ``{"outcome": "error", "error": "Type: message", "input_error": bool,
        "traceback", ...}``.
    """
    from ..model import BoltInputError
    from .jobs import load_job_function

    final = Path(task["job_dir"])
    tmp = Path(task["tmp_dir"])
    scratch = Path(task["scratch_dir"]) if task.get("scratch_dir") else None
    info = {"host": socket.gethostname(), "pid": os.getpid()}
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        for leftover in (scratch, tmp):
            if leftover is not None and leftover.exists():
                shutil.rmtree(leftover)
        tmp.mkdir(parents=True)
        fn = load_job_function(task["target"])
        if on_start is not None:
            on_start()
        t0, c0 = time.perf_counter(), time.process_time()
        result = fn(task["spec"], tmp)
        if result is None:
            result = {}
        if not isinstance(result, dict):
            raise TypeError(f"job function {task['target']} returned {type(result).__name__}, not a dict")
        if not tmp.is_dir():
            raise RuntimeError(f"job function {task['target']} removed its output folder {tmp}")
        result = json.loads(json.dumps(result))  # JSON-able, and a plain copy
        checksums = file_checksums(tmp)
        commit_dir(tmp, final, aside=None if scratch is None else scratch / PREVIOUS)
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
        return {"outcome": "done", "result": result, "checksums": checksums, "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.process_time() - c0, **info}
    except Exception as err:  # noqa: BLE001  (the job's own failure: reported, retried or quarantined by the driver)
        shutil.rmtree(scratch if scratch is not None else tmp, ignore_errors=True)
        return {"outcome": "error", "error": f"{type(err).__name__}: {err}",
                "input_error": isinstance(err, BoltInputError), "traceback": traceback.format_exc(limit=20),
                "seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0, **info}
