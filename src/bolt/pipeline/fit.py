"""One character end to end (``bolt fit``): validate → proxy → transfer → refit → progressive
drape → restore → quality gates (retried by a ladder) → rig → export.

This module is the only place that knows the order of the stages.  Every stage is timed and
its warnings collected.  The character is built beside its output folder and swapped in only
on success: a stage that fails writes its error into ``<out>.failed/report.json`` and raises
:class:`FitError`; a character that still breaks a quality gate after the retry ladder goes to
``<out>.failed/`` whole and raises :class:`QualityGateError`.  An earlier result in ``<out>``
is never touched by a failure (docs/quality.md).
"""

from __future__ import annotations

import dataclasses
import json
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .. import quality as presets
from ..cli_args import (
    check_output_folder,
    safe_name,  # noqa: F401  (re-exported: the gallery and demo use it)
)
from ..drape import ClothConfig
from ..drape.draper import DrapeConfig
from ..metrics.gates import CONTACT_GATES, GATES, GateFailure, QualityGates, check_gates, opening_shifts
from ..model import Body, BoltError, BoltInputError, Garment
from ..model.body import floor_height
from ..rig import RigConfig
from ..transfer import RefitConfig, TransferConfig

#: Stage names, in order.
STAGES = ("validate", "proxy", "transfer", "refit", "drape", "restore", "rig", "export")



@dataclass(frozen=True)
class RetryStep:
    """One rung of the retry ladder: the settings of a further attempt, relative to the
    character's own :class:`FitConfig`.

    Attributes:
        name: what the rung changes, for the report.
        cell_scale: transfer cell size × this (< 1: a finer displacement field).
        steps_scale: the drape's step budget (``max_steps`` and ``min_steps``) × this.
        untangle_rounds: untangling rounds added to the drape's.
        fixes: the gates this rung can mend; it is skipped when none of the failing gates is
            among them (more drape steps do not move an opening or grow a pattern).
    """

    name: str
    cell_scale: float = 1.0
    steps_scale: float = 1.0
    untangle_rounds: int = 0
    fixes: tuple[str, ...] = GATES

    def apply(self, config: "FitConfig") -> "FitConfig":
        """``config`` with this rung's changes."""
        transfer = dataclasses.replace(config.transfer, cell_size=config.transfer.cell_size * self.cell_scale)
        drape = config.drape
        cloth = dataclasses.replace(drape.cloth, max_steps=max(1, round(drape.cloth.max_steps * self.steps_scale)),
                                    min_steps=max(1, round(drape.cloth.min_steps * self.steps_scale)))
        untangle = dataclasses.replace(drape.untangle, rounds=drape.untangle.rounds + self.untangle_rounds)
        return dataclasses.replace(config, transfer=transfer,
                                   drape=dataclasses.replace(drape, cloth=cloth, untangle=untangle))

    def settings(self, config: "FitConfig") -> dict:
        c = self.apply(config)
        return {"cell_size": c.transfer.cell_size, "max_steps": c.drape.cloth.max_steps,
                "min_steps": c.drape.cloth.min_steps, "untangle_rounds": c.drape.untangle.rounds}


#: The default retry ladder (beyond the paper): a character whose cloth crosses something or
#: whose seams are open is draped again with twice the steps and two more untangling rounds;
#: one that still fails any gate is fitted again from a finer transfer field.
DEFAULT_RETRY_LADDER = (
    RetryStep("longer drape, more untangling", steps_scale=2.0, untangle_rounds=2, fixes=CONTACT_GATES),
    RetryStep("finer transfer cells, longer drape", cell_scale=0.75, steps_scale=2.0, untangle_rounds=2),
)

_FIRST_ATTEMPT = RetryStep("as configured")


