"""Wavefront OBJ for bodies and garments, parsed strictly.

Garments keep their 2D pattern coordinates [m] as ``vt`` (one per vertex, same index) and their
panels as groups (``g panel-name``).  The parser is Bolt's own: general-purpose loaders merge
duplicate vertices, drop NaN vertices or re-triangulate, and Bolt must refuse such data with a
message instead (trimesh's ``process=True`` silently drops NaN vertices, for one).
"""

from __future__ import annotations

import dataclasses
import math
from array import array
from pathlib import Path

import numpy as np

from ..model import FABRICS, Body, EmptyMeshError, FileFormatError, Garment, Panel, PatternError, tol
from .atomic import write_text_atomic


class Rows:
    """Rows of ``width`` numbers kept in one flat typed array (8 bytes a number, not a Python
    list per row).  ``len()`` counts rows, ``np.array(rows)`` is the [n, width] array, and
    indexing or iterating gives rows as lists."""

    __slots__ = ("flat", "width")

    def __init__(self, typecode: str, width: int) -> None:
        self.flat = array(typecode)
        self.width = width

    def __len__(self) -> int:
        return len(self.flat) // self.width

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        kind = np.float64 if self.flat.typecode == "d" else np.int64
        out = np.array(self.flat, dtype=kind).reshape(-1, self.width)
        return out if dtype is None else out.astype(dtype, copy=False)

    def __getitem__(self, i: int) -> list:
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(i)
        return self.flat[i * self.width:(i + 1) * self.width].tolist()

    def __iter__(self):
        w = self.width
        flat = self.flat
        return (flat[i:i + w].tolist() for i in range(0, len(flat), w))


class ObjData:
    """Raw OBJ content: vertices, texture coordinates, faces with their vt and group.

    Attributes:
        v: vertex coordinates, :class:`Rows` of 3 (``np.array(v)`` is [V, 3]).
        vt: texture coordinates, :class:`Rows` of 2.
        faces: 0-based vertex indices of each triangle, :class:`Rows` of 3.
        face_vt: per face, its three 0-based texture coordinate indices, or None.
        face_group: per face, the name of its ``g``/``o`` group.
    """

    def __init__(self) -> None:
        self.v = Rows("d", 3)
        self.vt = Rows("d", 2)
        self.faces = Rows("q", 3)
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


def check_file_size(path: str | Path, *, limit: int | None = None, what: str = "mesh file") -> int:
    """Refuse a file larger than any body or garment Bolt can use, before reading it.

    Args:
        limit: the largest accepted size [bytes]; ``tol.max_mesh_file_bytes`` by default, None
            for no limit.

    Returns:
        The file's size [bytes].
    """
    size = Path(path).stat().st_size
    limit = tol.max_mesh_file_bytes if limit is None else limit
    if size > limit:
        raise FileFormatError(
            f"{what} is {size / 2**20:.1f} MiB; Bolt reads bodies and garments up to "
            f"{limit / 2**20:.0f} MiB (a body or garment it can drape is a few MiB)",
            file=str(path), element="file size",
            fix="check that this is the right file; decimate or remesh the mesh (an Anny body is "
            "about 14k vertices, a garment a few 10k) and export it again",
        )
    return size


_CHUNK = 1 << 22


def _has_face_line(block: bytes) -> bool:
    """Whether ``block`` (whole lines) holds a line starting with "f" and a blank (leading
    blanks allowed). Plain byte searches: a block without any "f" (vertices only) costs one
    memchr; otherwise one step per line that has an "f"."""
    pos = block.find(b"f")
    while pos != -1:
        start = max(block.rfind(b"\n", 0, pos), block.rfind(b"\r", 0, pos)) + 1
        if not block[start:pos].strip(b" \t") and block[pos + 1:pos + 2] in (b" ", b"\t"):
            return True
        ends = [e for e in (block.find(b"\n", pos), block.find(b"\r", pos)) if e != -1]
        if not ends:
            return False
        pos = block.find(b"f", min(ends))
    return False


