"""Batch manifests: which characters (body × outfit) to make, where, and how (``docs/manifest.md``).

::

    job: body                  # job kind (bolt.batch.JOB_KINDS) or "package.module:function"
    output: out/               # output root, relative to this file (--out overrides)
    bodies:
      - preset: female-average           # a preset (optionally with phenotype/local_changes overrides)
      - presets: [obese-1, obese-2]      # several presets
      - name: tall-thin                  # a phenotype (name required)
        phenotype: {height: 0.6, weight: 0.1}
      - file: scans/alice.glb            # a body file (.glb, .obj); name = file stem unless given
      - name: grid                       # a phenotype grid: every combination
        grid: {gender: [0, 1], weight: [0.2, 0.6, 1.0]}
    outfits:
      - file: outfits/casual.yaml        # name = file stem unless given
        source: male-average             # optional: the body it was authored on (preset or file)
    characters: cross          # every body × every outfit (default), or a list of {body:, outfit:}
    settings: {}               # given to every job (job-kind specific)
    retries: 2                 # re-attempts of a job that raised
    max_crashes: 2             # crashes (or timeouts) that quarantine a job
    timeout: 1800              # seconds one attempt may run [s]
    workers: null              # local worker processes (default: one per core)

Every problem raises :class:`ManifestError` naming the file, the key and the fix, before any job runs.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from pathlib import Path

from ..model import BoltInputError, FileFormatError
from .jobs import Job, JobKind, job_kind


class ManifestError(FileFormatError):
    """A batch manifest that cannot be used: bad YAML, an unknown key, a bad value, a missing file."""


TOP_KEYS = ("version", "job", "output", "bodies", "outfits", "characters", "settings", "retries",
            "max_crashes", "timeout", "workers")
BODY_KEYS = ("name", "preset", "presets", "phenotype", "local_changes", "file", "grid")
OUTFIT_KEYS = ("name", "file", "garments", "source")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")


@dataclass(frozen=True)
class Manifest:
    """A validated manifest.

    Attributes:
        path: the manifest file.
        job: the job kind's name (or import path); kind: its :class:`~bolt.batch.jobs.JobKind`.
        output: the output root (absolute) or None when the manifest gives none.
        bodies / outfits: resolved entries, one per body / outfit, each with a unique ``name``.
        characters: (body name, outfit name or None) pairs, in order.
        settings: the settings given to every job (kind defaults filled in).
        retries, max_crashes: the retry policy; timeout: seconds per attempt (None: no limit);
        workers: local worker processes (None: one per core).
    """

    path: Path
    job: str
    kind: JobKind
    output: Path | None
    bodies: tuple[dict, ...]
    outfits: tuple[dict, ...]
    characters: tuple[tuple[str, str | None], ...]
    settings: dict
    retries: int
    max_crashes: int
    timeout: float | None
    workers: int | None

    def jobs(self) -> list[Job]:
        """One :class:`~bolt.batch.jobs.Job` per character; id = body name, or ``body__outfit``."""
        bodies = {b["name"]: b for b in self.bodies}
        outfits = {o["name"]: o for o in self.outfits}
        out = []
        for body, outfit in self.characters:
            job_id = body if outfit is None else f"{body}__{outfit}"
            spec = {"job_id": job_id, "body": bodies[body], "outfit": outfits.get(outfit),
                    "settings": self.settings}
            out.append(Job(job_id, self.kind.target, spec, body=body, outfit=outfit))
        return out


def load_manifest(path: str | Path) -> Manifest:
    """Read and validate the manifest at ``path`` (YAML); relative paths in it are relative to its folder."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ManifestError("no such manifest file", file=str(path), fix="check the path")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise ManifestError(f"not valid YAML: {getattr(err, 'problem', None) or err}", file=str(path), element=where,
                            fix="fix the YAML syntax (indentation, colons, brackets)") from err
    except UnicodeDecodeError as err:
        raise ManifestError("not a text file", file=str(path), fix="give a YAML manifest") from err
    return parse_manifest(data, path=path)


