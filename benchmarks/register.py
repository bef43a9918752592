"""Registration (bolt.bodies.register) on bodies of another topology made from Anny, where the
truth is known: per body its vertex count, the seconds per stage, the fit as the report gives
it (the given surface's distance to the registered body and back, mean and p99 per region)
and the error against the truth (the registered surface's distance to the true surface, and
how far each registered vertex is from the same Anny vertex of the truth: a tangential slide
the surface distance does not see).

    .venv/bin/python benchmarks/register.py [--repeat 3] [--only NAME]

Bodies: a decimated adult man (8k vertices), the same refined and decimated to 25k vertices,
a woman in a T-pose (arms 3° below horizontal) with holes at the eyes and mouth, a child, and
a short heavy woman.  Medians over ``--repeat`` runs for the times.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

CASES = {
    "man-8k": dict(phenotype={"gender": 0.3, "weight": 0.65, "height": 0.45, "muscle": 0.6}, faces_kept=0.6),
    "man-25k": dict(phenotype={"gender": 0.3, "weight": 0.65, "height": 0.45, "muscle": 0.6}, faces_kept=1.8, refine=1),
    "woman-t-pose-holes": dict(phenotype={"gender": 0.9, "weight": 0.35, "age": 0.55}, arms_deg=45.0, legs_deg=6.0,
                                faces_kept=0.45, holes=True),
    "child": dict(phenotype={"age": 0.25, "gender": 0.7}, faces_kept=0.45),
    "short-heavy-woman": dict(phenotype={"gender": 1.0, "weight": 0.9, "height": 0.3}, legs_deg=6.0, arms_deg=8.0,
                              faces_kept=0.45),
}


def main() -> None:
    import igl

    from bolt.bodies.anny_adapter import anny_faces
    from bolt.bodies.register import register_body
    from bolt.bodies.synthetic import other_topology, posed_anny
    from bolt.model import Body

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--only", default=None)
    args = parser.parse_args()
    faces = anny_faces()
    print("body | V | parametric s | offset s | total s | given->reg body mean/p99 mm | hands | feet | head | "
          "reg->truth mean/p99 mm | same-vertex mean/p99 mm")
    for name, case in CASES.items():
        if args.only and name != args.only:
            continue
        case = dict(case)
        truth = posed_anny(case.pop("phenotype"), arms_deg=case.pop("arms_deg", 0.0),
                           legs_deg=case.pop("legs_deg", 0.0))
        v, f = other_topology(truth, faces, **case)
        given = Body(vertices=v, faces=f, name=name)
        runs = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            reg = register_body(given)
            runs.append((time.perf_counter() - t, reg))
        reg = runs[-1][1]
        sec = {k: statistics.median(r.report["seconds"][k] for _, r in runs) for k in ("parametric", "offset")}
        total = statistics.median(t for t, _ in runs)
        back = reg.report["given_to_registered"]
        d = np.sqrt(igl.point_mesh_squared_distance(reg.fitted.vertices, truth, faces)[0])
        same = np.linalg.norm(reg.fitted.vertices - truth, axis=1)

        def mm(s):
            return f"{s['mean'] * 1000:.2f} / {s['p99'] * 1000:.1f}"

        print(f"{name} | {len(v)} | {sec['parametric']:.1f} | {sec['offset']:.1f} | {total:.1f} | {mm(back['body'])} | "
              f"{mm(back['hands'])} | {mm(back['feet'])} | {mm(back['head'])} | "
              f"{d.mean() * 1000:.2f} / {np.percentile(d, 99) * 1000:.1f} | "
              f"{same.mean() * 1000:.1f} / {np.percentile(same, 99) * 1000:.1f}", flush=True)


if __name__ == "__main__":
    main()
