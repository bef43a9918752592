"""``bolt refit``: refit a garment's sewing pattern to its transferred 3D shape (paper §4.2)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..cli_args import check_output_folder, run_reporting_errors, safe_name


@click.command(name="refit")
@click.option("--source-garment", "source_path", type=click.Path(path_type=Path), required=True,
              help="The garment on the source body, with its pattern (.bolt.json or .obj with UVs).")
@click.option("--transferred", "transferred_path", type=click.Path(path_type=Path), required=True,
              help="The same garment transferred onto the target body (same mesh, new 3D positions).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True, help="Output folder.")
@click.option("--edge-weight", type=float, default=None, help="κ [m] of the edge terms, eq. (6); 0 = quadratic only.")
@click.option("--iterations", type=int, default=None, help="Maximum ADMM iterations.")
@click.option("--no-tidy-up", is_flag=True, help="Skip the Dirichlet tidy-up of interior vertices (§4.2.5).")
@click.option("--device", default=None, help="Warp device (default: Warp's default device).")
def command(source_path, transferred_path, out, edge_weight, iterations, no_tidy_up, device):
    """Refit the sewing pattern of --source-garment to its --transferred 3D shape.

    \b
    Writes to --out: NAME.refit.bolt.json (the garment on the target with its new pattern),
    NAME.pattern.json, NAME.pattern.svg (source and refit outlines), NAME.pattern.dxf
    (DXF-AAMA), NAME.pattern.png and refit-report.json (quality and timings).
    Exit codes: 0 ok, 3 bad input, 4 output not written.
    """
    run_reporting_errors(_run, source_path, transferred_path, out, edge_weight, iterations, no_tidy_up, device)


def _run(source_path, transferred_path, out, edge_weight, iterations, no_tidy_up, device):
    import dataclasses

    from ..io import load_asset, write_garment, write_text_atomic
    from ..io.atomic import atomic_folder
    from ..io.pattern_export import (
        write_pattern_dxf,
        write_pattern_json,
        write_pattern_png,
        write_pattern_svg,
    )
    from ..model import BoltInputError, FileFormatError, Garment
    from ..patterns.garmentcode_export import write_garmentcode
    from .refit import RefitConfig, check_same_garment, refit_pattern

    check_output_folder(out, marker="refit-report.json")
    garments = []
    for path in (source_path, transferred_path):
        asset = load_asset(path)
        if not isinstance(asset, Garment):
            raise FileFormatError("this is a body, not a garment", file=str(path),
                                  fix="give a garment file (.bolt.json, or .obj with pattern UVs)")
        garments.append(asset)
    source, transferred = garments
    check_same_garment(source, transferred, file=str(transferred_path))
    overrides = {"device": device}
    if edge_weight is not None:
        overrides["edge_weight"] = edge_weight
    if iterations is not None:
        overrides["admm_iterations"] = iterations
    if no_tidy_up:
        overrides["tidy_up"] = False
    config = dataclasses.replace(RefitConfig(), **overrides)
    result = refit_pattern(source, transferred.vertices, config)
    refit = dataclasses.replace(result.garment, file=None)

    stem = safe_name(source.name)
    files = {
        "garment": f"{stem}.refit.bolt.json", "json": f"{stem}.pattern.json", "svg": f"{stem}.pattern.svg",
        "dxf": f"{stem}.pattern.dxf", "png": f"{stem}.pattern.png",
    }
    with atomic_folder(out) as work:  # an earlier OUT stays until this one is whole
        write_garment(work / files["garment"], refit)
        write_pattern_json(work / files["json"], refit, source.pattern)
        write_pattern_svg(work / files["svg"], refit, source.pattern)
        write_pattern_dxf(work / files["dxf"], refit)
        write_pattern_png(work / files["png"], refit, source.pattern)
        try:  # GarmentCode holds no seam inside a panel and no hole: say so rather than drop them
            write_garmentcode(work / f"{stem}_specification.json", refit)
            files["garmentcode"] = f"{stem}_specification.json"
        except BoltInputError as err:
            click.echo(f"note: no GarmentCode spec written: {err.problem} ({err.element})")
        report = {
            "garment": source.name, "vertices": source.vertex_count, "triangles": len(source.triangles),
            "config": {k: v for k, v in dataclasses.asdict(config).items()},
            "admm_iterations": result.iterations,
            "objective": {"start": float(result.objective[0]), "end": float(result.objective[-1])},
            "quality": result.quality, "timings": result.timings, "files": files,
        }
        write_text_atomic(work / "refit-report.json", json.dumps(report, indent=1))
    q = result.quality
    click.echo(f"refit {source.name!r}: {source.vertex_count} vertices, {result.iterations} ADMM iterations, "
               f"{result.timings['total']:.2f} s")
    click.echo(f"  seam length mismatch {q['seam_mismatch_max']:.3%}, straight edges within "
               f"{q['straight_deviation_max'] * 1000:.2f} mm, strain error {q['strain_error_mean']:.4f} (mean), "
               f"{q['inverted_triangles']} inverted triangles, area x{q['area_ratio']:.3f}")
    click.echo(f"wrote {', '.join(files.values())} and refit-report.json to {out}/")