def parse_manifest(data, *, path: str | Path = "manifest.yaml") -> Manifest:
    """Validate a manifest already parsed from YAML (a dict); ``path`` names it and anchors relative paths."""
    path = Path(path)
    file = str(path)
    base = path.resolve().parent

    def fail(problem, key, fix):
        raise ManifestError(problem, file=file, element=key, fix=fix)

    if not isinstance(data, dict):
        fail("the manifest must be a mapping of keys", None, "start with keys such as 'bodies:' and 'output:'")
    for key in data:
        if key not in TOP_KEYS:
            fail(f"unknown key {key!r}", str(key), f"use only: {', '.join(TOP_KEYS)}")
    if data.get("version", 1) != 1:
        fail(f"unsupported version {data['version']!r}", "version", "use version: 1 (or leave it out)")

    job = data.get("job", "body")
    if not isinstance(job, str):
        fail("the job kind must be a name", "job", "write e.g. job: body")
    try:
        kind = job_kind(job, file=file)
    except BoltInputError as err:
        fail(err.problem, "job", err.fix)

    output = data.get("output")
    if output is not None:
        if not isinstance(output, str) or not output.strip():
            fail("the output root must be a path", "output", "write e.g. output: out/")
        output = (base / output).resolve()

    bodies = _bodies(data.get("bodies"), base, fail)
    if kind.needs_outfit is False and data.get("outfits"):
        fail(f"the {job!r} job takes no outfits", "outfits", "remove 'outfits:' or use a job that fits outfits")
    outfits = _outfits(data.get("outfits") or [], base, fail)
    if kind.needs_outfit is True and not outfits:
        fail(f"the {job!r} job needs outfits", "outfits", "list at least one outfit under 'outfits:'")
    characters = _characters(data.get("characters", "cross"), bodies, outfits, fail)
    settings = _settings(data.get("settings") or {}, kind, job, fail)

    retries = _int(data, "retries", 2, 0, fail)
    max_crashes = _int(data, "max_crashes", 2, 1, fail)
    workers = data.get("workers")
    if workers is not None:
        workers = _int(data, "workers", None, 1, fail)
    timeout = data.get("timeout", 1800)
    if timeout is not None:
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
            fail(f"timeout must be a positive number of seconds, not {timeout!r}", "timeout",
                 "write e.g. timeout: 1800 (or timeout: null for no limit)")
        timeout = float(timeout)
    return Manifest(path, job, kind, output, tuple(bodies), tuple(outfits), tuple(characters), settings,
                    retries, max_crashes, timeout, workers)


def _int(data, key, default, least, fail):
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        fail(f"{key} must be a whole number >= {least}, not {value!r}", key, f"write e.g. {key}: {max(least, 2)}")
    return value


def _name(value, key, fail):
    if not isinstance(value, str) or not _NAME.match(value) or "__" in value:
        fail(f"{value!r} is not a usable name (it names folders)", key,
             "use letters, digits, '.', '_', '+', '-' (no '__', no leading '.' or '-')")
    return value


def _numbers(values, key, lo, hi, fail):
    if not isinstance(values, dict):
        fail("must be a mapping of parameter: value", key, "write e.g. {weight: 0.5}")
    out = {}
    for k, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            fail(f"{k} must be a number in [{lo}, {hi}], not {v!r}", f"{key}.{k}", f"give a value in [{lo}, {hi}]")
        out[str(k)] = float(v)
    return out


def _phenotype(values, key, fail):
    from ..bodies import PHENOTYPE_DEFAULTS

    for k in values if isinstance(values, dict) else ():
        if k not in PHENOTYPE_DEFAULTS:
            fail(f"unknown phenotype parameter {k!r}", f"{key}.{k}", f"use one of {', '.join(PHENOTYPE_DEFAULTS)}")
    return _numbers(values, key, 0.0, 1.0, fail)