def _scan_for_faces(path: str | Path) -> tuple[bool, int]:
    """(has a face line, vertex lines counted until the first face) in one streaming pass over
    the bytes, without parsing numbers: a file of vertices only is refused in about a second
    per 100 MB instead of being parsed whole."""
    vertices = 0
    tail = b""
    with open(path, "rb") as fh:
        while True:
            chunk = fh.read(_CHUNK)
            if not chunk:
                block, tail = tail, b""
            else:
                buf = tail + chunk
                cut = max(buf.rfind(b"\n"), buf.rfind(b"\r")) + 1
                block, tail = buf[:cut], buf[cut:]
            if _has_face_line(block):
                return True, vertices
            vertices += block.count(b"\nv ") + block.count(b"\rv ") + block.startswith(b"v ")
            if not chunk:
                return False, vertices


def read_obj_data(path: str | Path, *, max_bytes: int | None = None, require_faces: bool = False) -> ObjData:
    """Parse an OBJ file without changing anything in it.

    The file is streamed line by line into flat arrays (about 24 bytes per vertex). Before
    parsing, a file larger than ``max_bytes`` (``tol.max_mesh_file_bytes`` by default) is refused,
    and, with ``require_faces`` (what the body and garment readers ask), so is one without a
    single face line, after a scan of its bytes that parses no numbers.

    Raises:
        FileFormatError: too large, not text, or a malformed line. EmptyMeshError: no faces.
    """
    file = str(path)
    check_file_size(path, limit=max_bytes, what="OBJ file")
    if require_faces:
        has_faces, vertices = _scan_for_faces(path)
        if not has_faces:
            raise EmptyMeshError(
                f"mesh has no faces (the file holds about {vertices} vertex lines and no 'f' line)",
                file=file, fix="export the mesh with its triangles (not as a point cloud)",
            )
    data = ObjData()
    v, vt, faces = data.v.flat, data.vt.flat, data.faces.flat
    face_vt, face_group = data.face_vt, data.face_group
    group = "default"
    line_no = 0
    try:
        with open(path, encoding="utf-8", newline=None) as fh:
            for line_no, raw in enumerate(fh, start=1):
                line = raw.split("#", 1)[0] if "#" in raw else raw
                parts = line.split()
                if not parts:
                    continue
                tag = parts[0]
                if tag == "v":
                    n = len(parts) - 1
                    if n not in (3, 4, 6, 7):
                        raise FileFormatError(
                            f"vertex line has {n} values, expected 3", file=file, element=f"line {line_no}",
                            fix="the file is malformed or truncated; re-export it",
                        )
                    try:
                        v.extend((float(parts[1]), float(parts[2]), float(parts[3])))
                    except ValueError:
                        raise FileFormatError(f"vertex line {raw.strip()!r} is not numeric", file=file,
                                              element=f"line {line_no}", fix="re-export the file") from None
                elif tag == "vt":
                    n = len(parts) - 1
                    if n not in (2, 3):
                        raise FileFormatError(
                            f"texture line has {n} values, expected 2", file=file, element=f"line {line_no}",
                            fix="the file is malformed or truncated; re-export it",
                        )
                    try:
                        vt.extend((float(parts[1]), float(parts[2])))
                    except ValueError:
                        raise FileFormatError(f"texture line {raw.strip()!r} is not numeric", file=file,
                                              element=f"line {line_no}", fix="re-export the file") from None
                elif tag == "f":
                    rest = parts[1:]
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
                    vcount, tcount = len(v) // 3, len(vt) // 2
                    vs, vts = [], []
                    for corner in rest:
                        ref = corner.split("/")
                        vs.append(_index(ref[0], vcount, line_no, file, "vertex"))
                        if len(ref) > 1 and ref[1]:
                            vts.append(_index(ref[1], tcount, line_no, file, "texture coordinate"))
                    if vts and len(vts) != 3:
                        raise FileFormatError("face mixes corners with and without texture coordinates",
                                              file=file, element=f"line {line_no}", fix="re-export the file")
                    faces.extend(vs)
                    face_vt.append(vts or None)
                    face_group.append(group)
                elif tag in ("g", "o"):
                    group = " ".join(parts[1:]) or "default"
                # other tags (vn, s, mtllib, usemtl, l) carry nothing Bolt needs
    except UnicodeDecodeError as err:
        raise FileFormatError("not a text OBJ file", file=file, element=f"line {line_no + 1}",
                              fix="give a Wavefront OBJ file") from err
    return data


