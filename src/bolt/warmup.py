"""Compile Bolt's Warp kernels side by side before a job needs them.

Warp compiles a module (every kernel in one Python file) as one unit, on its first launch, and
caches the result on disk (``~/.cache/warp``).  A fresh machine therefore pays the compilation
once, one module after another as the job reaches them: 56 s for Bolt's own modules on one core
of this project's 2-core machine, out of about 90 s that the first character of ``bolt demo``
takes longer than the next.  :func:`compile_kernels` loads the modules at the start of a job in
a pool of threads instead (Warp's :func:`warp.force_load`; the compiler runs outside the GIL),
so they compile at once on as many cores as there are: 39.5 s on 2 cores (the cloth engine's
modules are split so that no single one holds the pool up).  With a warm cache it costs a few
milliseconds per module.

warp.fem's kernels are generated for the fields a job builds, so they compile when the
transfer first launches them, as before.
"""

from __future__ import annotations

import importlib
import os

#: Bolt's modules that hold Warp kernels (each compiled as one unit).
KERNEL_MODULES = (
    "bolt.drape.kernels",
    "bolt.drape.contact_kernels",
    "bolt.drape.cg_kernels",
    "bolt.drape.untangle_kernels",
    "bolt.metrics.kernels",
    "bolt.rig.kernels",
    "bolt.transfer.field_kernels",
    "bolt.transfer.refit_kernels",
    "bolt.render.raycast",
    "bolt.proxy.kernels",
    "bolt.patterns.kernels",
)


def compile_kernels(device=None, modules=KERNEL_MODULES, *, workers: int | None = None) -> None:
    """Compile (or, when cached, load) ``modules`` on ``device`` now, ``workers`` at a time
    (default: one per CPU core, at most one per module)."""
    import warp as wp

    wp.init()
    found = [wp.get_module(importlib.import_module(name).__name__) for name in modules]
    if workers is None:
        workers = min(os.cpu_count() or 1, len(found))
    wp.force_load(device=wp.get_device(device), modules=found, max_workers=workers if workers > 1 else 0)
