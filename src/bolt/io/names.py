"""One naming rule for every name Bolt exports: joints, meshes and materials.

Each client rewrites the names it does not like, each in its own way: three.js drops ``.``, ``:``,
``/``, ``[`` and ``]`` from node names (``upperarm01.L`` → ``upperarm01L``), USD allows only
identifiers in prim paths and Blender's USD import takes those (``upperarm01_L``, ``t_shirt``),
Blender cuts names at 63 bytes. A name made of ASCII letters, digits and ``_``, not starting with a
digit and at most 63 characters long, is kept unchanged by glTF, USD, FBX, Blender and three.js, so
Bolt writes every exported name in that form, the same in GLB and USD:

- each character outside ``[A-Za-z0-9_]`` becomes ``_`` (``upperarm01.L`` → ``upperarm01_L``,
  ``hi-vis-vest/strap`` → ``hi_vis_vest_strap``);
- a name starting with a digit gets a leading ``_``; an empty name is ``_``;
- where two names of one kind meet (joints and meshes share one kind, the nodes of a glTF scene;
  materials are the other), the later one gets ``_2``, ``_3``, ...

Bolt's own name is kept beside the exported one where it differs (glTF ``extras.boltName``, USD
``customData`` ``boltName``), and Bolt's readers give it back.
"""

from __future__ import annotations

import re

MAX_LENGTH = 63
_UNSAFE = re.compile(r"[^A-Za-z0-9_]")


def export_name(name: str) -> str:
    """``name`` in the form every client keeps (see the module docstring), without de-duplication."""
    out = _UNSAFE.sub("_", str(name)) or "_"
    if out[0].isdigit():
        out = "_" + out
    return out[:MAX_LENGTH]


class ExportNames:
    """Unique export names within one kind of name (``reserved`` are taken from the start)."""

    def __init__(self, reserved=()) -> None:
        self.taken: set[str] = set(reserved)

    def __call__(self, name: str) -> str:
        base = export_name(name)
        out, k = base, 2
        while out in self.taken:
            suffix = f"_{k}"
            out, k = base[:MAX_LENGTH - len(suffix)] + suffix, k + 1
        self.taken.add(out)
        return out
