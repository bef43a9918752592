"""Garments from DCC tools (Marvelous Designer, CLO, Style3D): a draped mesh whose UV islands are
the sewing-pattern panels.

Such an export is a triangle mesh with one texture coordinate per face corner.  Along a seam the
3D vertex is shared (or duplicated at the same position), one copy per panel, each with the UV of
its own panel.  The importer:

1. splits every 3D vertex into one garment vertex per distinct (vertex, UV) corner;
2. takes the edge-connected components of the faces as the panels (UV islands) and checks each
   is a disc (holes allowed), not folded over itself in UV, and apart from the other islands;
3. chooses the units: 3D from ``units=``, USD's ``metersPerUnit`` or the garment's extent;
   the pattern from ``units=`` or the median ratio of 3D to UV triangle size (a drape stretches
   cloth by a few percent, never by a factor of 2.54 or 10);
4. recovers the seams: vertices within ``tolerance`` [m] of each other in 3D are one seam
   group; an outline edge whose two ends are in the same two groups as an outline edge of
   another island (or of its own: a dart) is sewn to it, or, when no outline edge matches, to an
   interior edge of another island (a pocket sewn onto a front: side b inside its host).  Sewn
   edges are chained along the outline of side a for as long as they follow one outline of one
   partner, so each side runs over one panel and a seam ends at the panel corner where its
   partner changes; a seam all round an outline (a cuff) is cut in two.  Geometric corners
   within one run are not split: the two sides of a short piece between a corner and the end of
   a curve can differ by more than the 1 % seam tolerance where the whole seam matches (library
   t-shirt at 3 cm edges: 3.3 % on a one-edge piece of an armhole whose sides differ by 0.5 %).
   Sides whose 2D lengths differ by more than 1 % get the gathering ratio of their lengths.

Panels are named after their faces' OBJ group (``g``/``o``) or USD GeomSubset (the prim's name
otherwise), numbered when a group holds several islands; the label is the group or material
(``usemtl``) name when that is one of :data:`bolt.model.PANEL_LABELS`, else a word of the group
name that is ("Sleeve_Left" -> sleeve), else "body"; every such choice is in ``notes``.

    from bolt.patterns import read_dcc_garment

    imported = read_dcc_garment("shirt.obj", fabric="cotton-poplin")
    imported.garment, imported.notes

:func:`write_dcc_obj` and :func:`write_dcc_usd` write a Bolt garment in the same form (3D vertices
welded per seam group, a UV per face corner), the way the DCC tools export it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import (
    FABRICS,
    PANEL_LABELS,
    BoltInputError,
    Fabric,
    FileFormatError,
    Garment,
    NonFiniteError,
    Panel,
    PatternError,
    Seam,
    SeamError,
    UnitsError,
    mesh,
    tol,
)
from .pattern import _segments_intersect, point_in_polygon, polygon_area

#: Units a DCC file may be in, as metres per unit.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
#: Accepted ratio (either way) of the median 3D triangle size to its pattern size once the
#: units are chosen: a drape stretches or compresses cloth by far less.
MAX_SIZE_RATIO = 1.35
DEFAULT_FABRIC = "cotton-jersey"
#: the sidecar of a DCC-form file written by Bolt (OBJ: a file beside it; USD: the mesh's customData key)
DCC_SIDECAR = "bolt-garment-dcc-sidecar"
DCC_SIDECAR_VERSION = 1


@dataclass
class DccImport:
    """A garment read from a DCC export and what the import did.

    Attributes:
        garment: the garment (3D positions and pattern in metres).
        notes: one line per decision worth reporting (units, labels, gathering ratios, ...).
        metres_per_unit: scale applied to the file's 3D positions.
        pattern_metres_per_unit: scale applied to the file's UVs.
    """

    garment: Garment
    notes: list[str] = field(default_factory=list)
    metres_per_unit: float = 1.0
    pattern_metres_per_unit: float = 1.0


@dataclass
class _Corners:
    """Raw DCC mesh: positions [N, 3] (file units), per face its 3 vertex ids and 3 UVs, the face's
    group and material names."""

    positions: np.ndarray
    corner_vertex: np.ndarray  # [F, 3]
    corner_uv: np.ndarray  # [F, 3, 2]
    group: list[str]
    material: list[str]
    metres_per_unit: float | None = None  # from the file, when it says
    notes: list[str] = field(default_factory=list)
    corner_uv_index: np.ndarray | None = None  # [F, 3]: the file's UV index of each corner
    sidecar: dict | None = None  # what Bolt's DCC writer kept beside the mesh (see DCC_SIDECAR)
    sidecar_file: str = ""


# -- entry point ------------------------------------------------------------------------------


def read_dcc_garment(path: str | Path, *, units: str | float | None = None, tolerance: float = 1e-5,
                     fabric: str | Fabric | None = None, name: str | None = None, layer: int | None = None,
                     grain_angle: float | None = None) -> DccImport:
    """Read a DCC garment (OBJ or USD) whose UV islands are its pattern panels.

    Args:
        path: ``.obj``, or ``.usd``/``.usda``/``.usdc`` with ``UsdGeom.Mesh`` prims carrying a
            ``st`` primvar (faceVarying or vertex).
        units: units of both the 3D positions and the UVs: ``"m"``, ``"cm"``, ``"mm"``, ``"in"``
            or metres per unit; None detects them (see the module docstring).
        tolerance: distance [m] within which boundary vertices of different islands are one
            seam vertex (after the unit conversion).
        fabric: a :data:`bolt.model.FABRICS` name or a Fabric for every panel (default
            cotton jersey).
        name: the garment's name (default: the file stem).
        layer: its layer number (default 0).
        grain_angle: warp direction [rad] of every panel from the pattern's +u axis (OBJ and USD
            carry none; default +v, the vertical of the DCC tools' 2D view and of Bolt's panels).

    A file written by :func:`write_dcc_obj` or :func:`write_dcc_usd` keeps what the DCC form
    cannot hold (name, layer, fabrics, panel labels and grain, seams as sewn, the pattern's
    place) in a sidecar (OBJ: ``NAME.bolt-sidecar.json``; USD: the mesh's ``customData``); read
    with it, the garment is the one written, seams and all, checked against the file's faces
    (``name``, ``layer`` and ``fabric``, when given, override the sidecar's; ``units``,
    ``tolerance`` and ``grain_angle`` are not used). Remove the sidecar to import the mesh as a
    plain DCC export.

    Raises:
        FileFormatError, NonFiniteError, UnitsError, PatternError, SeamError: naming the file, the
            element and the fix (no UVs, islands overlapping, an island that is not a disc, no
            seams between several islands, ...).
    """
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise FileFormatError("no such file", file=file, fix="check the path")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise BoltInputError(f"seam tolerance {tolerance!r} m must be positive", file=file, element="tolerance",
                             fix="give the largest 3D distance [m] between two copies of a seam vertex, e.g. 1e-5")
    suffix = path.suffix.lower()
    if suffix == ".obj":
        raw = _read_obj(path)
    elif suffix in (".usd", ".usda", ".usdc"):
        raw = _read_usd(path)
    else:
        raise FileFormatError(f"unknown DCC file type {path.suffix!r}", file=file,
                              fix="give an .obj or a .usd/.usda/.usdc file")
    if raw.sidecar is not None:
        return _restore(raw, file=file, name=name, layer=layer, fabric=fabric)
    fab = _fabric(fabric, file)
    try:
        grain = math.pi / 2 if grain_angle is None else float(grain_angle)
        return _build(raw, name=name or path.name.split(".")[0], file=file, units=units, tolerance=tolerance,
                      fabric=fab, layer=layer or 0, grain_angle=grain)
    except BoltInputError as err:
        raise err.with_file(file) from None


def _fabric(fabric, file: str) -> Fabric:
    if fabric is None:
        return FABRICS[DEFAULT_FABRIC]
    if isinstance(fabric, Fabric):
        return fabric
    if fabric not in FABRICS:
        raise BoltInputError(f"unknown fabric {fabric!r}", file=file, element="fabric",
                             fix=f"use one of {', '.join(sorted(FABRICS))}")
    return FABRICS[fabric]


# -- readers ----------------------------------------------------------------------------------


def _read_obj(path: Path) -> _Corners:
    """The strict OBJ parser of :mod:`bolt.io.obj`, plus the ``usemtl`` name of every face."""
    from ..io.obj import read_obj_data, sidecar_path

    file = str(path)
    data = read_obj_data(path)
    if not data.faces:
        raise FileFormatError("the OBJ has no faces", file=file, fix="export the garment mesh")
    if not data.vt or any(fv is None for fv in data.face_vt):
        first = next((i for i, fv in enumerate(data.face_vt) if fv is None), 0)
        raise PatternError(
            "faces have no texture coordinates (vt): a DCC garment's UVs are its pattern", file=file,
            element=f"face {first}", fix="export the garment with its UVs (the pattern layout) from the DCC tool",
        )
    material, current = [], "default"
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.split("#", 1)[0].split()
        if not line:
            continue
        if line[0] == "usemtl":
            current = " ".join(line[1:]) or "default"
        elif line[0] == "f":
            material.append(current)
    vt = np.array(data.vt, dtype=np.float64)
    face_vt = np.array(data.face_vt, dtype=np.int64).reshape(-1, 3)
    side = sidecar_path(path)
    return _Corners(
        positions=np.array(data.v, dtype=np.float64).reshape(-1, 3),
        corner_vertex=np.array(data.faces, dtype=np.int64).reshape(-1, 3),
        corner_uv=vt[face_vt],
        group=list(data.face_group), material=material, corner_uv_index=face_vt,
        sidecar=_load_json(str(side), side.read_text(encoding="utf-8"), what="sidecar") if side.is_file() else None,
        sidecar_file=str(side),
    )


def _read_usd(path: Path) -> _Corners:
    """Every ``UsdGeom.Mesh`` of the stage in world space (+Y up), with its ``st`` primvar;
    face GeomSubsets name the groups (the prim's name otherwise)."""
    from pxr import Tf, Usd, UsdGeom

    file = str(path)
    try:
        stage = Usd.Stage.Open(file)
    except Tf.ErrorException as err:
        raise FileFormatError(f"USD cannot open the file ({str(err).strip().splitlines()[-1]})", file=file,
                              fix="give a valid .usda/.usdc file") from None
    if stage is None:
        raise FileFormatError("USD cannot open the file", file=file, fix="give a valid .usda/.usdc file")
    notes = []
    mpu = float(UsdGeom.GetStageMetersPerUnit(stage)) if stage.HasAuthoredMetadata("metersPerUnit") else None
    z_up = UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    if z_up:
        notes.append("stage is Z-up: rotated to Bolt's +Y up")
    positions, corners, uvs, uv_indices, group, material = [], [], [], [], [], []
    base = 0
    prims = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    if not prims:
        raise FileFormatError("the stage has no UsdGeom.Mesh", file=file, fix="export the garment as a mesh")
    for prim in prims:
        element = f"prim {prim.GetPath()}"
        m = UsdGeom.Mesh(prim)
        points = np.array(m.GetPointsAttr().Get() or [], dtype=np.float64).reshape(-1, 3)
        counts = np.array(m.GetFaceVertexCountsAttr().Get() or [], dtype=np.int64)
        indices = np.array(m.GetFaceVertexIndicesAttr().Get() or [], dtype=np.int64)
        if len(counts) == 0:
            raise FileFormatError("mesh has no faces", file=file, element=element, fix="export the garment mesh")
        if (counts != 3).any():
            f = int(np.flatnonzero(counts != 3)[0])
            raise FileFormatError(f"face has {int(counts[f])} corners; Bolt reads triangles only", file=file,
                                  element=f"{element} face {f}", fix="triangulate the mesh before export")
        if len(indices) != 3 * len(counts) or (indices < 0).any() or (indices >= len(points)).any():
            raise FileFormatError("faceVertexIndices do not match the points and face counts", file=file,
                                  element=element, fix="the file is inconsistent; re-export it")
        faces = indices.reshape(-1, 3)
        pv = UsdGeom.PrimvarsAPI(m).GetPrimvar("st")
        if not pv or not pv.HasValue():
            raise PatternError("mesh has no 'st' primvar (UVs): a DCC garment's UVs are its pattern", file=file,
                               element=element, fix="export the garment with its UVs (the pattern layout)")
        st = np.array(pv.ComputeFlattened(), dtype=np.float64).reshape(-1, 2)
        st_index = np.array(pv.GetIndices() or [], dtype=np.int64) if pv.IsIndexed() else np.arange(len(st))
        interpolation = pv.GetInterpolation()
        if interpolation == UsdGeom.Tokens.faceVarying and len(st) == len(indices):
            uv, uv_index = st.reshape(-1, 3, 2), st_index.reshape(-1, 3)
        elif interpolation in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying) and len(st) == len(points):
            uv, uv_index = st[faces], faces
        else:
            raise PatternError(f"'st' has {interpolation} interpolation and {len(st)} values for {len(points)} "
                               f"points and {len(indices)} face corners", file=file, element=element,
                               fix="write 'st' as faceVarying (one UV per face corner)")
        if m.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded:
            faces, uv, uv_index = faces[:, ::-1], uv[:, ::-1], uv_index[:, ::-1]
        xf = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
        world = points @ xf[:3, :3] + xf[3, :3]  # USD: row vectors, p' = p M
        if z_up:
            world = np.stack([world[:, 0], world[:, 2], -world[:, 1]], axis=1)
        names = [prim.GetName()] * len(faces)
        for subset in UsdGeom.Subset.GetAllGeomSubsets(m):
            if subset.GetElementTypeAttr().Get() != UsdGeom.Tokens.face:
                continue
            for f in np.array(subset.GetIndicesAttr().Get() or [], dtype=np.int64):
                if 0 <= f < len(names):
                    names[f] = subset.GetPrim().GetName()
        positions.append(world)
        corners.append(faces + base)
        uvs.append(uv)
        uv_indices.append(uv_index)
        group += names
        material += names
        base += len(points)
    kept = prims[0].GetCustomDataByKey(DCC_SIDECAR) if len(prims) == 1 else None
    sidecar = _load_json(file, kept, what=f"customData {DCC_SIDECAR!r}") if isinstance(kept, str) else None
    return _Corners(np.concatenate(positions), np.concatenate(corners), np.concatenate(uvs), group, material,
                    metres_per_unit=mpu, notes=notes, corner_uv_index=np.concatenate(uv_indices), sidecar=sidecar,
                    sidecar_file=f"{file} (customData {DCC_SIDECAR!r} of {prims[0].GetPath()})")


# -- units ------------------------------------------------------------------------------------


def _units_scale(units, what: str) -> float:
    if isinstance(units, str):
        if units not in UNITS:
            raise UnitsError(f"unknown units {units!r}", element=what, fix=f"use one of {', '.join(UNITS)}")
        return UNITS[units]
    if isinstance(units, (int, float)) and np.isfinite(units) and units > 0:
        return float(units)
    raise UnitsError(f"units {units!r} must be a name or a positive number of metres per unit", element=what,
                     fix=f"use one of {', '.join(UNITS)} or metres per unit")


def _unit_name(scale: float) -> str:
    return next((k for k, v in UNITS.items() if math.isclose(v, scale)), f"{scale:g} m")


def _extent_units(extent: float) -> float:
    """3D units from a garment's bounding-box diagonal in file units: up to 6 ⇒ metres, up to
    350 ⇒ centimetres (a 3.5 m garment), beyond ⇒ millimetres (from 35 cm)."""
    if extent <= tol.max_garment_extent:
        return UNITS["m"]
    if extent <= 350.0:
        return UNITS["cm"]
    return UNITS["mm"]


def size_ratio(vertices: np.ndarray, pattern: np.ndarray, triangles: np.ndarray) -> float:
    """Median over triangles of sqrt(3D area / pattern area): the length scale from pattern to
    drape, ~1 when both are in the same units (robust to the few stretched triangles)."""
    a3 = mesh.triangle_areas(vertices, triangles)
    a2 = mesh.triangle_areas(pattern, triangles)
    ok = (a2 > 0) & (a3 > 0)
    if not ok.any():
        return float("nan")
    return float(np.sqrt(np.median(a3[ok] / a2[ok])))


# -- building the garment ---------------------------------------------------------------------


def _build(raw: _Corners, *, name: str, file: str, units, tolerance: float, fabric: Fabric,
           layer: int, grain_angle: float) -> DccImport:
    notes = list(raw.notes)
    for what, values, shape in (("vertex", raw.positions, 3), ("texture coordinate", raw.corner_uv, 2)):
        bad = ~np.isfinite(values.reshape(-1, shape)).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            where = f"vertex {i}" if what == "vertex" else f"face {i // 3} corner {i % 3}"
            raise NonFiniteError(f"{what} is not finite ({int(bad.sum())} such)", element=where,
                                 fix="the export is broken (NaN or infinite values); re-export it")

    # 1. one garment vertex per distinct (3D vertex, UV) corner, numbered in order of appearance
    keys = np.concatenate([raw.corner_vertex.reshape(-1, 1).astype(np.float64),
                           raw.corner_uv.reshape(-1, 2) + 0.0], axis=1)  # + 0.0: -0 == 0
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    triangles = rank[inverse.reshape(-1)].reshape(-1, 3)
    source = raw.corner_vertex.reshape(-1)[first[order]]
    uv = raw.corner_uv.reshape(-1, 2)[first[order]]
    split = len(source) - len(np.unique(source))
    if split:
        notes.append(f"{split} vertices with several UVs split into one vertex per UV (seam copies)")

    # 2. units
    if units is not None:
        s3 = s2 = _units_scale(units, "units")
        notes.append(f"units given: {_unit_name(s3)}")
    else:
        if raw.metres_per_unit is not None:
            s3 = raw.metres_per_unit
            notes.append(f"3D units from the file: {_unit_name(s3)}")
        else:
            extent = float(np.linalg.norm(np.ptp(raw.positions[source], axis=0)))
            s3 = _extent_units(extent)
            notes.append(f"3D units detected from the extent ({extent:.4g}): {_unit_name(s3)}")
        ratio = size_ratio(raw.positions[source] * s3, uv, triangles)  # metres per UV unit
        s2 = min(UNITS.values(), key=lambda s: abs(math.log(ratio / s)) if ratio > 0 else 0.0)
        if not (np.isfinite(ratio) and abs(math.log(ratio / s2)) <= math.log(MAX_SIZE_RATIO)):
            raise UnitsError(
                f"the UVs are not at pattern scale: a UV unit is {ratio:.4g} m of draped cloth, not one of "
                f"{', '.join(UNITS)}", element="texture coordinates",
                fix="export the UVs as the 2D pattern (real size, e.g. Marvelous Designer's 'UV: pattern "
                "coordinates'), or pass units=",
            )
        notes.append(f"pattern units detected from the 3D/UV size ratio ({ratio:.4g} m per unit): "
                     f"{_unit_name(s2)}")
    vertices = raw.positions[source] * s3
    pattern = uv * s2

    # 3. islands = edge-connected faces
    edges, edge_faces, _ = mesh.edge_topology(triangles)
    island = _face_components(edge_faces, len(triangles))
    island_count = int(island.max()) + 1
    panels, names = _panels(raw, island, island_count, fabric, grain_angle, notes)
    vertex_island = np.full(len(vertices), -1, dtype=np.int64)
    for k in range(3):
        clash = (vertex_island[triangles[:, k]] >= 0) & (vertex_island[triangles[:, k]] != island)
        if clash.any():
            f = int(np.flatnonzero(clash)[0])
            v = int(triangles[f, k])
            raise PatternError(
                f"UV islands touch at UV point {np.round(uv[v], 6).tolist()} (file vertex {int(source[v])}, "
                f"face {f})", element=f"panels {names[vertex_island[v]]!r} and {names[island[f]]!r}",
                fix="lay the pattern panels apart in UV space; islands must not touch or overlap")
        vertex_island[triangles[:, k]] = island
    loops = mesh.boundary_loops(edges, edge_faces, triangles)
    outlines, holes = _check_islands(pattern, triangles, edges, island, loops, vertex_island, names, notes)
    _check_apart(pattern, outlines, holes, names)

    # 4. seams
    seams = _recover_seams(vertices, pattern, edges, edge_faces, loops, vertex_island, names, tolerance, notes)
    if not seams and island_count > 1:
        gap = _closest_boundary_gap(vertices, loops, vertex_island)
        raise SeamError(
            f"no seams found between the {island_count} UV islands: the closest boundary vertices of two "
            f"islands are {gap * 1000:.3g} mm apart in 3D, the tolerance is {tolerance * 1000:.3g} mm",
            element="seams", fix="export the garment with its seam vertices welded (same 3D position on both "
            "panels), or pass a larger tolerance=")
    sewn = {int(vertex_island[s.side_a[0]]) for s in seams} | {int(vertex_island[s.side_b[0]]) for s in seams}
    loose = [names[i] for i in range(island_count) if i not in sewn]
    if loose and seams:
        notes.append(f"panels sewn to nothing: {', '.join(loose)}")
    garment = Garment(name=name, vertices=vertices, pattern=pattern, triangles=triangles, triangle_panel=island,
                      panels=tuple(panels), seams=tuple(seams), layer=layer, file=file)
    return DccImport(garment, notes, metres_per_unit=s3, pattern_metres_per_unit=s2)


def _face_components(edge_faces: np.ndarray, face_count: int) -> np.ndarray:
    """Island index per face (edge-connected components), numbered by their first face."""
    inner = edge_faces[edge_faces[:, 1] >= 0]
    labels = mesh.connected_groups(inner, face_count)  # smallest face index of each component
    _, island = np.unique(labels, return_inverse=True)
    return island.reshape(-1).astype(np.int64)


def _panels(raw: _Corners, island: np.ndarray, count: int, fabric: Fabric, grain_angle: float, notes: list[str]):
    """One Panel per island: named after its faces' group (numbered when a group holds several
    islands), labelled by its group or material name when that is a Bolt label, else 'body'."""
    groups, materials = np.array(raw.group, dtype=object), np.array(raw.material, dtype=object)
    base_names, labels, fallback, worded = [], [], [], []
    for i in range(count):
        faces = np.flatnonzero(island == i)
        values, counts = np.unique(groups[faces].astype(str), return_counts=True)
        group = str(values[np.argmax(counts)])
        if len(values) > 1:
            notes.append(f"UV island {i} spans groups {', '.join(map(str, values))}: named after {group!r}")
        mat = str(materials[faces[0]])
        base_names.append(group)
        label = next((c for c in (group, mat) if c in PANEL_LABELS), None)
        if label is None:  # a word of the name: "Sleeve_Left" -> sleeve
            words = [w for w in re.split(r"[^a-z]+", group.lower()) if w in PANEL_LABELS]
            if words:
                label = words[0]
                worded.append(f"{group} -> {label}")
        if label is None:
            label = "body"
            fallback.append(group)
        labels.append(label)
    names, seen = [], {}
    for n in base_names:
        seen[n] = seen.get(n, 0) + 1
    taken: dict[str, int] = {}
    for n in base_names:
        if seen[n] > 1:
            taken[n] = taken.get(n, 0) + 1
            names.append(f"{n}-{taken[n]}")
        else:
            names.append(n)
    if worded:
        notes.append(f"labels from a word of the group name: {', '.join(worded)}")
    if fallback:
        notes.append(f"label 'body' for panels whose group and material name no Bolt label: "
                     f"{', '.join(sorted(set(fallback)))}")
    panels = [Panel(name=n, label=lab, fabric=fabric, grain_angle=grain_angle) for n, lab in zip(names, labels)]
    return panels, names


def _check_islands(pattern, triangles, edges, island, loops, vertex_island, names, notes):
    """Each island is a disc (holes allowed) whose UV triangles all turn the same way.

    Returns:
        (outlines, holes): each island's outer loop, and per island its hole loops.
    """
    count = len(names)
    tri_count = np.bincount(island, minlength=count)
    vert_count = np.bincount(vertex_island, minlength=count)
    edge_count = np.bincount(vertex_island[edges[:, 0]], minlength=count)
    loop_island = [int(vertex_island[lp[0]]) for lp in loops]
    loop_count = np.bincount(np.array(loop_island, dtype=np.int64), minlength=count)
    walked = np.concatenate(loops) if loops else np.zeros(0, np.int64)
    for i in range(count):
        chi = int(vert_count[i] - edge_count[i] + tri_count[i])
        if loop_count[i] == 0 or chi != 2 - loop_count[i]:
            what = "it is closed (no outline)" if loop_count[i] == 0 else \
                f"Euler characteristic {chi} with {loop_count[i]} outline loops, not a disc with holes"
            raise PatternError(f"UV island is not a flat panel: {what}", element=f"panel {names[i]!r}",
                               fix="cut the piece into panels that each unfold flat (one UV island per panel)")
    touching = np.flatnonzero(np.bincount(walked, minlength=len(pattern)) > 1)
    if len(touching):
        v = int(touching[0])
        raise PatternError("the panel outline touches itself at a vertex", element=f"panel {names[vertex_island[v]]!r}",
                           fix="separate the outline (or the UV island) at that vertex")
    a, b, c = (pattern[triangles[:, k]] for k in range(3))
    signed = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]
    outlines: list[np.ndarray | None] = [None] * count
    holes: dict[int, list[np.ndarray]] = {}
    for i in range(count):
        s = signed[island == i]
        pos, neg = int((s > 0).sum()), int((s < 0).sum())
        if pos and neg:
            f = int(np.flatnonzero(island == i)[np.argmin(s) if pos >= neg else np.argmax(s)])
            raise PatternError(f"UV island folds over itself: {min(pos, neg)} of {pos + neg} triangles are flipped",
                               element=f"panel {names[i]!r} face {f}",
                               fix="unfold the panel's UVs without overlaps (use the 2D pattern as UVs)")
        if neg:
            notes.append(f"panel {names[i]!r} is mirrored in UV (clockwise triangles)")
        own = [lp for lp, k in zip(loops, loop_island) if k == i]
        own.sort(key=lambda lp: -abs(polygon_area(pattern[lp])))
        outlines[i], holes[i] = own[0], own[1:]
        for lp in own:
            seg = np.stack([pattern[lp], pattern[np.roll(lp, -1)]], axis=1)
            hits = _segments_intersect(seg, seg)
            if hits.any():
                raise PatternError("the panel's UV outline crosses itself", element=f"panel {names[i]!r}",
                                   fix="unfold the panel's UVs without overlaps")
    return outlines, holes


