"""``bolt rig``: skin weights for garments on a body, written as a rigged GLB + USD with a report."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click
import numpy as np

from ..cli_args import check_body_spec, load_body, load_garment, run_reporting_errors


def _strongest_joints(result, joint_count: int, count: int = 3) -> list[int]:
    total = result.dense(joint_count).sum(axis=0)
    return [int(j) for j in np.argsort(-total)[:count] if total[j] > 0]


@click.command("rig")
@click.option("--body", "body_spec", required=True, metavar="PRESET|FILE",
              help="A body preset name (see `bolt body --list`) or a body file (.glb, .obj; one of another "
                   "topology is registered to Anny first and keeps its own rig if it has one).")
@click.option("--garment", "garment_paths", multiple=True, required=True,
              type=click.Path(dir_okay=False, path_type=Path),
              help="A garment draped on that body (.bolt.json or .obj with pattern vt); repeatable, inner layer first.")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Output .glb; the USD, report.json and pictures go beside it.")
@click.option("--usd", "usd_format", type=click.Choice(["usda", "usdc"]), default="usda", show_default=True,
              help="USD flavour written beside the GLB.")
@click.option("--influences", type=click.Choice(["4", "8"]), default="4", show_default=True,
              help="Skin influences per vertex.")
@click.option("--method", type=click.Choice(["normal", "closest"]), default="normal", show_default=True,
              help="normal: search along the cloth normals (paper §7); closest: closest body point (baseline).")
@click.option("--search-distance", type=float, default=0.12, show_default=True,
              help="How far the normal search looks in each direction [m].")
@click.option("--inpaint", is_flag=True, help="Solve unmatched vertices by a Laplace equation instead of closest point.")
@click.option("--panel-colors", is_flag=True,
              help="One material per panel instead of the fabric and label materials (docs/exports.md).")
@click.option("--pictures/--no-pictures", default=True, show_default=True,
              help="Write weight heat maps and the posed character as PNG.")
def command(body_spec, garment_paths, out, usd_format, influences, method, search_distance, inpaint, panel_colors,
            pictures):
    """Rig garments to a body: weights by cloth normals, a GLB + USD character and report.json.

    \b
    Writes OUT (.glb), OUT's stem .usda/.usdc, report.json (weights matched by normal or by
    fallback, body penetration and layer intersections in the bind pose, arms lowered 40° and a
    walking frame) and, unless --no-pictures, PNG heat maps and posed views beside OUT.
    """
    run_reporting_errors(_run, body_spec, garment_paths, out, usd_format, int(influences), method, search_distance, inpaint,
             panel_colors, pictures)


def _run(body_spec, garment_paths, out, usd_format, influences, method, search_distance, inpaint, panel_colors,
         pictures):
    from ..io import write_text_atomic
    from ..io.glb import write_character_glb
    from ..io.usd import write_character_usd
    from ..model import Outfit, SkeletonError
    from . import POSES, RigConfig, pose_character, posed_report, transfer_weights
    from .pose import posed_local_matrices

    if out.suffix.lower() != ".glb":
        raise click.UsageError("--out must end in .glb")
    config = RigConfig(method=method, max_influences=influences, search_distance=search_distance, inpaint=inpaint)
    seconds = {}
    t0 = time.perf_counter()
    check_body_spec(body_spec)  # the cheap checks first: no body is built for a typo
    garments = [load_garment(p) for p in garment_paths]
    Outfit(tuple(garments), name=out.stem)  # unique garment names
    body = load_body(body_spec)
    if not body.is_rigged:
        from ..model import SkinWeightError

        raise SkinWeightError("the body has no rig", file=body.file, fix="give a rigged body (a preset or a skinned GLB)")
    seconds["load"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    rigs = [transfer_weights(g, body, config) for g in garments]
    seconds["weights"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    usd_path = out.with_suffix(f".{usd_format}")
    write_character_glb(out, body, garments, rigs, max_influences=influences, panel_colors=panel_colors)
    frames = [body.skeleton.local_matrices]
    poses = []
    for pose in POSES.values():
        try:
            frames.append(posed_local_matrices(body.skeleton, pose))
            poses.append(pose)
        except SkeletonError:
            pass  # a skeleton without Anny's joint names: reported as skipped below
    write_character_usd(usd_path, body, garments, rigs, max_influences=influences, panel_colors=panel_colors,
                        frames=frames)
    seconds["export"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    posed = posed_report(body, garments, rigs, tuple(POSES.values()))
    seconds["posed_check"] = time.perf_counter() - t0

    images = []
    if pictures:
        from ..render import save_png
        from .pictures import posed_pictures, weight_heatmaps

        t0 = time.perf_counter()
        for g, rig in zip(garments, rigs):
            joints = _strongest_joints(rig, body.skeleton.joint_count)
            name = f"{out.stem}-weights-{g.name}.png"
            save_png(out.parent / name, weight_heatmaps(body, g, rig, joints))
            images.append({"file": name, "joints": [body.skeleton.joint_names[j] for j in joints]})
        shots = [("bind", *pose_character(body, garments, rigs, None))]
        shots += [(p.name, *pose_character(body, garments, rigs, p)) for p in poses]
        name = f"{out.stem}-posed.png"
        save_png(out.parent / name, posed_pictures(body, garments, shots))
        images.append({"file": name, "poses": [s[0] for s in shots]})
        seconds["pictures"] = time.perf_counter() - t0

    report = {
        "body": body.name, "method": method, "influences": influences,
        "files": {"glb": out.name, "usd": usd_path.name, "images": images},
        "garments": {g.name: {"layer": g.layer, **r.summary()} for g, r in zip(garments, rigs)},
        "poses": posed,
        "seconds": seconds,
    }
    write_text_atomic(out.parent / "report.json", json.dumps(report, indent=1))
    for g, r in zip(garments, rigs):
        click.echo(f"{g.name}: {g.vertex_count} vertices, {r.normal_count} matched by normal, "
                   f"{r.fallback_count} by closest-point fallback, {r.inpainted_count} inpainted")
    for pose_name, entry in posed.items():
        if "skipped" in entry:
            click.echo(f"pose {pose_name}: skipped ({entry['skipped']})")
            continue
        inside = sum(e["body_penetration"]["count"] for e in entry["garments"].values())
        crossings = sum(entry["layer_intersections"].values())
        click.echo(f"pose {pose_name}: {inside} garment vertices inside the body, {crossings} layer intersections")
    click.echo(f"wrote {out}, {usd_path.name} and report.json to {out.parent}/")
