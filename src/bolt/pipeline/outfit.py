"""The OUTFIT file of ``bolt fit``: which garment files make an outfit, their layers and the
source body each was fitted on.  The format is documented in docs/outfit.md::

    name: office                      # optional, default: the file's stem
    source: female-average            # optional default source body (preset name or .glb/.obj)
    garments:
      - file: shirt.bolt.json         # a garment file, relative to this YAML
        layer: 0                      # optional; default: the layer stored in the garment file
      - file: skirt.bolt.json
        layer: 0
        source: bodies/model-b.glb    # this garment was fitted on another body

Relative body paths are relative to the YAML too; a name that is not a file is a body preset.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..model import BoltInputError, FileFormatError

_TOP_KEYS = {"name", "source", "garments"}
_ENTRY_KEYS = {"file", "layer", "source"}


@dataclass(frozen=True)
class OutfitEntry:
    """One garment of an outfit file.

    Attributes:
        file: the garment file (.bolt.json, or .obj with pattern vt), as written in the YAML.
        layer: layer number in the outfit (0 = next to the skin); None keeps the file's.
        source: the body the garment was fitted on (preset name or body file); None means the
            outfit's default source (the YAML's ``source`` or ``bolt fit --source``).
    """

    file: str
    layer: int | None = None
    source: str | None = None


@dataclass(frozen=True)
class OutfitSpec:
    """A parsed outfit file.  ``folder`` is where relative paths are resolved from."""

    name: str
    garments: tuple[OutfitEntry, ...]
    source: str | None = None
    folder: Path = Path(".")

    def garment_path(self, entry: OutfitEntry) -> Path:
        path = Path(entry.file)
        return path if path.is_absolute() else self.folder / path

    def source_spec(self, entry: OutfitEntry, default: str | None) -> str:
        """The body spec of ``entry``'s source: a preset name or a resolved file path."""
        spec = entry.source or self.source or default
        if spec is None:
            raise BoltInputError("no source body for this garment", file=str(self.folder),
                                 element=f"garment {entry.file!r}",
                                 fix="give `source:` in the outfit file (per garment or at the top) or --source")
        path = Path(spec)
        if entry.source or self.source:  # written in the YAML: relative to it
            if path.suffix.lower() in (".glb", ".obj") and not path.is_absolute():
                return str(self.folder / path)
        return spec


def parse_outfit(data, *, file: str = "<outfit>", folder: Path = Path(".")) -> OutfitSpec:
    """Validate the YAML document ``data`` of an outfit file (see the module docstring)."""
    if not isinstance(data, dict):
        raise FileFormatError("the outfit file is not a mapping with a `garments:` list", file=file,
                              fix="start the file with `garments:` and list one `- file: ...` per garment")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise FileFormatError(f"unknown key {unknown[0]!r}", file=file,
                              fix=f"use only {', '.join(sorted(_TOP_KEYS))} at the top level")
    name = data.get("name", Path(file).stem.removesuffix(".outfit"))
    if not isinstance(name, str) or not name:
        raise FileFormatError(f"name {name!r} is not a string", file=file, element="name", fix="give a short name")
    source = data.get("source")
    if source is not None and (not isinstance(source, str) or not source):
        raise FileFormatError(f"source {source!r} is not a body name or path", file=file, element="source",
                              fix="give a preset name (see `bolt body --list`) or a .glb/.obj path")
    items = data.get("garments")
    if not isinstance(items, list) or not items:
        raise FileFormatError("`garments:` is missing or empty", file=file, element="garments",
                              fix="list at least one garment as `- file: NAME.bolt.json`")
    entries = []
    for i, item in enumerate(items):
        where = f"garments[{i}]"
        if isinstance(item, str):
            item = {"file": item}
        if not isinstance(item, dict):
            raise FileFormatError(f"entry is a {type(item).__name__}, not a mapping", file=file, element=where,
                                  fix="write each garment as `- file: NAME.bolt.json` with optional layer/source")
        bad = sorted(set(item) - _ENTRY_KEYS)
        if bad:
            raise FileFormatError(f"unknown key {bad[0]!r}", file=file, element=where,
                                  fix=f"use only {', '.join(sorted(_ENTRY_KEYS))} in a garment entry")
        path = item.get("file")
        if not isinstance(path, str) or not path:
            raise FileFormatError("entry has no `file:`", file=file, element=where,
                                  fix="give the garment file, relative to the outfit file")
        layer = item.get("layer")
        if layer is not None and (isinstance(layer, bool) or not isinstance(layer, int) or layer < 0):
            raise FileFormatError(f"layer {layer!r} is not a non-negative integer", file=file, element=where,
                                  fix="number layers from 0 (next to the skin) upwards")
        src = item.get("source")
        if src is not None and (not isinstance(src, str) or not src):
            raise FileFormatError(f"source {src!r} is not a body name or path", file=file, element=where,
                                  fix="give a preset name or a .glb/.obj path")
        entries.append(OutfitEntry(file=path, layer=layer, source=src))
    files = [e.file for e in entries]
    dup = next((f for f in files if files.count(f) > 1), None)
    if dup is not None:
        raise FileFormatError(f"garment file {dup!r} is listed twice", file=file, element="garments",
                              fix="list each garment once")
    return OutfitSpec(name=name, garments=tuple(entries), source=source, folder=folder)


def read_outfit(path: str | Path) -> OutfitSpec:
    """Read and validate an outfit YAML file (garment files are checked when loaded)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise FileFormatError("no such outfit file", file=str(path), fix="check the path given to --outfit")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise FileFormatError(f"not valid YAML ({str(err).splitlines()[0]})", file=str(path),
                              fix="check the indentation and the `- file:` entries") from err
    return parse_outfit(data, file=str(path), folder=path.parent)


def outfit_to_dict(spec: OutfitSpec) -> dict:
    out: dict = {"name": spec.name}
    if spec.source:
        out["source"] = spec.source
    out["garments"] = [{k: v for k, v in (("file", e.file), ("layer", e.layer), ("source", e.source))
                        if v is not None} for e in spec.garments]
    return out


def write_outfit(path: str | Path, spec: OutfitSpec) -> None:
    """Write ``spec`` as an outfit YAML file (atomically)."""
    import yaml

    from ..io import write_text_atomic

    header = "# Bolt outfit file: garment files, their layers and source bodies (docs/outfit.md)\n"
    write_text_atomic(Path(path), header + yaml.safe_dump(outfit_to_dict(spec), sort_keys=False))


def load_outfit_items(outfit_path: str | Path, default_source: str | None = None) -> list:
    """The garments of an outfit file with their source bodies, as :class:`~bolt.pipeline.fit.OutfitItem`.

    The layer written in the outfit file replaces the garment file's.  Bodies are loaded once
    per distinct source."""
    import dataclasses

    from ..cli_args import check_body_spec, load_body, load_garment
    from .fit import OutfitItem

    spec = read_outfit(outfit_path)
    # the cheap checks first (every garment file read, every source named right), then the bodies
    loaded = []
    for entry in spec.garments:
        garment = load_garment(spec.garment_path(entry))
        if entry.layer is not None:
            garment = dataclasses.replace(garment, layer=entry.layer)
        source = spec.source_spec(entry, default_source)
        check_body_spec(source)
        loaded.append((garment, source))
    bodies: dict[str, object] = {}
    items = []
    for garment, source in loaded:
        if source not in bodies:
            bodies[source] = load_body(source)
        items.append(OutfitItem(garment=garment, source=bodies[source], source_spec=source))
    return items