def _check_apart(pattern, outlines, holes, names) -> None:
    """No two islands' UV outlines cross, and no island lies inside another (outside its holes)."""
    lo = np.array([pattern[o].min(0) for o in outlines])
    hi = np.array([pattern[o].max(0) for o in outlines])
    for i in range(len(outlines)):
        for j in range(i + 1, len(outlines)):
            if (lo[i] > hi[j]).any() or (lo[j] > hi[i]).any():
                continue
            pi, pj = pattern[outlines[i]], pattern[outlines[j]]
            si = np.stack([pi, np.roll(pi, -1, axis=0)], axis=1)
            sj = np.stack([pj, np.roll(pj, -1, axis=0)], axis=1)
            crossing = bool(_segments_intersect(si, sj).any())
            inside = False
            for a, b in ((i, j), (j, i)):
                q = pattern[outlines[a][:1]]
                if point_in_polygon(q, pattern[outlines[b]])[0] and \
                        not any(point_in_polygon(q, pattern[h])[0] for h in holes[b]):
                    inside = True
            if crossing or inside:
                how = "their outlines cross" if crossing else "one lies inside the other"
                raise PatternError(f"UV islands overlap ({how})", element=f"panels {names[i]!r} and {names[j]!r}",
                                   fix="lay the pattern panels apart in UV space (a DCC export of the 2D pattern "
                                   "does); overlapping UVs are a texture atlas, not a pattern")


