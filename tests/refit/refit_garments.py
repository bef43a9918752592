"""Garments and 3D deformations for the refit tests and benchmark (closed-form shapes)."""

from __future__ import annotations

import dataclasses

import numpy as np
import triangle

from bolt.model import FABRICS, Garment, Panel, Seam


def bulge(x: np.ndarray, *, waist=0.15, front=0.10, stretch_y=1.1, y0=0.9, height=0.4) -> np.ndarray:
    """A smooth, non-uniform 3D deformation of a tube around +Y [m]: the radius grows by up to
    ``waist`` in the middle of the height and by ``front`` towards +Z, and the height stretches
    by ``stretch_y``. Points that coincide stay coincident, so seams stay closed."""
    theta = np.arctan2(x[:, 2], x[:, 0])
    r = np.hypot(x[:, 0], x[:, 2])
    f = 1 + waist * np.sin(np.pi * (x[:, 1] - y0) / height) + front * np.sin(theta)
    return np.stack([r * f * np.cos(theta), y0 + (x[:, 1] - y0) * stretch_y, r * f * np.sin(theta)], axis=1)


def arched_panel(width: float, height: float, sag: float, n_u: int, n_v: int, max_area: float):
    """A rectangle [0, w] × [0, h] whose top edge is a circular-ish arc dipping by ``sag`` (a
    neckline), meshed by Triangle without Steiner points on the outline.

    Returns (uv [V, 2], triangles [F, 3], left side indices bottom→top, right side bottom→top);
    the outline points come first, in counter-clockwise order.
    """
    u = np.linspace(0, width, n_u)
    v = np.linspace(0, height, n_v)
    bottom = np.stack([u, np.zeros_like(u)], 1)
    right = np.stack([np.full(n_v - 2, width), v[1:-1]], 1)
    top_u = u[::-1]
    top = np.stack([top_u, height - sag * np.sin(np.pi * top_u / width)], 1)
    left = np.stack([np.zeros(n_v - 2), v[1:-1][::-1]], 1)
    outline = np.concatenate([bottom, right, top, left])
    n = len(outline)
    seg = np.stack([np.arange(n), (np.arange(n) + 1) % n], 1)
    mesh = triangle.triangulate({"vertices": outline, "segments": seg}, f"pq30a{max_area:.10f}Y")
    uv, tris = mesh["vertices"], mesh["triangles"]
    if not np.allclose(uv[:n], outline):
        raise RuntimeError("Triangle reordered the outline points")
    # orient counter-clockwise
    a, b, c = uv[tris[:, 0]], uv[tris[:, 1]], uv[tris[:, 2]]
    cw = (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0] < 0
    tris[cw] = tris[cw][:, ::-1]
    right_idx = np.concatenate([[n_u - 1], n_u + np.arange(n_v - 2), [n_u + n_v - 2]])
    left_idx = np.concatenate([[0], (n - np.arange(1, n_v - 1)), [n_u + n_v - 2 + n_u - 1]])
    return uv, tris, left_idx, right_idx


def arched_tube_garment(radius=0.15, height=0.4, sag=0.05, n_u=17, n_v=11, max_area=4e-4) -> Garment:
    """Front and back panels with a curved top edge, sewn along both sides into a tube around +Y."""
    w = np.pi * radius
    uv, tris, left, right = arched_panel(w, height, sag, n_u, n_v, max_area)
    n = len(uv)
    verts, faces = [], []
    for p, phase in enumerate((0.0, np.pi)):
        theta = phase + uv[:, 0] / radius
        verts.append(np.stack([radius * np.cos(theta), 0.9 + uv[:, 1], radius * np.sin(theta)], 1))
        faces.append(tris + p * n)
    seams = (Seam(right, left + n, name="side-1"), Seam(right + n, left, name="side-2"))
    fab = FABRICS["cotton-jersey"]
    return Garment(
        name="arched-tube", vertices=np.concatenate(verts), pattern=np.concatenate([uv, uv]),
        triangles=np.concatenate(faces), triangle_panel=np.repeat([0, 1], len(tris)),
        panels=(Panel("front", "front", fab), Panel("back", "back", fab)), seams=seams,
    )


