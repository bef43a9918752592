"""Batch at scale: manifests of bodies × outfits, a local process pool or a Ray cluster, resumable.

    from bolt.batch import load_manifest, JobStore, RetryPolicy, LocalExecutor, run_batch, write_report

    m = load_manifest("manifest.yaml")
    with JobStore(m.output, RetryPolicy(m.retries, m.max_crashes)) as store, LocalExecutor() as pool:
        run_batch(m.jobs(), store, pool, timeout=m.timeout)
        write_report(m.jobs(), store)

Job kinds are registered by name in :data:`JOB_KINDS` (``bolt.batch.jobs``); ``RayExecutor``
(``bolt.batch.ray_backend``) is imported on demand because Ray is optional.
"""

from .jobs import JOB_KINDS, Job, JobKind, body_job, job_kind, register_job
from .local import LocalExecutor
from .manifest import Manifest, ManifestError, load_manifest, parse_manifest
from .report import batch_summary, job_rows, summary_table, write_report
from .runner import run_batch
from .store import (
    DONE,
    FAILED,
    PENDING,
    QUARANTINED,
    RUNNING,
    JobStatus,
    JobStore,
    RetryPolicy,
    spec_digest,
)

__all__ = [
    "DONE",
    "FAILED",
    "JOB_KINDS",
    "PENDING",
    "QUARANTINED",
    "RUNNING",
    "Job",
    "JobKind",
    "JobStatus",
    "JobStore",
    "LocalExecutor",
    "Manifest",
    "ManifestError",
    "RetryPolicy",
    "batch_summary",
    "body_job",
    "job_kind",
    "job_rows",
    "load_manifest",
    "parse_manifest",
    "register_job",
    "run_batch",
    "spec_digest",
    "summary_table",
    "write_report",
]
