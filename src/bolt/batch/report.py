"""The batch report: every job's state, metrics and times, as CSV and JSON, and a summary table."""

from __future__ import annotations

import csv
import io
import json
import statistics

from ..io import write_text_atomic
from .store import DONE, JobStore


def job_rows(jobs, store: JobStore) -> list[dict]:
    """One flat row per job: ids, state, attempts, the last attempt's times, ``metric.*`` and ``time.*``."""
    rows = []
    for job in jobs:
        st = store.status(job.job_id)
        last = st.attempts[-1] if st.attempts else {}
        row = {"job_id": job.job_id, "body": job.body, "outfit": job.outfit or "", "state": st.state,
               "attempts": len(st.attempts), "crashes": st.crashes, "interrupted": st.interrupted,
               "seconds": last.get("seconds"), "job_seconds": last.get("job_seconds"),
               "cpu_seconds": last.get("cpu_seconds"),
               "host": last.get("host") or "", "reason": st.reason or ""}
        result = st.result or {}
        quality = result.get("quality")
        row["quality"] = "" if st.state != DONE or quality is None else ("pass" if quality.get("passed") else "FAIL")
        row["quality_failures"] = "; ".join(quality.get("failures", ())) if quality else ""
        for k, v in (result.get("metrics") or {}).items():
            row[f"metric.{k}"] = v
        for k, v in (result.get("times") or {}).items():
            row[f"time.{k}"] = v
        rows.append(row)
    return rows


def batch_summary(jobs, store: JobStore, *, wall_seconds: float | None = None, backend: str = "",
                  workers: int | None = None, ran: list | None = None) -> dict:
    """The report as a dict: census (the invariant), the store's warnings (unreadable status files,
    damaged outputs, each naming its file), throughput, per-stage medians, every job.

    ``ran``: the jobs this run worked on (``run_batch``'s return); the throughput counts those that
    ended done in ``wall_seconds``.  None: every done job counts (a batch run from scratch).
    """
    jobs = list(jobs)
    census = store.census(jobs)
    rows = job_rows(jobs, store)
    done_rows = [r for r in rows if r["state"] == DONE]
    stages = sorted({k for r in done_rows for k in r if k.startswith("time.")})
    stage_medians = {k[5:]: statistics.median(r[k] for r in done_rows if r.get(k) is not None) for k in stages}
    job_seconds = [r["job_seconds"] for r in done_rows if r["job_seconds"] is not None]
    summary = {"backend": backend, "workers": workers, "census": census, "warnings": list(store.warnings),
               "wall_seconds": wall_seconds,
               "median_job_seconds": statistics.median(job_seconds) if job_seconds else None,
               "stage_median_seconds": stage_medians,
               "jobs": [{"job_id": j.job_id, "body": j.body, "outfit": j.outfit, **store.status(j.job_id).to_dict()}
                        for j in jobs]}
    ran_ids = None if ran is None else {j.job_id for j in ran}
    finished = [r for r in done_rows if ran_ids is None or r["job_id"] in ran_ids]
    summary["finished_this_run"] = len(finished)
    judged = [r for r in done_rows if r["quality"]]
    summary["quality"] = {"judged": len(judged), "passed": sum(r["quality"] == "pass" for r in judged),
                          "failed": [r["job_id"] for r in judged if r["quality"] == "FAIL"]}
    if judged:
        summary["quality"]["pass_rate"] = summary["quality"]["passed"] / len(judged)
    if wall_seconds and finished:
        summary["throughput_per_hour"] = 3600.0 * len(finished) / wall_seconds
    return summary


def write_report(jobs, store: JobStore, **kwargs) -> dict:
    """Write ``report.json`` and ``report.csv`` in the output root (atomically); returns the summary."""
    jobs = list(jobs)
    summary = batch_summary(jobs, store, **kwargs)
    write_text_atomic(store.root / "report.json", json.dumps(summary, indent=1) + "\n")
    rows = job_rows(jobs, store)
    columns = list(rows[0]) if rows else ["job_id"]
    for r in rows:
        columns += [k for k in r if k not in columns]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(store.root / "report.csv", buf.getvalue())
    return summary


def summary_table(summary: dict) -> str:
    """A few lines for the terminal: counts, the invariant, throughput, stage medians, quarantined jobs."""
    c = summary["census"]
    lines = [f"{'jobs':<13}{c['inputs']:>6}",
             f"{'done':<13}{c['done']:>6}",
             f"{'quarantined':<13}{c['quarantined']:>6}"]
    if c.get("damaged"):
        lines.append(f"{'damaged':<13}{len(c['damaged']):>6}")
    if c["other"]:
        lines.append(f"{'unfinished':<13}{c['other']:>6}")
    notes = [f"stray folders: {', '.join(c['stray'])}"] if c["stray"] else []
    notes += [f"damaged {job_id}: {', '.join(problems)}" for job_id, problems in (c.get("damaged") or {}).items()]
    lines.append(f"outputs + quarantined = inputs: {'yes' if c['ok'] else 'NO'}"
                 + (f" ({'; '.join(notes)})" if notes else ""))
    if c.get("kept"):
        lines.append(f"earlier outputs kept for quarantined jobs (their re-run failed): {', '.join(c['kept'])}")
    if summary.get("wall_seconds") is not None:
        line = f"wall time {summary['wall_seconds']:.1f} s, {summary['finished_this_run']} jobs finished in this run"
        if summary.get("throughput_per_hour"):
            line += f", {summary['throughput_per_hour']:.0f} jobs/hour"
        if summary.get("workers"):
            line += f" on {summary['workers']} {summary.get('backend', '')} workers"
        lines.append(line)
    if summary.get("median_job_seconds") is not None:
        stages = ", ".join(f"{k} {v:.2f}" for k, v in summary["stage_median_seconds"].items())
        lines.append(f"median job {summary['median_job_seconds']:.2f} s" + (f" ({stages})" if stages else ""))
    q = summary.get("quality") or {}
    if q.get("judged"):
        lines.append(f"quality gates: {q['passed']} of {q['judged']} done jobs passed ({100 * q['pass_rate']:.0f} %)"
                     + (f"; failed: {', '.join(q['failed'])}" if q["failed"] else ""))
    for job in summary["jobs"]:
        if job["state"] == "quarantined":
            lines.append(f"quarantined {job['job_id']}: {job['reason']}")
    lines += [f"warning: {w}" for w in summary.get("warnings", ())]
    return "\n".join(lines)
