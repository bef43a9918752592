"""``bolt drape``: drape garments on a body layer by layer, with a picture per layer and a report."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

from ..cli_args import (
    check_body_spec,
    check_output_folder,
    load_body,
    load_garment,
    run_reporting_errors,
    safe_name,
)

#: Layer colours of the pictures (the body is drawn in the renderer's body colour).
LAYER_COLORS = ((0.20, 0.42, 0.80), (0.85, 0.45, 0.15), (0.25, 0.65, 0.35), (0.65, 0.30, 0.65))


@click.command()
@click.option("--body", "body_spec", required=True, metavar="BODY",
              help="A body preset name (see `bolt body --list`) or a body file (.glb, .obj; one of another "
                   "topology is registered to Anny first).")
@click.option("--garment", "garment_paths", multiple=True, required=True, metavar="GARMENT",
              type=click.Path(dir_okay=False, path_type=Path),
              help="A garment file (.bolt.json or OBJ with pattern UVs); repeat for an outfit.")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output folder.")
@click.option("--max-steps", default=300, show_default=True, help="Step budget per layer.")
@click.option("--no-self-collision", is_flag=True, help="Skip cloth–cloth contact (faster, less safe).")
def command(body_spec, garment_paths, out, max_steps, no_self_collision):
    """Drape garments on a body, lowest layer first (the progressive draper).

    \b
    Writes OUT/<garment>.bolt.json (the draped garments), OUT/layer-<k>-<garment>.png and
    OUT/report.json: per garment its penetration into the body, self-intersections,
    intersections with each lower layer, seam gap, strain, steps and time.  OUT is built
    beside itself and replaces an earlier OUT only once everything is written; it must be new,
    empty or an earlier Bolt result.
    """
    run_reporting_errors(_run, body_spec, garment_paths, out, max_steps, not no_self_collision)


def _run(body_spec, garment_paths, out: Path, max_steps: int, self_collision: bool) -> None:
    import dataclasses

    import numpy as np

    from ..io import write_garment, write_text_atomic
    from ..io.atomic import atomic_folder
    from ..model import Outfit
    from ..render import BODY_COLOR, render, save_png
    from .draper import DrapeConfig, drape

    t0 = time.perf_counter()
    check_body_spec(body_spec)  # the cheap checks first: no body is built for a typo
    garments = [load_garment(p) for p in garment_paths]
    Outfit(tuple(garments), name="drape")  # unique names, one outfit
    check_output_folder(out)
    body = load_body(body_spec)
    load_s = time.perf_counter() - t0
    config = DrapeConfig()
    config = dataclasses.replace(config, cloth=dataclasses.replace(config.cloth, max_steps=max_steps,
                                                                   self_collision=self_collision))

    def told(g, i, n, simulated):
        click.echo(f"draping layer {g.layer} ({i + 1}/{n}): {g.name}, {simulated.vertex_count} vertices", err=True)

    result = drape(body, garments, config, progress=told)
    with atomic_folder(out) as work:  # an earlier result in OUT stays until this one is whole
        meshes = [(body.vertices, body.faces, BODY_COLOR)]
        files = []
        for k, layer in enumerate(result.layers):
            g = layer.garment
            path = work / f"{safe_name(g.name)}.bolt.json"
            write_garment(path, g)
            meshes.append((g.vertices, g.triangles, LAYER_COLORS[k % len(LAYER_COLORS)]))
            views = [render(meshes, view=v, height=640) for v in ("front", "side", "back")]
            png = work / f"layer-{k}-{safe_name(g.name)}.png"
            save_png(png, np.concatenate(views, axis=1))
            files += [path.name, png.name]
        report = {"body": body.name, "load_seconds": round(load_s, 3), **result.report(), "files": files}
        write_text_atomic(work / "report.json", json.dumps(report, indent=2))
    for g in report["garments"]:
        sim = g["simulation"]
        click.echo(f"{g['name']}: {sim['steps']} steps, {sim['seconds']:.1f} s, settled={sim['settled']}, "
                   f"inside body {g['penetration']['count']}, self-intersections {g['self_intersections']}, "
                   f"seam gap {g['seam_gap_max_m'] * 1000:.2f} mm")
    click.echo(f"wrote {len(result.layers)} draped garments, pictures and report.json to {out}/")


