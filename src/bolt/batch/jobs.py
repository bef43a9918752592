"""Job kinds: what one batch job does, registered by name.

A *job* is ``(job id, spec)``: the spec is a JSON-able dict, built from the manifest::

    {"job_id": "female-average",
     "body":   {"name": ..., "preset": ...} | {"name": ..., "phenotype": {...}, "local_changes": {...}}
               | {"name": ..., "file": "/abs/path.glb"},
     "outfit": {"name": ..., "file": "/abs/path" | "garments": ["/abs/path", ...],
                "source"?: {"preset": ...} | {"file": "/abs/path"}} | None,
     "settings": {...}}                       # the manifest's settings, job-kind specific

A *job function* ``fn(spec: dict, out_dir: pathlib.Path) -> dict`` runs in a worker process,
writes its outputs into ``out_dir`` (a fresh private folder; the executor renames it into place
when the function returns) and returns a JSON-able result::

    {"metrics": {name: number, ...},          # quality numbers, one report column each
     "times":   {stage: seconds, ...},        # per-stage wall times, one report column each
     "files":   [relative output paths]}

Outputs must be deterministic (no timestamps or host names inside files): re-running a job gives
byte-identical files; times belong in the result, which goes to the status file and the report.

Register a kind with one line in :data:`JOB_KINDS`; the target is an import path, so worker
processes (spawned locally or on a Ray node) import it themselves::

    "fit": JobKind("bolt.pipeline.batch_job:fit_job", needs_outfit=True),

A manifest may also name a job function directly as ``job: package.module:function``.
"""

from __future__ import annotations

import importlib
import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..model import BoltInputError

JobFunction = Callable[[dict, Path], dict]


@dataclass(frozen=True)
class JobKind:
    """A registered job kind.

    Attributes:
        target: ``"package.module:function"`` of the job function (imported in the worker).
        needs_outfit: True if every job needs an outfit (``fit``); False if it takes none (``body``).
        settings: the settings the kind accepts, with their defaults (unknown keys are refused;
            a value must have its default's type); None accepts any (the job function checks).
        choices: for some settings, the values allowed.
    """

    target: str
    needs_outfit: bool | None = None
    settings: Mapping[str, object] | None = None
    choices: Mapping[str, tuple] = field(default_factory=dict)


@dataclass(frozen=True)
class Job:
    """One job of a batch.

    Attributes:
        job_id: unique in the batch; names its output folder and status file.
        target: ``"module:function"`` of the job function.
        spec: the JSON-able spec given to the function (see the module docstring).
        body: the body's name; outfit: the outfit's name or None (for the report).
    """

    job_id: str
    target: str
    spec: dict
    body: str = ""
    outfit: str | None = None


BODY_SETTINGS = {"influences": 4, "png": True, "png_height": 256}

#: job kind name -> JobKind.  ``fit`` joins as one line when ``bolt.pipeline`` lands.
JOB_KINDS: dict[str, JobKind] = {
    "body": JobKind("bolt.batch.jobs:body_job", needs_outfit=False, settings=BODY_SETTINGS,
                    choices={"influences": (4, 8)}),
    "fit": JobKind("bolt.pipeline.batch_job:fit_job", needs_outfit=True,
                   settings={"cell_size": 0.02, "max_steps": 300, "render_height": 640}),
}


def register_job(name: str, target: str, *, needs_outfit: bool | None = None,
                 settings: Mapping[str, object] | None = None,
                 choices: Mapping[str, tuple] | None = None) -> JobKind:
    """Register (or replace) the job kind ``name`` running ``target`` (``"module:function"``).

    ``settings=None`` accepts any settings (the job function checks them).
    """
    _split_target(target, element=f"job kind {name!r}")
    kind = JobKind(target, needs_outfit, None if settings is None else dict(settings), dict(choices or {}))
    JOB_KINDS[name] = kind
    return kind


def job_kind(name: str, *, file: str | None = None) -> JobKind:
    """The kind called ``name``, or a ``module:function`` path taken as an unregistered kind."""
    if name in JOB_KINDS:
        return JOB_KINDS[name]
    if ":" in name:
        _split_target(name, element=f"job {name!r}", file=file)
        return JobKind(name)
    raise BoltInputError(f"unknown job kind {name!r}", file=file, element="job",
                         fix=f"use one of: {', '.join(sorted(JOB_KINDS))}, or a 'package.module:function' path")


def _split_target(target: str, *, element: str, file: str | None = None) -> tuple[str, str]:
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr.isidentifier():
        raise BoltInputError(f"{target!r} is not an import path", file=file, element=element,
                             fix="write it as 'package.module:function'")
    return module, attr


def load_job_function(target: str) -> JobFunction:
    """Import the job function at ``target`` (``"module:function"``), in the calling process."""
    module, attr = _split_target(target, element="job target")
    try:
        fn = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as err:
        raise BoltInputError(f"cannot import job function {target!r}: {err}", element="job",
                             fix="check the module is installed on every worker and the function name") from err
    return fn


def body_from_spec(spec: Mapping) -> object:
    """The :class:`~bolt.model.Body` a job spec's ``body`` entry describes (preset, phenotype or file)."""
    from ..bodies import make_body, make_preset

    b = spec["body"]
    if "preset" in b and not b.get("phenotype") and not b.get("local_changes"):
        return make_preset(b["preset"])
    if "file" in b:
        from ..cli_args import load_body

        try:  # read as every command reads a body: an Anny mesh gains its landmarks, another is registered
            return load_body(str(b["file"]))
        except BoltInputError as err:
            raise err.with_file(str(b["file"])) from err
    base_pheno, base_changes = {}, {}
    if "preset" in b:
        from ..bodies import preset

        p = preset(b["preset"])
        base_pheno, base_changes = dict(p.phenotype), dict(p.local_changes)
    return make_body({**base_pheno, **b.get("phenotype", {})}, {**base_changes, **b.get("local_changes", {})},
                     name=b["name"])


def body_job(spec: dict, out_dir: Path) -> dict:
    """The cheap real job: build a body, write ``body.glb`` (rigged), ``measurements.json``, ``body.png``.

    Settings: ``influences`` (4 or 8 skin influences in the GLB), ``png`` (write the front render),
    ``png_height`` (its height in pixels).
    """
    from .worker import quiet_warp

    quiet_warp()
    settings = {**BODY_SETTINGS, **spec.get("settings", {})}
    times = {}
    t0 = time.perf_counter()
    body = body_from_spec(spec)
    times["body"] = time.perf_counter() - t0

    from ..io import write_body_glb, write_text_atomic

    t0 = time.perf_counter()
    write_body_glb(out_dir / "body.glb", body, max_influences=int(settings["influences"]))
    measurements = {k: float(v) for k, v in dict(body.measurements).items()}
    write_text_atomic(out_dir / "measurements.json", json.dumps(
        {"name": spec["body"]["name"], "vertices": int(body.vertex_count), "faces": len(body.faces),
         "measurements": measurements}, indent=1, sort_keys=True) + "\n")
    times["write"] = time.perf_counter() - t0
    files = ["body.glb", "measurements.json"]
    if settings["png"]:
        from ..render import BODY_COLOR, render, save_png

        t0 = time.perf_counter()
        save_png(out_dir / "body.png", render([(body.vertices, body.faces, BODY_COLOR)], view="front",
                                              height=int(settings["png_height"])))
        times["render"] = time.perf_counter() - t0
        files.append("body.png")
    metrics = {"vertices": int(body.vertex_count), "closed": bool(body.is_closed), **measurements}
    return {"metrics": metrics, "times": times, "files": files}
