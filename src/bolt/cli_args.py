"""Arguments the stage commands share: a body given as a preset name or a file, garment files."""

from __future__ import annotations

from pathlib import Path


def load_body(spec: str):
    """A body from a preset name or a body file (.glb, .obj)."""
    from .bodies import make_preset
    from .io import load_asset
    from .model import Body, BoltInputError

    path = Path(spec)
    if path.suffix.lower() in (".glb", ".obj") or path.exists():
        body = load_asset(path)
        if not isinstance(body, Body):
            raise BoltInputError("this file holds a garment, not a body", file=str(path),
                                 fix="give a rigged body (.glb) or a preset name to --body")
        return body
    return make_preset(spec)


def load_garment(path: Path):
    """A garment from a native garment file (.bolt.json) or a garment OBJ (with vt = pattern)."""
    from .io import load_asset, read_garment
    from .model import FileFormatError, Garment

    if not path.is_file():
        raise FileFormatError("no such garment file", file=str(path), fix="check the path given to --garment")
    if path.name.lower().endswith(".json"):
        return read_garment(path)
    garment = load_asset(path)
    if not isinstance(garment, Garment):
        from .model import BoltInputError

        raise BoltInputError("this file holds a body, not a garment", file=str(path),
                             fix="give a .bolt.json garment or an OBJ with pattern coordinates (vt) to --garment")
    return garment
