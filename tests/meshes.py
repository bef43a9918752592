"""Small meshes the tests share."""

from __future__ import annotations

import numpy as np


def with_a_fin(v, f):
    """``v, f`` with one more face on an existing edge (three faces on it): a small fin 2 mm out,
    a scan's non-manifold spot."""
    a, b = f[0, 0], f[0, 1]
    n = np.cross(v[f[0, 1]] - v[f[0, 0]], v[f[0, 2]] - v[f[0, 0]])
    tip = 0.5 * (v[a] + v[b]) + 0.002 * n / np.linalg.norm(n)
    return np.vstack([v, tip]), np.vstack([f, [b, a, len(v)]])
