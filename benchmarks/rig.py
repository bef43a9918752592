"""Rig benchmark: skin weights by cloth normals (§7) beside the closest-point method and libigl.

    .venv/bin/python benchmarks/rig.py [--repeat 5] [--device cpu] [--out /tmp/bolt-bench-rig]

Two inputs on Anny's female-average body:
  * the Fig. 7 armpit: the body re-bound with its upper arms turned 20° in (1-2 cm between arm
    and torso) and two sleeves around the left upper arm, 1 cm and 2 cm from the skin;
  * a loose skirt: a tube of radius 0.2 m around the thighs, whose normals at the front and back
    pass between the legs (the normal search misses there: fallback vs inpainting).
Methods: ``normal`` (Bolt, §7), ``normal+inpaint``, ``closest`` (Bolt's closest-point mode, Fig. 7a)
and ``igl-closest`` (libigl's point_mesh_squared_distance + barycentric interpolation, no
smoothing: the independent peer of the closest-point method). Prints problem sizes, median
times, match counts, the Fig. 7 count (armpit vertices of the inner layer dominated by torso
bones), the weights' Dirichlet energy over garment edges, and the posed check (garment vertices
inside the posed body, layer intersections, self-intersections) with arms lowered 40° and
walking. Writes heat-map PNGs to --out.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the closed-form test garments live in tests/


from timing import median_time  # noqa: E402  (benchmarks/ is the script folder)


def igl_closest(garment, body, influences):
    """Closest body point by libigl, the body's weights interpolated there, top-k renormalized."""
    import igl

    from bolt.rig import top_influences
    from bolt.rig.weights import dense_weights

    _, face, point = igl.point_mesh_squared_distance(garment.vertices, body.vertices, body.faces)
    tri = body.vertices[body.faces[face]]
    bary = igl.barycentric_coordinates(point, tri[:, 0].copy(), tri[:, 1].copy(), tri[:, 2].copy())
    w_body = dense_weights(body.skin_joints, body.skin_weights, body.skeleton.joint_count)
    dense = np.einsum("vc,vcj->vj", bary, w_body[body.faces[face]])
    return top_influences(dense, influences)


