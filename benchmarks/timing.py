"""Timing shared by the benchmarks: the median of several runs (the machine is shared and noisy)."""

from __future__ import annotations

import statistics
import time


def median_time(fn, repeat: int, *, synchronize=None):
    """Run ``fn`` ``repeat`` times; return (median seconds, the last result).

    ``synchronize`` (e.g. ``warp.synchronize``) is called before each clock read, so that
    asynchronous device work is inside the measured time.
    """
    times, out = [], None
    for _ in range(repeat):
        if synchronize is not None:
            synchronize()
        t0 = time.perf_counter()
        out = fn()
        if synchronize is not None:
            synchronize()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out
