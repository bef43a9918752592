"""The union collision field (§5.1): signs by winding number, sealed openings, union, normals."""

import numpy as np
import pytest
import trimesh

from bolt.drape import CollisionField, FieldConfig
from bolt.model import BoltInputError


def open_cylinder(radius=0.1, height=0.4, n=48, m=12):
    """A tube without caps (a sleeve), axis +Y from y=0, outward-facing triangles."""
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ys = np.linspace(0, height, m)
    v = np.array([(radius * np.cos(t), y, radius * np.sin(t)) for y in ys for t in th])
    f = []
    for j in range(m - 1):
        for i in range(n):
            a, b = j * n + i, j * n + (i + 1) % n
            c, d = a + n, b + n
            f += [(a, c, b), (b, c, d)]
    return v, np.array(f)


def test_sphere_distance_sign_and_gradient():
    s = trimesh.creation.icosphere(4, radius=0.3)
    field = CollisionField([(s.vertices, s.faces)], FieldConfig(eps_sdf=0.0))
    rng = np.random.default_rng(0)
    p = rng.normal(size=(200, 3))
    p *= (rng.uniform(0.05, 0.6, 200) / np.linalg.norm(p, axis=1))[:, None]
    d, n = field.query(p)
    r = np.linalg.norm(p, axis=1)
    # the icosphere's faces lie up to ~1 mm inside the true sphere
    assert np.abs(d - (r - 0.3)).max() < 2e-3
    assert ((d < 0) == (r < 0.298)).sum() >= 195
    away = np.abs(r - 0.3) > 0.01
    cos = np.einsum("ij,ij->i", n[away], p[away] / r[away, None])
    assert cos.min() > 0.99  # the gradient points away from the centre, inside and outside


def test_open_cylinder_is_sealed_by_the_winding_threshold():
    v, f = open_cylinder()
    field = CollisionField([(v, f)], FieldConfig(eps_sdf=0.0))
    inside = np.array([[0, 0.2, 0], [0.05, 0.1, 0.0], [0, 0.39, 0.0], [0, 0.01, 0.03]])
    # the 0.25 seal bulges out of each opening (winding number 0.26 on the axis 5 cm beyond it),
    # so "outside" along the axis starts a radius or so away
    outside = np.array([[0.2, 0.2, 0], [0, 0.52, 0], [0, -0.12, 0], [0.0, 0.2, 0.15]])
    d_in, _ = field.query(inside)
    d_out, _ = field.query(outside)
    assert (d_in < 0).all(), d_in
    assert (d_out > 0).all(), d_out
    # a plain threshold of 0.5 leaves points near the openings outside: 0.25 seals them
    half = CollisionField([(v, f)], FieldConfig(eps_sdf=0.0, winding_threshold=0.6))
    assert (half.query(inside[2:])[0] > 0).any()


def test_union_is_the_minimum_less_the_offset():
    s = trimesh.creation.icosphere(3, radius=0.2)
    v, f = open_cylinder(radius=0.1)
    v = v + [0.5, 0, 0]
    both = CollisionField([(s.vertices, s.faces), (v, f)], FieldConfig(eps_sdf=0.002))
    a = CollisionField([(s.vertices, s.faces)], FieldConfig(eps_sdf=0.0))
    b = CollisionField([(v, f)], FieldConfig(eps_sdf=0.0))
    p = np.random.default_rng(1).uniform([-0.4, -0.2, -0.3], [0.8, 0.6, 0.3], (300, 3))
    d = both.query(p)[0]
    assert np.allclose(d, np.minimum(a.query(p)[0], b.query(p)[0]) - 0.002, atol=1e-6)
    assert np.allclose(a.union(b).query(p)[0], d + 0.002, atol=1e-6)


def test_collider_with_nan_is_refused():
    v, f = open_cylinder()
    v[3, 1] = np.nan
    with pytest.raises(BoltInputError, match="non-finite coordinate"):
        CollisionField([(v, f)])


def test_the_floor_is_a_closed_slab_under_the_soles():
    """The floor collider: watertight and wound outwards, its top at the body's lowest point;
    above it the distance is the height less the offset, below it negative, its normal +Y."""
    from bolt.drape.field import floor_slab

    body = trimesh.creation.capsule(height=1.4, radius=0.15)  # along Z
    body.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    body.apply_translation([0.2, 0.85, -0.1])  # standing, soles at y = 0.85 - 0.7 - 0.15 = 0.0
    v, f = floor_slab(body.vertices)
    slab = trimesh.Trimesh(v, f, process=False)
    assert slab.is_watertight and slab.volume > 0
    assert v[:, 1].max() == pytest.approx(body.vertices[:, 1].min()) == pytest.approx(0.0, abs=1e-9)
    field = CollisionField([(v, f)], FieldConfig(eps_sdf=0.002))
    x0, z0 = body.vertices[:, 0].mean(), body.vertices[:, 2].mean()
    d, n = field.query(np.array([[x0, 0.05, z0], [x0 + 1.0, 0.01, z0 - 1.0], [x0, -0.004, z0]]))
    assert d == pytest.approx([0.048, 0.008, -0.006], abs=1e-5)
    assert np.allclose(n, [0.0, 1.0, 0.0], atol=1e-4)
