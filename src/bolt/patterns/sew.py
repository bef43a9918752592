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
from ..quality import DEFAULT_QUALITY, QUALITIES, median_edge_length, quality
from .garmentcode import GC_ARMSCYE_DEPTH, GC_BUST_HEIGHT, GC_NECK_HEIGHT, GC_NECK_WIDTH, GC_SHOULDER_WIDTH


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


HOLD_STIFFNESS = 1.0e4
"""Stiffness of a :class:`~bolt.patterns.pattern.Hold` per metre of held edge [N/m per m]: an
80 cm waistband is held by 8,000 N/m in all, so that a skirt's weight moves it < 1 mm."""

UNDERARM_FRACTION = GC_ARMSCYE_DEPTH / (GC_NECK_HEIGHT - GC_BUST_HEIGHT)
"""The underarm's height between the neck joint (0) and the bust line (1): GarmentCode's mean body's
armscye depth over its bust line (12.9 and 25.7 cm below the neck)."""

NECK_HALF_WIDTH = (GC_NECK_WIDTH - 0.02) / 2 / GC_SHOULDER_WIDTH
"""How far out from the neck joint a neckline or collar edge may go, as a fraction of the shoulder
width: GarmentCode keeps it 1 cm inside the side of the neck (neck width 18.9 cm, shoulders
36.5 cm)."""


def body_holds(pattern, garment: Garment, info, body: Body, *, stiffness: float = HOLD_STIFFNESS):
    """The pattern's :class:`~bolt.patterns.pattern.Hold` s on ``body`` as
    :class:`~bolt.drape.solver.PlaneHolds` on the meshed ``garment`` (``info``: its
    :class:`~bolt.patterns.meshing.MeshInfo`), or None when the pattern holds nothing: a
    ``waist`` edge is held at the waist's height and an ``underarm`` edge at the underarm's, both
    ways, a ``neck.L`` / ``neck.R`` edge kept from going farther out than the side of the neck; a
    vertex placed lower than its landmark (farther in than the neck's side) is held where it is
    placed instead.  Each vertex of a held edge is held by ``stiffness`` × its share of the
    edge's length.

    Raises:
        BoltInputError: the body lacks a landmark a hold needs.
    """
    import numpy as np

    from ..drape.solver import PlaneHolds
    from ..model import BoltInputError

    if not pattern.holds:
        return None
    lm, m = body.landmarks or {}, body.measurements or {}

    def need(name, where=lm, what="landmark"):
        if name not in where:
            raise BoltInputError(f"body has no {what} {name!r}, which the pattern's holds need",
                                 element=f"body {body.name!r}", fix="use an Anny body or a body with landmarks")
        return np.asarray(where[name], np.float64)

    planes = {}
    for kind in {h.kind for h in pattern.holds}:
        if kind == "waist":
            planes[kind] = ((0.0, 1.0, 0.0), need("waist")[1])
        elif kind == "underarm":
            neck, bust = need("neck")[1], need("bust")[1]
            planes[kind] = ((0.0, 1.0, 0.0), neck - UNDERARM_FRACTION * (neck - bust))
        else:  # neck.L / neck.R: not farther out than the side of the neck (the body's left is +x)
            half = NECK_HALF_WIDTH * float(need("shoulder_width", m, "measurement"))
            side = 1.0 if kind == "neck.L" else -1.0
            planes[kind] = ((-side, 0.0, 0.0), -side * (need("neck")[0] + side * half))
    share: dict[int, float] = {}
    kind_of: dict[int, str] = {}
    for h in pattern.holds:
        ids = info.edge_vertices[(h.panel, h.edge)]
        seg = np.linalg.norm(np.diff(garment.pattern[ids], axis=0), axis=1)
        w = np.zeros(len(ids))
        w[:-1] += 0.5 * seg
        w[1:] += 0.5 * seg
        for v, wv in zip(ids.tolist(), w):
            share[v] = share.get(v, 0.0) + wv
            kind_of.setdefault(v, h.kind)
    vertices = np.array(sorted(share), np.int64)
    normals = np.array([planes[kind_of[v]][0] for v in vertices], np.float64)
    offsets = np.array([planes[kind_of[v]][1] for v in vertices], np.float64)
    # a vertex placed below its landmark is held where it is: a dress placed from its shoulders,
    # its waist seam below a shorter body's waist, is not pushed up to the waist
    placed = np.einsum("ij,ij->i", normals, garment.vertices[vertices])
    # a waist or underarm edge stays at its height both ways: the closing has no friction, and a
    # tight waistband rides up the body as a loose one slips down
    level = np.array([kind_of[v] in ("waist", "underarm") for v in vertices])
    return PlaneHolds(vertices, normals, np.minimum(offsets, placed),
                      stiffness * np.array([share[v] for v in vertices]), two_sided=level)


