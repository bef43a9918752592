"""Test garments for the field transfer, made from the body itself (until the garment library lands).

``shell_garment(body)``: the body surface over the torso and the upper arms, offset outward along
the vertex normals, split into a front and a back panel (vertices on the split are duplicated),
each panel flattened by least-squares conformal maps (LSCM) and scaled to the panel's 3D area.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

from bolt.model import FABRICS, Garment, Panel

TORSO_JOINTS = ("spine01", "spine02", "spine03", "spine04", "spine05", "clavicle", "shoulder01", "upperarm01",
                "upperarm02")


def _vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for c in range(3):
        np.add.at(n, f[:, c], fn)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def lscm(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Least-squares conformal flattening of a disc-like mesh, scaled to its 3D area [m], shape [V, 2]."""
    e1 = v[f[:, 1]] - v[f[:, 0]]
    e2 = v[f[:, 2]] - v[f[:, 0]]
    x1 = np.linalg.norm(e1, axis=1)
    ax = e1 / x1[:, None]
    x2 = np.einsum("ij,ij->i", e2, ax)
    y2 = np.linalg.norm(e2 - x2[:, None] * ax, axis=1)
    area2 = x1 * y2
    local = np.stack([np.zeros((len(f), 2)), np.stack([x1, np.zeros(len(f))], 1), np.stack([x2, y2], 1)], 1)
    rows, cols, vals = [], [], []
    n = len(v)
    s = 1.0 / np.sqrt(area2)
    for j in range(3):
        a, b = local[:, (j + 2) % 3] - local[:, (j + 1) % 3], None  # W_j = p_{j+2} - p_{j+1}
        wr, wi = a[:, 0] * s, a[:, 1] * s
        t = np.arange(len(f))
        # real row: wr u - wi v ; imaginary row: wi u + wr v
        rows += [2 * t, 2 * t, 2 * t + 1, 2 * t + 1]
        cols += [f[:, j], f[:, j] + n, f[:, j], f[:, j] + n]
        vals += [wr, -wi, wi, wr]
        del b
    m = scipy.sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                shape=(2 * len(f), 2 * n))
    # pin the two vertices farthest apart along the panel's longest axis
    axis = np.linalg.svd(v - v.mean(0), full_matrices=False)[2][0]
    p0, p1 = int(np.argmin(v @ axis)), int(np.argmax(v @ axis))
    pinned = np.array([p0, p1, p0 + n, p1 + n])
    values = np.array([0.0, np.linalg.norm(v[p1] - v[p0]), 0.0, 0.0])
    free = np.setdiff1d(np.arange(2 * n), pinned)
    rhs = -m[:, pinned] @ values
    mf = m[:, free]
    sol = scipy.sparse.linalg.spsolve((mf.T @ mf).tocsc(), mf.T @ rhs)
    uv = np.zeros(2 * n)
    uv[free], uv[pinned] = sol, values
    uv = np.stack([uv[:n], uv[n:]], 1)
    d1, d2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    signed = 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    if signed.sum() < 0:
        uv[:, 1] *= -1
    return uv * np.sqrt(0.5 * area2.sum() / np.abs(signed).sum())


def shell_garment(body, offset: float = 0.015, name: str = "shell") -> Garment:
    """The torso + upper-arm skin of ``body`` pushed out by ``offset`` [m], as a two-panel garment."""
    names = body.skeleton.joint_names
    wanted = np.array([n.split(".")[0] in TORSO_JOINTS for n in names])
    dominant = body.skin_joints[np.arange(body.vertex_count), np.argmax(body.skin_weights, axis=1)]
    keep = wanted[dominant] & (body.vertices[:, 1] > body.landmarks["waist"][1] - 0.05)
    faces = body.faces[keep[body.faces].all(1)]
    normals = _vertex_normals(body.vertices, body.faces)
    centre_z = float(body.vertices[keep, 2].mean())
    front = body.vertices[faces].mean(1)[:, 2] > centre_z
    verts, pattern, tris, tri_panel = [], [], [], []
    for p, mask in enumerate((front, ~front)):
        fp = faces[mask]
        used, local = np.unique(fp, return_inverse=True)
        local = local.reshape(-1, 3)
        # keep the largest edge-connected piece of the panel
        comp = _components(local, len(used))
        big = np.argmax(np.bincount(comp[local[:, 0]]))
        local = local[comp[local[:, 0]] == big]
        used2, local = np.unique(local, return_inverse=True)
        local = local.reshape(-1, 3)
        idx = used[used2]
        v3 = body.vertices[idx] + offset * normals[idx]
        tris.append(local + sum(len(x) for x in verts))
        verts.append(v3)
        pattern.append(lscm(v3, local) + np.array([0.0, 1.5 * p]))
        tri_panel.append(np.full(len(local), p))
    fab = FABRICS["cotton-jersey"]
    return Garment(name=name, vertices=np.concatenate(verts), pattern=np.concatenate(pattern),
                   triangles=np.concatenate(tris), triangle_panel=np.concatenate(tri_panel),
                   panels=(Panel("front", "front", fab), Panel("back", "back", fab)))


def _components(faces: np.ndarray, n: int) -> np.ndarray:
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    g = scipy.sparse.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    return scipy.sparse.csgraph.connected_components(g, directed=False)[1]


@pytest.fixture(scope="session")
def female_shell(female_body):
    return shell_garment(female_body)


@pytest.fixture(scope="session")
def make_shell():
    """The :func:`shell_garment` factory, for tests that need another offset."""
    return shell_garment
