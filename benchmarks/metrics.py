"""Metrics benchmark: Bolt's Warp intersection/penetration checks beside libigl on the same input.

    .venv/bin/python benchmarks/metrics.py [--repeat 5] [--device cpu]

Prints problem sizes, median times of ``--repeat`` runs and the counts found by both (they
must agree).  Input: an Anny body and an offset shell of it pushed 3 mm inward in places.
"""

from __future__ import annotations

import argparse

import numpy as np

from timing import median_time  # noqa: E402  (benchmarks/ is the script folder)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--device", default=None)
    ap.add_argument("--preset", default="obese-2")
    args = ap.parse_args()

    import igl
    import igl.predicates
    import warp as wp

    from bolt.bodies import make_preset
    from bolt.metrics import body_penetration, mesh_intersections, self_intersections

    wp.config.log_level = 30
    body = make_preset(args.preset)
    v, f = body.vertices, body.faces
    rng = np.random.default_rng(0)
    wobble = 0.006 * np.sin(v[:, 1] * 40.0)[:, None] + rng.normal(0, 0.0005, v.shape)
    shell = v + (0.003 + wobble) * body.vertex_normals  # partly inside, crossing the body
    # warm-up (kernel compile / load) outside the timings
    self_intersections(v, f[:10], device=args.device)

    rows = []
    t, ours = median_time(lambda: mesh_intersections(shell, f, v, f, device=args.device), args.repeat)
    ti, ref = median_time(lambda: igl.predicates.find_intersections(shell, f, v, f), args.repeat)
    rows.append(("shell x body intersections", f"{len(f)} x {len(f)} tris", t, len(ours), ti, len(ref[1])))
    t, ours = median_time(lambda: self_intersections(v, f, device=args.device), args.repeat)
    ti, ref = median_time(lambda: igl.predicates.find_self_intersections(v, f), args.repeat)
    rows.append(("body self-intersections", f"{len(f)} tris", t, len(ours), ti, len(ref[1])))
    t, pen = median_time(lambda: body_penetration(v, f, shell, device=args.device), args.repeat)
    ti, w = median_time(lambda: igl.fast_winding_number(v, f, shell), args.repeat)
    rows.append(("penetration (winding number)", f"{len(shell)} pts", t, pen.count, ti, int((w > 0.5).sum())))

    print(f"device: {wp.get_device(args.device)}  body: {args.preset}  repeats: {args.repeat} (median)")
    print(f"{'check':<30} {'size':>22} {'bolt s':>8} {'bolt n':>7} {'libigl s':>9} {'libigl n':>9} {'ratio':>6}")
    for name, size, tb, nb, tl, nl in rows:
        print(f"{name:<30} {size:>22} {tb:8.3f} {nb:7d} {tl:9.3f} {nl:9d} {tl / tb:6.2f}")


if __name__ == "__main__":
    main()