def sewing_colliders(body: Body, *, floor: bool = True, body_obstacles: bool = True, device=None):
    """What :func:`sew_pattern` sews against on ``body``: the collision field (the body, and the
    floor it stands on when ``floor``), the body's vertices as obstacles (vertices, normals,
    edges) or None, and the meshes the sewn cloth must not cross."""
    from ..drape import CollisionField
    from ..drape.field import floor_slab
    from ..model.mesh import vertex_normals

    field = CollisionField([(body.vertices, body.faces)] + ([floor_slab(body.vertices)] if floor else []),
                           device=device)
    if not body_obstacles:
        return field, None, []
    obstacles = (body.vertices, vertex_normals(body.vertices, body.faces), body.topology[0])
    return field, obstacles, [(body.vertices, body.faces)]


#: The sewing's retry (beyond the paper): a garment that still intersects itself or the body after
#: its untangling rounds is sewn again from its placement with cloth–cloth contact within each
#: panel while the seams close (``SewConfig.sew_self_collision = "panel"``), and the attempt with
#: fewer intersections is kept.  Not the default, by measurement on the GarmentCode corpus at
#: 1.5 cm on female-average (benchmarks/corpus.py --sew sew_self_collision=panel): it passes
#: rand_s01183, whose flaring back panel the closing without contact folds through itself
#: (1,733 pairs within it after closing, 104 left after untangling; with contact none), but it
#: stalls the seams of others (a sleeve's cap held off its armhole by the panel's own contacts,
#: then snapped shut through the torso): 9 of 40 designs fail against 7 without it.
SEW_RETRY: tuple[tuple[str, dict], ...] = (("cloth contact within each panel while the seams close",
                                            {"sew_self_collision": "panel"}),)


def _plain(changes: dict) -> dict:
    """``changes`` as JSON can hold them (a nested config as its fields)."""
    return {k: dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v for k, v in changes.items()}


def sew_pattern(pattern, body: Body, *, edge_length: float = 0.015, config=None, body_obstacles: bool = True,
                floor: bool = True, holds: bool = True, retry=SEW_RETRY, device=None) -> SewnGarment:
    """Mesh, place and sew ``pattern`` on ``body``; the report holds the metrics module's figures.

    A pattern too small for the body is refused before the simulation
    (:func:`bolt.patterns.wearable.check_wearable`, :class:`~bolt.patterns.wearable.UnwearableError`);
    the report's ``girths`` holds the comparisons of one that passed.

    ``body_obstacles`` also keeps the body's vertices off the cloth's faces while settling (see
    :class:`bolt.drape.draper.DrapeConfig`); on by default, by measurement: over the library on the
    average bodies it cut cloth triangles crossed by body triangles from 284 to 78 at no extra time.
    The report's ``body_intersections`` counts those crossings.  ``floor`` adds the ground the body
    stands on to the colliders (:func:`bolt.drape.field.floor_slab`), as a drape has it.  ``holds``
    holds the pattern's held edges (:class:`~bolt.patterns.pattern.Hold`, e.g. a GarmentCode
    waistband) at their landmarks while the seams close and the garment first settles
    (:func:`body_holds`), then lets go.

    ``retry``: (name, SewConfig changes) tried in order while the sewn garment is inside, crossed
    by or intersecting itself (:data:`SEW_RETRY`; empty: none); each attempt sews from the
    placement again, and the one with the fewest of those is kept.  The report's ``attempts``
    lists every attempt's counts and seconds, ``attempt`` names the one kept."""
    from ..drape.sewing import SewConfig, sew
    from ..metrics import garment_report
    from ..warmup import compile_kernels
    from .meshing import mesh_pattern
    from .wearable import check_wearable

    compile_kernels(device)  # a fresh machine compiles them side by side, not one by one
    t0 = time.perf_counter()
    placed, info = mesh_pattern(pattern, edge_length=edge_length, body=body)
    mesh_s = time.perf_counter() - t0
    girths = check_wearable(placed, body)  # a pattern too small for the body costs no simulation
    field, obstacles, fixed = sewing_colliders(body, floor=floor, body_obstacles=body_obstacles, device=device)
    held = body_holds(pattern, placed, info, body) if holds else None
    config = config or SewConfig()
    best, attempts = None, []
    for name, changes in (("as configured", {}), *retry):
        tried = dataclasses.replace(config, **changes)
        if changes and tried == config:
            continue
        result = sew(placed, field, tried, obstacles=obstacles, fixed=fixed, holds=held, device=device)
        report = garment_report(result.garment, body, device=device)
        # cloth vertices inside the body, triangles crossed by it, self-intersecting pairs
        counts = {"inside": report["penetration"]["count"], "body_intersections": report["body_intersections"],
                  "self_intersections": report["self_intersections"]}
        attempts.append({"name": name, "changes": _plain(changes), **counts, "seconds": round(result.seconds, 3)})
        tangled = sum(counts.values())
        if best is None or tangled < best[3]:
            best = (result, report, name, tangled)
        if tangled == 0:
            break
    result, report, kept, _ = best
    report["sewing"] = result.summary()
    report["attempts"], report["attempt"] = attempts, kept
    report["mesh_seconds"] = round(mesh_s, 3)
    report["girths"] = [dataclasses.asdict(c) for c in girths]
    return SewnGarment(result.garment, report, placed)


