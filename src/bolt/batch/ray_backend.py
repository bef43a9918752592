"""The Ray backend: the same attempts as Ray tasks on a cluster (``bolt batch MANIFEST --ray ADDRESS``).

Each attempt is one task running :func:`bolt.batch.worker.execute`, asking for one GPU when the
cluster has GPUs (one CPU otherwise).  Ray's own task retries are off (``max_retries=0``): the
driver's :class:`~bolt.batch.store.RetryPolicy` decides, the same as locally.  The driver keeps at
most ``slots`` tasks in flight (the cluster's GPUs, or CPUs).

A task's timeout counts from the moment its job function starts, not from the submission: the
task writes a marker file (``started``) in its attempt's folder just before it calls the job
function, and the driver starts the clock when it sees it, so the time a task waits in Ray's queue,
or for a worker process to start and import the job's module, is not the job's.  At the timeout
the task is cancelled with ``force=True`` (Ray kills its worker process).  ``startup_timeout``
(default: none) bounds the wait for the marker.

The output root must be on a filesystem every node shares with the driver (NFS, Lustre, or a
single machine): workers write the job folders, the driver writes the status files.
"""

from __future__ import annotations

import logging
import time

STARTED_MARKER = "started"


def _ray_execute(task: dict) -> dict:
    from pathlib import Path

    from .worker import execute, single_thread_env

    single_thread_env()
    scratch = task.get("scratch_dir")
    return execute(task, on_start=None if not scratch else (Path(scratch) / STARTED_MARKER).touch)


def task_resources(cluster: dict, slots: int | None = None) -> tuple[dict, int]:
    """What each task asks for and how many run at once, from ``ray.cluster_resources()``.

    One GPU (and one CPU) per task when the cluster has GPUs, and as many in flight as GPUs;
    otherwise one CPU per task and as many as CPUs.  ``slots`` overrides the count.
    """
    gpus, cpus = int(cluster.get("GPU", 0)), int(cluster.get("CPU", 1))
    per_task = {"num_gpus": 1, "num_cpus": 1} if gpus else {"num_cpus": 1}
    return per_task, max(1, int(slots or gpus or cpus))


class _Task:
    """A task in flight: its deadline (start-up's until its marker file appears, then the job's)."""

    def __init__(self, job_id: str, marker, timeout: float | None, startup_timeout: float | None) -> None:
        self.job_id, self.marker, self.timeout, self.startup_timeout = job_id, marker, timeout, startup_timeout
        self.started = marker is None  # no attempt folder to signal in: the clock starts now
        limit = timeout if self.started else startup_timeout
        self.deadline = None if limit is None else time.monotonic() + float(limit)

    def check_started(self) -> None:
        if not self.started and self.marker.exists():
            self.started = True
            self.deadline = None if self.timeout is None else time.monotonic() + float(self.timeout)

    def overdue(self) -> str:
        if self.started:
            return f"timed out: still running after {self.timeout:g} s, Ray task cancelled (killed)"
        return (f"timed out: the job had not started after {self.startup_timeout:g} s (queued or starting), "
                "Ray task cancelled (killed)")


class RayExecutor:
    """Run attempts as tasks on the Ray cluster at ``address``.

    Args:
        address: the cluster (``host:port`` of the head's GCS, or ``"auto"``); None starts a
            local Ray instance.
        slots: tasks in flight at once; None = the cluster's GPUs if it has any, else its CPUs.
        startup_timeout: seconds from a submission until the job function starts (queueing, worker
            start-up) before the task is cancelled and the attempt counted as timed out; None = no
            limit.  The job's own ``timeout`` counts from its start.
    """

    name = "ray"

    def __init__(self, address: str | None, *, slots: int | None = None,
                 startup_timeout: float | None = None) -> None:
        import ray

        from ..model import BoltInputError

        self._ray = ray
        if not ray.is_initialized():
            try:
                ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
            except (ConnectionError, RuntimeError, ValueError) as err:
                raise BoltInputError(f"cannot connect to the Ray cluster at {address!r}: {err}", element="--ray",
                                     fix="start it with `ray start --head` and give its address (host:port)") from err
        resources = ray.cluster_resources()
        self.gpus = int(resources.get("GPU", 0))
        per_task, self.slots = task_resources(resources, slots)
        self._remote = ray.remote(_ray_execute).options(max_retries=0, retry_exceptions=False, **per_task)
        self.startup_timeout = startup_timeout
        self._inflight: dict = {}  # ObjectRef -> _Task

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def submit(self, task: dict, timeout: float | None = None) -> None:
        from pathlib import Path

        marker = Path(task["scratch_dir"]) / STARTED_MARKER if task.get("scratch_dir") else None
        ref = self._remote.remote(task)
        self._inflight[ref] = _Task(task["job_id"], marker, timeout, self.startup_timeout)

    def poll(self, wait: float = 0.2) -> list[dict]:
        """Finished attempts (done, error, crash, timeout); waits up to ``wait`` seconds for one."""
        ray = self._ray
        if not self._inflight:
            return []
        now = time.monotonic()
        deadlines = [t.deadline for t in self._inflight.values() if t.deadline is not None]
        wait = max(0.0, min([wait] + [d - now for d in deadlines]))
        refs = list(self._inflight)
        ready, rest = ray.wait(refs, num_returns=1, timeout=wait)
        if ready and rest:
            more, _ = ray.wait(rest, num_returns=len(rest), timeout=0)
            ready += more
        events = []
        for ref in ready:
            job_id = self._inflight.pop(ref).job_id
            try:
                event = {"job_id": job_id, **ray.get(ref)}
            except ray.exceptions.RayTaskError as err:  # execute() catches the job's errors: this is Ray's
                event = {"job_id": job_id, "outcome": "error", "error": f"{type(err).__name__}: {err}"}
            except ray.exceptions.RayError as err:  # worker or node died, object lost
                event = {"job_id": job_id, "outcome": "crash",
                         "error": f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"}
            events.append(event)
        for ref, t in list(self._inflight.items()):
            t.check_started()
            if t.deadline is not None and time.monotonic() >= t.deadline:
                ray.cancel(ref, force=True)
                del self._inflight[ref]
                events.append({"job_id": t.job_id, "outcome": "timeout", "error": t.overdue()})
        return events

    def close(self) -> None:
        """Cancel what is still in flight and disconnect from the cluster."""
        for ref in list(self._inflight):
            self._ray.cancel(ref, force=True)
        self._inflight = {}
        if self._ray.is_initialized():
            self._ray.shutdown()
