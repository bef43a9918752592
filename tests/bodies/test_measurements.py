"""Girths against closed forms."""

import numpy as np
import pytest
import trimesh

from bolt.bodies import cross_section, girth


def test_girth_of_a_cylinder_is_its_circumference():
    c = trimesh.creation.cylinder(radius=0.15, height=1.0, sections=256)
    v = np.asarray(c.vertices)[:, [0, 2, 1]] + [0, 0.5, 0]  # axis along +Y
    f = np.asarray(c.faces)[:, ::-1]
    assert girth(v, f, 0.5, np.zeros(2)) == pytest.approx(2 * np.pi * 0.15, rel=1e-3)


def test_girth_bridges_hollows_like_a_tape_and_ignores_other_loops():
    box = trimesh.creation.box(extents=(0.3, 1.0, 0.2))
    dent = trimesh.creation.box(extents=(0.3, 1.0, 0.2))
    dent.apply_translation([1.0, 0.5, 0])  # a second body part far away
    v = np.vstack([box.vertices + [0, 0.5, 0], dent.vertices])
    f = np.vstack([box.faces, dent.faces + len(box.vertices)])
    assert girth(v, f, 0.5, np.zeros(2)) == pytest.approx(2 * (0.3 + 0.2), rel=1e-9)
    assert len(cross_section(v, f, 0.5)) > 0
    assert girth(v, f, 2.0, np.zeros(2)) == 0.0  # above the mesh
