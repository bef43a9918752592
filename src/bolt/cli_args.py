"""Arguments the stage commands share: a body given as a preset name or a file, garment files."""

from __future__ import annotations

import sys
from pathlib import Path

EXIT_INPUT, EXIT_OUTPUT = 3, 4


def run_reporting_errors(fn, *args, **kwargs):
    """Run a stage command's body: bad input exits 3 with the error's one-line message, an
    unreadable or unwritable file exits 4 (the codes of the main group)."""
    import click

    from .model import BoltInputError

    try:
        return fn(*args, **kwargs)
    except BoltInputError as err:
        click.echo(f"bolt: error: {err}", err=True)
        sys.exit(EXIT_INPUT)
    except OSError as err:
        click.echo(f"bolt: cannot write or read {getattr(err, 'filename', '') or ''}: {err.strerror or err}", err=True)
        sys.exit(EXIT_OUTPUT)


def safe_name(name: str) -> str:
    """A file-name stem for a garment or character name."""
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "garment"


def check_output_folder(out, marker: str = "report.json") -> None:
    """Refuse an output folder that a command could not safely replace whole: one that holds
    files an earlier Bolt run did not write (no ``marker``, the report every command writes),
    or a file where the folder should be.  Run before any work."""
    from .io.atomic import is_replaceable_folder
    from .model import BoltInputError

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BoltInputError("the output is a file, not a folder", file=str(out), fix="give a folder for --out")
    if not is_replaceable_folder(out, marker):
        raise BoltInputError(f"the output folder holds files that Bolt did not write (no {marker}); the "
                             "command replaces its whole output folder", file=str(out),
                             fix="give a new or empty folder, or one an earlier Bolt run wrote")


def check_body_spec(spec: str) -> None:
    """The cheap half of :func:`load_body`: the file exists, or the preset name is known.
    Run before any body is built, so a typo costs no body build."""
    from .bodies import preset
    from .model import FileFormatError

    path = Path(spec)
    if path.suffix.lower() in (".glb", ".obj", ".gltf", ".usd", ".usda", ".usdc") or path.exists():
        if not path.is_file():
            raise FileFormatError("no such body file", file=str(path),
                                  fix="check the path, or give a preset name (see `bolt body --list`)")
        return
    preset(spec)


def load_body(spec: str, *, register: bool = True):
    """A body from a preset name or a body file (.glb, .obj).  A file whose mesh is not Anny's
    (a scan, another body model, an avatar) is registered: Anny is fitted to it, and it gains
    landmarks, measurements, a ``reference`` for transfers and, unless it has its own, a rig
    (:func:`bolt.bodies.register.register_body`, about 20 s; ``register=False`` reads the file
    only, for :func:`registered` later).  Edges shared by more than two faces (a scan's
    non-manifold spots) are split, with a warning, not refused."""
    from .bodies import make_preset
    from .io import load_asset
    from .model import Body, BoltInputError

    path = Path(spec)
    if path.suffix.lower() in (".glb", ".obj") or path.exists():
        body = load_asset(path, split_nonmanifold=True)  # a scan's non-manifold spots: split, and said
        if not isinstance(body, Body):
            raise BoltInputError("this file holds a garment, not a body", file=str(path),
                                 fix="give a rigged body (.glb) or a preset name to --body")
        for repair in body.provenance.get("repairs", ()):
            import click

            click.echo(f"bolt: warning: {path}: {repair['detail']}", err=True)
        return registered(body) if register else body
    return make_preset(spec)


def registered(body):
    """``body`` itself when it is already registered, an Anny mesh with its landmarks (from its
    skeleton, which a body file keeps where it does not keep landmarks), else the registered
    body (:func:`bolt.bodies.register.register_body`)."""
    from .bodies.anny_adapter import with_landmarks
    from .bodies.register import is_anny_topology, register_body

    if body.reference is not None:
        return body
    if is_anny_topology(body):
        return with_landmarks(body)
    return register_body(body).body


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