def _recover_seams(vertices, pattern, edges, edge_faces, loops, vertex_island, names, tolerance,
                   notes) -> list[Seam]:
    """Seams from 3D-coincident boundary vertices (see the module docstring, step 4)."""
    from scipy.spatial import cKDTree

    if not loops:
        return []
    pairs = cKDTree(vertices).query_pairs(tolerance, output_type="ndarray")
    group = mesh.connected_groups(pairs, len(vertices)) if len(pairs) else np.arange(len(vertices))
    coincident = np.bincount(group, minlength=len(vertices))[group] > 1
    # edges by the groups of their ends: outline edges as (loop, position), interior edges whose
    # ends both coincide with other vertices (a piece sewn onto a face) as (-1 - island, edge)
    by_key: dict[tuple[int, int], list[tuple[int, int, int, int]]] = {}
    for li, lp in enumerate(loops):
        for k, (p, q) in enumerate(zip(lp, np.roll(lp, -1))):
            if group[p] != group[q]:
                by_key.setdefault((min(group[p], group[q]), max(group[p], group[q])), []).append(
                    (li, k, int(p), int(q)))
    inner = np.flatnonzero((edge_faces[:, 1] >= 0) & coincident[edges].all(axis=1))
    interior: dict[tuple[int, int], list[tuple[int, int, int, int]]] = {}
    for e in inner:
        p, q = (int(x) for x in edges[e])
        if group[p] != group[q]:
            interior.setdefault((min(group[p], group[q]), max(group[p], group[q])), []).append(
                (-1 - int(vertex_island[p]), int(e), p, q))

    def partners(li: int, k: int) -> list[tuple[int, int, np.ndarray]]:
        """Edges sewn to edge k of loop li: (loop, position, [2] vertices matching its ends);
        interior edges of other panels when no outline edge matches."""
        lp = loops[li]
        p, q = int(lp[k]), int(lp[(k + 1) % len(lp)])
        key = (min(group[p], group[q]), max(group[p], group[q]))
        out = [(lj, kj, np.array([a, b] if group[a] == group[p] else [b, a]))
               for lj, kj, a, b in by_key.get(key, []) if (lj, kj) != (li, k)]
        if not out:
            out = [(lj, kj, np.array([a, b] if group[a] == group[p] else [b, a]))
                   for lj, kj, a, b in interior.get(key, []) if -1 - lj != vertex_island[p]]
        return out

    def following(li, k, lj, b_end) -> tuple[int, int, np.ndarray] | None:
        """The pair continuing (li, k) → (li, k+1) whose side b starts at b_end on loop lj."""
        k1 = (k + 1) % len(loops[li])
        return next(((lj2, kj, vb) for lj2, kj, vb in partners(li, k1) if lj2 == lj and vb[0] == b_end), None)

    def preceding(li, k, lj, b_start) -> bool:
        k0 = (k - 1) % len(loops[li])
        return any(lj2 == lj and vb[1] == b_start for lj2, _, vb in partners(li, k0))

    done: set[tuple[int, int, int, int]] = set()
    runs = []
    candidates = [(li, k, lj, kj, vb) for li, lp in enumerate(loops) for k in range(len(lp))
                  for lj, kj, vb in partners(li, k) if lj < 0 or (li, k) < (lj, kj)]
    # maximal runs first (those with no predecessor), then closed cycles
    for cycle_pass in (False, True):
        for li, k, lj, kj, vb in candidates:
            if (li, k, lj, kj) in done or (not cycle_pass and preceding(li, k, lj, vb[0])):
                continue
            side_a, side_b = [int(loops[li][k])], [int(vb[0])]
            cur = (li, k, lj, kj, vb)
            while True:
                ci, ck, cj, ckj, cvb = cur
                done.add((ci, ck, cj, ckj))
                done.add((cj, ckj, ci, ck))
                side_a.append(int(loops[ci][(ck + 1) % len(loops[ci])]))
                side_b.append(int(cvb[1]))
                nxt = following(ci, ck, cj, cvb[1])
                if nxt is None or (ci, (ck + 1) % len(loops[ci]), nxt[0], nxt[1]) in done:
                    break
                cur = (ci, (ck + 1) % len(loops[ci]), nxt[0], nxt[1], nxt[2])
            runs.append((np.array(side_a), np.array(side_b)))
    seams, gathered = [], []
    counts: dict[tuple[str, str], int] = {}
    for side_a, side_b in runs:
        pieces = [(side_a, side_b)]
        if side_a[0] == side_a[-1]:  # a closed loop (a cuff sewn all round): two halves
            h = len(side_a) // 2
            pieces = [(side_a[: h + 1], side_b[: h + 1]), (side_a[h:], side_b[h:])]
        for a, b in pieces:
            keep = a != b  # a dart's apex is not sewn to itself
            a, b = a[keep], b[keep]
            if len(a) < 2:
                continue
            pa, pb = names[vertex_island[a[0]]], names[vertex_island[b[0]]]
            counts[(pa, pb)] = counts.get((pa, pb), 0) + 1
            la = float(np.linalg.norm(np.diff(pattern[a], axis=0), axis=1).sum())
            lb = float(np.linalg.norm(np.diff(pattern[b], axis=0), axis=1).sum())
            gathering = 1.0
            if abs(la - lb) > tol.seam_length_rel * max(la, lb):
                gathering = la / lb
                gathered.append(f"{pa}/{pb} {gathering:.3f}")
            seams.append(Seam(a, b, gathering=gathering, name=f"{pa}:{pb}:{counts[(pa, pb)]}"))
    if gathered:
        notes.append(f"gathering ratios set where the sides' 2D lengths differ by more than "
                     f"{tol.seam_length_rel:.0%}: {', '.join(gathered)}")
    sewn = np.zeros(len(vertices), dtype=bool)
    for s in seams:
        sewn[s.side_a] = sewn[s.side_b] = True
    boundary = np.zeros(len(vertices), dtype=bool)
    boundary[np.concatenate(loops)] = True
    stray = int((coincident & boundary & ~sewn).sum())
    if stray:
        notes.append(f"{stray} 3D-coincident boundary vertices lie on no shared edge (panels touching at a "
                     "point): not sewn")
    notes.append(f"{len(seams)} seams recovered, {int(sewn.sum())} sewn vertices")
    return seams


