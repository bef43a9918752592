"""Shared fixtures: small garments built in closed form, and Anny bodies (built once)."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import numpy as np
import pytest

# registrations of bodies of another topology are cached on disk (bolt.bodies.register): the
# suite keeps its own, so that every run registers what it tests
# (each pytest-xdist worker its own), removed when the run ends
os.environ["BOLT_CACHE_DIR"] = tempfile.mkdtemp(prefix="bolt-test-cache-")
atexit.register(shutil.rmtree, os.environ["BOLT_CACHE_DIR"], ignore_errors=True)

from bolt.model import FABRICS, Garment, Panel, Seam


def grid_panel(width: float, height: float, nu: int, nv: int):
    """A flat rectangle [0, width] × [0, height] meshed as a regular grid.

    Returns (uv [V,2], triangles [F,3], index(i, j) -> vertex) with i along u, j along v.
    """
    us, vs = np.linspace(0, width, nu), np.linspace(0, height, nv)
    uv = np.array([(u, v) for v in vs for u in us])
    idx = lambda i, j: j * nu + i
    tris = []
    for j in range(nv - 1):
        for i in range(nu - 1):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            tris += [(a, b, c), (a, c, d)]
    return uv, np.array(tris), idx


def tube_garment(radius=0.15, height=0.4, nu=13, nv=9, y0=0.9, name="tube", layer=0) -> Garment:
    """Two half-cylinder panels (front, back) sewn along both sides into a closed tube around +Y."""
    w = np.pi * radius
    uv, tris, idx = grid_panel(w, height, nu, nv)
    verts, pattern, faces, tri_panel = [], [], [], []
    for p, phase in enumerate((0.0, np.pi)):
        theta = phase + uv[:, 0] / radius
        xyz = np.stack([radius * np.cos(theta), y0 + uv[:, 1], radius * np.sin(theta)], axis=1)
        offset = len(verts) and sum(len(v) for v in verts)
        verts.append(xyz)
        pattern.append(uv)
        faces.append(tris + offset)
        tri_panel.append(np.full(len(tris), p))
    n = nu * nv
    left = np.array([idx(0, j) for j in range(nv)])
    right = np.array([idx(nu - 1, j) for j in range(nv)])
    seams = (Seam(right, left + n, name="side-1"), Seam(right + n, left, name="side-2"))
    fab = FABRICS["cotton-jersey"]
    return Garment(
        name=name, vertices=np.concatenate(verts), pattern=np.concatenate(pattern),
        triangles=np.concatenate(faces), triangle_panel=np.concatenate(tri_panel),
        panels=(Panel("front", "front", fab), Panel("back", "back", fab)), seams=seams, layer=layer,
    )


def box_corner_garment() -> Garment:
    """Three unit-ish squares on the faces of a box corner, sewn pairwise: the corner vertex of
    each panel lies in two seams, so the three corner vertices form one seam group."""
    n = 5
    s = 0.2
    uv, tris, idx = grid_panel(s, s, n, n)
    frames = [  # (origin, u axis, v axis) in 3D
        (np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])),  # A: xy
        (np.zeros(3), np.array([0, 0, 1.0]), np.array([0, 1.0, 0])),  # B: zy
        (np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 0, 1.0])),  # C: xz
    ]
    verts, faces, tp = [], [], []
    for p, (o, a, b) in enumerate(frames):
        verts.append(o + uv[:, :1] * a + uv[:, 1:] * b)
        faces.append(tris + p * n * n)
        tp.append(np.full(len(tris), p))
    edge_u0 = np.array([idx(0, j) for j in range(n)])      # u = 0 edge (along v)
    edge_v0 = np.array([idx(i, 0) for i in range(n)])      # v = 0 edge (along u)
    N = n * n
    seams = (
        Seam(edge_u0, edge_u0 + N, name="A-B"),            # both along +y from the corner
        Seam(edge_v0, edge_v0 + 2 * N, name="A-C"),        # both along +x
        Seam(edge_v0 + N, edge_u0 + 2 * N, name="B-C"),    # both along +z
    )
    fab = FABRICS["polyester"]
    return Garment(
        name="corner", vertices=np.concatenate(verts), pattern=np.concatenate([uv] * 3),
        triangles=np.concatenate(faces), triangle_panel=np.concatenate(tp),
        panels=tuple(Panel(k, "body", fab) for k in "ABC"), seams=seams,
    )


@pytest.fixture
def tube():
    return tube_garment()


@pytest.fixture(scope="session")
def foreign_truth():
    """An Anny man, the truth behind the body of another topology below."""
    from bolt.bodies import make_body

    return make_body({"gender": 0.3, "weight": 0.65, "height": 0.45, "muscle": 0.6}, name="truth")


@pytest.fixture(scope="session")
def foreign_mesh(foreign_truth):
    """``foreign_truth`` as a body of another topology: decimated to 60 % of its faces, with a
    fin at the face (a non-manifold edge), in single precision (as a GLB keeps it), so that the
    registration tests and the fit onto it as a GLB register the same mesh (once: the suite's
    registration cache)."""
    from bolt.bodies.synthetic import other_topology
    from meshes import with_a_fin

    v, f = with_a_fin(*other_topology(foreign_truth.vertices, foreign_truth.faces, faces_kept=0.6))
    return v.astype(np.float32).astype(np.float64), f


@pytest.fixture(scope="session")
def female_body():
    from bolt.bodies import make_preset

    return make_preset("female-average")


@pytest.fixture(scope="session")
def male_body():
    from bolt.bodies import make_preset

    return make_preset("male-average")


@pytest.fixture(scope="session")
def obese_body():
    from bolt.bodies import make_preset

    return make_preset("obese-2")


def torso_tube(body, nu: int = 60, nv: int = 16, offset: float = 0.012, squeeze: float = 0.97,
               name: str = "torso-tube", layer: int = 0, fabric: str = "cotton-jersey",
               above_hip: float = 0.02, below_chest: float = 0.06) -> Garment:
    """A one-panel tube around the torso from the hips to below the armpits, ``offset`` outside the skin,
    its pattern ``squeeze`` times the mean 3D girth (so it grips), sewn along one vertical seam.

    Rows follow the convex hull of the torso's cross-section (arms and hands cut away by |x|).
    """
    from scipy.spatial import ConvexHull

    from bolt.bodies.measurements import cross_section

    lm = body.landmarks
    y0, y1 = lm["hip.L"][1] + above_hip, lm["chest"][1] - below_chest  # below the armpits
    xlim = 2.0 * abs(lm["hip.L"][0] - lm["pelvis"][0])
    heights = np.linspace(y0, y1, nv)
    theta = np.linspace(0.0, 2 * np.pi, nu)
    rows, girths = [], []
    for y in heights:
        pts = cross_section(body.vertices, body.faces, y).reshape(-1, 2)
        pts = pts[np.abs(pts[:, 0] - lm["pelvis"][0]) < xlim]
        hull = pts[ConvexHull(pts).vertices]
        c = hull.mean(axis=0)
        d = np.stack([np.cos(theta), -np.sin(theta)], axis=1)  # outward-facing winding
        # ray from the centre to the hull polygon, per direction
        a, b = hull, np.roll(hull, -1, axis=0)
        r = np.full(nu, np.inf)
        for k in range(len(a)):
            e = b[k] - a[k]
            m = np.stack([d, np.broadcast_to(-e, d.shape)], axis=2)  # [nu, 2, 2]
            rhs = a[k] - c
            det = np.linalg.det(m)
            ok = np.abs(det) > 1e-12
            sol = np.zeros((nu, 2))
            sol[ok] = np.linalg.solve(m[ok], np.broadcast_to(rhs, (ok.sum(), 2))[..., None])[..., 0]
            hit = ok & (sol[:, 0] > 0) & (sol[:, 1] >= -1e-9) & (sol[:, 1] <= 1 + 1e-9)
            r = np.where(hit, np.minimum(r, sol[:, 0]), r)
        ring = c + d * (r + offset)[:, None]
        rows.append(np.stack([ring[:, 0], np.full(nu, y), ring[:, 1]], axis=1))
        girths.append(np.linalg.norm(np.diff(ring, axis=0), axis=1).sum())
    verts = np.concatenate(rows)
    width = squeeze * float(np.mean(girths))
    uv, tris, idx = grid_panel(width, y1 - y0, nu, nv)
    seam = Seam(np.array([idx(0, j) for j in range(nv)]), np.array([idx(nu - 1, j) for j in range(nv)]), name="back")
    return Garment(name=name, vertices=verts, pattern=uv, triangles=tris, triangle_panel=np.zeros(len(tris), int),
                   panels=(Panel("body", "body", FABRICS[fabric]),), seams=(seam,), layer=layer)


def pytest_configure(config):
    """Under pytest-xdist, build Anny's on-disk cache once in the controller before the workers
    start: Anny writes it in place, so two workers building it at once could read a half-written
    file."""
    if getattr(config, "workerinput", None) is None and config.getoption("numprocesses", None):
        from bolt.bodies.anny_adapter import anny_model

        anny_model()
