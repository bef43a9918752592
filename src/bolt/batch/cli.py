"""``bolt batch``: run a manifest's jobs locally (a process per core) or on a Ray cluster, resumably."""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import click

EXIT_INPUT, EXIT_OUTPUT, EXIT_QUARANTINED, EXIT_QUALITY = 3, 4, 5, 6


@click.command("batch")
@click.argument("manifest", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              help="Output root (overrides the manifest's 'output').")
@click.option("--ray", "ray_address", metavar="ADDRESS",
              help="Run the jobs as tasks on the Ray cluster at ADDRESS (host:port, or 'auto').")
@click.option("--workers", type=click.IntRange(min=1),
              help="Jobs at once (default: the manifest's 'workers', else one per core, or the cluster's GPUs/CPUs).")
@click.option("--requeue-quarantined", is_flag=True, help="Give quarantined jobs a fresh start.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Show a progress bar.")
def command(manifest, out, ray_address, workers, requeue_quarantined, progress):
    """Make every character of MANIFEST; a re-run resumes (finished jobs are skipped).

    \b
    Each job writes OUT/jobs/<id>/ atomically and OUT/status/<id>.json; OUT/report.csv and
    OUT/report.json hold every job's metrics and times.  A job that raised is retried (the
    manifest's 'retries'); one that crashed or timed out twice, or was given bad input, is
    quarantined with its reason.  A resume also runs again every job whose status file is
    unreadable or whose outputs no longer match their checksums (with a warning naming them).

    \b
    Exit codes:
      0  every job done, every output intact
      1  internal error (a bug: please report it with the traceback)
      2  usage error (unknown option)
      3  bad manifest (the message names the file, the key and the fix)
      4  output not written (or not readable)
      5  the batch ran to its end, but some jobs are quarantined (or the census check
         outputs + quarantined = inputs failed): see OUT/report.json
      6  every job done, but some characters failed their quality gates (their output
         is kept, marked failed: see the quality column of OUT/report.csv)
    """
    from ..model import BoltInputError

    try:
        code = _run(manifest, out, ray_address, workers, requeue_quarantined, progress)
    except BoltInputError as err:
        click.echo(f"bolt batch: error: {err}", err=True)
        sys.exit(EXIT_INPUT)
    except OSError as err:
        click.echo(f"bolt batch: cannot write or read {getattr(err, 'filename', '') or ''}: {err.strerror or err}",
                   err=True)
        sys.exit(EXIT_OUTPUT)
    sys.exit(code)


def _run(manifest_path, out, ray_address, workers, requeue_quarantined, progress) -> int:
    from ..model import BoltInputError
    from .manifest import load_manifest

    m = load_manifest(manifest_path)
    root = out or m.output
    if root is None:
        raise BoltInputError("no output folder", file=str(manifest_path), element="output",
                             fix="add 'output: DIR' to the manifest or pass --out DIR")
    jobs = m.jobs()
    workers = workers or m.workers
    handler = _WarningEcho()
    logger = logging.getLogger("bolt.batch")
    logger.addHandler(handler)
    propagate, logger.propagate = logger.propagate, False
    try:
        return _run_store(m, root, jobs, workers, ray_address, requeue_quarantined, progress)
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


class _WarningEcho(logging.Handler):
    """The store's warnings (unreadable status files, damaged outputs), one line each on stderr."""

    def emit(self, record: logging.LogRecord) -> None:
        from tqdm import tqdm

        tqdm.write(f"bolt batch: warning: {record.getMessage()}", file=sys.stderr)


def _run_store(m, root, jobs, workers, ray_address, requeue_quarantined, progress) -> int:
    from tqdm import tqdm

    from .report import summary_table, write_report
    from .runner import run_batch
    from .store import DONE, FAILED, JobStore, RetryPolicy

    with JobStore(root, RetryPolicy(m.retries, m.max_crashes)) as store:
        if requeue_quarantined:
            store.requeue_quarantined(jobs)
        if ray_address:
            from .ray_backend import RayExecutor

            backend = RayExecutor(ray_address, slots=workers)
            where = f"Ray at {ray_address}: {backend.slots} at once"
            where += f", a GPU each ({backend.gpus} GPUs)" if backend.gpus else ""
        else:
            from .local import LocalExecutor

            backend = LocalExecutor(workers)
            where = f"{backend.slots} local worker processes"
        todo = sum(not store.is_finished(j) for j in jobs)
        click.echo(f"{len(jobs)} jobs ({m.job}), {len(jobs) - todo} already finished; {where}; output {store.root}")
        bar = tqdm(total=todo, unit="job", desc="batch", disable=not progress, file=sys.stderr)

        def on_finish(job, status, event):
            if status.state != FAILED:
                bar.update(1)
            if status.state != DONE:
                bar.write(f"{job.job_id}: {status.state}: {status.attempts[-1].get('reason', '')}")

        t0 = time.perf_counter()
        try:
            ran = run_batch(jobs, store, backend, timeout=m.timeout, on_finish=on_finish)
        finally:
            bar.close()
            backend.close()
        wall = time.perf_counter() - t0
        summary = write_report(jobs, store, wall_seconds=wall, backend=backend.name, workers=backend.slots, ran=ran)
    click.echo(summary_table(summary))
    click.echo(f"wrote {store.root / 'report.csv'} and report.json")
    census = summary["census"]
    if not (census["done"] == census["inputs"] and census["ok"]):
        return EXIT_QUARANTINED
    return EXIT_QUALITY if summary["quality"]["failed"] else 0