@dataclass(frozen=True)
class FitConfig:
    """Settings of one character fit; each stage's own config with its documented defaults.

    Attributes:
        transfer: the displacement-field transfer (§4.1); ``cell_size`` [m] sets its cost.
        refit: the pattern refit (§4.2).
        drape: the progressive drape (§5); ``cloth.max_steps`` bounds each layer's steps.  The
            pipeline's default takes at least 60 steps per layer (the drape stage's own default
            is 5): a transferred layer often starts crossing the one below it with few vertices
            moving, and stopping at the first quiet step leaves those crossings in (on the demo's
            child, vest/t-shirt crossings 411 → 78 triangle pairs).
        rig: the skin-weight transfer (§7).
        render_height: height of each PNG view [px], at least 16.
        usd_format: ``"usda"`` (text) or ``"usdc"`` (binary).
        use_proxy: simulate the semantic proxy (§6) and restore the decorative panels; False
            simulates every panel (the baseline of benchmarks/character.py).
        gates: the quality gates every garment must pass after the drape
            (:class:`bolt.metrics.gates.QualityGates`, defaults in docs/quality.md).
        retry: the attempts made after the first while a gate fails, in order; each one's
            changes are relative to this config.  An empty tuple: no retry.
        quality: the resolution preset (:mod:`bolt.quality`) the transfer cell was taken from
            (:func:`with_overrides`) and the outfit's garments are compared with: one meshed
            coarser is named in the validate stage's warnings.
    """

    transfer: TransferConfig = TransferConfig()
    refit: RefitConfig = RefitConfig()
    drape: DrapeConfig = DrapeConfig(cloth=ClothConfig(min_steps=60))
    rig: RigConfig = RigConfig()
    render_height: int = 640
    usd_format: str = "usda"
    use_proxy: bool = True
    gates: QualityGates = QualityGates()
    retry: tuple[RetryStep, ...] = DEFAULT_RETRY_LADDER
    quality: str = presets.DEFAULT_QUALITY

    def __post_init__(self) -> None:
        presets.quality(self.quality)  # a typo fails here
        if not (isinstance(self.render_height, int) and self.render_height >= 16):
            raise BoltInputError(f"render height {self.render_height!r} is not a whole number of pixels >= 16",
                                 element="render_height", fix="give e.g. 640")
        if self.usd_format not in ("usda", "usdc"):
            raise BoltInputError(f"USD format {self.usd_format!r} is unknown", element="usd_format",
                                 fix="give usda or usdc")


@dataclass(frozen=True)
class OutfitItem:
    """One garment to fit: the garment on its source body, with the source body's name/spec."""

    garment: Garment
    source: Body
    source_spec: str


class FitError(BoltError):
    """A stage of ``bolt fit`` failed; ``report.json`` holds the details."""

    def __init__(self, stage: str, cause: BaseException, report_path: Path):
        self.stage, self.cause, self.report_path = stage, cause, report_path
        first = str(cause).splitlines()[0] if str(cause) else type(cause).__name__
        super().__init__(f"stage {stage} failed: {first} (details in {report_path})")


class QualityGateError(BoltError):
    """The character was fitted but breaks a quality gate after every attempt of the retry
    ladder.  It was written to the failed folder (``report_path``'s folder), not shipped."""

    def __init__(self, failures: list[GateFailure], attempts: int, report_path: Path):
        self.failures, self.attempts, self.report_path = failures, attempts, report_path
        first = str(failures[0]) + (f" and {len(failures) - 1} more" if len(failures) > 1 else "")
        super().__init__(f"quality gates failed after {attempts} attempt{'s' * (attempts > 1)}: {first} "
                         f"(character and report in {report_path.parent})")


class RefitFailedError(BoltError):
    """The refit (§4.2) of a valid garment produced a pattern the garment validator refuses (a
    folded panel, seams of unequal length): a defect of Bolt's, reported as an internal error
    (exit 1), not as bad input."""


@dataclass
class FitResult:
    """What :func:`fit_character` wrote: ``report`` is report.json's content, ``files`` its paths."""

    report: dict
    out: Path
    garments: list[Garment] = field(default_factory=list)
    body: Body | None = None


Progress = Callable[[str, str], None]


class _Report:
    """report.json under construction: per stage its time, warnings and (on failure) error."""

    def __init__(self, out: Path, character: str):
        self.out = out
        self.data: dict = {"character": character, "status": "running", "stages": {}, "garments": {}, "files": {}}

    def stage(self, name: str) -> dict:
        return self.data["stages"].setdefault(name, {"seconds": 0.0, "warnings": []})

    def warn(self, stage: str, text: str) -> None:
        self.stage(stage)["warnings"].append(text)

    def write(self) -> Path:
        from ..io import write_text_atomic

        path = self.out / "report.json"
        write_text_atomic(path, json.dumps(self.data, indent=1, default=_json_default))
        return path


