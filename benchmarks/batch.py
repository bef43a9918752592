"""Batch throughput: the same body jobs with 1 and with 2 local worker processes (the ratio is the
figure; goal >= 1.8x on 2 cores), against the baseline of calling the job function in a loop in
one process (what a plain script does: no pool, no status files, no atomic folders).

    .venv/bin/python benchmarks/batch.py [--jobs 8] [--repeats 3] [--ray ADDRESS]

"job" is the median wall time of one job inside its worker, "cpu/job" the CPU seconds one
job used, "cores busy" the workers' CPU seconds over the batch's wall time: with 2 workers on 2
otherwise idle cores it approaches 2; on a shared machine it shows how much CPU the batch got.

Steady state: each pool first runs one warm-up job per worker (Anny's model and the Warp
kernels load once per process, ~5 s), then the timed batch; the one-off start-up is printed apart.
Prints problem sizes, per-stage medians (body build, GLB + JSON write, render) and the
throughputs; every figure is the median of --repeats runs (the machine is shared and noisy).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bolt.batch import JobStore, LocalExecutor, body_job, parse_manifest, run_batch

PRESETS = ["female-average", "male-average", "female-slim", "male-slim", "obese-1", "obese-2", "child", "elderly",
           "tall", "short", "teen", "pregnant"]


def manifest(names, root: Path, prefix: str):
    bodies = [{"preset": p, "name": f"{prefix}-{i}-{p}"} for i, p in enumerate(names)]
    return parse_manifest({"bodies": bodies, "output": str(root), "settings": {"png_height": 256}},
                          path=root / "manifest.yaml")


def sleep_job(spec: dict, out_dir: Path) -> dict:
    """A job that uses no CPU: sleeps ``settings["sleep"]`` seconds and writes one small file.

    With it, 2 workers / 1 worker measures the executor's own ceiling (dispatch, status files,
    renames), whatever else the machine's cores are doing."""
    t0 = time.perf_counter()
    time.sleep(float(spec["settings"]["sleep"]))
    (out_dir / "out.txt").write_text(spec["job_id"] + "\n")
    return {"metrics": {}, "times": {"sleep": time.perf_counter() - t0}}


def sleep_manifest(count: int, root: Path, prefix: str, seconds: float):
    bodies = [{"name": f"{prefix}-{i}", "phenotype": {}} for i in range(count)]
    return parse_manifest({"job": "batch:sleep_job", "bodies": bodies, "output": str(root),
                           "settings": {"sleep": seconds}}, path=root / "manifest.yaml")


def timed_pool(make_backend, workers: int, names, scratch: Path, run: int, sleep: float | None = None,
               label: str = "local") -> dict:
    """Start a pool, warm it up, time one batch (in fresh output roots); returns wall and stage times."""
    t0 = time.perf_counter()
    backend = make_backend(workers)
    tag = f"{label}-{'sleep' if sleep else 'body'}"
    if sleep:
        warm = sleep_manifest(workers, scratch / f"warm-{tag}-{workers}-{run}", "warm", sleep)
    else:
        warm = manifest(PRESETS[:workers], scratch / f"warm-{tag}-{workers}-{run}", "warm")
    with JobStore(warm.output) as store:
        run_batch(warm.jobs(), store, backend)
    startup = time.perf_counter() - t0
    if sleep:
        m = sleep_manifest(len(names), scratch / f"run-{tag}-{workers}-{run}", "job", sleep)
    else:
        m = manifest(names, scratch / f"run-{tag}-{workers}-{run}", "job")
    with JobStore(m.output) as store:
        t0 = time.perf_counter()
        run_batch(m.jobs(), store, backend, poll_seconds=0.02)
        wall = time.perf_counter() - t0
        statuses = [store.status(j.job_id) for j in m.jobs()]
    backend.close()
    if not all(s.state == "done" for s in statuses):
        sys.exit(f"a benchmark job failed: {[s.reason for s in statuses if s.reason]}")
    stages = {k: [s.result["times"][k] for s in statuses] for k in statuses[0].result["times"]}
    return {"startup": startup, "wall": wall, "stages": stages,
            "job": [s.attempts[-1]["job_seconds"] for s in statuses],
            "cpu": sum(s.attempts[-1]["cpu_seconds"] or 0.0 for s in statuses),
            "cpu_job": [s.attempts[-1]["cpu_seconds"] for s in statuses]}