def _closest_boundary_gap(vertices, loops, vertex_island) -> float:
    """Smallest 3D distance [m] between boundary vertices of two different islands."""
    from scipy.spatial import cKDTree

    walked = np.concatenate(loops)
    isl = vertex_island[walked]
    best = np.inf
    for i in np.unique(isl):
        mine, other = walked[isl == i], walked[isl != i]
        if len(other):
            d, _ = cKDTree(vertices[other]).query(vertices[mine])
            best = min(best, float(d.min()))
    return best


# -- writers (the DCC form of a Bolt garment) ---------------------------------------------------


def dcc_layout(garment: Garment, *, layout: bool) -> np.ndarray:
    """The pattern [m] the DCC writers store as UVs: as it is, or with panels laid out apart
    (``bolt.io.pattern_export.panel_offsets``) when their pattern coordinates overlap."""
    return garment.pattern + _panel_offsets(garment, layout)[garment.vertex_panel]


def _welded(garment: Garment) -> tuple[np.ndarray, np.ndarray]:
    """One 3D point per seam group (at the group's centroid): (points [P, 3], point of each vertex [V])."""
    roots, point_of = np.unique(garment.seam_group_of, return_inverse=True)
    point_of = point_of.reshape(-1)
    sums = np.zeros((len(roots), 3))
    np.add.at(sums, point_of, garment.vertices)
    return sums / np.bincount(point_of)[:, None], point_of


