"""Wavefront OBJ for bodies and garments, parsed strictly.

Garments keep their 2D pattern coordinates [m] as ``vt`` (one per vertex, same index) and their
panels as groups (``g panel-name``).  The parser is Bolt's own: general-purpose loaders merge
duplicate vertices, drop NaN vertices or re-triangulate, and Bolt must refuse such data with a
message instead (see MEASURED.md on trimesh's ``process=True``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..model import FABRICS, Body, FileFormatError, Garment, Panel, PatternError
from .atomic import write_text_atomic


class ObjData:
    """Raw OBJ content: vertices, texture coordinates, faces with their vt and group."""

    def __init__(self) -> None:
        self.v: list[list[float]] = []
        self.vt: list[list[float]] = []
        self.faces: list[list[int]] = []
        self.face_vt: list[list[int] | None] = []
        self.face_group: list[str] = []


def _index(token: str, count: int, line_no: int, file: str, kind: str) -> int:
    try:
        i = int(token)
    except ValueError:
        raise FileFormatError(
            f"face index {token!r} is not an integer", file=file, element=f"line {line_no}",
            fix="the file is malformed or truncated; re-export it",
        ) from None
    if i < 0:
        i = count + i  # OBJ relative index
    else:
        i -= 1
    if not 0 <= i < count:
        raise FileFormatError(
            f"face refers to {kind} {token} but only {count} are defined before it",
            file=file, element=f"line {line_no}", fix="the file is truncated or inconsistent; re-export it",
        )
    return i


def read_obj_data(path: str | Path) -> ObjData:
    """Parse an OBJ file without changing anything in it."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise FileFormatError("not a text OBJ file", file=file, fix="give a Wavefront OBJ file") from err
    data = ObjData()
    group = "default"
    for line_no, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tag, *rest = line.split()
        if tag == "v":
            if len(rest) not in (3, 4, 6, 7):
                raise FileFormatError(
                    f"vertex line has {len(rest)} values, expected 3", file=file, element=f"line {line_no}",
                    fix="the file is malformed or truncated; re-export it",
                )
            try:
                data.v.append([float(x) for x in rest[:3]])
            except ValueError:
                raise FileFormatError(f"vertex line {raw.strip()!r} is not numeric", file=file,
                                      element=f"line {line_no}", fix="re-export the file") from None
        elif tag == "vt":
            if len(rest) not in (2, 3):
                raise FileFormatError(
                    f"texture line has {len(rest)} values, expected 2", file=file, element=f"line {line_no}",
                    fix="the file is malformed or truncated; re-export it",
                )
            try:
                data.vt.append([float(x) for x in rest[:2]])
            except ValueError:
                raise FileFormatError(f"texture line {raw.strip()!r} is not numeric", file=file,
                                      element=f"line {line_no}", fix="re-export the file") from None
        elif tag == "f":
            if len(rest) < 3:
                raise FileFormatError(
                    f"face has {len(rest)} corners", file=file, element=f"line {line_no}",
                    fix="the file is malformed or truncated; re-export it",
                )
            if len(rest) > 3:
                raise FileFormatError(
                    f"face has {len(rest)} corners; Bolt reads triangles only", file=file,
                    element=f"line {line_no}", fix="triangulate the mesh before export",
                )
            vs, vts = [], []
            for corner in rest:
                parts = corner.split("/")
                vs.append(_index(parts[0], len(data.v), line_no, file, "vertex"))
                if len(parts) > 1 and parts[1]:
                    vts.append(_index(parts[1], len(data.vt), line_no, file, "texture coordinate"))
            if vts and len(vts) != 3:
                raise FileFormatError("face mixes corners with and without texture coordinates", file=file,
                                      element=f"line {line_no}", fix="re-export the file")
            data.faces.append(vs)
            data.face_vt.append(vts or None)
            data.face_group.append(group)
        elif tag in ("g", "o"):
            group = " ".join(rest) or "default"
        # other tags (vn, s, mtllib, usemtl, l) carry nothing Bolt needs
    return data


def read_body_obj(path: str | Path, *, name: str | None = None) -> Body:
    """A body (no rig) from an OBJ file in metres, +Y up."""
    d = read_obj_data(path)
    return Body(
        vertices=np.array(d.v, dtype=np.float64).reshape(-1, 3),
        faces=np.array(d.faces, dtype=np.int64).reshape(-1, 3),
        name=name or Path(path).stem,
        file=str(path),
    )


