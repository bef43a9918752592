"""``bolt demo``: the built-in outfit on four target bodies, with a gallery.

The source outfit (trousers, t-shirt, hi-vis vest sewn on ``female-average``) ships as package
data in ``bolt/data`` (made by ``python -m bolt.pipeline.make_demo_outfit``), so the demo does
not sew.  Each target is one :func:`~bolt.pipeline.fit.fit_character` run into
``OUT/<target>/``; ``OUT/index.html`` shows them side by side.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from .fit import STAGES, FitConfig, FitError, QualityGateError, fit_character, with_overrides

#: The four demo targets: obesity class 1 (a man), slim woman, child, elderly woman.
DEMO_TARGETS = ("obese-1", "female-slim", "child", "elderly")
QUICK_TARGETS = ("female-slim",)
DATA = Path(__file__).resolve().parent.parent / "data"
DEMO_OUTFIT = DATA / "demo-outfit.yaml"
#: A character's status in :func:`run_demo`'s summary when it failed only its quality gates.
GATES_FAILED = "failed quality gates"


def demo_config(quick: bool = False) -> FitConfig:
    """The demo's settings: 2.5 cm transfer cells, 200 drape steps per layer, 640 px renders
    (chosen so that four characters fit in 15 minutes on 2 CPU cores); ``quick``: 4 cm cells,
    40 steps, 240 px."""
    # the demo outfit ships sewn at 2.5 cm: draft resolution (bolt.quality), with finer cells
    if quick:
        config = with_overrides(FitConfig(), quality="draft", cell_size=0.04, max_steps=40, render_height=240)
    else:
        config = with_overrides(FitConfig(), quality="draft", cell_size=0.025, max_steps=200, render_height=640)
    return dataclasses.replace(config, usd_format="usda")


def run_demo(out: str | Path, *, quick: bool = False, targets=None, echo=print, outfit: Path = DEMO_OUTFIT) -> dict:
    """Fit the demo outfit to each target and write ``out/index.html``.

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
    config = demo_config(quick)
    spec = read_outfit(outfit)
    items = load_outfit_items(outfit)
    out.mkdir(parents=True, exist_ok=True)
    echo(f"demo outfit {spec.name!r}: " + ", ".join(f"{i.garment.name} (layer {i.garment.layer}, "
                                                    f"{i.garment.vertex_count} vertices)" for i in items)
         + f", sewn on {items[0].source_spec}; targets: {', '.join(names)}")
    t_start = time.perf_counter()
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