def dirichlet(garment, joints, weights, joint_count):
    """Σ over garment edges of |w_i − w_j|² (dense weights): how rough the weights are."""
    from bolt.rig.weights import dense_weights

    d = dense_weights(joints, weights, joint_count)
    e = garment.topology[0]
    return float(((d[e[:, 0]] - d[e[:, 1]]) ** 2).sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--device", default=None)
    ap.add_argument("--out", type=Path, default=Path("/tmp/bolt-bench-rig"))
    args = ap.parse_args()

    import warp as wp
    from tests.conftest import tube_garment
    from tests.rig.arm_sleeves import PINCH, arm_frame, arm_sleeve, descendants

    from bolt.bodies import make_preset
    from bolt.render import View, render, save_png
    from bolt.rig import ARMS_DOWN, WALK, RigConfig, posed_report, transfer_weights
    from bolt.rig.pictures import captioned, heat_meshes
    from bolt.rig.pose import rebind

    wp.config.log_level = 30
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    body = rebind(make_preset("female-average"), PINCH)
    print(f"body: {body.vertex_count} vertices, {len(body.faces)} triangles, {body.skeleton.joint_count} joints "
          f"({time.perf_counter() - t0:.1f} s to build)")
    J = body.skeleton.joint_count
    sleeves = [arm_sleeve(body, 0.01, start=0.3, end=0.9, nu=64, nv=28, name="inner"),
               arm_sleeve(body, 0.02, start=0.3, end=0.9, nu=64, nv=28, name="outer", layer=1)]
    skirt = tube_garment(radius=0.2, height=0.3, nu=61, nv=25, y0=0.45, name="skirt")
    cases = {"armpit": sleeves, "skirt": [skirt]}
    for name, gs in cases.items():
        print(f"{name}: " + ", ".join(f"{g.name} {g.vertex_count} vertices / {len(g.triangles)} triangles" for g in gs))
    transfer_weights(sleeves[0], body, device=args.device)  # warm-up: kernel load/compile

    methods = {
        "normal": lambda g: transfer_weights(g, body, RigConfig(), device=args.device),
        "normal+inpaint": lambda g: transfer_weights(g, body, RigConfig(inpaint=True), device=args.device),
        "closest": lambda g: transfer_weights(g, body, RigConfig(method="closest"), device=args.device),
        "igl-closest": lambda g: igl_closest(g, body, 4),
    }
    a, axis, length, _, _ = arm_frame(body)
    toward_torso = np.array([-1.0, 0, 0]) + axis[0] * axis
    toward_torso /= np.linalg.norm(toward_torso)
    arm = descendants(body.skeleton, "upperarm01.L")
    left_leg = descendants(body.skeleton, "upperleg01.L")

    header = (f"{'case':<7} {'method':<15} {'time/garment':>12} {'normal':>7} {'fallbk':>6} {'inpnt':>5} {'fig7':>5} "
              f"{'dirichlet':>9} | {'inside: down':>12} {'walk':>5} | {'layer x: down':>13} {'walk':>5} | "
              f"{'self x: down':>12} {'walk':>5}")
    print(header)
    print("-" * len(header))
    results = {}
    for case, gs in cases.items():
        for method, fn in methods.items():
            t, rigs = median_time(lambda fn=fn, gs=gs: [fn(g) for g in gs], args.repeat)
            results[case, method] = rigs
            pairs = [(r.joints, r.weights) if hasattr(r, "joints") else r for r in rigs]
            counts = [(r.normal_count, r.fallback_count, r.inpainted_count) if hasattr(r, "source")
                      else (0, gs[k].vertex_count, 0) for k, r in enumerate(rigs)]
            fig7 = "-"
            if case == "armpit":
                inner = gs[0]
                rel = inner.vertices - a
                radial = rel - np.outer(rel @ axis, axis)
                radial /= np.linalg.norm(radial, axis=1, keepdims=True)
                pit = (radial @ toward_torso > 0.7) & (rel @ axis < 0.5 * length)
                from bolt.rig.weights import dense_weights

                arm_w = dense_weights(*pairs[0], J)[:, arm].sum(axis=1)
                fig7 = f"{int((arm_w[pit] < 0.5).sum())}/{int(pit.sum())}"
            energy = sum(dirichlet(g, *p, J) for g, p in zip(gs, pairs))
            rep = posed_report(body, gs, pairs, (ARMS_DOWN, WALK), device=args.device)

            def total(pose, key, rep=rep):
                return sum(e[key] if key == "self_intersections" else e["body_penetration"]["count"]
                           for e in rep[pose]["garments"].values())

            layer = {p: sum(rep[p]["layer_intersections"].values()) for p in ("arms-down-40", "walk")}
            n, f, i = (sum(c[k] for c in counts) for k in range(3))
            print(f"{case:<7} {method:<15} {t / len(gs) * 1000:10.1f}ms {n:7d} {f:6d} {i:5d} {fig7:>5} {energy:9.3f} | "
                  f"{total('arms-down-40', 'inside'):12d} {total('walk', 'inside'):5d} | {layer['arms-down-40']:13d} "
                  f"{layer['walk']:5d} | {total('arms-down-40', 'self_intersections'):12d} "
                  f"{total('walk', 'self_intersections'):5d}")

    # agreement of Bolt's closest-point mode (no smoothing) with libigl's
    from bolt.rig.weights import dense_weights

    raw = transfer_weights(sleeves[1], body, RigConfig(method="closest", weight_smoothing_iterations=0),
                           device=args.device)
    ref = igl_closest(sleeves[1], body, 4)
    diff = np.abs(raw.dense(J) - dense_weights(*ref, J)).max()
    print(f"closest point, Bolt (unsmoothed) vs libigl: max weight difference {diff:.2e}")

    # timings of export and the posed check on the armpit character
    from bolt.io.glb import write_character_glb
    from bolt.io.usd import write_character_usd

    rigs = results["armpit", "normal"]
    t_glb, _ = median_time(lambda: write_character_glb(args.out / "armpit.glb", body, sleeves, rigs), args.repeat)
    t_usd, _ = median_time(lambda: write_character_usd(args.out / "armpit.usdc", body, sleeves, rigs), args.repeat)
    t_rep, _ = median_time(lambda: posed_report(body, sleeves, rigs, device=args.device), args.repeat)
    print(f"export: GLB {t_glb * 1000:.0f} ms, USD (usdc) {t_usd * 1000:.0f} ms; posed check (3 poses) {t_rep * 1000:.0f} ms")

    # pictures: the arm's share of the inner layer's weights (Fig. 7), the skirt's left-leg weight
    # seen from inside the torso toward the arm: the sleeve's armpit side, which faces the torso
    from_torso = View(forward=tuple(-toward_torso), up=tuple(-axis))
    images = []
    for method in ("closest", "normal"):
        r = results["armpit", method][0]
        value = r.dense(J)[:, arm].sum(axis=1)
        meshes = heat_meshes(sleeves[0].vertices, sleeves[0].triangles, value)
        images.append(captioned(render(meshes, view=from_torso, height=360),
                                f"inner sleeve, armpit side: arm bones' weight, {method}"))
    for method in ("normal", "normal+inpaint"):
        r = results["skirt", method][0]
        meshes = [(body.vertices, body.faces, (0.85, 0.85, 0.85)),
                  *heat_meshes(skirt.vertices, skirt.triangles, r.dense(J)[:, left_leg].sum(axis=1))]
        meshes = _crop(meshes, skirt.vertices.min(0) - 0.15, skirt.vertices.max(0) + 0.1)
        images.append(captioned(render(meshes, view="front", height=420), f"skirt, left leg's weight: {method}"))
    for k, image in enumerate(images):
        name = ["fig7-closest", "fig7-normal", "skirt-fallback", "skirt-inpaint"][k]
        save_png(args.out / f"{name}.png", image)
    print(f"pictures: {args.out}/fig7-closest.png, fig7-normal.png, skirt-fallback.png, skirt-inpaint.png")


def _crop(meshes, lo, hi):
    out = []
    for v, f, c in meshes:
        keep = ((v[f] >= lo) & (v[f] <= hi)).all(axis=2).any(axis=1)
        if keep.any():
            used, faces = np.unique(f[keep], return_inverse=True)
            out.append((v[used], faces.reshape(-1, 3), c))
    return out


if __name__ == "__main__":
    main()