def read_body_obj(path: str | Path, *, name: str | None = None, flip_inverted: bool = False,
                  split_nonmanifold: bool = False, data: ObjData | None = None) -> Body:
    """A body (no rig) from an OBJ file in metres, +Y up.

    Args:
        flip_inverted: reverse the winding of a closed surface that is inside out instead of
            refusing it; the repair is recorded in ``body.provenance["repairs"]``.
        split_nonmanifold: split edges shared by more than two faces instead of refusing them
            (see :class:`bolt.model.Body`); recorded the same way.
        data: the file's parsed content, when the caller has already read it.
    """
    d = read_obj_data(path, require_faces=True) if data is None else data
    return Body(
        vertices=np.array(d.v, dtype=np.float64).reshape(-1, 3),
        faces=np.array(d.faces, dtype=np.int64).reshape(-1, 3),
        name=name or Path(path).stem,
        file=str(path),
        flip_inverted=flip_inverted,
        split_nonmanifold=split_nonmanifold,
    )


#: The file beside a garment OBJ that holds what OBJ cannot: seams, labels, fabrics, layer, name.
SIDECAR_FORMAT = "bolt-garment-obj-sidecar"
SIDECAR_VERSION = 1


def sidecar_path(path: str | Path) -> Path:
    """``shirt.obj`` → ``shirt.bolt-sidecar.json``: where :func:`write_garment_obj` keeps what the
    OBJ cannot hold, and where :func:`read_garment_obj` looks for it."""
    return Path(path).with_suffix(".bolt-sidecar.json")