def read_garment_obj(path: str | Path, *, name: str | None = None, layer: int = 0, fabric: str = "cotton-jersey") -> Garment:
    """A garment from an OBJ whose ``vt`` are the pattern coordinates [m], one per vertex.

    Groups become panels (label ``body``, given fabric); seams are not stored in OBJ, so the
    garment has none: use the native garment format to keep them.
    """
    file = str(path)
    d = read_obj_data(path)
    v = np.array(d.v, dtype=np.float64).reshape(-1, 3)
    faces = np.array(d.faces, dtype=np.int64).reshape(-1, 3)
    if not d.vt or any(fv is None for fv in d.face_vt):
        raise PatternError(
            "garment OBJ has no pattern coordinates (vt) on its faces", file=file,
            fix="export the garment with its sewing pattern as UVs in metres",
        )
    face_vt = np.array(d.face_vt, dtype=np.int64)
    pattern = np.full((len(v), 2), np.nan)
    for k in range(3):
        pattern[faces[:, k]] = np.array(d.vt)[face_vt[:, k]]
    conflict = np.zeros(len(v), dtype=bool)
    for k in range(3):
        conflict[faces[:, k]] |= np.any(np.array(d.vt)[face_vt[:, k]] != pattern[faces[:, k]], axis=1)
    if conflict.any():
        i = int(np.flatnonzero(conflict)[0])
        raise PatternError(
            "vertex has several pattern coordinates (a welded seam)", file=file, element=f"vertex {i}",
            fix="give each panel its own vertices (one vt per v); welded DCC meshes need the DCC importer",
        )
    unused = np.isnan(pattern[:, 0])
    if unused.any():
        i = int(np.flatnonzero(unused)[0])
        raise PatternError("vertex is not used by any face", file=file, element=f"vertex {i}",
                           fix="remove unused vertices before export")
    names = list(dict.fromkeys(d.face_group))
    fab = FABRICS[fabric]
    panels = tuple(Panel(name=n, label="body", fabric=fab) for n in names)
    lookup = {n: i for i, n in enumerate(names)}
    return Garment(
        name=name or Path(path).stem, vertices=v, pattern=pattern, triangles=faces,
        triangle_panel=np.array([lookup[g] for g in d.face_group], dtype=np.int64),
        panels=panels, layer=layer, file=file,
    )


def _fmt(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else "nan"


def write_obj(path: str | Path, vertices: np.ndarray, faces: np.ndarray, *, pattern: np.ndarray | None = None,
              groups: list[tuple[str, np.ndarray]] | None = None, header: str = "") -> None:
    """Write an OBJ atomically; floats as ``repr`` so that reading back is exact.

    Args:
        pattern: optional per-vertex 2D coordinates written as ``vt`` with the vertex's index.
        groups: optional (name, face indices) written as ``g`` blocks; all faces otherwise.
    """
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"v {_fmt(a)} {_fmt(b)} {_fmt(c)}" for a, b, c in vertices]
    if pattern is not None:
        lines += [f"vt {_fmt(a)} {_fmt(b)}" for a, b in pattern]
    groups = groups or [("mesh", np.arange(len(faces)))]
    for name, idx in groups:
        lines.append(f"g {name}")
        for a, b, c in faces[idx] + 1:
            lines.append(f"f {a}/{a} {b}/{b} {c}/{c}" if pattern is not None else f"f {a} {b} {c}")
    write_text_atomic(path, "\n".join(lines) + "\n")


def write_body_obj(path: str | Path, body: Body) -> None:
    write_obj(path, body.vertices, body.faces, header=f"Bolt body {body.name}: metres, +Y up")


def write_garment_obj(path: str | Path, garment: Garment) -> None:
    groups = [(p.name, np.flatnonzero(garment.triangle_panel == i)) for i, p in enumerate(garment.panels)]
    write_obj(path, garment.vertices, garment.triangles, pattern=garment.pattern, groups=groups,
              header=f"Bolt garment {garment.name}: metres, +Y up; vt = pattern coordinates in metres")