#: Steps of the drift check (:func:`drift_check`): 1 s of simulated time at the default step.
DRIFT_STEPS = 30


def drift_check(garment: Garment, body: Body, config=None, steps: int = DRIFT_STEPS, device=None) -> dict:
    """Is the sewn ``garment`` at rest?  How far [mm] its vertices move in ``steps`` more steps of
    the sewing's settling (``config``'s cloth settings; the body and the floor as colliders, the
    body's vertices as obstacles), from rest: median, p99 and max, and the simulated time [s].

    The sewing's settling stops when few vertices move more than a few millimetres a step, which
    is not equilibrium; its rest phase then steps on until fewer than 1 % of the vertices move
    0.03 mm a step (the report's ``sewing.settling.at_rest``), and this check says,
    independently, whether the garment stays where it is (docs/quality.md, *Not at rest*).  It
    runs the contact model the rest phase ends in (every edge).  Continuing the sewing's own
    solver gives the same numbers: it carries no velocity past its settling."""
    from ..drape.draper import drift
    from ..drape.sewing import SewConfig

    config = config or SewConfig()
    field, obstacles, _ = sewing_colliders(body, device=device)
    return drift(garment, field, config.cloth, steps, obstacles=obstacles, device=device)


@click.command()
@click.argument("pattern", required=False)
@click.option("--list", "list_", is_flag=True, help="List the library garments and exit.")
@click.option("--body", "body_spec", default="female-average", show_default=True, metavar="BODY",
              help="A body preset name or a body file (.glb, .obj; one of another topology is registered "
                   "to Anny first, docs/bodies.md).")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path),
              help="Output garment file (.bolt.json); a PNG and report.json are written beside it.")
@click.option("--quality", "quality_name", type=click.Choice(list(QUALITIES)), default=DEFAULT_QUALITY,
              show_default=True, help="Cloth edges of 2.5, 1.5 or 1.0 cm (bolt.quality).")
@click.option("--edge-length", type=float, default=None,
              help="Target mesh edge length [m]; overrides --quality.")
@click.option("--option", "options", multiple=True, metavar="KEY=VALUE",
              help="A library garment option, e.g. ease=0.12 (repeatable).")
@click.option("--layer", type=int, help="Override the garment's layer number.")
@click.option("--no-gates", is_flag=True, help="Report the quality gates but do not judge (exit 0).")
def command(pattern, list_, body_spec, out, quality_name, edge_length, options, layer, no_gates):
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
    if edge_length is None:
        edge_length = quality(quality_name).edge_length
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
    from ..model.body import floor_height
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
    # on the floor the sewing stands the body on, with the shadow: a hem on the ground shows
    ground = floor_height(body.vertices)
    views = [render([(body.vertices, body.faces, BODY_COLOR), (g.vertices, g.triangles, GARMENT_COLOR)], view=v,
                    height=640, ground=ground) for v in ("front", "side", "back")]
    png = target.with_name(target.name.split(".")[0] + (".failed" if failures else "") + ".png")
    save_png(png, np.concatenate(views, axis=1))
    report = {"pattern": pattern_spec, "body": body.name, "garment": g.name, "layer": g.layer,
              "edge_length_m": edge_length, "median_edge_m": round(median_edge_length(g), 4),
              "seconds": round(time.perf_counter() - t0, 3), **sewn.report, "drift": drift_check(g, body),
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
