"""glTF 2.0 binary (GLB): skinned meshes on one skeleton, written and read back.

Bolt writes the JSON and the binary chunk itself (the format is small and fully specified);
what a general scene library would add, Bolt does not need, and what it needs — exact
control of accessor types, alignment and weight normalization so that the Khronos
glTF-Validator reports nothing — is easiest to guarantee here.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import (
    MAX_INFLUENCES,
    Body,
    FileFormatError,
    Garment,
    Skeleton,
    limit_influences,
)
from ..model.appearance import BODY_RGB, linear_to_srgb, srgb_to_linear
from ..model.mesh import vertex_normals
from .atomic import write_bytes_atomic
from .names import ExportNames

_MAGIC = 0x46546C67  # "glTF"
_JSON = 0x4E4F534A
_BIN = 0x004E4942
_FLOAT, _UBYTE, _USHORT, _UINT = 5126, 5121, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_DTYPES = {_FLOAT: np.float32, _UBYTE: np.uint8, _USHORT: np.uint16, _UINT: np.uint32, 5120: np.int8, 5122: np.int16}


@dataclass
class SkinnedMesh:
    """One mesh bound to the shared skeleton.

    Attributes:
        name: node and mesh name.
        vertices: bind-pose positions [m], shape [V, 3].
        faces: triangles, shape [F, 3].
        joints, weights: skin influences, shape [V, K]; rows sum to one.
        uv: optional TEXCOORD_0, shape [V, 2] (Bolt stores pattern coordinates in metres).
        color: base colour, sRGB and alpha in [0, 1] (of the one material when there are no face
            groups); the GLB stores it linear, as glTF asks.
        face_groups: optional group index per face, shape [F]; each group becomes its own
            primitive (sharing the vertex data) with its own material, e.g. one per panel.
        group_names, group_colors: material name and RGBA colour of each face group (without
            face groups, one name: of the one material, else it is named after the mesh).
        layer: a garment's layer (0 next to the skin), kept in the node's ``extras.boltLayer``;
            None for the body.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    uv: np.ndarray | None = None
    color: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    face_groups: np.ndarray | None = None
    group_names: tuple[str, ...] = ()
    group_colors: tuple[tuple[float, float, float, float], ...] = ()
    layer: int | None = None

    def groups(self) -> list[tuple[str, tuple, np.ndarray]]:
        """(material name, RGBA, faces [n, 3]) of each primitive to write."""
        faces = np.asarray(self.faces)
        if self.face_groups is None:
            return [(self.group_names[0] if len(self.group_names) == 1 else self.name, tuple(self.color), faces)]
        groups = np.asarray(self.face_groups).reshape(-1)
        count = len(self.group_names)
        if groups.shape != (len(faces),) or len(self.group_colors) != count or count == 0:
            raise FileFormatError(
                f"{groups.size} face groups for {len(faces)} faces, {count} group names and "
                f"{len(self.group_colors)} colours", element=f"mesh {self.name!r}",
                fix="give one group index per face and one name and colour per group")
        if groups.min() < 0 or groups.max() >= count or len(np.unique(groups)) != count:
            raise FileFormatError("face groups must use every index 0..n-1 of the group names",
                                  element=f"mesh {self.name!r}", fix="drop empty groups and renumber them")
        return [(self.group_names[g], tuple(self.group_colors[g]), faces[groups == g]) for g in range(count)]


@dataclass
class GlbScene:
    """What :func:`read_glb` found: the skeleton and the skinned meshes."""

    skeleton: Skeleton | None
    meshes: list[SkinnedMesh] = field(default_factory=list)


# -- matrices -----------------------------------------------------------------------------------


