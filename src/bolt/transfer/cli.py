"""``bolt transfer``: move garments from a source body to a target body by the displacement field."""

from __future__ import annotations

import json
import time
from pathlib import Path

import click

from ..cli_args import check_body_spec, check_output_folder, load_body, load_garment, run_reporting_errors


@click.command()
@click.option("--source", "source_spec", required=True, metavar="BODY", help="The body the garments fit (preset or file).")
@click.option("--target", "target_spec", required=True, metavar="BODY", help="The body to move them to (preset or file).")
@click.option("--garment", "garment_paths", multiple=True, required=True, metavar="GARMENT",
              type=click.Path(dir_okay=False, path_type=Path), help="A garment file; repeat for several.")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output folder.")
@click.option("--cell-size", type=float, help="Grid cell size [m] (default: TransferConfig's).")
def command(source_spec, target_spec, garment_paths, out, cell_size):
    """Transfer garments to another body (§4.1): garments, a before/after PNG and report.json."""
    run_reporting_errors(_run, source_spec, target_spec, garment_paths, out, cell_size)


def _run(source_spec, target_spec, garment_paths, out: Path, cell_size) -> None:
    import dataclasses

    import numpy as np

    from ..io import write_garment, write_text_atomic
    from ..io.atomic import atomic_folder
    from ..metrics import body_penetration
    from ..render import BODY_COLOR, GARMENT_COLOR, render, save_png
    from .field import TransferConfig, transfer_garment

    check_output_folder(out)  # the cheap checks first: no body is built for a typo
    check_body_spec(source_spec)
    check_body_spec(target_spec)
    garments = [load_garment(p) for p in garment_paths]
    source, target = load_body(source_spec), load_body(target_spec)
    config = TransferConfig() if cell_size is None else dataclasses.replace(TransferConfig(), cell_size=cell_size)
    t0 = time.perf_counter()
    result = transfer_garment(garments, source, target, config)
    seconds = time.perf_counter() - t0
    with atomic_folder(out) as work:  # an earlier OUT stays until this one is whole
        report = {"source": source.name, "target": target.name, "seconds": round(seconds, 3),
                  "field": result.summary(), "garments": []}
        for before, after in zip(garments, result.garments):
            stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in after.name) or "garment"
            write_garment(work / f"{stem}.bolt.json", after)
            views = []
            for body, g in ((source, before), (target, after)):
                for view in ("front", "side"):
                    meshes = [(body.vertices, body.faces, BODY_COLOR), (g.vertices, g.triangles, GARMENT_COLOR)]
                    views.append(render(meshes, view=view, height=560))
            save_png(work / f"{stem}-before-after.png", np.concatenate(views, axis=1))
            report["garments"].append({
                "name": after.name,
                "penetration_on_source": body_penetration(source.vertices, source.faces,
                                                          before.vertices).summary(),
                "penetration_on_target": body_penetration(target.vertices, target.faces, after.vertices).summary(),
            })
        write_text_atomic(work / "report.json", json.dumps(report, indent=2))
    for g in report["garments"]:
        click.echo(f"{g['name']}: inside target {g['penetration_on_target']['count']} vertices")
    click.echo(f"field: {len(result.solves)} outer iterations, converged={result.converged}, {seconds:.1f} s; "
               f"wrote garments, pictures and report.json to {out}/")