def _bodies(entries, base: Path, fail) -> list[dict]:
    from ..bodies import PRESETS

    if not isinstance(entries, list) or not entries:
        fail("no bodies", "bodies", "list bodies, e.g. 'bodies: [{preset: female-average}]'")
    out = []
    for i, entry in enumerate(entries):
        key = f"bodies[{i}]"
        if isinstance(entry, str):
            entry = {"preset": entry}
        if not isinstance(entry, dict):
            fail("a body entry must be a mapping", key, "write e.g. '- preset: female-average'")
        for k in entry:
            if k not in BODY_KEYS:
                fail(f"unknown key {k!r}", f"{key}.{k}", f"use only: {', '.join(BODY_KEYS)}")
        sources = [k for k in ("preset", "presets", "file", "grid") if k in entry]
        if len(sources) > 1 and sources not in (["preset", "grid"],):
            fail(f"give one of preset, presets, file, grid, not {' and '.join(sources)}", key, "split it into entries")
        for k in ("preset",) + (("presets",) if "presets" in entry else ()):
            names = entry.get(k)
            if names is None:
                continue
            names = names if k == "presets" else [names]
            if not isinstance(names, list) or not names:
                fail("presets must be a list of names", f"{key}.{k}", "write e.g. presets: [obese-1, obese-2]")
            for n in names:
                if n not in PRESETS:
                    fail(f"unknown body preset {n!r}", f"{key}.{k}", f"use one of: {', '.join(PRESETS)}")
        pheno = _phenotype(entry.get("phenotype", {}), f"{key}.phenotype", fail)
        changes = _numbers(entry.get("local_changes", {}), f"{key}.local_changes", -1.0, 1.0, fail)
        extra = {"phenotype": pheno} if pheno else {}
        if changes:
            extra["local_changes"] = changes
        if "presets" in entry:
            if "name" in entry:
                fail("'presets' entries are named after their presets", f"{key}.name", "remove 'name'")
            out.extend({"name": n, "preset": n, **extra} for n in entry["presets"])
        elif "file" in entry:
            if not isinstance(entry["file"], str):
                fail("file must be a path", f"{key}.file", "write e.g. file: bodies/alice.glb")
            f = (base / entry["file"]).resolve()
            if not f.is_file():
                fail(f"no such body file {str(f)!r}", f"{key}.file", "check the path (relative to the manifest)")
            if f.suffix.lower() not in (".glb", ".obj"):
                fail(f"a body file must be .glb or .obj, not {f.suffix!r}", f"{key}.file",
                     "convert it with bolt convert")
            if extra:
                fail("a body file takes no phenotype or local changes", key, "remove them or use a preset")
            out.append({"name": _name(entry.get("name", f.stem), f"{key}.name", fail), "file": str(f)})
        elif "grid" in entry:
            grid = entry["grid"]
            if "name" not in entry:
                fail("a grid needs a name (the prefix of its bodies' names)", f"{key}.name", "add e.g. name: grid")
            prefix = _name(entry["name"], f"{key}.name", fail)
            if not isinstance(grid, dict) or not grid:
                fail("grid must map phenotype parameters to lists of values", f"{key}.grid",
                     "write e.g. grid: {gender: [0, 1], weight: [0.2, 1.0]}")
            axes = []
            for k, values in grid.items():
                if not isinstance(values, list) or not values:
                    fail(f"grid values of {k!r} must be a non-empty list", f"{key}.grid.{k}", "write e.g. [0, 0.5, 1]")
                checked = [_phenotype({k: v}, f"{key}.grid", fail)[k] for v in values]
                axes.append([(k, v) for v in checked])
            for combo in itertools.product(*axes):
                name = prefix + "".join(f"-{k}{v:g}" for k, v in combo)
                body = {"name": name, **({"preset": entry["preset"]} if "preset" in entry else {}),
                        "phenotype": {**pheno, **dict(combo)}}
                if changes:
                    body["local_changes"] = changes
                out.append(body)
        elif "preset" in entry:
            out.append({"name": _name(entry.get("name", entry["preset"]), f"{key}.name", fail),
                        "preset": entry["preset"], **extra})
        elif pheno or changes or "phenotype" in entry:
            if "name" not in entry:
                fail("a phenotype body needs a name", f"{key}.name", "add e.g. name: tall-thin")
            out.append({"name": _name(entry["name"], f"{key}.name", fail), "phenotype": pheno,
                        **({"local_changes": changes} if changes else {})})
        else:
            fail("the entry says no body", key, "give preset, presets, phenotype, file or grid")
    _unique([b["name"] for b in out], "bodies", fail)
    return out


def _outfits(entries, base: Path, fail) -> list[dict]:
    if not isinstance(entries, list):
        fail("outfits must be a list", "outfits", "write e.g. 'outfits: [{file: outfits/casual.yaml}]'")
    out = []
    for i, entry in enumerate(entries):
        key = f"outfits[{i}]"
        if isinstance(entry, str):
            entry = {"file": entry}
        if not isinstance(entry, dict):
            fail("an outfit entry must be a mapping", key, "write e.g. '- file: outfits/casual.yaml'")
        for k in entry:
            if k not in OUTFIT_KEYS:
                fail(f"unknown key {k!r}", f"{key}.{k}", f"use only: {', '.join(OUTFIT_KEYS)}")
        if ("file" in entry) == ("garments" in entry):
            fail("give either file or garments", key, "write file: OUTFIT or garments: [GARMENT, ...]")
        files = [entry["file"]] if "file" in entry else entry["garments"]
        if not isinstance(files, list) or not files or not all(isinstance(f, str) for f in files):
            fail("garments must be a list of paths", f"{key}.garments", "write e.g. garments: [tee.bolt.json]")
        resolved = []
        for f in files:
            p = (base / f).resolve()
            if not p.is_file():
                fail(f"no such outfit file {str(p)!r}", f"{key}.{'file' if 'file' in entry else 'garments'}",
                     "check the path (relative to the manifest)")
            resolved.append(str(p))
        if "file" in entry:
            default = Path(resolved[0]).name.split(".")[0]
            outfit = {"name": _name(entry.get("name", default), f"{key}.name", fail), "file": resolved[0]}
        else:
            if "name" not in entry:
                fail("an outfit of garments needs a name", f"{key}.name", "add e.g. name: casual")
            outfit = {"name": _name(entry["name"], f"{key}.name", fail), "garments": resolved}
        if "source" in entry:
            outfit["source"] = _source(entry["source"], base, f"{key}.source", fail)
        out.append(outfit)
    _unique([o["name"] for o in out], "outfits", fail)
    return out


