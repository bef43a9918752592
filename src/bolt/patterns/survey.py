"""A survey table of the library and the GarmentCode samples: sizes, meshing and placement
times (median of several runs), edge lengths, penetration, intersections with the body, panels
crossing each other (self-intersecting triangle pairs) and open seam gaps.

    python -m bolt.patterns.survey [BODY ...] [--garmentcode DIR]
"""

from __future__ import annotations

import time

import numpy as np


def _median_time(fn, runs: int):
    times, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), out


def survey_row(pattern, body, *, edge_length: float = 0.015, runs: int = 3) -> dict:
    """Mesh ``pattern`` flat and placed around ``body``; the numbers of one table row."""
    from ..metrics import body_penetration, mesh_intersections, self_intersections
    from ..quality import median_edge_length
    from .meshing import mesh_pattern

    t_mesh, (flat, _) = _median_time(lambda: mesh_pattern(pattern, edge_length=edge_length), runs)
    t_all, (placed, _) = _median_time(lambda: mesh_pattern(pattern, edge_length=edge_length, body=body), runs)
    gaps = [np.linalg.norm(placed.vertices[s.side_a] - placed.vertices[s.side_b], axis=1).max() for s in placed.seams]
    return {
        "panels": len(pattern.panels), "seams": len(pattern.seams), "vertices": flat.vertex_count,
        "median_edge_cm": 100 * median_edge_length(flat), "mesh_ms": 1000 * t_mesh,
        "mesh_and_place_ms": 1000 * t_all,
        "inside": body_penetration(body.vertices, body.faces, placed.vertices).count,
        "intersections": len(mesh_intersections(placed.vertices, placed.triangles, body.vertices, body.faces)),
        "self_intersections": len(self_intersections(placed.vertices, placed.triangles,
                                                     vertex_group=placed.seam_group_of, sewn=False)),
        "max_seam_gap_cm": 100 * float(max(gaps)),
    }


def main(argv=None) -> None:
    import argparse

    from ..bodies import make_preset
    from .garmentcode import read_garmentcode
    from .library import build_pattern, garment_names
    from .meshing import mesh_pattern

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bodies", nargs="*", default=["female-average", "male-average", "child", "obese-2"])
    ap.add_argument("--garmentcode", default=None, help="folder of GarmentCode *_specification.json files")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    cols = ["panels", "seams", "vertices", "median_edge_cm", "mesh_ms", "mesh_and_place_ms", "inside",
            "intersections", "self_intersections", "max_seam_gap_cm"]
    print("| body | garment | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 2) + "|")
    for name in args.bodies:
        body = make_preset(name)
        mesh_pattern(build_pattern("skirt", body), edge_length=0.05, body=body)  # warm kernels, envelope
        items = [(g, build_pattern(g, body)) for g in garment_names()]
        if args.garmentcode:
            from pathlib import Path

            for f in sorted(Path(args.garmentcode).glob("*_specification.json")):
                items.append((f"gc:{f.stem}", read_garmentcode(f, body=body).pattern))
        for label, pattern in items:
            row = survey_row(pattern, body, runs=args.runs)
            cells = [f"{row[c]:.2f}" if isinstance(row[c], float) else str(row[c]) for c in cols]
            print(f"| {name} | {label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
