"""Benchmark of the 3D garment transfer (§4.1) against the naive transfer.

The naive transfer moves each garment vertex by the displacement of its closest source-body point
(it keeps its offset from the body). Both run on the same inputs: a torso + upper-arm shell
garment made from the source body (tests/transfer/conftest.py, until the garment library lands)
moved from ``female-average`` to the target preset. Printed: problem sizes, per-stage times
(median of ``--repeat`` runs), iterations, penetrations (``bolt.metrics.body_penetration``) and the
triangle strain distribution (``bolt.metrics.triangle_strain``); PNGs of the results go to
``--out``. ``--preconditioners`` also times one linear solve of the pressure formulation with
each preconditioner.

    .venv/bin/python benchmarks/transfer.py --cell-size 0.02 --repeat 3
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "transfer"))


def _strain_line(garment, positions) -> str:
    from bolt.metrics import triangle_strain

    st = triangle_strain(garment, positions)
    hi, lo = st["stretch_max"], st["stretch_min"]
    q = lambda a, p: np.percentile(a, p)
    return (f"stretch_max p50 {q(hi, 50):.3f} p95 {q(hi, 95):.3f} p99 {q(hi, 99):.3f} | "
            f"stretch_min p01 {q(lo, 1):.3f} p05 {q(lo, 5):.3f} p50 {q(lo, 50):.3f}")


def _penetration_line(body, positions) -> str:
    from bolt.metrics import body_penetration

    p = body_penetration(body.vertices, body.faces, positions)
    return f"inside {p.count:4d} ({p.percent:.2f} %), max depth {1e3 * p.max_depth:.1f} mm"


def _render(path: Path, body, garment, positions) -> None:
    from bolt.render import BODY_COLOR, GARMENT_COLOR, render, save_png

    images = [render([(body.vertices, body.faces, BODY_COLOR), (positions, garment.triangles, GARMENT_COLOR)],
                     view=view, height=480) for view in ("front", "side")]
    h = max(i.shape[0] for i in images)
    save_png(path, np.concatenate([np.pad(i, ((0, h - i.shape[0]), (0, 8), (0, 0)), constant_values=255)
                                   for i in images], axis=1))


def _plane_segments(v: np.ndarray, f: np.ndarray, y: float) -> np.ndarray:
    """Segments [S, 2, 2] (x, z) where the mesh crosses the plane Y = y."""
    d = v[f][:, :, 1] - y
    segs = []
    for t, dt in zip(v[f], d):
        pts = [t[i] + (t[j] - t[i]) * dt[i] / (dt[i] - dt[j]) for i, j in ((0, 1), (1, 2), (2, 0))
               if (dt[i] < 0) != (dt[j] < 0)]
        if len(pts) == 2:
            segs.append([[p[0], p[2]] for p in pts])
    return np.asarray(segs).reshape(-1, 2, 2)


def _draw_slice(path: Path, body, curves, y: float) -> None:
    """Horizontal cross-section at height y [m] through the target body (grey) and garments (colours)."""
    from PIL import Image, ImageDraw

    body_segs = _plane_segments(body.vertices, body.faces, y)
    lo, hi = body_segs.reshape(-1, 2).min(0) - 0.05, body_segs.reshape(-1, 2).max(0) + 0.05
    scale = 1400.0
    size = ((hi - lo) * scale).astype(int)
    image = Image.new("RGB", (int(size[0]), int(size[1]) + 24), "white")
    draw = ImageDraw.Draw(image)
    to_px = lambda p: ((p[0] - lo[0]) * scale, (hi[1] - p[1]) * scale + 24)
    for segs, colour in [(body_segs, (120, 120, 120))] + [(_plane_segments(v, f, y), c) for v, f, c, _ in curves]:
        for a, b in segs:
            draw.line([to_px(a), to_px(b)], fill=colour, width=2)
    draw.text((4, 4), f"y = {y:.3f} m: body grey, " + ", ".join(n for *_, n in curves), fill=(0, 0, 0))
    buf = path.with_suffix(".tmp.png")
    image.save(buf)
    buf.replace(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", default="obese-2")
    parser.add_argument("--cell-size", type=float, default=0.02)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default="/tmp/bolt-transfer-bench")
    parser.add_argument("--preconditioners", action="store_true")
    parser.add_argument("--set", nargs="*", default=[], help="TransferConfig overrides, name=value")
    args = parser.parse_args()

    from bolt.bodies import make_preset
    from bolt.transfer import TransferConfig, transfer_garment
    from bolt.transfer.field import naive_transfer
    from conftest import shell_garment

    overrides = {}
    for item in args.set:
        name, value = item.split("=")
        overrides[name] = type(getattr(TransferConfig(), name))(value) if value not in ("True", "False") \
            else value == "True"
    config = TransferConfig(cell_size=args.cell_size, **overrides)
    source, target = make_preset("female-average"), make_preset(args.target)
    garment = shell_garment(source)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"female-average -> {args.target}: body {source.vertex_count} vertices, garment {garment.vertex_count} "
          f"vertices / {len(garment.triangles)} triangles; cell {config.cell_size * 100:.1f} cm")
    print("config:", {k: v for k, v in dataclasses.asdict(config).items() if k != "device"})

    # warm-up (kernel compilation / cache load), not timed
    transfer_garment(source, target, garment, dataclasses.replace(config, outer_iterations=1,
                                                                  fixed_point_iterations=1))
    naive_transfer(source, target, garment)

    times, results = [], []
    for _ in range(args.repeat):
        t = time.perf_counter()
        naive = naive_transfer(source, target, garment)
        times.append(time.perf_counter() - t)
    naive_time = float(np.median(times))
    times = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        results.append(transfer_garment(source, target, garment, config))
        times.append(time.perf_counter() - t)
    field_time = float(np.median(times))
    r = results[int(np.argsort(times)[len(times) // 2])]

    print("\n== field solves (median run) ==")
    for i, s in enumerate(r.solves):
        print(f"outer {i + 1}: cells {s.cell_count} (boundary {s.boundary_cell_count}), dofs {s.dof_count}, "
              f"band {100 * s.band_outside:.1f} cm out / {100 * s.band_inside:.1f} cm in; fixed-point "
              f"{s.fixed_point_iterations}, CG {list(s.cg_iterations)}, compressed cells {s.compressed_cells}; "
              f"body discrepancy p95 {1e3 * s.discrepancy:.2f} mm, mean {1e3 * s.discrepancy_mean:.2f} mm, "
              f"max {1e3 * s.discrepancy_max:.1f} mm")
        print("         seconds", {k: round(v, 2) for k, v in s.seconds.items()})
    print(f"converged {r.converged}; stage totals", {k: round(v, 2) for k, v in r.seconds.items()})

    print("\n== quality on the target body ==")
    print(f"{'method':8s} {'time [s]':>9s}  penetration / strain")
    print(f"{'source':8s} {'':>9s}  {_penetration_line(source, garment.vertices)}")
    print(f"{'':8s} {'':>9s}  {_strain_line(garment, garment.vertices)}")
    for name, t, pos in (("naive", naive_time, naive), ("field", field_time, r.vertices[0])):
        print(f"{name:8s} {t:9.3f}  {_penetration_line(target, pos)}")
        print(f"{'':8s} {'':>9s}  {_strain_line(garment, pos)}")
        _render(out / f"transfer_{name}_{args.target}.png", target, garment, pos)
    _render(out / "transfer_source.png", source, garment, garment.vertices)
    armpit_y = source.landmarks["shoulder.L"][1] - 0.085 + float((target.vertices - source.vertices)[:, 1].mean())
    _draw_slice(out / f"transfer_slice_armpit_{args.target}.png", target,
                [(naive, garment.triangles, (220, 40, 40), "naive red"),
                 (r.vertices[0], garment.triangles, (30, 80, 220), "field blue")], armpit_y)
    print(f"times: median of {args.repeat} runs, all runs field {[round(x, 2) for x in times]}")
    print(f"renders in {out}")

    if args.preconditioners:
        print("\n== one linear solve of the pressure formulation, eq. (1), per preconditioner ==")
        for name, cap in (("multigrid", 400), ("diagonal", 20000)):
            cfg = dataclasses.replace(config, unilateral=False, outer_iterations=1, preconditioner=name,
                                      cg_max_iterations=cap)
            t = time.perf_counter()
            res = transfer_garment(source, target, garment, cfg)
            s = res.solves[0]
            print(f"{name:10s} CG iterations {s.cg_iterations[0]:6d} (cap {cap}), setup "
                  f"{s.seconds.get('preconditioner', 0.0):.2f} s, solve {s.seconds['solve']:.2f} s, "
                  f"total {time.perf_counter() - t:.2f} s")


if __name__ == "__main__":
    main()