def _source(value, base: Path, key: str, fail) -> dict:
    """The body an outfit was authored on: a preset name or a body file."""
    from ..bodies import PRESETS

    if isinstance(value, str) and value in PRESETS:
        return {"preset": value}
    if isinstance(value, str) and Path(value).suffix.lower() in (".glb", ".obj"):
        f = (base / value).resolve()
        if not f.is_file():
            fail(f"no such source body file {str(f)!r}", key, "check the path (relative to the manifest)")
        return {"file": str(f)}
    fail(f"{value!r} is neither a body preset nor a .glb/.obj body file", key,
         f"give a preset ({', '.join(list(PRESETS)[:3])}, ...) or a body file")


def _characters(value, bodies, outfits, fail):
    body_names = [b["name"] for b in bodies]
    outfit_names = [o["name"] for o in outfits]
    if value == "cross":
        return [(b, o) for b in body_names for o in (outfit_names or [None])]
    if not isinstance(value, list) or not value:
        fail("characters must be 'cross' or a list of {body:, outfit:}", "characters",
             "write characters: cross, or a list such as [{body: obese-1, outfit: casual}]")
    out = []
    for i, entry in enumerate(value):
        key = f"characters[{i}]"
        if not isinstance(entry, dict) or set(entry) - {"body", "outfit"} or "body" not in entry:
            fail("a character is {body: NAME, outfit: NAME}", key, "write e.g. {body: obese-1, outfit: casual}")
        if entry["body"] not in body_names:
            fail(f"no body named {entry['body']!r}", f"{key}.body", f"use one of: {', '.join(body_names)}")
        outfit = entry.get("outfit")
        if outfits and outfit is None:
            fail("the character has no outfit", f"{key}.outfit", f"use one of: {', '.join(outfit_names)}")
        if outfit is not None and outfit not in outfit_names:
            fail(f"no outfit named {outfit!r}", f"{key}.outfit",
                 f"use one of: {', '.join(outfit_names)}" if outfit_names else "list it under 'outfits:'")
        out.append((entry["body"], outfit))
    seen = set()
    for i, pair in enumerate(out):
        if pair in seen:
            fail(f"character {pair[0]} × {pair[1]} is listed twice", f"characters[{i}]", "remove the duplicate")
        seen.add(pair)
    return out


def _settings(settings, kind: JobKind, job: str, fail) -> dict:
    if not isinstance(settings, dict):
        fail("settings must be a mapping", "settings", "write e.g. settings: {png: false}")
    if kind.settings is None:
        return dict(settings)
    out = dict(kind.settings)
    for k, v in settings.items():
        if k not in kind.settings:
            fail(f"the {job!r} job has no setting {k!r}", f"settings.{k}",
                 f"use only: {', '.join(kind.settings) or '(none)'}")
        default = kind.settings[k]
        if type(v) is not type(default) and not (isinstance(default, float) and type(v) is int):
            fail(f"{k} must be a {type(default).__name__}, not {v!r}", f"settings.{k}", f"write e.g. {k}: {default!r}")
        if k in kind.choices and v not in kind.choices[k]:
            fail(f"{k} must be one of {list(kind.choices[k])}, not {v!r}", f"settings.{k}",
                 f"write e.g. {k}: {kind.choices[k][0]!r}")
        out[k] = v
    return out


def _unique(names, key, fail):
    seen = set()
    for n in names:
        if n in seen:
            fail(f"two entries are named {n!r}", key, "give each entry its own 'name'")
        seen.add(n)
