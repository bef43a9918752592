"""Collision field (§5.1): direct BVH queries against a baked grid, and the cost per layer.

    PYTHONPATH=. .venv/bin/python benchmarks/field.py [--points 8000] [--repeat 5] [--voxel 0.005]

Direct: each query runs a closest-point + winding-number search per collider (``CollisionField``).
Baked: the same union field sampled once on a grid around the body (Warp ``Volume``), then
trilinear lookups; it only pays off when the baking cost is spread over enough queries.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

from timing import median_time  # noqa: E402  (benchmarks/ is the script folder)


@wp.kernel
def _sample(volume: wp.uint64, points: wp.array(dtype=wp.vec3), out: wp.array(dtype=float)):
    i = wp.tid()
    uvw = wp.volume_world_to_index(volume, points[i])
    out[i] = wp.volume_sample_f(volume, uvw, wp.Volume.LINEAR)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=8000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--voxel", type=float, default=0.005)
    args = ap.parse_args()

    from tests.conftest import torso_tube

    from bolt.bodies import make_preset
    from bolt.drape import CollisionField

    body = make_preset("female-average")
    layers = [torso_tube(body, nu=120, nv=30, offset=0.012 + 0.015 * k, squeeze=1.0 + 0.1 * k) for k in range(3)]
    rng = np.random.default_rng(0)
    # query points where cloth lives: the layers' vertices, jittered by a centimetre
    cloth = np.concatenate([g.vertices for g in layers])
    pts = (cloth[rng.integers(0, len(cloth), args.points)] + rng.normal(0, 0.01, (args.points, 3))).astype(np.float32)
    lo, hi = cloth.min(0) - 0.05, cloth.max(0) + 0.05
    p = wp.array(pts, dtype=wp.vec3)
    d = wp.empty(len(pts), dtype=float)
    n = wp.empty(len(pts), dtype=wp.vec3)

    print(f"{args.points} query points; body {len(body.vertices)} vertices; layers of "
          f"{layers[0].vertex_count} vertices")
    print("| colliders | direct query [ms] | per collider [ms] |")
    print("|---|---|---|")
    meshes = [(body.vertices, body.faces)]
    direct = []
    for k in range(len(layers) + 1):
        field = CollisionField(meshes)
        field.query_wp(p, d, n)  # warm-up (kernel load)
        t = median_time(lambda f=field: f.query_wp(p, d, n), args.repeat, synchronize=wp.synchronize)[0]
        direct.append(t)
        print(f"| body + {k} layers | {t * 1e3:.1f} | {t * 1e3 / (k + 1):.1f} |")
        if k < len(layers):
            meshes.append((layers[k].vertices, layers[k].triangles))

    # baked dense grid over the same box, all colliders
    field = CollisionField(meshes)
    h = args.voxel
    shape = np.ceil((hi - lo) / h).astype(int) + 1
    grid = np.stack(np.meshgrid(*[lo[a] + h * np.arange(shape[a]) for a in range(3)], indexing="ij"), axis=-1)
    gp = wp.array(grid.reshape(-1, 3).astype(np.float32), dtype=wp.vec3)
    gd = wp.empty(len(gp), dtype=float)
    gn = wp.empty(len(gp), dtype=wp.vec3)
    t0 = time.perf_counter()
    field.query_wp(gp, gd, gn)
    wp.synchronize()
    values = gd.numpy().reshape(tuple(shape))
    volume = wp.Volume.load_from_numpy(values, min_world=tuple(lo.tolist()), voxel_size=h, bg_value=1.0)
    bake = time.perf_counter() - t0
    out = wp.empty(len(pts), dtype=float)
    wp.launch(_sample, dim=len(pts), inputs=[volume.id, p, out])
    t_sample = median_time(lambda: wp.launch(_sample, dim=len(pts), inputs=[volume.id, p, out]), args.repeat,
                           synchronize=wp.synchronize)[0]
    field.query_wp(p, d, n)
    err = np.abs(out.numpy() - d.numpy())
    near = np.abs(d.numpy()) < 0.01
    print()
    print(f"baked grid: {int(np.prod(shape))} voxels at {h * 1000:.0f} mm, bake {bake:.2f} s, lookup "
          f"{t_sample * 1e3:.2f} ms; |error| near the surface (<1 cm): median {np.median(err[near]) * 1e3:.2f} mm, "
          f"max {err[near].max() * 1e3:.2f} mm")
    steps = bake / max(direct[-1] - t_sample, 1e-9)
    print(f"the bake costs as much as {steps:.0f} steps of direct queries at body + {len(layers)} layers")


if __name__ == "__main__":
    main()