def pocket_garment(radius=0.15, height=0.4, nu=25, nv=17, offset=0.004) -> Garment:
    """A half-cylinder front panel with a patch pocket sewn on its inside along a U (left side,
    bottom, right side): side b of the seam runs through interior vertices of the front; the
    pocket floats ``offset`` [m] outside the front."""
    from tests.conftest import grid_panel

    w = np.pi * radius
    uv, tris, idx = grid_panel(w, height, nu, nv)
    du, dv = w / (nu - 1), height / (nv - 1)
    pu, pv = 7, 6  # pocket grid, same spacing as the front
    i0, j0 = 9, 4  # pocket's lower-left corner on the front grid
    puv, ptris, pidx = grid_panel((pu - 1) * du, (pv - 1) * dv, pu, pv)
    puv = puv + [i0 * du, j0 * dv]
    n = len(uv)

    def on_cylinder(q, r):
        theta = q[:, 0] / radius
        return np.stack([r * np.cos(theta), 0.9 + q[:, 1], r * np.sin(theta)], 1)

    u_chain = ([pidx(0, j) for j in range(pv - 1, 0, -1)] + [pidx(i, 0) for i in range(pu - 1)]
               + [pidx(pu - 1, j) for j in range(pv)])
    f_chain = ([idx(i0, j0 + j) for j in range(pv - 1, 0, -1)] + [idx(i0 + i, j0) for i in range(pu - 1)]
               + [idx(i0 + pu - 1, j0 + j) for j in range(pv)])
    fab = FABRICS["cotton-poplin"]
    return Garment(
        name="pocket-front", vertices=np.concatenate([on_cylinder(uv, radius), on_cylinder(puv, radius + offset)]),
        pattern=np.concatenate([uv, puv]), triangles=np.concatenate([tris, ptris + n]),
        triangle_panel=np.repeat([0, 1], [len(tris), len(ptris)]),
        panels=(Panel("front", "front", fab), Panel("pocket", "pocket", fab)),
        seams=(Seam(np.array(u_chain) + n, np.array(f_chain), name="pocket"),),
    )


def body_tube(source_body, target_body, vertex_count: int = 5000, *, y_lo=0.86, y_hi=1.16, ease=0.015):
    """A tube fitted around the torso of ``source_body`` and its transfer onto ``target_body``.

    Two half-tubes: the 3D shape follows the torso's smoothed radius per (height, angle) plus
    ``ease`` [m]; each panel is as wide as half the girth at its height, so the panels have shaped
    sides and the source drape is nearly unstrained (stretched where the girth is uneven).
    The "transfer" moves each garment vertex by the mean
    displacement of its 8 nearest body vertices (bodies of one body model share topology), a
    crude stand-in for §4.1 that gives a realistic, non-uniform target.

    Returns (garment on the source, target positions [V, 3]).
    """
    from scipy.ndimage import gaussian_filter, map_coordinates
    from scipy.spatial import cKDTree
    from tests.conftest import tube_garment

    bv = source_body.vertices
    torso = bv[(bv[:, 1] > y_lo - 0.04) & (bv[:, 1] < y_hi + 0.04) & (np.abs(bv[:, 0]) < 0.2)]
    cz = 0.5 * (torso[:, 2].min() + torso[:, 2].max())
    ny, nt = 24, 64
    ys = np.linspace(y_lo - 0.04, y_hi + 0.04, ny)
    t_theta = np.arctan2(torso[:, 2] - cz, torso[:, 0])
    t_r = np.hypot(torso[:, 0], torso[:, 2] - cz)
    iy = np.clip(np.round((torso[:, 1] - ys[0]) / (ys[1] - ys[0])).astype(int), 0, ny - 1)
    it = np.round((t_theta + np.pi) / (2 * np.pi) * nt).astype(int) % nt
    grid = np.zeros((ny, nt))
    np.maximum.at(grid, (iy, it), t_r)
    for _ in range(nt):  # fill empty cells from their neighbours along the angle
        empty = grid == 0
        if not empty.any():
            break
        grid[empty] = np.maximum(np.roll(grid, 1, 1), np.roll(grid, -1, 1))[empty]
    grid = gaussian_filter(grid, sigma=(1.5, 2.0), mode=("nearest", "wrap"))
    height = y_hi - y_lo
    n_side = int(np.sqrt(vertex_count / 2 * np.pi * 0.16 / height))
    g = tube_garment(radius=0.16, height=height, nu=n_side, nv=max(3, int(vertex_count / 2 / n_side)), y0=y_lo,
                     name="body-tube")
    x = g.vertices

    def radius(y, th):
        coords = np.stack([(y - ys[0]) / (ys[1] - ys[0]), (th + np.pi) / (2 * np.pi) * nt])
        return map_coordinates(grid, coords.reshape(2, -1), order=1, mode="grid-wrap").reshape(y.shape) + ease

    theta = np.arctan2(x[:, 2], x[:, 0])
    src = np.stack([radius(x[:, 1], theta) * np.cos(theta), x[:, 1], cz + radius(x[:, 1], theta) * np.sin(theta)], 1)
    # the pattern: each panel as wide as half the girth at its height, spread evenly in angle,
    # so both panels get the same shaped sides (a fitted garment's pattern) and seams match
    w = g.pattern[:, 0] / 0.16 - 0.5 * np.pi  # angle from the panel's centre line, [-pi/2, pi/2]
    ring = np.linspace(-np.pi, np.pi, 129)
    girth = 2 * np.pi * radius(np.repeat(x[:, 1:2], len(ring), 1), np.broadcast_to(ring, (len(x), len(ring)))).mean(1)
    u = girth / 4 * w / (0.5 * np.pi) + 0.5 * np.pi * 0.16
    pattern = np.stack([u, x[:, 1] - y_lo], 1)
    garment = dataclasses.replace(g, vertices=src, pattern=pattern)
    _, near = cKDTree(bv).query(src, k=8)
    target = src + (target_body.vertices[near] - bv[near]).mean(axis=1)
    return garment, target
