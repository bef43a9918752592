"""Pattern-refit benchmark (§4.2): Bolt's refit beside the quadratic-only refit and a plain ARAP
flattening (libigl) of the target, on the same input.

    .venv/bin/python benchmarks/refit.py [--repeat 3] [--sizes 5000,20000] [--png DIR]

Inputs: (1) two panels with a curved neckline, meshed by Triangle (unstructured), sewn into a
tube around +Y; target = the tube deformed non-uniformly (``bulge``: +15 % girth at mid-height,
more towards the front, +10 % height). (2) a tube with shaped sides fitted around the torso of
the Anny ``female-average`` body, moved to ``obese-2`` by the displacement of the nearest body
vertices (a crude stand-in for the §4.1 transfer: a strained source, a crumpled target);
with ``--field`` (3) the same tube moved by ``bolt.transfer.transfer_garment`` (§4.1). Prints problem sizes, the median time per step over
``--repeat`` runs (after one warm-up run that compiles the kernels) and the quality of each
method: seam length mismatch, straight-edge deviation from the chord, curved-edge deviation from
its rest shape (up to similarity), strain error against the source (principal stretches).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


from timing import median_time  # noqa: E402  (benchmarks/ is the script folder)


def garment_with(vertex_count: int):
    from tests.refit.refit_garments import arched_tube_garment

    # edge length h for V vertices over two 0.47 × 0.4 m panels; Triangle's area bound is a maximum
    h = np.sqrt(2 * 0.47 * 0.38 / vertex_count * 2 / np.sqrt(3)) * 1.1
    return arched_tube_garment(n_u=int(0.47 / h) + 1, n_v=int(0.4 / h) + 1, max_area=0.55 * h * h)


def arap_flatten(garment, target: np.ndarray) -> np.ndarray:
    """libigl ARAP parametrization of each target panel (10 iterations, one vertex pinned),
    started from the source pattern."""
    import igl

    out = np.zeros_like(garment.pattern)
    for p in range(len(garment.panels)):
        tris = garment.triangles[garment.triangle_panel == p]
        verts = np.unique(tris)
        local = np.searchsorted(verts, tris)
        data = igl.ARAPData()
        data.max_iter = 10
        pin = np.zeros(1, np.int32)  # one pinned vertex fixes the translation
        igl.arap_precomputation(target[verts], local.astype(np.int64), 2, pin, data)
        uv = igl.arap_solve(garment.pattern[verts[pin]], data, garment.pattern[verts])
        out[verts] = uv
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="5000,20000")
    ap.add_argument("--device", default=None)
    ap.add_argument("--png", type=Path, default=None, help="write before/after pattern PNGs here")
    ap.add_argument("--no-anny", action="store_true", help="skip the Anny-body input")
    ap.add_argument("--field", action="store_true",
                    help="also refit the torso tube moved by the §4.1 field transfer (slow: minutes on CPU)")
    args = ap.parse_args()

    import logging

    import warp as wp

    wp.config.log_level = logging.WARNING
    from tests.refit.refit_garments import body_tube, bulge

    from bolt.transfer import RefitConfig, refit_pattern
    from bolt.transfer.refit import pattern_quality

    print(f"device {wp.get_device(args.device)}, median of {args.repeat} runs after a warm-up")
    warm = garment_with(500)
    t0 = time.perf_counter()
    refit_pattern(warm, bulge(warm.vertices), RefitConfig(device=args.device))
    print(f"warm-up (kernel load/compile) {time.perf_counter() - t0:.2f} s")
    cases = []
    for n in (int(s) for s in args.sizes.split(",")):
        g = garment_with(n)
        cases.append(("arched tube, bulge", g, bulge(g.vertices)))
    if not args.no_anny:
        from bolt.bodies import make_preset

        src_body, tgt_body = make_preset("female-average"), make_preset("obese-2")
        for n in (int(s) for s in args.sizes.split(",")):
            cases.append(("Anny torso tube, female-average -> obese-2", *body_tube(src_body, tgt_body, n)))
        if args.field:
            from bolt.transfer import transfer_garment

            n = min(int(s) for s in args.sizes.split(","))
            g, _ = body_tube(src_body, tgt_body, n)
            t0 = time.perf_counter()
            moved = transfer_garment(src_body, tgt_body, g)
            print(f"§4.1 transfer of the {g.vertex_count}-vertex torso tube: {time.perf_counter() - t0:.1f} s, "
                  f"converged {moved.converged}")
            cases.append(("Anny torso tube, §4.1 field transfer to obese-2", g, moved.vertices[0]))
    rows = []
    for label, g, target in cases:
        print(f"\n== {label}: {g.vertex_count} vertices, {len(g.triangles)} triangles, "
              f"{sum(len(lp) for lp in g.boundary_loops)} outline vertices, {len(g.seams)} seams")
        configs = {
            "bolt refit (eq. 5 + 6 by ADMM + tidy-up)": RefitConfig(device=args.device),
            "bolt refit without tidy-up": RefitConfig(tidy_up=False, device=args.device),
            "quadratic only (eq. 5)": RefitConfig(edge_weight=0.0, tidy_up=False, device=args.device),
        }
        results = {}
        for name, cfg in configs.items():
            t, res = median_time(lambda: refit_pattern(g, target, cfg), args.repeat)  # noqa: B023
            results[name] = res
            rows.append((label, g.vertex_count, name, t, res.quality))
        t_arap, arap = median_time(lambda: arap_flatten(g, target), args.repeat)  # noqa: B023
        rows.append((label, g.vertex_count, "libigl ARAP flattening", t_arap, pattern_quality(g, target, arap)))
        full = results["bolt refit (eq. 5 + 6 by ADMM + tidy-up)"]
        steps = ", ".join(f"{k} {v:.3f}" for k, v in full.timings.items())
        print(f"bolt refit steps [s] (last run): {steps}; {full.iterations} ADMM iterations, "
              f"objective {full.objective[0]:.4g} -> {full.objective[-1]:.4g}")
        if args.png:
            from bolt.io.pattern_export import write_pattern_png

            args.png.mkdir(parents=True, exist_ok=True)
            stem = "anny" if label.startswith("Anny") else "tube"
            write_pattern_png(args.png / f"refit-{stem}-{g.vertex_count}.png", full.garment, g.pattern)
    print("\n| input | vertices | method | time [s] | seam mismatch | straight dev [mm] | curve dev [mm] | "
          "turn change [deg] | strain err mean | strain err max | shape distortion | inverted |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for label, v, name, t, q in rows:
        print(f"| {label} | {v} | {name} | {t:.3f} | {q['seam_mismatch_max']:.3%} | "
              f"{q['straight_deviation_max'] * 1e3:.2f} | {q['curved_deviation_max'] * 1e3:.2f} | "
              f"{np.degrees(q['turn_change_max']):.2f} | {q['strain_error_mean']:.4f} | {q['strain_error_max']:.3f} | "
              f"{q['shape_distortion_mean']:.4f} | {q['inverted_triangles']} |")

if __name__ == "__main__":
    main()