def _topology_digest(triangles: np.ndarray, triangle_panel: np.ndarray, panel_names: list[str]) -> str:
    """SHA-256 of the faces, their panels and the panel names: what the sidecar's seams (vertex
    indices) and panels refer to.  Positions and UVs are left out, so that moving the cloth or
    its pattern in a DCC tool keeps the pairing; welding, reordering or re-triangulating breaks it."""
    import hashlib

    h = hashlib.sha256()
    h.update(np.ascontiguousarray(triangles, dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(triangle_panel, dtype="<i8").tobytes())
    h.update("\n".join(panel_names).encode("utf-8"))
    return h.hexdigest()


def read_garment_obj(path: str | Path, *, name: str | None = None, layer: int | None = None,
                     fabric: str | None = None, data: ObjData | None = None) -> Garment:
    """A garment from an OBJ whose ``vt`` are the pattern coordinates [m], one per vertex.

    With its sidecar beside it (:func:`sidecar_path`, written by :func:`write_garment_obj`) the
    garment is whole again: name, layer, panel labels, fabrics, grain and seams, checked against
    the OBJ's faces.  Without one, groups become panels (label ``body``, fabric ``fabric`` or
    cotton-jersey) and the garment has no seams, as the OBJ holds none.  ``name``, ``layer`` and
    ``fabric``, when given, override the sidecar's.  ``data``: the file's parsed content, when the
    caller has already read it.

    Raises:
        PatternError: no ``vt``, a welded vertex (several ``vt``) or an unused vertex.
        FileFormatError: a sidecar that is not one, or that no longer matches the OBJ's faces.
    """
    file = str(path)
    d = read_obj_data(path, require_faces=True) if data is None else data
    v = np.array(d.v, dtype=np.float64).reshape(-1, 3)
    faces = np.array(d.faces, dtype=np.int64).reshape(-1, 3)
    if not d.vt or any(fv is None for fv in d.face_vt):
        raise PatternError(
            "garment OBJ has no pattern coordinates (vt) on its faces", file=file,
            fix="export the garment with its sewing pattern as UVs in metres",
        )
    face_vt = np.array(d.face_vt, dtype=np.int64)
    vt = np.array(d.vt, dtype=np.float64).reshape(-1, 2)
    pattern = np.full((len(v), 2), np.nan)
    for k in range(3):
        pattern[faces[:, k]] = vt[face_vt[:, k]]
    conflict = np.zeros(len(v), dtype=bool)
    for k in range(3):
        conflict[faces[:, k]] |= np.any(vt[face_vt[:, k]] != pattern[faces[:, k]], axis=1)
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
    lookup = {n: i for i, n in enumerate(names)}
    triangle_panel = np.array([lookup[g] for g in d.face_group], dtype=np.int64)
    side = sidecar_path(path)
    if side.is_file():
        garment = _with_sidecar(side, file, v, pattern, faces, triangle_panel, names)
        changes = {"name": name, "layer": layer}
        if fabric is not None:
            fab = FABRICS[fabric]
            changes["panels"] = tuple(dataclasses.replace(p, fabric=fab) for p in garment.panels)
        return dataclasses.replace(garment, **{k: x for k, x in changes.items() if x is not None})
    fab = FABRICS[fabric or "cotton-jersey"]
    panels = tuple(Panel(name=n, label="body", fabric=fab) for n in names)
    return Garment(
        name=name or Path(path).stem, vertices=v, pattern=pattern, triangles=faces,
        triangle_panel=triangle_panel, panels=panels, layer=0 if layer is None else layer, file=file,
    )


def check_sidecar_header(meta, where: str, form: str, version: int) -> None:
    """Refuse a sidecar that is not of format ``form`` and ``version`` (FileFormatError naming it)."""
    if not isinstance(meta, dict) or meta.get("format") != form:
        raise FileFormatError(f"not a {form} file", file=where,
                              fix="remove or rename it: Bolt reads this name as the file's sidecar")
    if meta.get("version") != version:
        raise FileFormatError(f"sidecar version {meta.get('version')!r} is not supported (this Bolt reads "
                              f"{version})", file=where, fix="upgrade Bolt or write the file again")


def _with_sidecar(side: Path, file: str, v, pattern, faces, triangle_panel, names) -> Garment:
    """The garment of an OBJ whose sidecar holds the rest (see :func:`read_garment_obj`)."""
    import json

    from .garment_file import FORMAT, VERSION, garment_from_dict

    where = str(side)
    check_file_size(side, what="sidecar file")
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise FileFormatError(f"the OBJ's sidecar is not valid JSON: {err}", file=where,
                              fix=f"write {Path(file).name} again with bolt convert, or remove the sidecar to "
                                  "read the OBJ without its seams") from err
    if isinstance(meta, dict) and meta.get("format") == "bolt-garment-dcc-sidecar":
        raise FileFormatError("the OBJ is in DCC form (its sidecar says so)", file=where,
                              fix="read it with bolt.patterns.read_dcc_garment")
    check_sidecar_header(meta, where, SIDECAR_FORMAT, SIDECAR_VERSION)
    digest = _topology_digest(faces, triangle_panel, names)
    if meta.get("topology_sha256") != digest:
        counts = f"{len(v)} vertices, {len(faces)} triangles, {len(names)} groups"
        was = f"{meta.get('vertex_count')} vertices, {meta.get('triangle_count')} triangles"
        raise FileFormatError(
            f"the OBJ's faces or groups are not those its sidecar was written for (OBJ: {counts}; "
            f"sidecar: {was}): its seams would join the wrong vertices", file=file,
            element=f"sidecar {side.name}",
            fix="keep vertex order, faces and groups when editing the OBJ (move vertices only), or remove the "
                "sidecar to read the OBJ without its seams, or export a welded DCC mesh for the DCC importer")
    d = {key: meta[key] for key in ("name", "layer", "fabrics", "panels", "seams") if key in meta}
    d.update(format=FORMAT, version=VERSION, units="m", vertices=v.tolist(), pattern=pattern.tolist(),
             triangles=faces.tolist(), triangle_panel=triangle_panel.tolist())
    panels = d.get("panels")
    if not isinstance(panels, list) or [p.get("name") if isinstance(p, dict) else None for p in panels] != names:
        raise FileFormatError("the sidecar's panels are not the OBJ's groups", file=where, element="panels",
                              fix="write the OBJ and its sidecar again with bolt convert")
    garment = garment_from_dict(d, file=where)
    return dataclasses.replace(garment, file=file)


def _fmt(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else "nan"


def write_obj(path: str | Path, vertices: np.ndarray, faces: np.ndarray, *, pattern: np.ndarray | None = None,
              groups: list[tuple[str, np.ndarray]] | None = None, materials: dict[str, str] | None = None,
              header: str = "") -> None:
    """Write an OBJ atomically; floats as ``repr`` so that reading back is exact.

    Args:
        pattern: optional per-vertex 2D coordinates written as ``vt`` with the vertex's index.
        groups: optional (name, face indices) written as ``g`` blocks; all faces otherwise.
        materials: optional group name → ``usemtl`` name written after the group's ``g``.
    """
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"v {_fmt(a)} {_fmt(b)} {_fmt(c)}" for a, b, c in vertices]
    if pattern is not None:
        lines += [f"vt {_fmt(a)} {_fmt(b)}" for a, b in pattern]
    groups = groups or [("mesh", np.arange(len(faces)))]
    for name, idx in groups:
        lines.append(f"g {name}")
        if materials and name in materials:
            lines.append(f"usemtl {materials[name]}")
        for a, b, c in faces[idx] + 1:
            lines.append(f"f {a}/{a} {b}/{b} {c}/{c}" if pattern is not None else f"f {a} {b} {c}")
    write_text_atomic(path, "\n".join(lines) + "\n")


def write_body_obj(path: str | Path, body: Body) -> None:
    write_obj(path, body.vertices, body.faces, header=f"Bolt body {body.name}: metres, +Y up")


def write_garment_obj(path: str | Path, garment: Garment, *, sidecar: bool = True) -> None:
    """Write ``garment`` as an OBJ (``vt`` = pattern [m], one per vertex; ``g`` panel and
    ``usemtl`` label per panel) and, with ``sidecar``, what OBJ cannot hold beside it
    (:func:`sidecar_path`: name, layer, labels, fabrics, grain, seams), so that
    :func:`read_garment_obj` gives the same garment back.  Both are written atomically."""
    import json

    from .garment_file import garment_metadata

    side = sidecar_path(path)
    groups = [(p.name, np.flatnonzero(garment.triangle_panel == i)) for i, p in enumerate(garment.panels)]
    names = [p.name for p in garment.panels]  # unique: the garment holds them so
    labels = {p.name: p.label for p in garment.panels}
    note = f"; seams, labels, fabrics and layer in {side.name}" if sidecar else "; no seams (OBJ holds none)"
    write_obj(path, garment.vertices, garment.triangles, pattern=garment.pattern, groups=groups, materials=labels,
              header=f"Bolt garment {garment.name}: metres, +Y up; vt = pattern coordinates in metres{note}")
    if not sidecar:
        return
    # the OBJ's own order: faces grouped by panel, as read back
    order = np.concatenate([idx for _, idx in groups])
    meta = {"format": SIDECAR_FORMAT, "version": SIDECAR_VERSION, "obj": Path(path).name,
            "vertex_count": garment.vertex_count, "triangle_count": len(garment.triangles),
            "topology_sha256": _topology_digest(garment.triangles[order], garment.triangle_panel[order], names),
            **garment_metadata(garment)}
    write_text_atomic(side, json.dumps(meta, indent=1, allow_nan=False))