def _quat_from_matrix(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix."""
    m = r
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def _matrix_from_trs(t, q, s) -> np.ndarray:
    x, y, z, w = q
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = r * np.asarray(s)[None, :]
    m[:3, 3] = t
    return m


def _node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
    return _matrix_from_trs(node.get("translation", [0, 0, 0]), node.get("rotation", [0, 0, 0, 1]),
                            node.get("scale", [1, 1, 1]))


def _trs(local: np.ndarray) -> dict:
    u, sigma, vt = np.linalg.svd(local[:3, :3])
    r = u @ vt
    if np.linalg.det(r) < 0:
        raise FileFormatError("a joint transform mirrors space", fix="use right-handed joint frames")
    if np.abs(sigma - sigma.mean()).max() > 1e-6 * max(1.0, sigma.mean()):
        raise FileFormatError("a joint transform has non-uniform scale or shear",
                              fix="use rigid or uniformly scaled joint frames")
    q = _quat_from_matrix(r)
    out = {"translation": [float(x) for x in local[:3, 3]], "rotation": [float(x) for x in q]}
    if abs(sigma.mean() - 1.0) > 1e-9:
        out["scale"] = [float(sigma.mean())] * 3
    return out


# -- writing ------------------------------------------------------------------------------------


class _Buffer:
    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, array: np.ndarray, component: int, kind: str, target: int | None, *, minmax: bool = False) -> int:
        array = np.ascontiguousarray(array, dtype=_DTYPES[component])
        while len(self.data) % 4:
            self.data.append(0)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": array.nbytes}
        if target is not None:
            view["target"] = target
        self.data.extend(array.tobytes())
        self.views.append(view)
        acc = {"bufferView": len(self.views) - 1, "componentType": component, "count": int(array.shape[0]), "type": kind}
        if minmax:
            flat = array.reshape(array.shape[0], -1)
            acc["min"] = [float(x) for x in flat.min(axis=0)]
            acc["max"] = [float(x) for x in flat.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def _float32_weights(weights: np.ndarray) -> np.ndarray:
    """Weights in float32 whose rows sum to one in float32 (validator's check)."""
    w = weights.astype(np.float32)
    for _ in range(2):
        total = w.sum(axis=1, dtype=np.float32)
        largest = np.argmax(w, axis=1)
        rows = np.arange(len(w))
        w[rows, largest] = (w[rows, largest] + (np.float32(1.0) - total)).astype(np.float32)
    return w


#: names the USD layout uses for its own prims, kept free for it in every export
RESERVED_NAMES = ("Character", "Skeleton", "Garments", "Materials", "Poses")


def export_names(skeleton: Skeleton, meshes: list[SkinnedMesh]) -> tuple[list[str], list[str], list[list[str]]]:
    """The names GLB and USD both write (:mod:`bolt.io.names`): of the joints, of the meshes, and
    of each mesh's materials. Joints and meshes share one kind (glTF nodes), materials another."""
    nodes, materials = ExportNames(RESERVED_NAMES), ExportNames()
    joints = [nodes(name) for name in skeleton.joint_names]
    mesh_names = [nodes(m.name) for m in meshes]
    return joints, mesh_names, [[materials(name) for name, _, _ in m.groups()] for m in meshes]


def _named(name: str, exported: str) -> dict:
    """The export name and, where it differs from Bolt's, Bolt's in ``extras.boltName``."""
    return {"name": exported} if exported == name else {"name": exported, "extras": {"boltName": name}}


def _extra(item: dict, key: str, kind: type):
    """``item["extras"][key]`` when Bolt wrote it (of type ``kind``), else None."""
    extras = item.get("extras")
    value = extras.get(key) if isinstance(extras, dict) else None
    return value if isinstance(value, kind) else None


def _bolt_name(item: dict, default: str) -> str:
    """The name Bolt wrote an item under: ``extras.boltName``, else ``name``."""
    kept = _extra(item, "boltName", str)
    return kept if kept is not None else item.get("name", default)


def glb_bytes(skeleton: Skeleton, meshes: list[SkinnedMesh], *, max_influences: int = 4) -> bytes:
    """A GLB with every mesh skinned to ``skeleton``; influences limited to 4 or 8."""
    if max_influences not in (4, 8):
        raise ValueError("max_influences must be 4 or 8")
    buf = _Buffer()
    nodes: list[dict] = []
    local = skeleton.local_matrices
    world = np.zeros_like(local)
    joint_names, mesh_names, material_names = export_names(skeleton, meshes)
    for j, name in enumerate(skeleton.joint_names):
        node = {**_named(name, joint_names[j]), **_trs(local[j])}
        nodes.append(node)
        m = _node_matrix(node)
        world[j] = m if skeleton.parents[j] < 0 else world[skeleton.parents[j]] @ m
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            nodes[p].setdefault("children", []).append(j)
    inverse_bind = np.linalg.inv(world)
    inverse_bind[:, 3] = (0, 0, 0, 1)
    ibm = buf.add(inverse_bind.transpose(0, 2, 1).reshape(-1, 16), _FLOAT, "MAT4", None)
    roots = [j for j, p in enumerate(skeleton.parents) if p < 0]
    skin = {"inverseBindMatrices": ibm, "joints": list(range(skeleton.joint_count)), "skeleton": roots[0]}
    joint_type = _UBYTE if skeleton.joint_count <= 256 else _USHORT

    gltf_meshes, materials, mesh_nodes = [], [], []
    for k, m in enumerate(meshes):
        joints, weights = limit_influences(np.asarray(m.joints, np.int64), np.asarray(m.weights, np.float64), max_influences)
        weights = _float32_weights(weights)
        attrs = {
            "POSITION": buf.add(m.vertices, _FLOAT, "VEC3", _ARRAY_BUFFER, minmax=True),
            "NORMAL": buf.add(vertex_normals(m.vertices, m.faces), _FLOAT, "VEC3", _ARRAY_BUFFER),
        }
        if m.uv is not None:
            attrs["TEXCOORD_0"] = buf.add(m.uv, _FLOAT, "VEC2", _ARRAY_BUFFER)
        for set_index in range(max_influences // 4):
            cols = slice(4 * set_index, 4 * set_index + 4)
            attrs[f"JOINTS_{set_index}"] = buf.add(joints[:, cols], joint_type, "VEC4", _ARRAY_BUFFER)
            attrs[f"WEIGHTS_{set_index}"] = buf.add(weights[:, cols], _FLOAT, "VEC4", _ARRAY_BUFFER)
        primitives = []
        for (material_name, color, faces), exported in zip(m.groups(), material_names[k]):
            indices = buf.add(faces.reshape(-1), _UINT, "SCALAR", _ELEMENT_ARRAY_BUFFER)
            factor = [*srgb_to_linear(color[:3]), float(color[3]) if len(color) > 3 else 1.0]
            materials.append({
                **_named(material_name, exported),
                "pbrMetallicRoughness": {"baseColorFactor": factor, "metallicFactor": 0.0, "roughnessFactor": 0.8},
                "doubleSided": True,
            })
            primitives.append({"attributes": attrs, "indices": indices, "material": len(materials) - 1, "mode": 4})
        named = _named(m.name, mesh_names[k])
        gltf_meshes.append({**named, "primitives": primitives})
        node = {**named, "mesh": len(gltf_meshes) - 1, "skin": 0}
        if m.layer is not None:
            node["extras"] = {**node.get("extras", {}), "boltLayer": int(m.layer)}
        nodes.append(node)
        mesh_nodes.append(len(nodes) - 1)
    while len(buf.data) % 4:
        buf.data.append(0)
    doc = {
        "asset": {"version": "2.0", "generator": "Bolt"},
        "scene": 0,
        "scenes": [{"name": "character", "nodes": roots + mesh_nodes}],
        "nodes": nodes,
        "skins": [skin],
        "meshes": gltf_meshes,
        "materials": materials,
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{"byteLength": len(buf.data)}],
    }
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(buf.data)
    return b"".join([
        struct.pack("<III", _MAGIC, 2, total),
        struct.pack("<II", len(text), _JSON), text,
        struct.pack("<II", len(buf.data), _BIN), bytes(buf.data),
    ])


def write_glb(path: str | Path, skeleton: Skeleton, meshes: list[SkinnedMesh], *, max_influences: int = 4) -> None:
    """Write a skinned GLB atomically."""
    write_bytes_atomic(path, glb_bytes(skeleton, meshes, max_influences=max_influences))


def write_body_glb(path: str | Path, body: Body, *, max_influences: int = 4,
                   color=(0.82, 0.66, 0.56, 1.0)) -> None:
    """Write a rigged body as GLB (skeleton, inverse binds, 4 or 8 influences)."""
    if not body.is_rigged:
        raise FileFormatError("the body has no rig; a skinned GLB needs skeleton and weights",
                              element=f"body {body.name!r}", fix="make the body with bolt.bodies or read a rigged GLB")
    write_glb(path, body.skeleton, [SkinnedMesh(body.name, body.vertices, body.faces, body.skin_joints,
                                                body.skin_weights, color=color)], max_influences=max_influences)


#: the body's colour (sRGB and alpha)
BODY_COLOR = (*BODY_RGB, 1.0)


def _panel_colors(base, count: int) -> tuple:
    """``count`` distinguishable shades around the garment colour ``base`` (RGBA)."""
    if count == 1:
        return (tuple(base),)
    out = []
    for k in range(count):
        t = k / (count - 1)
        shade = 0.65 + 0.6 * t
        out.append(tuple(float(min(1.0, c * shade)) for c in base[:3]) + (float(base[3]),))
    return tuple(out)


def _rig_arrays(rig):
    return (rig.joints, rig.weights) if hasattr(rig, "joints") else tuple(rig)


def character_meshes(body: Body, garments: list[Garment], rigs: list, *,
                     panel_colors: bool = False) -> list[SkinnedMesh]:
    """The body and every garment as skinned meshes on the body's skeleton.

    Each garment's materials come from its fabrics and panel labels
    (:func:`bolt.model.appearance.garment_materials`), one face group per material.

    Args:
        rigs: per garment, a ``bolt.rig.RigResult`` or a (joints, weights) pair, shapes [V, k].
        panel_colors: one material per panel (named ``garment/panel``, shades of the garment's
            first material) instead, to tell the panels apart.

    Garments carry their pattern coordinates [m] as TEXCOORD_0.
    """
    from ..model import check_skin_weights
    from ..model.appearance import garment_materials

    if not body.is_rigged:
        raise FileFormatError("the body has no rig; a rigged character needs skeleton and weights",
                              element=f"body {body.name!r}", fix="make the body with bolt.bodies or read a rigged GLB")
    if len(rigs) != len(garments):
        raise FileFormatError(f"{len(rigs)} rigs for {len(garments)} garments", fix="give one rig per garment")
    meshes = [SkinnedMesh(body.name, body.vertices, body.faces, body.skin_joints, body.skin_weights, color=BODY_COLOR)]
    for g, rig in zip(garments, rigs):
        joints, weights = check_skin_weights(*_rig_arrays(rig), vertex_count=g.vertex_count,
                                             joint_count=body.skeleton.joint_count, file=g.file)
        materials, triangle_material = garment_materials(g)
        colors = tuple(tuple(m.color) + (1.0,) for m in materials)
        mesh = SkinnedMesh(g.name, g.vertices, g.triangles, joints, weights, uv=g.pattern, color=colors[0],
                           layer=int(g.layer))
        if panel_colors:
            mesh.face_groups = g.triangle_panel
            mesh.group_names = tuple(f"{g.name}/{p.name}" for p in g.panels)
            mesh.group_colors = _panel_colors(colors[0], len(g.panels))
        else:
            mesh.face_groups = triangle_material
            mesh.group_names = tuple(m.name for m in materials)
            mesh.group_colors = colors
        meshes.append(mesh)
    return meshes


def write_character_glb(path: str | Path, body: Body, garments: list[Garment], rigs: list, *,
                        max_influences: int = 4, panel_colors: bool = False) -> None:
    """Write a rigged character atomically: body + garments skinned to one skeleton.

    Materials from fabrics and panel labels (per panel with ``panel_colors``), pattern
    coordinates as TEXCOORD_0, 4 or 8 influences, names by :mod:`bolt.io.names`. See
    :func:`character_meshes` for the arguments.
    """
    meshes = character_meshes(body, garments, rigs, panel_colors=panel_colors)
    write_glb(path, body.skeleton, meshes, max_influences=max_influences)


# -- reading ------------------------------------------------------------------------------------


def _parse(data: bytes, file: str) -> tuple[dict, bytes]:
    if len(data) < 12:
        raise FileFormatError(f"file is {len(data)} bytes, shorter than a GLB header", file=file,
                              fix="the file is truncated; export it again")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != _MAGIC:
        raise FileFormatError("not a GLB file (bad magic)", file=file, fix="give a binary glTF 2.0 (.glb) file")
    if version != 2:
        raise FileFormatError(f"GLB version {version}, expected 2", file=file, fix="export glTF 2.0")
    if length != len(data):
        raise FileFormatError(f"header says {length} bytes but the file has {len(data)}", file=file,
                              fix="the file is truncated or padded; export it again")
    chunks, offset = [], 12
    while offset < len(data):
        if offset + 8 > len(data):
            raise FileFormatError("chunk header cut off", file=file, fix="the file is truncated; export it again")
        size, kind = struct.unpack_from("<II", data, offset)
        if offset + 8 + size > len(data):
            raise FileFormatError(f"chunk of {size} bytes runs past the end", file=file,
                                  fix="the file is truncated; export it again")
        chunks.append((kind, data[offset + 8: offset + 8 + size]))
        offset += 8 + size
    if not chunks or chunks[0][0] != _JSON:
        raise FileFormatError("first chunk is not JSON", file=file, fix="export a valid GLB")
    try:
        doc = json.loads(chunks[0][1].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise FileFormatError(f"GLB JSON chunk is invalid: {err}", file=file, fix="export a valid GLB") from err
    binary = next((c for k, c in chunks[1:] if k == _BIN), b"")
    return doc, binary


def _accessor(doc: dict, binary: bytes, index: int, file: str) -> np.ndarray:
    try:
        acc = doc["accessors"][index]
        view = doc["bufferViews"][acc["bufferView"]]
        if view.get("buffer", 0) != 0 or "uri" in doc["buffers"][view.get("buffer", 0)]:
            raise FileFormatError("external buffers are not supported", file=file, element=f"accessor {index}",
                                  fix="embed all data in the GLB")
        dtype = np.dtype(_DTYPES[acc["componentType"]])
        comps = _COMPONENTS[acc["type"]]
        count = acc["count"]
        stride = view.get("byteStride", dtype.itemsize * comps)
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        end = start + stride * (count - 1) + dtype.itemsize * comps
        if count and end > view.get("byteOffset", 0) + view["byteLength"] or end > len(binary):
            raise FileFormatError("accessor runs past its buffer", file=file, element=f"accessor {index}",
                                  fix="the file is truncated or corrupt; export it again")
        raw = np.ndarray((count, comps), dtype=dtype, buffer=binary, offset=start, strides=(stride, dtype.itemsize))
        out = np.array(raw)
        if acc.get("normalized") and dtype != np.float32:
            out = out.astype(np.float64) / np.iinfo(dtype).max
        return out
    except (KeyError, IndexError, TypeError) as err:
        raise FileFormatError(f"accessor {index} is malformed ({err!r})", file=file, fix="export a valid GLB") from err


def read_glb(path: str | Path) -> GlbScene:
    """Read the skeleton and skinned meshes of a GLB (mesh data as stored, bind pose)."""
    file = str(path)
    doc, binary = _parse(Path(path).read_bytes(), file)
    nodes = doc.get("nodes", [])
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    world_cache: dict[int, np.ndarray] = {}

    def world(i: int) -> np.ndarray:
        if i not in world_cache:
            m = _node_matrix(nodes[i])
            world_cache[i] = m if i not in parent else world(parent[i]) @ m
        return world_cache[i]

    skeleton, remap = None, None
    skins = doc.get("skins", [])
    if skins:
        skin = skins[0]
        joint_nodes = list(skin["joints"])
        if "inverseBindMatrices" in skin:
            ibm = _accessor(doc, binary, skin["inverseBindMatrices"], file).astype(np.float64).reshape(-1, 4, 4).transpose(0, 2, 1)
            bind = np.linalg.inv(ibm)
        else:
            bind = np.stack([world(n) for n in joint_nodes])
        depth = {n: 0 for n in joint_nodes}
        for n in joint_nodes:
            k, d = n, 0
            while k in parent:
                k, d = parent[k], d + 1
            depth[n] = d
        position = {n: j for j, n in enumerate(joint_nodes)}

        def joint_parent(n):
            p = parent.get(n)
            while p is not None and p not in position:
                p = parent.get(p)
            return p

        if all(joint_parent(n) is None or position[joint_parent(n)] < j for j, n in enumerate(joint_nodes)):
            order = list(range(len(joint_nodes)))  # already parents-first: keep the file's order
        else:
            order = sorted(range(len(joint_nodes)), key=lambda j: (depth[joint_nodes[j]], j))
        remap = np.empty(len(joint_nodes), dtype=np.int64)
        remap[order] = np.arange(len(order))
        node_to_joint = {joint_nodes[j]: int(remap[j]) for j in range(len(joint_nodes))}
        parents = [-1 if joint_parent(joint_nodes[j]) is None else node_to_joint[joint_parent(joint_nodes[j])]
                   for j in order]
        names = [_bolt_name(nodes[joint_nodes[j]], f"joint{j}") for j in order]
        skeleton = Skeleton(joint_names=tuple(names), parents=np.array(parents), bind_matrices=bind[order], file=file)

    meshes = []
    for node in nodes:
        if "mesh" not in node:
            continue
        gmesh = doc["meshes"][node["mesh"]]
        first = len(meshes)
        for prim in gmesh["primitives"]:
            if prim.get("mode", 4) != 4:
                raise FileFormatError("only triangle primitives are supported", file=file,
                                      element=f"mesh {gmesh.get('name', node['mesh'])!r}", fix="triangulate the mesh")
            attrs = prim["attributes"]
            pos = _accessor(doc, binary, attrs["POSITION"], file).astype(np.float64)
            if "indices" in prim:
                faces = _accessor(doc, binary, prim["indices"], file).astype(np.int64).reshape(-1, 3)
            else:
                faces = np.arange(len(pos)).reshape(-1, 3)
            joints_sets, weight_sets = [], []
            k = 0
            while f"JOINTS_{k}" in attrs:
                joints_sets.append(_accessor(doc, binary, attrs[f"JOINTS_{k}"], file).astype(np.int64))
                weight_sets.append(_accessor(doc, binary, attrs[f"WEIGHTS_{k}"], file).astype(np.float64))
                k += 1
            if joints_sets and remap is not None:
                joints = remap[np.concatenate(joints_sets, axis=1)]
                weights = np.concatenate(weight_sets, axis=1)
            else:
                joints = weights = None
            uv = _accessor(doc, binary, attrs["TEXCOORD_0"], file).astype(np.float64) if "TEXCOORD_0" in attrs else None
            material = doc.get("materials", [{}])[prim["material"]] if "material" in prim else {}
            factor = material.get("pbrMetallicRoughness", {}).get("baseColorFactor", [0.6, 0.6, 0.6, 1.0])
            color = (*linear_to_srgb(factor[:3]), float(factor[3]))
            meshes.append(SkinnedMesh(_bolt_name(node, gmesh.get("name", "mesh")), pos, faces, joints, weights, uv,
                                      color, group_names=(_bolt_name(material, ""),),
                                      layer=_extra(node, "boltLayer", int)))
        prims = gmesh["primitives"]
        if len(prims) > 1 and all(p["attributes"] == prims[0]["attributes"] for p in prims):
            meshes[first:] = [_merge_primitives(meshes[first:])]
        elif len(prims) > 1:
            for m in meshes[first:]:
                m.group_names = ()
    return GlbScene(skeleton=skeleton, meshes=meshes)


def _merge_primitives(parts: list[SkinnedMesh]) -> SkinnedMesh:
    """Primitives sharing one vertex set (e.g. a garment's panels) as one mesh with face groups."""
    base = parts[0]
    groups = np.concatenate([np.full(len(p.faces), k) for k, p in enumerate(parts)])
    return SkinnedMesh(base.name, base.vertices, np.concatenate([p.faces for p in parts]), base.joints, base.weights,
                       base.uv, base.color, face_groups=groups, group_names=tuple(p.group_names[0] for p in parts),
                       group_colors=tuple(tuple(p.color) for p in parts), layer=base.layer)


def read_body_glb(path: str | Path, *, name: str | None = None, flip_inverted: bool = False,
                  split_nonmanifold: bool = False) -> Body:
    """A rigged body from a GLB: its first skinned mesh, in metres, +Y up.  ``flip_inverted``,
    ``split_nonmanifold``: see :class:`bolt.model.Body` (the repair is recorded)."""
    scene = read_glb(path)
    if not scene.meshes:
        raise FileFormatError("GLB has no mesh", file=str(path), fix="export the body mesh")
    m = scene.meshes[0]
    joints, weights = m.joints, m.weights
    if joints is not None and joints.shape[1] > MAX_INFLUENCES:
        joints, weights = limit_influences(joints, weights, MAX_INFLUENCES)
    if joints is not None:
        # zero-weight slots may hold any joint index; make them 0 so duplicates mean something
        joints = np.where(weights > 0, joints, 0)
    return Body(vertices=m.vertices, faces=m.faces, skeleton=scene.skeleton if joints is not None else None,
                skin_joints=joints, skin_weights=weights, name=name or m.name, file=str(path),
                flip_inverted=flip_inverted, split_nonmanifold=split_nonmanifold)
