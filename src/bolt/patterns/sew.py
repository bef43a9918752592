"""Sewing a pattern onto a body: the *source garment* the rest of the pipeline starts from.

    pattern (library name, native pattern file or GarmentCode JSON)
      → mesh_pattern (matching seam vertices) → placement around the body
      → bolt.drape.sewing.sew: seams pulled shut, joined into seam groups, settled

and the ``bolt sew`` command.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import click

from ..cli_args import run_reporting_errors
from ..model import Body, Garment


@dataclass
class SewnGarment:
    """A sewn garment, its report, and the garment as placed before sewing (same topology)."""

    garment: Garment
    report: dict = field(default_factory=dict)
    placed: Garment | None = None


def prepare_pattern(spec: str, **options):
    """The cheap half of :func:`load_pattern`: everything checked that needs no body.

    A library name and its options are checked; a native pattern file is read and validated
    (units included); a GarmentCode specification is imported once without a body, which runs
    all of its checks.  Returns ``make(body) -> Pattern``, which drafts the library garment or
    imports the GarmentCode spec for that body (a native pattern is body-independent).

    Raises:
        BoltInputError (typed) for a bad pattern, ``click.UsageError`` for options given to a
        file.
    """
    from ..model import FileFormatError
    from . import garment_names, read_garmentcode, read_pattern
    from .library import build_pattern, check_options

    path = Path(spec)
    if spec in garment_names():
        check_options(spec, options)  # build_pattern's own checks, before any body is built
        return lambda body: build_pattern(spec, body, **options)
    if not path.is_file():
        raise FileFormatError(f"{spec!r} is neither a library garment nor a file", file=spec,
                              fix=f"use one of {', '.join(garment_names())} or a pattern file")
    if options:
        raise click.UsageError("garment options apply to library garments only")
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise FileFormatError(f"not JSON ({err.msg} at line {err.lineno})", file=str(path),
                              fix="give a bolt-pattern JSON or a GarmentCode specification") from None
    if isinstance(data, dict) and data.get("format") == "bolt-pattern":
        pattern = read_pattern(path)
        return lambda body: pattern
    read_garmentcode(path)  # every check of the import; the body only scales the placement
    return lambda body: read_garmentcode(path, body=body).pattern


def load_pattern(spec: str, body: Body, **options):
    """A Pattern from a library name (with keyword options), a native pattern file or a
    GarmentCode specification JSON."""
    return prepare_pattern(spec, **options)(body)


def sew_pattern(pattern, body: Body, *, edge_length: float = 0.015, config=None, body_obstacles: bool = True,
                floor: bool = True, device=None) -> SewnGarment:
    """Mesh, place and sew ``pattern`` on ``body``; the report holds the metrics module's figures.

    A pattern too small for the body is refused before the simulation
    (:func:`bolt.patterns.wearable.check_wearable`, :class:`~bolt.patterns.wearable.UnwearableError`);
    the report's ``girths`` holds the comparisons of one that passed.

    ``body_obstacles`` also keeps the body's vertices off the cloth's faces while settling (see
    :class:`bolt.drape.draper.DrapeConfig`); on by default, by measurement: over the library on the
    average bodies it cut cloth triangles crossed by body triangles from 284 to 78 at no extra time.
    The report's ``body_intersections`` counts those crossings.  ``floor`` adds the ground the body
    stands on to the colliders (:func:`bolt.drape.field.floor_slab`), as a drape has it."""
    from ..drape import CollisionField
    from ..drape.field import floor_slab
    from ..drape.sewing import SewConfig, sew
    from ..metrics import garment_report
    from ..model.mesh import vertex_normals
    from .meshing import mesh_pattern
    from .wearable import check_wearable

    t0 = time.perf_counter()
    placed, _info = mesh_pattern(pattern, edge_length=edge_length, body=body)
    mesh_s = time.perf_counter() - t0
    girths = check_wearable(placed, body)  # a pattern too small for the body costs no simulation
    field = CollisionField([(body.vertices, body.faces)] + ([floor_slab(body.vertices)] if floor else []),
                           device=device)
    obstacles, fixed = None, []
    if body_obstacles:
        obstacles = (body.vertices, vertex_normals(body.vertices, body.faces), body.topology[0])
        fixed = [(body.vertices, body.faces)]
    result = sew(placed, field, config or SewConfig(), obstacles=obstacles, fixed=fixed, device=device)
    report = garment_report(result.garment, body, device=device)
    report["sewing"] = result.summary()
    report["mesh_seconds"] = round(mesh_s, 3)
    report["girths"] = [dataclasses.asdict(c) for c in girths]
    return SewnGarment(result.garment, report, placed)


@click.command()
@click.argument("pattern", required=False)
@click.option("--list", "list_", is_flag=True, help="List the library garments and exit.")
@click.option("--body", "body_spec", default="female-average", show_default=True, metavar="BODY",
              help="A body preset name or a body file (.glb, .obj).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path),
              help="Output garment file (.bolt.json); a PNG and report.json are written beside it.")
@click.option("--edge-length", default=0.015, show_default=True, help="Target mesh edge length [m].")
@click.option("--option", "options", multiple=True, metavar="KEY=VALUE",
              help="A library garment option, e.g. ease=0.12 (repeatable).")
@click.option("--layer", type=int, help="Override the garment's layer number.")
@click.option("--no-gates", is_flag=True, help="Report the quality gates but do not judge (exit 0).")
def command(pattern, list_, body_spec, out, edge_length, options, layer, no_gates):
    """Sew a pattern onto a body: PATTERN is a library name, a pattern file or a GarmentCode JSON.

    \b
    The sewn garment is judged by the quality gates (docs/quality.md): nothing inside or crossed
    by the body, no self-intersection, seams <= 1 mm.  One that fails is written with .failed in
    its names (NAME.failed.bolt.json, NAME.failed.png, report.failed.json), so an earlier good
    garment at --out stays as it was, and the command exits 6.
    Exit codes: 0 ok, 2 usage error, 3 bad input, 4 output not written, 6 quality gates failed.
    """
    if list_:
        from . import list_garments

        for name, description in list_garments():
            click.echo(f"{name:14s} {description}")
        return
    if not pattern or out is None:
        raise click.UsageError("give PATTERN and --out (or --list)")
    failures = run_reporting_errors(_run, pattern, body_spec, out, edge_length, options, layer, not no_gates)
    if failures:
        import sys

        first = str(failures[0]) + (f" and {len(failures) - 1} more" if len(failures) > 1 else "")
        click.echo(f"bolt: error: quality gates failed: {first} (written to {_failed_path(out).name}, "
                   f"{out.name} left as it was)", err=True)
        sys.exit(6)


def _failed_path(path: Path) -> Path:
    """``shirt.bolt.json`` → ``shirt.failed.bolt.json``: where a garment that fails its gates goes."""
    stem, dot, rest = path.name.partition(".")
    return path.with_name(f"{stem}.failed{dot}{rest}")


def _parse_options(options) -> dict:
    out = {}
    for item in options:
        key, sep, value = item.partition("=")
        if not sep:
            raise click.UsageError(f"--option {item!r} must look like key=value")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            out[key.strip()] = value
    return out


def _run(pattern_spec, body_spec, out: Path, edge_length, options, layer, judge: bool = True) -> list:
    """Sew and write; returns the quality gates the garment fails (empty: passed or not judged)."""
    import dataclasses

    import numpy as np

    from ..cli_args import check_body_spec, load_body
    from ..io import write_garment, write_text_atomic
    from ..metrics.gates import QualityGates, check_gates
    from ..render import BODY_COLOR, GARMENT_COLOR, render, save_png
    from .meshing import check_edge_length
    from .wearable import UnwearableError

    if not out.name.endswith(".json"):
        raise click.UsageError("--out must be a .bolt.json garment file")
    # the cheap checks first: a broken pattern or an unknown body costs no body build (~11 s)
    make_pattern = prepare_pattern(pattern_spec, **_parse_options(options))
    check_edge_length(edge_length)
    check_body_spec(body_spec)
    body = load_body(body_spec)
    pattern = make_pattern(body)
    if layer is not None:
        pattern = dataclasses.replace(pattern, layer=layer)
    t0 = time.perf_counter()
    try:
        sewn = sew_pattern(pattern, body, edge_length=edge_length)
    except UnwearableError as err:
        raise err.with_file(pattern_spec) if Path(pattern_spec).is_file() else err from None
    g = sewn.garment
    gates = QualityGates() if judge else QualityGates(enabled=False)
    failures = check_gates(sewn.report, gates, garment=g.name)
    target = _failed_path(out) if failures else out
    write_garment(target, g)
    views = [render([(body.vertices, body.faces, BODY_COLOR), (g.vertices, g.triangles, GARMENT_COLOR)], view=v,
                    height=640) for v in ("front", "side", "back")]
    png = target.with_name(target.name.split(".")[0] + (".failed" if failures else "") + ".png")
    save_png(png, np.concatenate(views, axis=1))
    report = {"pattern": pattern_spec, "body": body.name, "garment": g.name, "layer": g.layer,
              "seconds": round(time.perf_counter() - t0, 3), **sewn.report,
              "quality": {"judged": gates.enabled, "passed": not failures, "failures": [str(f) for f in failures]}}
    report_path = out.with_name("report.failed.json" if failures else "report.json")
    write_text_atomic(report_path, json.dumps(report, indent=2))
    pen = report["penetration"]
    rounds = report["sewing"]["untangling"]
    untangled = f" (untangled from {rounds[0]['pairs_before']})" if rounds else ""
    click.echo(f"{g.name}: {g.vertex_count} vertices, inside body {pen['count']}, crossing the body "
               f"{report['body_intersections']}, self-intersections {report['self_intersections']}{untangled}, "
               f"seam gap {report['seam_gap_max_m'] * 1000:.2f} mm; "
               f"wrote {target}, {png.name}, {report_path.name}")
    return failures