def _dcc_sidecar(garment: Garment, uv_index: np.ndarray, groups: list[str], *, units: str,
                 offsets: np.ndarray) -> dict:
    """What the DCC form cannot hold, and the digest of the faces it belongs to."""
    from ..io.garment_file import garment_metadata

    return {"format": DCC_SIDECAR, "version": DCC_SIDECAR_VERSION, **garment_metadata(garment), "units": units,
            "panel_offsets": np.asarray(offsets, np.float64).tolist(), "vertex_count": garment.vertex_count,
            "triangle_count": len(garment.triangles), "topology_sha256": _corner_digest(uv_index, groups)}


def _corner_digest(uv_index: np.ndarray, groups: list[str]) -> str:
    """SHA-256 of each face's UV indices and group name: what the sidecar's vertex numbers refer
    to (moving points or UVs keeps it; welding, re-triangulating or regrouping changes it)."""
    import hashlib

    h = hashlib.sha256(np.ascontiguousarray(uv_index, dtype="<i8").tobytes())
    h.update("\n".join(groups).encode("utf-8"))
    return h.hexdigest()


def _panel_offsets(garment: Garment, layout: bool) -> np.ndarray:
    """Offset [m] of each panel's UVs from its pattern coordinates (zero without a layout)."""
    if not layout:
        return np.zeros((len(garment.panels), 2))
    from ..io.pattern_export import panel_offsets

    return np.asarray(panel_offsets(garment, [garment.pattern]), np.float64)


