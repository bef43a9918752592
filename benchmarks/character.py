"""One character end to end: per-stage times of ``bolt fit`` for the demo's 3-layer outfit
(trousers, t-shirt, hi-vis vest; package data, sewn at 2.5 cm on female-average) on one target,
at the default resolution of :class:`bolt.pipeline.fit.FitConfig` (2 cm transfer cells, up to
300 drape steps per layer).  Goal: ≤ 3 minutes on 2 CPU cores.

Baseline in the same run: the same character without the semantic proxy (§6), i.e. the vest's
straps and pockets simulated with the rest, to show what the proxy changes (drape time, the
vest's self-intersections and its intersections with the lower layers).

    .venv/bin/python benchmarks/character.py [--target obese-1] [--repeats 3] [--no-baseline]

Every figure is the median of --repeats runs (the machine is shared and noisy); the first run
also pays the one-off Warp kernel loads (printed as "first run").
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import statistics
import tempfile
import time
from pathlib import Path

import warp as wp

from bolt.bodies import make_preset
from bolt.pipeline.demo import DEMO_OUTFIT
from bolt.pipeline.fit import STAGES, FitConfig, fit_character
from bolt.pipeline.outfit import load_outfit_items


def one_run(target, items, config, folder: Path) -> tuple[float, dict]:
    t0 = time.perf_counter()
    report = fit_character(target, items, folder, config).report
    return time.perf_counter() - t0, report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", default="obese-1")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args()
    wp.config.log_level = logging.WARNING

    t0 = time.perf_counter()
    target = make_preset(args.target)
    items = load_outfit_items(DEMO_OUTFIT)
    load_s = time.perf_counter() - t0
    print(f"target {args.target}: {target.vertex_count} body vertices; outfit: "
          + ", ".join(f"{i.garment.name} layer {i.garment.layer} {i.garment.vertex_count} v" for i in items)
          + f"; loading {load_s:.1f} s")
    variants = {"proxy (default)": FitConfig()}
    if not args.no_baseline:
        variants["no proxy (baseline)"] = dataclasses.replace(FitConfig(), use_proxy=False)
    results = {}
    with tempfile.TemporaryDirectory() as scratch:
        for r in range(args.repeats):  # interleaved, so that load drifts hit both alike
            for name, config in variants.items():
                wall, report = one_run(target, items, config, Path(scratch) / f"{r}-{len(results)}")
                results.setdefault(name, []).append((wall, report))
                print(f"  run {r + 1} {name}: {wall:.1f} s", flush=True)
    cfg = FitConfig()
    print(f"\ndefault resolution: transfer cell {cfg.transfer.cell_size * 100:.1f} cm, "
          f"max {cfg.drape.cloth.max_steps} drape steps per layer, renders {cfg.render_height} px")
    header = f"{'stage':<10}" + "".join(f"{n:>22}" for n in results)
    print(header)
    for stage in STAGES:
        row = f"{stage:<10}"
        for runs in results.values():
            row += f"{statistics.median(r['stages'][stage]['seconds'] for _, r in runs):>20.1f} s"
        print(row)
    print(f"{'total':<10}" + "".join(f"{statistics.median(w for w, _ in runs):>20.1f} s" for runs in results.values()))
    print(f"{'first run':<10}" + "".join(f"{runs[0][0]:>20.1f} s" for runs in results.values()))
    print("\nquality (last run):")
    print(f"{'variant':<22}{'garment':<13}{'sim verts':>9}{'steps':>7}{'drape s':>8}{'inside':>7}{'self-x':>7}"
          f"{'lower-x':>8}{'seam mm':>8}{'p95 vs src':>11}")
    for name, runs in results.items():
        report = runs[-1][1]
        for g, v in report["garments"].items():
            d = v["drape"]
            sim_v = v["proxy"]["proxy_vertices"]
            print(f"{name:<22}{g:<13}{sim_v:>9}{d['simulation']['steps']:>7}{d['simulation']['seconds']:>8.1f}"
                  f"{d['penetration']['count']:>7}{d['self_intersections']:>7}"
                  f"{sum(d['lower_layer_intersections'].values()):>8}{d['seam_gap_max_m'] * 1000:>8.1f}"
                  f"{d['strain_vs_source']['stretch_max_p95']:>11.3f}")


if __name__ == "__main__":
    main()