def _json_default(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def failed_folder(out: str | Path) -> Path:
    """Where a failed fit into ``out`` writes its report (and, for a gate failure, the
    character): the sibling folder ``<out>.failed``; ``out`` itself is never touched."""
    out = Path(out)
    return out.with_name(out.name + ".failed")


def fit_character(target: Body, items: list[OutfitItem], out: str | Path, config: FitConfig = FitConfig(), *,
                  name: str | None = None, progress: Progress | None = None) -> FitResult:
    """Fit an outfit (garments, each on its own source body) to ``target`` and write the character.

    Writes to ``out``: ``character.glb``, ``character.usda``, per garment
    ``patterns/<garment>.pattern.{json,svg,dxf}``, ``render-{front,side,back}.png`` and
    ``report.json`` (per stage seconds and warnings, per garment the metrics, the quality gates
    and every attempt of the retry ladder).

    The character is built in a temporary folder beside ``out`` and replaces ``out`` only when
    every stage ran and every garment passed the gates: a failure leaves an earlier result in
    ``out`` exactly as it was and writes its report (and, for a gate failure, the character) to
    :func:`failed_folder` ``(out)``.  A success removes an older failed folder.

    Args:
        progress: optional callable(stage, detail) told when a stage (or a drape layer) starts.

    Raises:
        BoltInputError: ``out`` is not a folder a fit may replace (nothing is written).
        FitError: a stage failed; ``<out>.failed/report.json`` has ``status: failed`` and the error.
        QualityGateError: a gate still failed after the last attempt.
    """
    import shutil

    from ..io.atomic import atomic_folder

    out = Path(out)
    check_output_folder(out)
    failed = failed_folder(out)
    with atomic_folder(out, failed=failed) as work:
        result = _fit_into(work, target, items, config, name=name or target.name, progress=progress,
                           failed=failed)
    shutil.rmtree(failed, ignore_errors=True)
    result.out = out
    return result


def _fit_into(work: Path, target: Body, items: list[OutfitItem], config: FitConfig, *, name: str,
              progress: Progress | None, failed: Path) -> FitResult:
    from ..warmup import compile_kernels

    report = _Report(work, name)
    report.data["target"] = target.name
    t0 = time.perf_counter()
    compile_kernels(config.transfer.device)  # a fresh machine compiles them side by side, not one by one
    report.data["kernels_seconds"] = round(time.perf_counter() - t0, 3)
    state = _State(target=target, items=list(items), config=config)
    tell = progress or (lambda stage, detail: None)

    def run(stage: str) -> None:
        tell(stage, "")
        t0 = time.perf_counter()
        try:
            getattr(state, f"run_{stage}")(report, tell)
        except BaseException as err:  # noqa: BLE001 -- recorded, then re-raised as FitError
            entry = report.stage(stage)
            entry["seconds"] = round(entry["seconds"] + time.perf_counter() - t0, 3)
            entry["error"] = _error_entry(err)
            report.data["status"] = "failed"
            report.data["failed_stage"] = stage
            report.data["files"] = {}
            report.write()
            if isinstance(err, (KeyboardInterrupt, SystemExit)):
                raise
            raise FitError(stage, err, failed / "report.json") from err
        entry = report.stage(stage)
        entry["seconds"] = round(entry["seconds"] + time.perf_counter() - t0, 3)

    run("validate")
    run("proxy")
    failures = _attempts(state, report, run, config)
    run("rig")
    run("export")
    report.data["seconds"] = round(sum(s["seconds"] for s in report.data["stages"].values()), 3)
    if failures:
        report.data["status"] = "failed"
        report.data["failed_stage"] = "gates"
        report.write()
        raise QualityGateError(failures, report.data["quality"]["attempts"], failed / "report.json")
    report.data["status"] = "ok"
    report.write()
    return FitResult(report=report.data, out=work, garments=state.final, body=target)


def _attempts(state: "_State", report: _Report, run, config: FitConfig) -> list[GateFailure]:
    """Transfer, refit, drape and restore, then the gates; again by the retry ladder while a
    gate fails.  Returns the last attempt's failures (empty: passed)."""
    report.data["gates"] = dataclasses.asdict(config.gates)
    ladder = report.data["attempts"] = []
    failures: list[GateFailure] = []
    cell, made = None, 0
    for step in (_FIRST_ATTEMPT, *config.retry):
        if made and not {f.gate for f in failures} & set(step.fixes):
            ladder.append({"attempt": None, "rung": step.name, "skipped": "it mends none of the failing gates"})
            continue
        t0 = time.perf_counter()
        state.config = step.apply(config)
        if state.config.transfer.cell_size != cell:  # a new field: transfer and refit again
            run("transfer")
            run("refit")
            cell = state.config.transfer.cell_size
        run("drape")
        run("restore")
        failures = state.gate_failures(report)
        made += 1
        ladder.append({"attempt": made, "rung": step.name, "settings": step.settings(config), "passed": not failures,
                       "failures": [f.as_dict() for f in failures], "seconds": round(time.perf_counter() - t0, 3)})
        if not failures or not config.gates.enabled:
            break
    report.data["quality"] = {"passed": not failures, "attempts": made, "failures": [str(f) for f in failures]}
    return failures


@dataclass
class _State:
    """The data flowing between the stages of one character."""

    target: Body
    items: list[OutfitItem]
    config: FitConfig
    proxies: list = field(default_factory=list)
    transferred: list[Garment] = field(default_factory=list)
    refits: list = field(default_factory=list)
    final: list[Garment] = field(default_factory=list)
    rigs: list = field(default_factory=list)
    sim_reports: dict = field(default_factory=dict)

    # -- validate ---------------------------------------------------------------------------

    def run_validate(self, report: _Report, tell) -> None:
        from ..bodies.anny_adapter import limbs_crossing
        from ..model import Outfit, SkinWeightError, check_same_topology, transfer_body

        if not self.items:
            raise BoltInputError("the outfit has no garments", fix="list at least one garment")
        Outfit(tuple(i.garment for i in self.items), name=report.data["character"])  # unique names
        if not self.target.is_rigged:
            raise SkinWeightError("the target body has no rig", file=self.target.file,
                                  fix="give a preset or a rigged body (.glb with skin weights)")
        for item in self.items:
            try:
                check_same_topology(transfer_body(item.source), transfer_body(self.target))
            except BoltInputError as err:
                raise BoltInputError(f"garment {item.garment.name!r}: {err.problem}", file=err.file,
                                     element=err.element, fix=err.fix) from err
            if not item.garment.seams:
                report.warn("validate", f"{item.garment.name}: no seams (each panel drapes on its own)")
        preset = presets.quality(self.config.quality)
        coarser = presets.coarser_garments([i.garment for i in self.items], preset)
        report.data["resolution"] = {"quality": preset.name, "edge_length_m": preset.edge_length,
                                     "cell_size_m": self.config.transfer.cell_size, "coarser_garments": coarser}
        for name, edge in coarser.items():
            report.warn("validate", f"{name}: meshed at {edge * 100:.1f} cm edges, coarser than {preset.name}'s "
                                    f"{preset.edge_length * 100:.1f} cm (a fit keeps the outfit's triangles: sew "
                                    f"it at --quality {preset.name})")
        crossing = limbs_crossing(self.target)
        for key, part in (("legs", "its legs cross each other"), ("arms", "an arm crosses its torso")):
            if crossing[key]:
                report.warn("validate", f"target body: {part} at {crossing[key]} triangle pairs; cloth between "
                                        "them stays inside the body whatever the drape does (bodies Bolt builds "
                                        "have their limbs spread apart: re-pose this one so that they do not cross)")
        report.data["sources"] = {i.garment.name: i.source_spec for i in self.items}
        report.data["target_measurements"] = dict(self.target.measurements)
        registrations = {name: b.provenance["registration"] for name, b in
                         [("target", self.target)] + [(i.source_spec, i.source) for i in self.items]
                         if b.reference is not None and "registration" in b.provenance}
        if registrations:
            report.data["registration"] = registrations  # bodies of another topology (bolt.bodies.register)

    # -- proxy (§6) ---------------------------------------------------------------------------

    def run_proxy(self, report: _Report, tell) -> None:
        from ..proxy import identity_proxy, make_proxy

        device = self.config.transfer.device
        if self.config.use_proxy:
            self.proxies = [make_proxy(i.garment, device=device) for i in self.items]
        else:
            self.proxies = [identity_proxy(i.garment) for i in self.items]
        for item, px in zip(self.items, self.proxies):
            report.data["garments"].setdefault(item.garment.name, {})["proxy"] = px.summary()

    # -- transfer (§4.1) ----------------------------------------------------------------------

    def run_transfer(self, report: _Report, tell) -> None:
        from ..transfer import transfer_garment

        groups: dict[str, list[int]] = {}
        for k, item in enumerate(self.items):
            groups.setdefault(item.source_spec, []).append(k)
        self.transferred = [None] * len(self.items)
        summaries = {}
        for spec, members in groups.items():
            tell("transfer", f"from {spec}")
            source = self.items[members[0]].source
            result = transfer_garment(source, self.target, [self.proxies[k].garment for k in members],
                                      self.config.transfer)
            for k, moved in zip(members, result.garments):
                self.transferred[k] = self.proxies[k].restored(moved)
            s = result.summary()
            s.pop("solves", None)
            summaries[spec] = {**s, "garments": [self.items[k].garment.name for k in members]}
            if not result.converged:
                report.warn("transfer", f"field from {spec} did not converge: body discrepancy "
                                        f"{result.discrepancy * 1000:.1f} mm (95th percentile)")
        report.stage("transfer")["fields"] = summaries

    # -- refit (§4.2) -------------------------------------------------------------------------

    def run_refit(self, report: _Report, tell) -> None:
        from ..transfer import refit_pattern

        self.refits = []
        for item, moved in zip(self.items, self.transferred):
            tell("refit", item.garment.name)
            result = refit_pattern(item.garment, moved.vertices, self.config.refit)
            try:
                _ = result.garment  # validates the refit pattern and seams now, inside this stage
            except BoltInputError as err:  # valid input, invalid refit: Bolt's failure, not the user's
                raise RefitFailedError(f"the refit of garment {item.garment.name!r} made an invalid pattern: "
                                       f"{err}") from err
            self.refits.append(result)
            q = result.quality
            report.data["garments"][item.garment.name]["refit"] = {
                "admm_iterations": result.iterations, **{k: float(v) for k, v in q.items()}}
            if q.get("inverted_triangles", 0):
                report.warn("refit", f"{item.garment.name}: {int(q['inverted_triangles'])} inverted pattern triangles")

    # -- progressive drape (§5) with proxies, lower layers as detailed meshes (§6) ------------

    def run_drape(self, report: _Report, tell) -> None:
        garments = [r.garment for r in self.refits]
        result = drape_outfit(self.target, garments, self.proxies, self.config.drape,
                              sources=[i.garment for i in self.items], progress=lambda d: tell("drape", d))
        self.final = result.garments
        for g, metrics in zip(garments, result.metrics):
            report.data["garments"][g.name]["drape"] = metrics
            sim = metrics["simulation"]
            if not sim.get("settled", True):
                report.warn("drape", f"{g.name}: not settled after {sim.get('steps')} steps")
        # restoring ran inside the drape loop: its time is counted under its own stage
        report.stage("drape")["seconds"] -= result.restore_seconds
        report.stage("restore")["seconds"] += result.restore_seconds

    def run_restore(self, report: _Report, tell) -> None:
        """Restoring happens per layer inside the drape (the upper layers collide with the
        detailed lower ones); here the restored decorative vertices are checked."""
        from ..metrics import body_penetration

        for k, (item, g) in enumerate(zip(self.items, self.final)):
            px = self.proxies[k]
            if px.is_identity:
                continue
            inside = body_penetration(self.target.vertices, self.target.faces, g.vertices[px.removed]).summary()
            report.data["garments"][item.garment.name]["proxy"]["restored_inside_body"] = inside
            if inside.get("count", 0):
                report.warn("restore", f"{item.garment.name}: {inside['count']} restored decorative vertices "
                                       "inside the body")

    # -- quality gates (beyond the paper) -----------------------------------------------------

    def gate_failures(self, report: _Report) -> list[GateFailure]:
        """Every gate a draped garment breaks; each garment's report gains its ``gates``."""
        from ..metrics import strain_summary

        gates = self.config.gates
        failures = []
        for item, g in zip(self.items, self.final):
            entry = report.data["garments"][item.garment.name]
            shifts = opening_shifts(item.garment, item.source, g, self.target)
            source_stretch = strain_summary(item.garment)["stretch_max_p95"]
            broken = check_gates(entry["drape"], gates, garment=g.name, shifts=shifts, source_stretch=source_stretch)
            entry["openings"] = shifts
            entry["gates"] = {"passed": not broken, "failures": [str(f) for f in broken]}
            failures += broken
        return failures

    # -- rig (§7) -----------------------------------------------------------------------------

    def run_rig(self, report: _Report, tell) -> None:
        from ..rig import transfer_weights

        self.rigs = []
        for g in self.final:
            tell("rig", g.name)
            rig = transfer_weights(g, self.target, self.config.rig)
            self.rigs.append(rig)
            report.data["garments"][g.name]["rig"] = rig.summary()

    # -- export -------------------------------------------------------------------------------

    def run_export(self, report: _Report, tell) -> None:
        from ..io import write_garment
        from ..io.glb import write_character_glb
        from ..io.pattern_export import write_pattern_dxf, write_pattern_json, write_pattern_svg
        from ..io.usd import write_character_usd
        from ..patterns.garmentcode_export import write_garmentcode
        from ..render import save_png

        out = report.out
        files: dict = {"patterns": {}, "garments": {}, "renders": {}}
        (out / "patterns").mkdir(exist_ok=True)
        (out / "garments").mkdir(exist_ok=True)
        for item, g in zip(self.items, self.final):
            stem = safe_name(g.name)
            src = item.garment.pattern
            paths = {"json": f"patterns/{stem}.pattern.json", "svg": f"patterns/{stem}.pattern.svg",
                     "dxf": f"patterns/{stem}.pattern.dxf"}
            write_pattern_json(out / paths["json"], g, src)
            write_pattern_svg(out / paths["svg"], g, src)
            write_pattern_dxf(out / paths["dxf"], g, size=self.target.name, sample_size=item.source.name)
            try:
                gc_path = f"patterns/{stem}_specification.json"
                write_garmentcode(out / gc_path, g)
                paths["garmentcode"] = gc_path
            except BoltInputError as err:  # what GarmentCode cannot hold (a pocket sewn onto a front)
                report.warn("export", f"{g.name}: no GarmentCode spec: {err.problem} ({err.element})")
            files["patterns"][g.name] = paths
            gpath = f"garments/{stem}.bolt.json"
            write_garment(out / gpath, dataclasses.replace(g, file=None))
            files["garments"][g.name] = gpath
        tell("export", "renders")
        for view, image in render_views(self.target, self.final, height=self.config.render_height).items():
            save_png(out / f"render-{view}.png", image)
            files["renders"][view] = f"render-{view}.png"
        tell("export", "USD and GLB")
        usd = f"character.{self.config.usd_format}"
        influences = self.config.rig.max_influences
        write_character_usd(out / usd, self.target, self.final, self.rigs, max_influences=influences)
        # the GLB last: a failure before this leaves none behind (and a failure of it, none partial)
        write_character_glb(out / "character.glb", self.target, self.final, self.rigs, max_influences=influences)
        files["usd"] = usd
        files["glb"] = "character.glb"
        report.data["files"] = files


@dataclass
class OutfitDrape:
    """What :func:`drape_outfit` returns, in the order of the garments given."""

    garments: list[Garment]
    metrics: list[dict]
    restore_seconds: float


def drape_outfit(body: Body, garments: list[Garment], proxies: list, config: DrapeConfig = DrapeConfig(), *,
                 sources: list[Garment] | None = None, progress: Callable[[str], None] | None = None) -> OutfitDrape:
    """The progressive drape (§5, Algorithm 1) of an outfit simulated through its proxies (§6).

    :func:`bolt.drape.draper.drape` with the proxies: each garment's proxy is simulated against
    the union field of the body and the lower layers, its decorative vertices are restored, and
    the *detailed* garment is frozen into the collider and obstacles of the layers above it.
    Adds to each layer's report the strain against ``sources`` (default: ``garments``) and where
    its self-intersections come from.
    """
    from ..drape.draper import drape

    sources = list(sources or garments)

    def told(garment, i, n, simulated):
        if progress is not None:
            progress(f"layer {garment.layer} ({i + 1}/{n}): {garment.name}, {simulated.vertex_count} vertices")

    result = drape(body, garments, config, proxies=proxies, progress=told)
    by_name = {layer.garment.name: layer for layer in result.layers}
    final, metrics_out = [], []
    for garment, source in zip(garments, sources):
        layer = by_name[garment.name]
        metrics = dict(layer.report)
        metrics["strain_vs_source"] = _strain_vs_source(layer.garment, source)
        # where the self-intersections come from: the source garment's own (sewn-on pieces
        # crossing their host panel) and those of the simulated proxy alone
        metrics["self_intersections_source"] = _self_count(source)
        metrics["self_intersections_proxy"] = _self_count(layer.simulated)
        final.append(layer.garment)
        metrics_out.append(metrics)
    return OutfitDrape(final, metrics_out, sum(layer.restore_seconds for layer in result.layers))


def _self_count(garment: Garment) -> int:
    from ..metrics import self_intersections

    return int(len(self_intersections(garment.vertices, garment.triangles, vertex_group=garment.seam_group_of)))


def _strain_vs_source(draped: Garment, source: Garment) -> dict:
    """Strain of the draped garment measured against the source garment's pattern (how much
    the fitted garment is stretched relative to the original cut, not to its refit pattern)."""
    from ..metrics import strain_summary

    return strain_summary(source, draped.vertices)


def garment_colors(garments: list[Garment]) -> list[np.ndarray]:
    """Per-triangle sRGB render colours [F, 3] of each garment: its materials' colours, the same
    as in the GLB and USD (:func:`bolt.model.appearance.garment_materials`)."""
    from ..model.appearance import garment_materials

    out = []
    for g in garments:
        materials, triangle_material = garment_materials(g)
        out.append(np.array([m.color for m in materials])[triangle_material])
    return out


def render_views(body: Body, garments: list[Garment], *, height: int = 640, views=("front", "side", "back"),
                 supersample: int = 2) -> dict[str, np.ndarray]:
    """Front/side/back images [H, W, 3] uint8 of the body in its garments, each garment in its
    own colour, standing on the floor (the drape's, at the body's soles) with its shadow.

    The renderer colours per mesh, so each garment is split into one mesh per colour.  Each view
    is cast at ``supersample`` times the height and filtered down (Lanczos), which smooths the
    silhouettes and the shading across the coarse triangles."""
    from PIL import Image

    from ..render import BODY_COLOR, render

    meshes = [(body.vertices, body.faces, BODY_COLOR)]
    for g, colors in zip(garments, garment_colors(garments)):
        for color in np.unique(colors, axis=0):
            mask = (colors == color).all(axis=1)
            meshes.append((g.vertices, g.triangles[mask], tuple(float(c) for c in color)))
    out, ground = {}, floor_height(body.vertices)
    for v in views:
        big = render(meshes, view=v, height=height * supersample, ground=ground)
        if supersample > 1:
            w = max(1, round(big.shape[1] / supersample))
            big = np.asarray(Image.fromarray(big).resize((w, height), Image.LANCZOS))
        out[v] = big
    return out


def with_overrides(config: FitConfig, *, quality: str | None = None, cell_size: float | None = None,
                   max_steps: int | None = None, render_height: int | None = None, judge: bool = True) -> FitConfig:
    """``config`` with the command-line overrides that are given (None keeps the default);
    ``quality`` takes the preset's transfer cell (:mod:`bolt.quality`), and an explicit
    ``cell_size`` wins over it; ``judge=False`` reports the quality gates without judging (no
    gate fails, no retry)."""
    if quality is not None:
        config = dataclasses.replace(config, quality=quality, transfer=dataclasses.replace(
            config.transfer, cell_size=presets.quality(quality).cell_size))
    if not judge:
        config = dataclasses.replace(config, gates=dataclasses.replace(config.gates, enabled=False), retry=())
    if cell_size is not None:
        config = dataclasses.replace(config, transfer=dataclasses.replace(config.transfer, cell_size=cell_size))
    if max_steps is not None:
        drape = config.drape
        config = dataclasses.replace(config, drape=dataclasses.replace(
            drape, cloth=dataclasses.replace(drape.cloth, max_steps=max_steps,
                                             min_steps=min(drape.cloth.min_steps, max_steps))))
    if render_height is not None:
        config = dataclasses.replace(config, render_height=render_height)
    return config


def _error_entry(err: BaseException) -> dict:
    """A stage's ``error`` in report.json: type, message, whether it was bad input, traceback."""
    return {"type": type(err).__name__, "message": str(err), "input_error": isinstance(err, BoltInputError),
            "traceback": traceback.format_exc(limit=8)}


def write_failure(out: Path, stage: str, err: BaseException, *, character: str) -> Path:
    """report.json for a fit into ``out`` that failed before the stages ran (e.g. an unreadable
    input), written to :func:`failed_folder` ``(out)``; ``out`` is left as it was."""
    import shutil

    failed = failed_folder(out)
    shutil.rmtree(failed, ignore_errors=True)
    failed.mkdir(parents=True)
    report = _Report(failed, character)
    report.stage(stage)["error"] = _error_entry(err)
    report.data["status"] = "failed"
    report.data["failed_stage"] = stage
    return report.write()