def write_dcc_obj(path: str | Path, garment: Garment, *, layout: bool = False, units: str = "m",
                  sidecar: bool = True) -> None:
    """Write ``garment`` as a DCC tool exports it: 3D vertices welded per seam group, one ``vt``
    per garment vertex (several per ``v`` along seams), ``g <panel name>`` and ``usemtl <label>``
    per panel, coordinates in ``units``; with ``sidecar``, what the form cannot hold in
    ``NAME.bolt-sidecar.json`` beside it (see :func:`read_dcc_garment`). Written atomically."""
    from ..io.atomic import write_text_atomic
    from ..io.obj import _fmt, sidecar_path

    scale = 1.0 / _units_scale(units, "units")
    points, point_of = _welded(garment)
    offsets = _panel_offsets(garment, layout)
    uv = (garment.pattern + offsets[garment.vertex_panel]) * scale
    lines = [f"# Bolt garment {garment.name} in DCC form: UV islands = pattern panels, units {units}"]
    lines += [f"v {_fmt(a)} {_fmt(b)} {_fmt(c)}" for a, b, c in points * scale]
    lines += [f"vt {_fmt(a)} {_fmt(b)}" for a, b in uv]
    current = None
    for tri, i in zip(garment.triangles, garment.triangle_panel):  # the garment's face order, a group per run
        if i != current:
            lines += [f"g {garment.panels[i].name}", f"usemtl {garment.panels[i].label}"]
            current = i
        lines.append("f " + " ".join(f"{point_of[t] + 1}/{t + 1}" for t in tri))
    if sidecar:
        side = _dcc_sidecar(garment, garment.triangles, [garment.panels[i].name for i in garment.triangle_panel],
                            units=units, offsets=offsets)
        write_text_atomic(sidecar_path(path), json.dumps(side, indent=1))
    write_text_atomic(path, "\n".join(lines) + "\n")


