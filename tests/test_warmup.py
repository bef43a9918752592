"""Bolt's Warp modules are compiled up front, side by side (bolt.warmup)."""

from pathlib import Path

import numpy as np
import warp as wp

import bolt
from bolt.warmup import KERNEL_MODULES, compile_kernels


def test_every_bolt_module_with_warp_kernels_is_compiled_up_front():
    """A new module of kernels left out of the list would compile on first launch, one by one
    again, on a fresh machine."""
    root = Path(bolt.__file__).resolve().parent
    with_kernels = {".".join(("bolt",) + path.relative_to(root).with_suffix("").parts)
                    for path in root.rglob("*.py") if "@wp.kernel" in path.read_text()}
    assert with_kernels == set(KERNEL_MODULES)


def test_compiled_modules_are_the_ones_a_launch_uses():
    """After compile_kernels a launch loads nothing new: the variant compiled up front (device,
    block size) is the one an ordinary launch asks for."""
    from bolt.drape import contact_kernels

    compile_kernels("cpu")
    loaded = {name: set(wp.get_module(name).execs) for name in KERNEL_MODULES}
    assert all(loaded.values())
    dx = wp.array(np.full((4, 3), 2.0, np.float32), dtype=wp.vec3, device="cpu")
    scale = wp.array(np.ones(4, np.float32), dtype=float, device="cpu")
    wp.launch(contact_kernels.clamp_kernel, dim=4, device="cpu", inputs=[dx, scale, 1.0])
    assert np.allclose(np.linalg.norm(dx.numpy(), axis=1), 1.0)  # the move clamped to its limit
    assert set(wp.get_module("bolt.drape.contact_kernels").execs) == loaded["bolt.drape.contact_kernels"]
