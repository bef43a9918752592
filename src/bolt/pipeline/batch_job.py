"""The batch job that makes one character: ``bolt fit`` for a (body, outfit) pair of a manifest."""

from __future__ import annotations

from pathlib import Path


def _items(outfit: dict) -> list:
    from ..cli_args import load_body, load_garment
    from ..model import BoltInputError
    from .fit import OutfitItem
    from .outfit import load_outfit_items

    source = outfit.get("source") or {}
    source_spec = source.get("preset") or source.get("file")
    if "file" in outfit:
        return load_outfit_items(outfit["file"], source_spec)
    if source_spec is None:
        raise BoltInputError("an outfit given as a garment list needs a source body",
                             element=f"outfit {outfit.get('name')!r}", fix="add source: <preset or body file>")
    body = load_body(source_spec)
    return [OutfitItem(garment=load_garment(Path(p)), source=body, source_spec=source_spec)
            for p in outfit["garments"]]


def fit_job(spec: dict, out_dir: Path) -> dict:
    """Fit the job's outfit onto its body (see :func:`bolt.pipeline.fit.fit_character`).

    Bad input is raised as the input error itself, so the batch quarantines the job at once
    instead of retrying it.  A character that breaks a quality gate after the retry ladder is
    still written (to look at), and its result says ``quality.passed: false`` with the gates it
    broke: the batch report counts it as failed, never as good.  Settings: ``quality``
    (``draft``, ``standard``, ``high``: :mod:`bolt.quality`), ``cell_size`` [m] (over the quality's),
    ``max_steps``, ``render_height`` [px], ``gates: false`` to report without judging.
    """
    import json
    import shutil

    from ..batch.jobs import body_from_spec
    from ..batch.worker import quiet_warp
    from ..model import BoltInputError
    from .fit import FitConfig, FitError, QualityGateError, failed_folder, fit_character, with_overrides

    quiet_warp()
    out_dir = Path(out_dir)
    settings = spec.get("settings", {})
    config = with_overrides(FitConfig(), quality=settings.get("quality"), cell_size=settings.get("cell_size"),
                            max_steps=settings.get("max_steps"),
                            render_height=settings.get("render_height"), judge=settings.get("gates") is not False)
    failed = failed_folder(out_dir)
    try:
        report = fit_character(body_from_spec(spec), _items(spec["outfit"]), out_dir, config,
                               name=spec["job_id"]).report
    except QualityGateError:
        # the failed character becomes the job's output, marked failed in its report
        for path in failed.iterdir():
            shutil.move(str(path), out_dir / path.name)
        shutil.rmtree(failed, ignore_errors=True)
        report = json.loads((out_dir / "report.json").read_text())
    except FitError as err:
        shutil.rmtree(failed, ignore_errors=True)  # the batch keeps the error and its traceback
        if isinstance(err.cause, BoltInputError):
            raise err.cause from err
        raise
    metrics = {}
    for name, g in report.get("garments", {}).items():
        drape = g.get("drape", {})
        metrics[f"{name}.inside"] = drape.get("penetration", {}).get("count")
        metrics[f"{name}.self_intersections"] = drape.get("self_intersections")
        metrics[f"{name}.seam_gap_max_m"] = drape.get("seam_gap_max_m")
    times = {k: v.get("seconds") for k, v in report.get("stages", {}).items()}
    files = sorted(str(p.relative_to(out_dir)) for p in out_dir.rglob("*") if p.is_file())
    quality = report.get("quality", {"passed": True, "attempts": 1, "failures": []})
    return {"metrics": metrics, "times": times, "files": files, "quality": quality}