def write_dcc_usd(path: str | Path, garment: Garment, *, layout: bool = False, sidecar: bool = True) -> None:
    """Write ``garment`` as one ``UsdGeom.Mesh`` (metres, +Y up): points welded per seam group, an
    indexed faceVarying ``st`` primvar, one face GeomSubset per panel; with ``sidecar``, what the
    form cannot hold in the mesh's ``customData`` (see :func:`read_dcc_garment`). Written atomically."""
    from pxr import Sdf, Usd, UsdGeom, Vt

    from ..io.atomic import atomic_path
    from ..io.names import ExportNames, export_name

    path = Path(path)
    points, point_of = _welded(garment)
    offsets = _panel_offsets(garment, layout)
    uv = garment.pattern + offsets[garment.vertex_panel]
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    m = UsdGeom.Mesh.Define(stage, f"/{export_name(garment.name)}")
    stage.SetDefaultPrim(m.GetPrim())
    m.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))
    m.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(garment.triangles), 3, np.int32)))
    m.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(point_of[garment.triangles].reshape(-1).astype(np.int32)))
    m.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    st = UsdGeom.PrimvarsAPI(m).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.faceVarying)
    st.Set(Vt.Vec2fArray.FromNumpy(uv.astype(np.float32)))
    st.SetIndices(Vt.IntArray.FromNumpy(garment.triangles.reshape(-1).astype(np.int32)))
    subset_name = ExportNames()
    names = [subset_name(panel.name) for panel in garment.panels]
    for i, name in enumerate(names):
        faces = np.flatnonzero(garment.triangle_panel == i).astype(np.int32)
        UsdGeom.Subset.CreateGeomSubset(m, name, UsdGeom.Tokens.face, Vt.IntArray.FromNumpy(faces), "panel")
    if sidecar:
        side = _dcc_sidecar(garment, garment.triangles, [names[i] for i in garment.triangle_panel], units="m",
                            offsets=offsets)
        m.GetPrim().SetCustomDataByKey(DCC_SIDECAR, json.dumps(side, separators=(",", ":")))
    with atomic_path(path) as tmp:
        export = tmp.with_name(tmp.name + path.suffix)
        try:
            if not stage.GetRootLayer().Export(str(export)):
                raise OSError(f"USD could not write {export}")
            export.replace(tmp)
        finally:
            if export.exists():
                export.unlink()


