"""Sewing benchmark (issue: garments, part 5/9): every library garment and both GarmentCode samples
sewn onto Anny bodies, with per-phase times and the quality of the result.

    .venv/bin/python benchmarks/sew.py [--bodies female-average,male-average] [--edge 0.015] [--repeat 1]

Per garment × body it prints the problem size, the median over ``--repeat`` runs of the whole
sewing time and, from the last run, the phases (meshing and placement, closing steps, the
untangling: triangle pairs it started from, iterations and time, the settling steps) and the
result: vertices inside the body, cloth triangles crossed by the body, self-intersecting triangle
pairs, the largest seam gap and the mean warp / weft strain.  Untangling off (``--no-untangle``)
gives the same table without it, for the ratio; ``--sew key=value,...`` changes other sewing
settings (``bolt.drape.sewing.SewConfig``) the same way.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from corpus import sew_config  # noqa: E402  (benchmarks/ is the script folder)
from timing import median_time  # noqa: E402

GARMENTCODE = ROOT / "tests" / "data" / "garmentcode"


def patterns(body):
    from bolt.patterns import list_garments, read_garmentcode
    from bolt.patterns.library import build_pattern

    for name, _ in list_garments():
        yield name, build_pattern(name, body)
    for spec in sorted(GARMENTCODE.glob("*_specification.json")):
        yield "GC " + spec.name.split("_specification")[0], read_garmentcode(spec, body=body).pattern


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bodies", default="female-average,male-average")
    ap.add_argument("--edge", type=float, default=0.015)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--no-untangle", action="store_true", help="sew without the untangling rounds")
    ap.add_argument("--only", default="", help="comma-separated garment names (GarmentCode: 'GC shirt_mean')")
    ap.add_argument("--sew", default="", help="SewConfig overrides, key=value,... (e.g. sew_self_collision=all)")
    args = ap.parse_args()

    from bolt.bodies import make_preset
    from bolt.drape.untangle import UntangleConfig
    from bolt.patterns.sew import sew_pattern

    config = sew_config(args.sew)
    if args.no_untangle:
        config = dataclasses.replace(config, untangle=UntangleConfig(rounds=0))
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    print(f"edge {args.edge * 100:.1f} cm, untangling {'off' if args.no_untangle else 'on'}, "
          f"median of {args.repeat} run(s){', sewing ' + args.sew if args.sew else ''}")
    header = ("body", "garment", "V", "sew s", "mesh s", "closing", "untangle pairs/iter/s", "settle",
              "inside", "body-x", "self-x", "gap mm", "warp", "weft")
    print(" | ".join(header))
    totals = []
    for body_name in args.bodies.split(","):
        body = make_preset(body_name)
        for name, pattern in patterns(body):
            if only and name not in only:
                continue
            seconds, sewn = median_time(
                lambda p=pattern, b=body: sew_pattern(p, b, edge_length=args.edge, config=config), args.repeat)
            rep = sewn.report
            sw = rep["sewing"]
            rounds = sw["untangling"]
            unt = (f"{rounds[0]['pairs_before']}/{sum(r['iterations'] for r in rounds)}/"
                   f"{sum(r['seconds'] for r in rounds):.2f}") if rounds else "-"
            row = (body_name, name, rep["vertices"], f"{seconds:.1f}", f"{rep['mesh_seconds']:.2f}",
                   sw["closing"]["steps"], unt, sw["settling"]["steps"], rep["penetration"]["count"],
                   rep["body_intersections"], rep["self_intersections"], f"{rep['seam_gap_max_m'] * 1000:.2f}",
                   f"{rep['strain']['warp_mean']:.3f}", f"{rep['strain']['weft_mean']:.3f}")
            print(" | ".join(str(v) for v in row), flush=True)
            totals.append((rep["penetration"]["count"], rep["body_intersections"], rep["self_intersections"],
                           rep["seam_gap_max_m"] <= 1e-3))
    clean = sum(1 for t in totals if t[0] == 0 and t[1] == 0 and t[2] == 0 and t[3])
    print(f"clean (nothing inside, no crossing of the body or itself, seams <= 1 mm): {clean} of {len(totals)}")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - t0:.0f} s")
