"""``bolt demo``: the built-in outfit on four target bodies, with a gallery.

The source outfit (trousers, t-shirt, hi-vis vest sewn on ``female-average`` at 1.5 cm edges,
the ``standard`` quality) ships as package data in ``bolt/data`` (made by ``python -m
bolt.pipeline.make_demo_outfit``), so the demo at that quality does not sew; at ``draft`` or
``high`` it sews the outfit at that quality's edges first, into ``OUT/source-<quality>/``.
Each target is one :func:`~bolt.pipeline.fit.fit_character` run into ``OUT/<target>/``;
``OUT/index.html`` shows them side by side.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from ..quality import DEFAULT_QUALITY
from ..quality import quality as quality_preset
from .fit import STAGES, FitConfig, FitError, QualityGateError, fit_character, with_overrides

#: The four demo targets: obesity class 1 (a man), slim woman, child, elderly woman.
DEMO_TARGETS = ("obese-1", "female-slim", "child", "elderly")
QUICK_TARGETS = ("female-slim",)
DATA = Path(__file__).resolve().parent.parent / "data"
DEMO_OUTFIT = DATA / "demo-outfit.yaml"
#: A character's status in :func:`run_demo`'s summary when it failed only its quality gates.
GATES_FAILED = "failed quality gates"


#: The quality the shipped outfit is sewn at (its edges: :data:`bolt.quality.QUALITIES`).
SHIPPED_QUALITY = DEFAULT_QUALITY


def demo_config(quick: bool = False, quality: str = SHIPPED_QUALITY) -> FitConfig:
    """The demo's settings: the transfer cells of ``quality`` (:mod:`bolt.quality`), 200 drape
    steps per layer, 640 px renders; ``quick``: draft's 3 cm cells made 4 cm, 40 steps, 240 px
    (for tests: the shipped outfit is finer than draft, which a fit takes as it is)."""
    if quick:
        config = with_overrides(FitConfig(), quality="draft", cell_size=0.04, max_steps=40, render_height=240)
    else:
        config = with_overrides(FitConfig(), quality=quality, max_steps=200, render_height=640)
    return dataclasses.replace(config, usd_format="usda")


def run_demo(out: str | Path, *, quick: bool = False, targets=None, echo=print, outfit: Path = DEMO_OUTFIT,
             quality: str = SHIPPED_QUALITY) -> dict:
    """Fit the demo outfit to each target and write ``out/index.html``.

    At a ``quality`` other than :data:`SHIPPED_QUALITY` (and ``outfit`` the shipped one) the
    outfit is first sewn at that quality's edges into ``out/source-<quality>/``
    (:func:`bolt.pipeline.make_demo_outfit.make_demo_outfit`), and fitted from there.

    Each character is written atomically to ``out/<target>/``; one that fails (a stage, or the
    quality gates after the retry ladder) leaves an earlier ``out/<target>/`` as it was and goes
    to ``out/<target>.failed/``, which the gallery shows marked as failed.

    Returns ``{"index": path, "status": {target: "ok" | error}, "seconds": total}``."""
    from tqdm import tqdm

    from ..bodies import make_preset
    from ..bodies import preset as get_preset
    from .gallery import write_gallery
    from .outfit import load_outfit_items, read_outfit

    out = Path(out)
    names = list(targets or (QUICK_TARGETS if quick else DEMO_TARGETS))
    for n in names:
        get_preset(n)  # a typo fails before any work
    preset = quality_preset(quality)  # and so does an unknown quality
    config = demo_config(quick, preset.name)
    t_start = time.perf_counter()
    if preset.name != SHIPPED_QUALITY and Path(outfit) == DEMO_OUTFIT and not quick:
        from .make_demo_outfit import make_demo_outfit

        echo(f"sewing the demo outfit at {preset.name} quality ({preset.edge_length * 100:g} cm edges) into "
             f"{out / f'source-{preset.name}'}/")
        outfit = make_demo_outfit(preset.edge_length, out / f"source-{preset.name}", echo=echo)
    spec = read_outfit(outfit)
    items = load_outfit_items(outfit)
    out.mkdir(parents=True, exist_ok=True)
    echo(f"demo outfit {spec.name!r}: " + ", ".join(f"{i.garment.name} (layer {i.garment.layer}, "
                                                    f"{i.garment.vertex_count} vertices)" for i in items)
         + f", sewn on {items[0].source_spec}; targets: {', '.join(names)}")
    source_renders = _render_source(out, items, config.render_height)
    status, reports = {}, {}
    for name in names:
        target = make_preset(name)
        bars = {}

        def tell(stage, detail, _bars=bars, _name=name):
            if stage not in _bars:
                for bar in _bars.values():
                    if bar.n < bar.total:
                        bar.update(bar.total - bar.n)
                    bar.close()
                _bars.clear()
                total = len(items) if stage in ("refit", "drape", "rig") else 1
                _bars[stage] = tqdm(total=total, desc=f"{_name:>12} {stage:<8}", unit="step", file=sys.stderr,
                                    leave=False, bar_format="{desc} |{bar}| {n}/{total} {elapsed}{postfix}")
            bar = _bars[stage]
            if detail and stage in ("refit", "drape", "rig") and bar.n < bar.total and bar.postfix:
                bar.update(1)
            if detail:
                bar.set_postfix_str(detail[:50])

        t0 = time.perf_counter()
        try:
            result = fit_character(target, items, out / name, config, name=name, progress=tell)
            status[name] = "ok"
            reports[name] = result.report
        except (FitError, QualityGateError) as err:
            import json

            status[name] = GATES_FAILED if isinstance(err, QualityGateError) else str(err)
            reports[name] = {**json.loads(err.report_path.read_text()), "_folder": err.report_path.parent.name}
        finally:
            for bar in bars.values():
                bar.close()
        echo(f"{name}: {status[name] if status[name] != 'ok' else 'fitted'} in {time.perf_counter() - t0:.0f} s "
             f"-> {out / reports[name].get('_folder', name)}/")
    seconds = time.perf_counter() - t_start
    index = write_gallery(out, spec.name, items, reports, config=config, seconds=seconds, stages=STAGES,
                          source_renders=source_renders)
    return {"index": index, "status": status, "seconds": seconds}


def _render_source(out: Path, items, height: int) -> dict[str, str]:
    """Front/side/back of the source outfit on its (first) source body, for the gallery."""
    from ..render import save_png
    from .fit import render_views

    (out / "source").mkdir(parents=True, exist_ok=True)
    files = {}
    for view, image in render_views(items[0].source, [i.garment for i in items], height=height).items():
        save_png(out / "source" / f"render-{view}.png", image)
        files[view] = f"source/render-{view}.png"
    return files
