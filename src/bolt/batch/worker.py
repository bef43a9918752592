"""What runs inside a worker process (local or Ray): one attempt of one job, committed atomically.

:func:`execute` never raises for a job's own failure: it returns an outcome dict, so both
backends report exceptions the same way.  A crash (the process dies) or a hang (killed at the
timeout) is seen by the backend instead, and leaves at most a ``.tmp-*`` folder that the store
sweeps away.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import time
import traceback
from pathlib import Path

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


def commit_dir(tmp: Path, final: Path) -> None:
    """Move the finished folder ``tmp`` to ``final`` by rename; an older ``final`` is replaced.

    ``final`` is never seen half-written: it is either the old folder, absent for an instant
    (the status file still says "not done" then), or the new one.
    """
    trash = None
    if final.exists():
        trash = final.with_name(f".trash-{final.name}-{os.getpid()}-{time.monotonic_ns()}")
        os.rename(final, trash)
    os.rename(tmp, final)
    if trash is not None:
        shutil.rmtree(trash, ignore_errors=True)


def execute(task: dict) -> dict:
    """Run one attempt of a job and commit its folder.

    Args:
        task: ``{"job_id", "target", "spec", "job_dir", "tmp_dir", "attempt"}`` (job_dir: the final
            output folder, tmp_dir: this attempt's private folder beside it, both absolute and on a
            filesystem the worker shares with the driver).

    Returns:
        ``{"outcome": "done", "result": {...}, "seconds", "cpu_seconds", "host", "pid"}`` or
        ``{"outcome": "error", "error": "Type: message", "input_error": bool, "traceback", ...}``.
    """
    from ..model import BoltInputError
    from .jobs import load_job_function

    final = Path(task["job_dir"])
    tmp = Path(task["tmp_dir"])
    info = {"host": socket.gethostname(), "pid": os.getpid()}
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        fn = load_job_function(task["target"])
        result = fn(task["spec"], tmp)
        if result is None:
            result = {}
        if not isinstance(result, dict):
            raise TypeError(f"job function {task['target']} returned {type(result).__name__}, not a dict")
        result = json.loads(json.dumps(result))  # JSON-able, and a plain copy
        commit_dir(tmp, final)
        return {"outcome": "done", "result": result, "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.process_time() - c0, **info}
    except Exception as err:  # noqa: BLE001  (the job's own failure: reported, retried or quarantined by the driver)
        shutil.rmtree(tmp, ignore_errors=True)
        return {"outcome": "error", "error": f"{type(err).__name__}: {err}",
                "input_error": isinstance(err, BoltInputError), "traceback": traceback.format_exc(limit=20),
                "seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0, **info}