def in_process(names, scratch: Path, run: int) -> float:
    """The baseline: the job function called in a loop in this process (warmed up first)."""
    m = manifest(names, scratch / f"inproc-{run}", "job")
    jobs = m.jobs()
    warm = scratch / f"inproc-warm-{run}"
    warm.mkdir(parents=True)
    body_job(jobs[0].spec, warm)
    t0 = time.perf_counter()
    for job in jobs:
        out = m.output / job.job_id
        out.mkdir(parents=True)
        body_job(job.spec, out)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=8, help="body jobs per timed batch")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--ray", metavar="ADDRESS", help="also time the Ray backend on this cluster")
    ap.add_argument("--sleep", type=float, default=0.5, metavar="SECONDS",
                    help="also time jobs that only sleep this long (the executor's ceiling); 0 = skip")
    ap.add_argument("--wait-idle", type=float, default=0.0, metavar="MINUTES",
                    help="first wait up to this long for the 1-minute load average to fall below 0.7")
    args = ap.parse_args()
    deadline = time.monotonic() + 60 * args.wait_idle
    while os.getloadavg()[0] >= 0.7 and time.monotonic() < deadline:
        time.sleep(10)
    names = [PRESETS[i % len(PRESETS)] for i in range(args.jobs)]
    scratch = Path(tempfile.mkdtemp(prefix="bolt-bench-batch-"))
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch

        torch.set_num_threads(1)  # the in-process baseline on one core, like a worker
        print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
        print(f"problem: {args.jobs} body jobs (Anny 13,718 vertices, rigged GLB + measurements JSON + 256-px PNG),"
              f" {args.repeats} repeats, medians shown")
        backends = {"local": LocalExecutor}
        if args.ray:
            from bolt.batch.ray_backend import RayExecutor

            backends["ray"] = lambda w: RayExecutor(args.ray, slots=w)
        results = {(name, w): [] for name in backends for w in (1, 2)}
        sleeps = {w: [] for w in (1, 2)}
        base = []
        for r in range(args.repeats):  # interleaved, so every configuration sees the same load
            for name, make in backends.items():
                for w in (1, 2):
                    results[(name, w)].append(timed_pool(make, w, names, scratch, r, label=name))
            base.append(in_process(names, scratch, r))
            for w in (1, 2) if args.sleep else ():
                sleeps[w].append(timed_pool(LocalExecutor, w, names, scratch, r, sleep=args.sleep)["wall"])
        print(f"load average {os.getloadavg()[0]:.2f} at end")

        one = results[("local", 1)]
        stages = {k: statistics.median(t for r in one for t in r["stages"][k]) for k in one[0]["stages"]}
        print("per-stage medians, 1 worker [s]: " + ", ".join(f"{k} {v:.3f}" for k, v in stages.items())
              + f"; whole job {statistics.median(t for r in one for t in r['job']):.3f}")
        base_wall = statistics.median(base)
        print(f"\n{'configuration':<32}{'wall [s]':>10}{'jobs/hour':>11}{'vs 1 worker':>13}{'start-up [s]':>14}"
              f"{'job [s]':>9}{'cpu/job [s]':>13}{'cores busy':>12}")
        print(f"{'in-process loop (baseline)':<32}{base_wall:>10.2f}{3600 * args.jobs / base_wall:>11.0f}")
        for name in backends:
            ref = statistics.median(r["wall"] for r in results[(name, 1)])
            for w in (1, 2):
                wall = statistics.median(r["wall"] for r in results[(name, w)])
                start = statistics.median(r["startup"] for r in results[(name, w)])
                job = statistics.median(t for r in results[(name, w)] for t in r["job"])
                busy = statistics.median(r["cpu"] / r["wall"] for r in results[(name, w)])
                cpu_job = statistics.median(t for r in results[(name, w)] for t in r["cpu_job"])
                label = f"{name}, {w} worker{'s' if w > 1 else ''}"
                print(f"{label:<32}{wall:>10.2f}{3600 * args.jobs / wall:>11.0f}{ref / wall:>12.2f}x{start:>14.2f}"
                      f"{job:>9.3f}{cpu_job:>13.3f}{busy:>12.2f}")
        ratio = statistics.median(r["wall"] for r in results[("local", 1)]) / statistics.median(
            r["wall"] for r in results[("local", 2)])
        print(f"\nthroughput ratio, 2 workers / 1 worker (local, body jobs): {ratio:.2f}x (goal >= 1.8x)")
        c1, c2 = (statistics.median(t for r in results[("local", w)] for t in r["cpu_job"]) for w in (1, 2))
        if args.sleep:
            s1, s2 = statistics.median(sleeps[1]), statistics.median(sleeps[2])
            print("estimate for 2 idle cores (CPU-bound jobs): ceiling x cpu/job(1 worker) / cpu/job(2 workers)"
                  f" = {s1 / s2:.2f} x {c1:.3f} / {c2:.3f} = {s1 / s2 * c1 / c2:.2f}x")
            print(f"executor ceiling ({args.jobs} jobs sleeping {args.sleep:g} s, no CPU): 1 worker {s1:.2f} s, "
                  f"2 workers {s2:.2f} s, ratio {s1 / s2:.2f}x (ideal 2.00x; overhead per job "
                  f"{(s1 - args.jobs * args.sleep) / args.jobs * 1000:.0f} ms)")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
