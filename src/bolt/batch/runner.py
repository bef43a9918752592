"""The driver loop shared by every backend: plan (resume), submit, collect, retry, quarantine.

A backend runs attempts and reports how they ended; it knows nothing of retries or status files.
Its protocol (see :class:`~bolt.batch.local.LocalExecutor`, :class:`~bolt.batch.ray_backend.RayExecutor`)::

    name: str                      # recorded in each attempt ("local", "ray")
    slots: int                     # attempts it can run at once
    submit(task: dict, timeout: float | None) -> None    # task: see bolt.batch.worker.execute
    poll(wait: float) -> list[dict]                       # finished attempts: {"job_id", "outcome", ...}
    close() -> None

``outcome`` is ``"done"`` or ``"error"`` (from :func:`~bolt.batch.worker.execute`), ``"crash"``
(the process running it died) or ``"timeout"`` (the backend killed it at the timeout).  The
timeout counts from the moment the job function starts (``execute``'s ``on_start``), not from
the submission: starting a worker process, importing and queueing are not the job's time (a
backend may bound them separately, see its ``startup_timeout``).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable

from .store import FAILED, JobStatus, JobStore


def run_batch(jobs: Iterable, store: JobStore, backend, *, timeout: float | None = None,
              on_finish: Callable[[object, JobStatus, dict], None] | None = None,
              poll_seconds: float = 0.2) -> list:
    """Run every job of ``jobs`` not yet finished in ``store`` on ``backend``, to the end.

    Args:
        jobs: :class:`~bolt.batch.jobs.Job` objects (unique ids).
        store: an opened :class:`~bolt.batch.store.JobStore`.
        backend: an executor (see the module docstring).
        timeout: seconds one attempt's job function may run before its worker is killed; None = no limit.
        on_finish: called as ``on_finish(job, status, event)`` after each attempt is recorded.

    Returns:
        The jobs this call ran (planned), in their original order.
    """
    jobs = list(jobs)
    planned = store.plan(jobs)
    queue = deque(planned)
    running: dict[str, tuple[object, float]] = {}
    while queue or running:
        while queue and len(running) < backend.slots:
            job = queue.popleft()
            attempt = store.start(job, backend.name)
            running[job.job_id] = (job, time.time())
            backend.submit({"job_id": job.job_id, "target": job.target, "spec": job.spec,
                            "job_dir": str(store.job_dir(job.job_id)),
                            "tmp_dir": str(store.tmp_dir(job.job_id, attempt)),
                            "scratch_dir": str(store.scratch_dir(job.job_id, attempt)), "attempt": attempt}, timeout)
        for event in backend.poll(poll_seconds):
            job, started = running.pop(event["job_id"])
            st = store.finish(job.job_id, event, backend=backend.name, started=started)
            if st.state == FAILED:
                queue.append(job)
            if on_finish is not None:
                on_finish(job, st, event)
    return planned
