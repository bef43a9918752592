"""Bolt's native garment file (``*.bolt.json``): everything a garment is, exactly.

Format ``bolt-garment`` version 1, documented in ``docs/garment-format.md``.  Floats are
written with Python's shortest round-trip representation, so reading a file back gives
bit-identical arrays.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..model import BoltInputError, Fabric, FileFormatError, Garment, Panel, Seam
from .atomic import write_text_atomic

FORMAT = "bolt-garment"
VERSION = 1


def fabric_params(fabric: Fabric) -> dict:
    """A fabric's fields as the garment and pattern files store them: all but its name (the
    key), its colour only when it has one."""
    return {k: v for k, v in vars(fabric).items() if k != "name" and v is not None}


def garment_metadata(garment: Garment) -> dict:
    """What a garment is besides its mesh: ``name``, ``layer``, ``fabrics``, ``panels`` and
    ``seams``, as the native file holds them (also the OBJ sidecar's content)."""
    fabrics = {p.fabric.name: p.fabric for p in garment.panels}
    return {
        "name": garment.name,
        "layer": int(garment.layer),
        "fabrics": {
            name: fabric_params(f) for name, f in fabrics.items()
        },
        "panels": [
            {"name": p.name, "label": p.label, "fabric": p.fabric.name, "grain_angle": p.grain_angle}
            for p in garment.panels
        ],
        "seams": [
            {"name": s.name, "side_a": s.side_a.tolist(), "side_b": s.side_b.tolist(), "gathering": s.gathering}
            for s in garment.seams
        ],
    }


def garment_to_dict(garment: Garment) -> dict:
    meta = garment_metadata(garment)
    return {
        "format": FORMAT,
        "version": VERSION,
        "units": "m",
        "name": meta["name"],
        "layer": meta["layer"],
        "fabrics": meta["fabrics"],
        "panels": meta["panels"],
        "vertices": garment.vertices.tolist(),
        "pattern": garment.pattern.tolist(),
        "triangles": garment.triangles.tolist(),
        "triangle_panel": garment.triangle_panel.tolist(),
        "seams": meta["seams"],
    }


def _need(d: dict, key: str, kind, file: str, where: str):
    if key not in d:
        raise FileFormatError(f"missing field {key!r}", file=file, element=where,
                              fix=f"add {key!r} (see docs/garment-format.md)")
    value = d[key]
    if not isinstance(value, kind):
        raise FileFormatError(f"field {key!r} has type {type(value).__name__}", file=file, element=where,
                              fix="see docs/garment-format.md for the field types")
    return value


def garment_from_dict(d: dict, *, file: str | None = None) -> Garment:
    f = file or "<garment>"
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise FileFormatError(f"not a {FORMAT} file", file=f, fix="give a file written by Bolt (*.bolt.json)")
    version = d.get("version")
    if version != VERSION:
        raise FileFormatError(f"format version {version!r} is not supported (this Bolt reads {VERSION})",
                              file=f, fix="upgrade Bolt or re-export the garment")
    if d.get("units", "m") != "m":
        raise FileFormatError(f"units {d.get('units')!r}; the format stores metres", file=f,
                              fix="convert the file to metres")
    fabrics = {}
    for name, params in _need(d, "fabrics", dict, f, "fabrics").items():
        try:
            fabrics[name] = Fabric(name=name, **params)
        except TypeError as err:
            raise FileFormatError(f"fabric parameters are wrong: {err}", file=f, element=f"fabric {name!r}",
                                  fix="see docs/garment-format.md") from err
        except BoltInputError as err:
            raise err.with_file(f) from None
    panels = []
    for i, p in enumerate(_need(d, "panels", list, f, "panels")):
        where = f"panel {i}"
        fabric = _need(p, "fabric", str, f, where)
        if fabric not in fabrics:
            raise FileFormatError(f"panel uses undefined fabric {fabric!r}", file=f, element=where,
                                  fix="define it under 'fabrics'")
        try:
            panels.append(Panel(name=_need(p, "name", str, f, where), label=_need(p, "label", str, f, where),
                                fabric=fabrics[fabric], grain_angle=float(p.get("grain_angle", 0.0))))
        except BoltInputError as err:
            raise err.with_file(f) from None
    seams = []
    for i, s in enumerate(_need(d, "seams", list, f, "seams")):
        try:
            seams.append(Seam(side_a=np.array(_need(s, "side_a", list, f, f"seam {i}"), dtype=np.int64),
                              side_b=np.array(_need(s, "side_b", list, f, f"seam {i}"), dtype=np.int64),
                              gathering=float(s.get("gathering", 1.0)), name=str(s.get("name", ""))))
        except BoltInputError as err:
            raise err.with_file(f) from None
        except (TypeError, ValueError) as err:
            raise FileFormatError(f"seam vertex lists are malformed: {err}", file=f, element=f"seam {i}",
                                  fix="give integer vertex indices") from err

    def array(key, dtype):
        value = _need(d, key, list, f, key)
        try:
            return np.array(value, dtype=dtype)
        except (TypeError, ValueError) as err:
            raise FileFormatError(f"field {key!r} is not a rectangular numeric array", file=f,
                                  fix="see docs/garment-format.md") from err

    try:
        return Garment(
            name=_need(d, "name", str, f, "name"),
            vertices=array("vertices", np.float64),
            pattern=array("pattern", np.float64) if d.get("pattern") is not None else None,
            triangles=array("triangles", np.int64),
            triangle_panel=array("triangle_panel", np.int64),
            panels=tuple(panels),
            seams=tuple(seams),
            layer=int(_need(d, "layer", int, f, "layer")),
            file=file,
        )
    except BoltInputError as err:
        raise err.with_file(file) from None


def _reject_constant(token: str):
    raise ValueError(f"non-finite number {token} in JSON")


def read_garment(path: str | Path) -> Garment:
    """Read a native garment file (refused unread when larger than ``tol.max_mesh_file_bytes``)."""
    from .obj import check_file_size

    file = str(path)
    check_file_size(path, what="garment file")
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"), parse_constant=_reject_constant)
    except json.JSONDecodeError as err:
        raise FileFormatError(f"invalid JSON at line {err.lineno}, column {err.colno}: {err.msg}", file=file,
                              fix="the file is truncated or corrupt; write it again") from err
    except ValueError as err:
        raise FileFormatError(str(err), file=file, element="a number",
                              fix="NaN and Infinity are not valid coordinates; fix the exporting tool") from err
    return garment_from_dict(d, file=file)


def write_garment(path: str | Path, garment: Garment) -> None:
    """Write a native garment file atomically."""
    write_text_atomic(path, json.dumps(garment_to_dict(garment), allow_nan=False, separators=(",", ":")))