# -- the sidecar: a DCC file written by Bolt read back whole -----------------------------------


def _load_json(where: str, text: str, *, what: str) -> dict:
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise FileFormatError(f"the {what} is not valid JSON: {err}", file=where,
                              fix="write the garment again with Bolt, or remove the sidecar to import the mesh "
                                  "as a plain DCC export") from err


def _restore(raw: _Corners, *, file: str, name, layer, fabric) -> DccImport:
    """The garment Bolt wrote, from the file's points and UVs and its sidecar's metadata."""
    from ..io.garment_file import FORMAT, VERSION, garment_from_dict
    from ..io.obj import check_sidecar_header

    meta, where = raw.sidecar, raw.sidecar_file
    shown = Path(where.split(" (")[0]).name  # the sidecar file, or the USD file that holds it
    check_sidecar_header(meta, where, DCC_SIDECAR, DCC_SIDECAR_VERSION)
    if raw.corner_uv_index is None or meta.get("topology_sha256") != _corner_digest(raw.corner_uv_index, raw.group):
        raise FileFormatError(
            f"the file's faces, UV indices or groups are not those its sidecar was written for (file: "
            f"{len(raw.corner_vertex)} faces; sidecar: {meta.get('triangle_count')} triangles): its seams would join "
            "the wrong vertices", file=file, element=f"sidecar {shown}",
            fix="keep faces, UVs and groups when editing (move points only), or remove the sidecar to import "
                "the mesh as a plain DCC export")
    try:
        count, scale = int(meta["vertex_count"]), _units_scale(meta["units"], "units")
        offsets = np.asarray(meta["panel_offsets"], np.float64).reshape(-1, 2)
    except (KeyError, TypeError, ValueError) as err:
        raise FileFormatError(f"the sidecar lacks or mangles {err}", file=where,
                              fix="write the garment again with Bolt") from None
    triangles = raw.corner_uv_index
    if triangles.min(initial=0) < 0 or triangles.max(initial=-1) != count - 1 or len(np.unique(triangles)) != count:
        raise FileFormatError(f"the UV indices do not number {count} vertices", file=file,
                              fix="write the garment again with Bolt")
    vertices, pattern = np.empty((count, 3)), np.empty((count, 2))
    vertices[triangles.reshape(-1)] = raw.positions[raw.corner_vertex.reshape(-1)] * scale
    pattern[triangles.reshape(-1)] = raw.corner_uv.reshape(-1, 2) * scale
    panel_of = {p["name"]: k for k, p in enumerate(meta.get("panels", [])) if isinstance(p, dict)}
    groups = raw.group
    names = list(panel_of)
    if set(groups) - set(panel_of):
        from ..io.names import ExportNames  # the USD form names its subsets by the export rule

        rule = ExportNames()
        panel_of = {rule(n): k for n, k in panel_of.items()}
    try:
        triangle_panel = np.array([panel_of[g] for g in groups], np.int64)
    except KeyError as err:
        raise FileFormatError(f"face group {err} is not a panel of the sidecar", file=file,
                              fix="keep the panel groups when editing, or remove the sidecar") from None
    if len(offsets) != len(names):
        raise FileFormatError(f"the sidecar has {len(offsets)} panel offsets for {len(names)} panels: the UVs "
                              "cannot be put back at their pattern coordinates", file=where,
                              element="panel_offsets", fix="write the garment again with Bolt")
    vertex_panel = np.empty(count, np.int64)
    vertex_panel[triangles.reshape(-1)] = np.repeat(triangle_panel, 3)
    pattern -= offsets[vertex_panel]
    d = {key: meta[key] for key in ("name", "layer", "fabrics", "panels", "seams") if key in meta}
    d.update(format=FORMAT, version=VERSION, units="m", vertices=vertices.tolist(), pattern=pattern.tolist(),
             triangles=triangles.tolist(), triangle_panel=triangle_panel.tolist())
    if name is not None:
        d["name"] = name
    if layer is not None:
        d["layer"] = int(layer)
    garment = garment_from_dict(d, file=where)
    if fabric is not None:
        fab = _fabric(fabric, file)
        garment = dataclasses.replace(garment, panels=tuple(dataclasses.replace(p, fabric=fab)
                                                             for p in garment.panels))
    return DccImport(garment=dataclasses.replace(garment, file=file), metres_per_unit=scale,
                     pattern_metres_per_unit=scale,
                     notes=[f"restored from its sidecar ({shown}): name, layer, fabrics, "
                            "panel labels and grain, the seams as sewn; points welded at seams by the DCC form"])
