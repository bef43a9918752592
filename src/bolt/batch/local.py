"""The local executor: a pool of worker processes, one per core, each running one job at a time.

Warp's CPU kernels run on one thread, so the second core only works if a second process does.
Workers are *spawned* (not forked: the driver may hold torch/OpenMP threads), live for the whole
batch (Anny and the Warp kernels load once per worker) and die with the driver
(``PR_SET_PDEATHSIG`` on Linux, a parent watch elsewhere).  A worker that overruns the timeout is
killed (SIGKILL) and replaced; one that dies is reported as a crash and replaced.

An attempt's timeout counts from the moment its job function starts: the worker says so over its
pipe (``{"started": True}``) before it calls the function.  Spawning a worker and importing the job's
module (seconds on a loaded machine, once per worker) are not the job's time; they are bounded by
``startup_timeout`` instead.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import signal
import threading
import time
from multiprocessing.connection import wait as wait_ready
from typing import Self

from .worker import THREAD_VARS, execute, single_thread_env

STARTED = {"started": True}  # a worker's message: the job function starts now


def _die_with_parent() -> None:
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        if libc.prctl(1, signal.SIGKILL) == 0:  # PR_SET_PDEATHSIG
            return
    except OSError:
        pass
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker_main(conn, parent_pid: int) -> None:
    """A worker's loop: receive a task, run it, send the outcome; ``None`` or EOF ends it."""
    _die_with_parent()
    if os.getppid() != parent_pid:  # the driver died before the death signal was armed
        os._exit(1)
    single_thread_env()
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(execute(task, on_start=lambda: conn.send(STARTED)))


def _death_reason(exitcode: int | None) -> str:
    if exitcode is None:
        return "worker process vanished"
    if exitcode < 0:
        try:
            return f"worker process killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"worker process killed by signal {-exitcode}"
    return f"worker process exited with status {exitcode}"


class _Worker:
    def __init__(self, ctx) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, os.getpid()), daemon=True,
                                   name="bolt-batch-worker")
        saved = {k: os.environ.get(k) for k in THREAD_VARS}
        single_thread_env()  # the child inherits it before it imports numpy or torch (read once)
        try:
            self.process.start()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        child.close()

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(10)
        self.conn.close()


class _Attempt:
    """A submitted attempt: its worker, and its deadline (start-up's until the job says it started)."""

    def __init__(self, worker: _Worker, timeout: float | None, startup_timeout: float | None) -> None:
        self.worker, self.timeout, self.startup_timeout = worker, timeout, startup_timeout
        self.started = False
        self.deadline = None if startup_timeout is None else time.monotonic() + float(startup_timeout)

    def start(self) -> None:
        self.started = True
        self.deadline = None if self.timeout is None else time.monotonic() + float(self.timeout)

    def overdue(self) -> str:
        if self.started:
            return f"timed out: still running after {self.timeout:g} s, worker killed"
        return f"timed out: the job had not started after {self.startup_timeout:g} s (worker start-up), worker killed"


class LocalExecutor:
    """Run attempts in ``workers`` spawned processes on this machine.

    Args:
        workers: how many at once; None = one per core (``os.cpu_count()``).
        startup_timeout: seconds from a submission until the job function starts (spawning the
            worker, importing the job's module) before the worker is killed and the attempt counted
            as timed out; None = no limit.  The job's own ``timeout`` counts from its start.
    """

    name = "local"

    def __init__(self, workers: int | None = None, *, startup_timeout: float | None = 600.0) -> None:
        self.slots = max(1, int(workers or os.cpu_count() or 1))
        self.startup_timeout = startup_timeout
        self._ctx = mp.get_context("spawn")
        self._idle: list[_Worker] = []
        self._busy: dict[str, _Attempt] = {}

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def submit(self, task: dict, timeout: float | None = None) -> None:
        worker = None
        while self._idle and worker is None:
            candidate = self._idle.pop()
            if candidate.process.is_alive():
                worker = candidate
            else:
                candidate.kill()
        if worker is None:
            worker = _Worker(self._ctx)
        worker.conn.send(task)
        self._busy[task["job_id"]] = _Attempt(worker, timeout, self.startup_timeout)

    def poll(self, wait: float = 0.2) -> list[dict]:
        """Finished attempts (done, error, crash, timeout); waits up to ``wait`` seconds for one."""
        if not self._busy:
            return []
        now = time.monotonic()
        deadlines = [a.deadline for a in self._busy.values() if a.deadline is not None]
        wait = max(0.0, min([wait] + [d - now for d in deadlines]))
        workers = [a.worker for a in self._busy.values()]
        handles = [w.conn for w in workers] + [w.process.sentinel for w in workers]
        wait_ready(handles, timeout=wait)
        events = []
        for job_id, attempt in list(self._busy.items()):
            worker = attempt.worker
            event = None
            try:
                while event is None and worker.conn.poll():
                    message = worker.conn.recv()
                    if message == STARTED:
                        attempt.start()  # the job's clock starts when the driver hears of it
                    else:
                        event = {"job_id": job_id, **message}
                        self._idle.append(worker)
            except (EOFError, OSError, pickle.UnpicklingError):  # died mid-send
                worker.process.join(5)
                event = {"job_id": job_id, "outcome": "crash", "error": _death_reason(worker.process.exitcode)}
                worker.kill()
            if event is None and not worker.process.is_alive():
                worker.process.join(5)
                event = {"job_id": job_id, "outcome": "crash", "error": _death_reason(worker.process.exitcode),
                         "pid": worker.process.pid}
                worker.kill()
            elif event is None and attempt.deadline is not None and time.monotonic() >= attempt.deadline:
                pid = worker.process.pid
                worker.kill()
                event = {"job_id": job_id, "outcome": "timeout", "pid": pid, "error": attempt.overdue()}
            if event is not None:
                del self._busy[job_id]
                events.append(event)
        return events

    def close(self) -> None:
        """Stop every worker (idle ones are asked, busy ones killed)."""
        for worker in self._idle:
            try:
                worker.conn.send(None)
            except OSError:
                pass
        for worker in self._idle:
            worker.process.join(5)
            worker.kill()
        for attempt in self._busy.values():
            attempt.worker.kill()
        self._idle, self._busy = [], {}
