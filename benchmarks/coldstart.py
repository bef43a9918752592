"""Cold start: the demo's first character with an empty Warp kernel cache, against the second.

A fresh machine compiles every Warp module Bolt and warp.fem use on first use (then caches them
in ``~/.cache/warp``).  This script points the cache at a new, empty folder, fits the demo outfit
onto one target twice in one process and prints the per-stage times of both characters (the
first row, ``kernels``, is :func:`bolt.warmup.compile_kernels`: Bolt's modules compiled side by
side before the stages), the difference (what the first run pays once) and every module
compiled, slowest first, with its compile time as Warp reports it (modules compiled at once
each report their own wall time, so the times overlap).

    .venv/bin/python benchmarks/coldstart.py [--target child] [--top 15]

The measurement runs in a child process (the cache folder must be set before Warp starts); the
Anny model cache is not emptied (it is built once per machine, see the README).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

_CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path
import warp as wp
wp.config.quiet = False
from bolt.bodies import make_preset
from bolt.pipeline.demo import DEMO_OUTFIT
from bolt.pipeline.fit import FitConfig, fit_character
from bolt.pipeline.outfit import load_outfit_items
t0 = time.perf_counter()
target = make_preset(sys.argv[1])
items = load_outfit_items(DEMO_OUTFIT)
runs = [{"stage": "load body and outfit", "seconds": time.perf_counter() - t0}]
for k in range(2):
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        report = fit_character(target, items, Path(d) / "out", FitConfig()).report
    stages = {"kernels": report["kernels_seconds"], **{s: v["seconds"] for s, v in report["stages"].items()}}
    runs.append({"total": time.perf_counter() - t, "stages": stages})
print("RESULT " + json.dumps(runs), flush=True)
"""

_MODULE = re.compile(r"^Module (\S+) \S+ load on device '(\S+)' took ([0-9.]+) ms\s+\(compiled\)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", default="child")
    ap.add_argument("--top", type=int, default=15, help="slowest modules to list")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, WARP_CACHE_PATH=cache)
        proc = subprocess.run([sys.executable, "-c", _CHILD, args.target], env=env, capture_output=True, text=True)
    out = proc.stdout + proc.stderr
    result = [ln for ln in out.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not result:
        sys.exit(f"the cold run failed (exit {proc.returncode}):\n{out[-3000:]}")
    load, first, second = json.loads(result[-1][len("RESULT "):])
    modules = [(m.group(1), float(m.group(3)) / 1000.0) for m in map(_MODULE.match, out.splitlines()) if m]
    print(f"target {args.target}, empty Warp kernel cache; "
          f"{load['seconds']:.1f} s to build the body and load the outfit")
    print(f"{'stage':<12}{'first':>10}{'second':>10}{'first - second':>16}")
    for stage in first["stages"]:
        a, b = first["stages"][stage], second["stages"][stage]
        print(f"{stage:<12}{a:>9.1f}s{b:>9.1f}s{a - b:>15.1f}s")
    print(f"{'total':<12}{first['total']:>9.1f}s{second['total']:>9.1f}s{first['total'] - second['total']:>15.1f}s")
    total = sum(s for _, s in modules)
    bolt_s = sum(s for n, s in modules if n.startswith("bolt."))
    print(f"\n{len(modules)} modules compiled, {total:.1f} s in all ({bolt_s:.1f} s Bolt's own, "
          f"{total - bolt_s:.1f} s Warp's and warp.fem's); slowest:")
    for name, s in sorted(modules, key=lambda m: -m[1])[: args.top]:
        print(f"  {s:7.1f} s  {name}")


if __name__ == "__main__":
    main()
