"""Bolt's native pattern file (``*.pattern.json``): a :class:`Pattern`, exactly.

Format ``bolt-pattern`` version 1, documented in ``docs/pattern-format.md``.  Metres; floats
written with Python's shortest round-trip representation.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io.atomic import write_text_atomic
from ..io.garment_file import fabric_params
from ..model import FABRICS, BoltInputError, Fabric, FileFormatError
from .pattern import Edge, Hold, Pattern, PatternPanel, PatternSeam, Placement, SeamSide
from .units import check_pattern_size, metres_fix

FORMAT = "bolt-pattern"
VERSION = 1


def _edge_dict(e: Edge) -> dict:
    d = {"name": e.name, "kind": e.kind, "start": e.start.tolist(), "end": e.end.tolist()}
    if len(e.controls):
        d["controls"] = e.controls.tolist()
    if e.kind == "arc":
        d["bulge"] = e.bulge
    return d


def _placement_dict(p: Placement) -> dict:
    d = {"part": p.part, "angle": p.angle, "v0": p.v0, "u0": p.u0, "clearance": p.clearance,
         "girth_share": p.girth_share}
    if p.host is not None:
        d["host"] = p.host
        d["host_offset"] = list(p.host_offset)
    if p.matrix is not None:
        d["matrix"] = [list(r) for r in p.matrix]
    return d


def _side_dict(s: SeamSide) -> dict:
    d = {"panel": s.panel, "reverse": s.reverse}
    if s.edge is not None:
        d["edge"] = s.edge
    else:
        d["path"] = s.path.tolist()
    return d


def pattern_to_dict(pattern: Pattern) -> dict:
    """The pattern as plain JSON-able data (see docs/pattern-format.md)."""
    fabrics = {pattern.fabric.name: pattern.fabric}
    fabrics.update({p.fabric.name: p.fabric for p in pattern.panels if p.fabric is not None})
    return {
        "format": FORMAT,
        "version": VERSION,
        "units": "m",
        "name": pattern.name,
        "description": pattern.description,
        "layer": int(pattern.layer),
        "fabric": pattern.fabric.name,
        "fabrics": {k: fabric_params(f) for k, f in fabrics.items()},
        "panels": [
            {
                "name": p.name, "label": p.label, "grain_angle": p.grain_angle,
                **({"fabric": p.fabric.name} if p.fabric is not None else {}),
                **({"placement": _placement_dict(p.placement)} if p.placement is not None else {}),
                "edges": [_edge_dict(e) for e in p.edges],
            }
            for p in pattern.panels
        ],
        "seams": [
            {"name": s.name, "a": _side_dict(s.a), "b": _side_dict(s.b), "gathering": s.gathering}
            for s in pattern.seams
        ],
        **({"holds": [{"kind": h.kind, "panel": h.panel, "edge": h.edge} for h in pattern.holds]}
           if pattern.holds else {}),
    }


def _need(d, key, kind, file, where):
    if not isinstance(d, dict) or key not in d:
        raise FileFormatError(f"missing field {key!r}", file=file, element=where,
                              fix=f"add {key!r} (see docs/pattern-format.md)")
    value = d[key]
    if not isinstance(value, kind):
        raise FileFormatError(f"field {key!r} has type {type(value).__name__}", file=file, element=where,
                              fix="see docs/pattern-format.md for the field types")
    return value


def pattern_from_dict(d: dict, *, file: str | None = None) -> Pattern:
    """Parse and validate a ``bolt-pattern`` dictionary.

    Besides the format's own checks, a panel over 3 m across or a pattern whose largest panel is
    under 2 cm is refused as not in metres (:class:`bolt.model.UnitsError`, naming the panel, its
    size and the factor that fixes it), before anything is meshed."""
    f = file or "<pattern>"
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise FileFormatError(f"not a {FORMAT} file", file=f, fix="give a file written by Bolt (*.pattern.json)")
    if d.get("version") != VERSION:
        raise FileFormatError(f"format version {d.get('version')!r} is not supported (this Bolt reads {VERSION})",
                              file=f, fix="upgrade Bolt or re-export the pattern")
    if d.get("units", "m") != "m":
        raise FileFormatError(f"units {d.get('units')!r}; the format stores metres", file=f,
                              fix="convert the file to metres")
    try:
        fabrics = dict(FABRICS)
        for name, params in d.get("fabrics", {}).items():
            try:
                fabrics[name] = Fabric(name=name, **params)
            except TypeError as err:
                raise FileFormatError(f"fabric parameters are wrong: {err}", file=f, element=f"fabric {name!r}",
                                      fix="see docs/pattern-format.md") from err

        def fabric(name, where):
            if name not in fabrics:
                raise FileFormatError(f"unknown fabric {name!r}", file=f, element=where,
                                      fix="define it under 'fabrics' or use a built-in fabric")
            return fabrics[name]

        panels = []
        for i, p in enumerate(_need(d, "panels", list, f, "panels")):
            where = f"panel {p.get('name', i)!r}" if isinstance(p, dict) else f"panel {i}"
            edges = []
            for e in _need(p, "edges", list, f, where):
                try:
                    edges.append(Edge(str(_need(e, "name", str, f, where)), np.array(e["start"], float),
                                      np.array(e["end"], float), e.get("kind", "line"),
                                      np.array(e.get("controls", []), float).reshape(-1, 2),
                                      float(e.get("bulge", 0.0))))
                except (KeyError, TypeError, ValueError) as err:
                    if isinstance(err, BoltInputError):
                        raise
                    raise FileFormatError(f"bad edge: {err}", file=f, element=where,
                                          fix="give name, kind, start [u, v], end [u, v] in metres") from err
            pl = p.get("placement")
            placement = None
            if pl is not None:
                try:
                    placement = Placement(
                        part=pl["part"], angle=float(pl.get("angle", 90.0)), v0=float(pl.get("v0", 0.0)),
                        u0=float(pl.get("u0", 0.0)), clearance=float(pl.get("clearance", 0.0)),
                        host=pl.get("host"), host_offset=tuple(float(x) for x in pl.get("host_offset", (0, 0, 0))),
                        matrix=tuple(tuple(float(x) for x in r) for r in pl["matrix"]) if "matrix" in pl else None,
                        girth_share=float(pl.get("girth_share", 0.5)),
                    )
                except (KeyError, TypeError, ValueError) as err:
                    raise FileFormatError(f"bad placement: {err}", file=f, element=where,
                                          fix="see docs/pattern-format.md") from err
            panels.append((
                str(_need(p, "name", str, f, where)), str(_need(p, "label", str, f, where)), edges,
                float(p.get("grain_angle", np.pi / 2)),
                fabric(p["fabric"], where) if "fabric" in p else None, placement,
            ))
        # the units before the panels' own checks (a tiny panel would read as "empty") and long
        # before meshing (a pattern in centimetres has 10 000 times the triangles)
        check_pattern_size({name: np.concatenate([e.polyline() for e in edges] or [np.zeros((1, 2))])
                            for name, _, edges, *_ in panels}, file=f, fix=metres_fix)
        panels = [PatternPanel(*args) for args in panels]
        seams = []
        for i, s in enumerate(d.get("seams", [])):
            where = f"seam {s.get('name', i)!r}" if isinstance(s, dict) else f"seam {i}"
            sides = []
            for key in ("a", "b"):
                side = _need(s, key, dict, f, where)
                sides.append(SeamSide(str(_need(side, "panel", str, f, where)), side.get("edge"),
                                      np.array(side["path"], float) if "path" in side else None,
                                      bool(side.get("reverse", False))))
            seams.append(PatternSeam(sides[0], sides[1], float(s.get("gathering", 1.0)), str(s.get("name", ""))))
        holds = []
        for i, h in enumerate(d.get("holds", [])):
            holds.append(Hold(*(str(_need(h, key, str, f, f"hold {i}")) for key in ("kind", "panel", "edge"))))
        return Pattern(
            name=str(_need(d, "name", str, f, "pattern")), panels=tuple(panels), seams=tuple(seams),
            layer=int(d.get("layer", 0)), fabric=fabric(d.get("fabric", "cotton-jersey"), "pattern"),
            description=str(d.get("description", "")), holds=tuple(holds),
        )
    except BoltInputError as err:
        raise err.with_file(f) from None


def write_pattern(path, pattern: Pattern) -> None:
    """Write ``pattern`` to ``path`` atomically as a ``bolt-pattern`` JSON file."""
    write_text_atomic(path, json.dumps(pattern_to_dict(pattern), indent=1))


def read_pattern(path) -> Pattern:
    """Read a ``bolt-pattern`` JSON file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise FileFormatError("file does not exist", file=str(path), fix="check the path") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise FileFormatError(f"not valid JSON: {err}", file=str(path), fix="give a bolt-pattern JSON file") from err
    return pattern_from_dict(data, file=str(path))
