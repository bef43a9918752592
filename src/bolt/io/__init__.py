"""Reading and writing Bolt's assets: OBJ, GLB, native garment files."""

from __future__ import annotations

from pathlib import Path

from ..model import Body, FileFormatError, Garment
from .atomic import atomic_path, write_bytes_atomic, write_text_atomic
from .garment_file import garment_from_dict, garment_to_dict, read_garment, write_garment
from .glb import GlbScene, SkinnedMesh, glb_bytes, read_body_glb, read_glb, write_body_glb, write_glb
from .obj import (
    check_file_size,
    read_body_obj,
    read_garment_obj,
    read_obj_data,
    write_body_obj,
    write_garment_obj,
    write_obj,
)


def load_asset(path: str | Path, *, flip_inverted: bool = False, split_nonmanifold: bool = False) -> Body | Garment:
    """Read any asset Bolt knows, validating it: a body (.glb, .obj) or a garment (.bolt.json, .obj with vt).

    Args:
        flip_inverted: for a body, reverse the winding of a closed surface that is inside out
            instead of refusing it, and record the repair in ``body.provenance["repairs"]``.
        split_nonmanifold: for a body, split edges shared by more than two faces (a scan's
            non-manifold spots) instead of refusing them; recorded the same way.

    Raises:
        FileFormatError: no such file, unknown type, or a file larger than
            ``tol.max_mesh_file_bytes`` (checked before reading it); the readers' errors otherwise.
    """
    path = Path(path)
    if not path.is_file():
        raise FileFormatError("no such file", file=str(path), fix="check the path")
    name = path.name.lower()
    if name.endswith((".glb", ".json", ".obj")):
        check_file_size(path, what=f"{path.suffix.lstrip('.').upper()} file")
    if name.endswith(".glb"):
        return read_body_glb(path, flip_inverted=flip_inverted, split_nonmanifold=split_nonmanifold)
    if name.endswith(".json"):
        return read_garment(path)
    if name.endswith(".obj"):
        data = read_obj_data(path, require_faces=True)
        if data.vt:
            return read_garment_obj(path, data=data)
        return read_body_obj(path, data=data, flip_inverted=flip_inverted, split_nonmanifold=split_nonmanifold)
    raise FileFormatError(f"unknown file type {path.suffix!r}", file=str(path),
                          fix="give a .glb or .obj body, or a .bolt.json or .obj garment")


__all__ = [
    "atomic_path", "write_bytes_atomic", "write_text_atomic", "garment_from_dict", "garment_to_dict",
    "read_garment", "write_garment", "GlbScene", "SkinnedMesh", "glb_bytes", "read_body_glb", "read_glb",
    "write_body_glb", "write_glb", "read_body_obj", "read_garment_obj", "read_obj_data", "write_body_obj",
    "write_garment_obj", "write_obj", "load_asset", "check_file_size",
]
