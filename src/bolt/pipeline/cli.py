"""``bolt fit`` and ``bolt demo``: one character, or the built-in demo gallery."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..quality import DEFAULT_QUALITY, QUALITIES

EXIT_INTERNAL, EXIT_INPUT, EXIT_OUTPUT, EXIT_QUALITY = 1, 3, 4, 6


def _fail(err: BaseException) -> None:
    """One line on stderr and the documented exit code."""
    from ..model import BoltInputError
    from .fit import FitError, QualityGateError

    cause = err.cause if isinstance(err, FitError) else err
    click.echo(f"bolt: error: {err}", err=True)
    if isinstance(err, QualityGateError):
        sys.exit(EXIT_QUALITY)
    if isinstance(cause, BoltInputError):
        sys.exit(EXIT_INPUT)
    if isinstance(cause, OSError):
        sys.exit(EXIT_OUTPUT)
    sys.exit(EXIT_INTERNAL)


@click.command("fit")
@click.option("--source", "source_spec", default=None, metavar="BODY",
              help="The body the outfit's garments were fitted on (preset or .glb/.obj); garments may name "
                   "their own in the outfit file.")
@click.option("--outfit", "outfit_path", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Outfit YAML: garment files, layers, source bodies (docs/outfit.md).")
@click.option("--target", "target_spec", required=True, metavar="BODY",
              help="The body to dress: a preset, a rigged .glb, or any body mesh (.glb/.obj of another "
                   "topology is registered to Anny first, docs/bodies.md).")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output folder.")
@click.option("--quality", "quality_name", type=click.Choice(list(QUALITIES)), default=DEFAULT_QUALITY,
              show_default=True, help="Transfer cells of 3, 2 or 1.5 cm, for garments sewn at 2.5, 1.5 or 1.0 cm "
                                      "(bolt.quality); a garment meshed coarser is named in the report.")
@click.option("--cell-size", type=click.FloatRange(min=0.005, max=0.2), default=None,
              help="Transfer grid cell [m]; overrides --quality.")
@click.option("--max-steps", type=click.IntRange(min=1), default=None,
              help="Drape step budget per layer (default 300).")
@click.option("--render-height", type=click.IntRange(min=16, max=8192), default=640, show_default=True,
              help="PNG height [px].")
@click.option("--no-gates", is_flag=True, help="Report the quality gates but do not judge (no retry, exit 0).")
def fit_command(source_spec, outfit_path, target_spec, out, quality_name, cell_size, max_steps, render_height,
                no_gates):
    """Fit an OUTFIT from its source body onto --target and write the rigged character.

    \b
    Stages: validate, proxy (§6), transfer (§4.1), refit (§4.2), progressive drape (§5),
    restore the decorative pieces, rig (§7), export.  Writes to --out: character.glb,
    character.usda, patterns/<garment>.pattern.{json,svg,dxf}, garments/<garment>.bolt.json,
    render-{front,side,back}.png and report.json (per stage its time and warnings, per garment
    its metrics, the quality gates and every attempt).

    \b
    The character is built beside OUT and replaces it only on success: a failure leaves an
    earlier result in OUT as it was and writes report.json to OUT.failed/ (with the character
    too when a quality gate failed: nothing inside the body, no crossing of the body, of the
    garment itself or of a lower layer, seams <= 1 mm, stretch, openings where the source had
    them; see docs/quality.md).  A character that fails a gate is retried by the ladder first.
    Exit codes: 0 ok, 1 internal error, 3 bad input, 4 output not written, 6 quality gates failed.
    """
    from tqdm import tqdm

    from ..cli_args import check_output_folder
    from .fit import STAGES, FitConfig, FitError, fit_character, with_overrides
    from .outfit import load_outfit_items

    config = with_overrides(FitConfig(), quality=quality_name, cell_size=cell_size, max_steps=max_steps,
                            render_height=render_height, judge=not no_gates)
    try:
        check_output_folder(out)
        target, items = _load_or_report(source_spec, outfit_path, target_spec, out, config, load_outfit_items)
        bar = tqdm(total=len(STAGES), desc="stages", unit="stage", file=sys.stderr, leave=True)
        try:
            result = fit_character(target, items, out, config, name=target.name, progress=_stage_bar(bar))
        finally:
            bar.close()
    except (FitError, Exception) as err:  # noqa: BLE001 -- one line and an exit code
        if isinstance(err, click.ClickException):
            raise
        _fail(err)
    report = result.report
    for name, g in report["garments"].items():
        d = g["drape"]
        click.echo(f"{name}: inside body {d['penetration']['count']}, self-intersections {d['self_intersections']}, "
                   f"lower-layer intersections {sum(d['lower_layer_intersections'].values())}, "
                   f"seam gap {d['seam_gap_max_m'] * 1000:.1f} mm, {d['simulation']['steps']} drape steps")
    times = ", ".join(f"{k} {v['seconds']:.1f} s" for k, v in report["stages"].items())
    click.echo(f"stages: {times}")
    q = report["quality"]
    judged = "passed" if config.gates.enabled else "not judged (--no-gates)"
    click.echo(f"quality gates: {judged}, {q['attempts']} attempt{'s' * (q['attempts'] > 1)}"
               + (f" ({'; '.join(q['failures'])})" if q["failures"] else ""))
    click.echo(f"wrote {out / 'character.glb'}, {report['files']['usd']}, renders, patterns and report.json "
               f"to {out}/")


def _stage_bar(bar):
    state = {"stage": None}

    def tell(stage: str, detail: str) -> None:
        if stage != state["stage"]:
            if state["stage"] is not None and bar.n < bar.total - 1:  # a retry runs stages again
                bar.update(1)
            state["stage"] = stage
        bar.set_postfix_str(f"{stage} {detail}".strip()[:60])

    return tell


def _load_or_report(source_spec, outfit_path, target_spec, out, config, loader):
    """Load the inputs, cheapest first; a bad one is written into OUT.failed/report.json as a
    failed validate stage."""
    from ..cli_args import check_body_spec, load_body, registered
    from .fit import FitError, write_failure

    try:
        check_body_spec(target_spec)  # cheap checks first: no body is built for a typo
        target_is_file = Path(target_spec).is_file()
        target = load_body(target_spec, register=False) if target_is_file else None  # read, not built
        items = loader(outfit_path, source_spec)
        target = load_body(target_spec) if target is None else registered(target)
    except Exception as err:  # noqa: BLE001 -- recorded, then re-raised as FitError
        path = write_failure(out, "validate", err, character=str(target_spec))
        raise FitError("validate", err, path) from err
    return target, items


@click.command("demo")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("bolt-demo"),
              show_default=True, help="Output folder.")
@click.option("--quick", is_flag=True, help="A small, fast version (two targets, coarse settings), for tests.")
@click.option("--targets", default=None, help="Comma-separated target presets (default: the four demo targets).")
@click.option("--quality", "quality_name", type=click.Choice(list(QUALITIES)), default=None,
              help=f"Resolution preset: cloth edges and transfer cells (default {DEFAULT_QUALITY}, the shipped "
                   "outfit's; another one sews the outfit at its edges first, into OUT/source-QUALITY/).")
def demo_command(out, quick, targets, quality_name):
    """Fit the built-in outfit (t-shirt, trousers, hi-vis vest, sewn on female-average) to four
    target bodies and write a gallery, OUT/index.html.

    \b
    Each character goes to OUT/<target>/ only when it passes the quality gates (after the retry
    ladder); one that fails goes to OUT/<target>.failed/ and the gallery marks it.
    Exit codes: 0 every character passed, 1 a stage failed, 3 bad input, 6 quality gates failed.
    """
    from .demo import GATES_FAILED, SHIPPED_QUALITY, run_demo

    if quick and quality_name is not None:
        raise click.UsageError("--quick fits the shipped outfit at coarse settings of its own: leave --quality out")
    names = [t.strip() for t in targets.split(",") if t.strip()] if targets else None
    try:
        summary = run_demo(out, quick=quick, targets=names, echo=click.echo, quality=quality_name or SHIPPED_QUALITY)
    except Exception as err:  # noqa: BLE001 -- one line and an exit code
        _fail(err)
    failed = [n for n, ok in summary["status"].items() if ok != "ok"]
    click.echo(f"open {summary['index'].resolve()} in a browser ({len(summary['status']) - len(failed)} of "
               f"{len(summary['status'])} characters fitted and passed the quality gates, "
               f"{summary['seconds']:.0f} s)")
    if failed:
        click.echo(f"bolt: error: failed characters: {', '.join(failed)} (see their report.json in "
                   f"{out}/<name>.failed/)", err=True)
        gates_only = all(summary["status"][n] == GATES_FAILED for n in failed)
        sys.exit(EXIT_QUALITY if gates_only else EXIT_INTERNAL)
