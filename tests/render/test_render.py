"""The ray-cast renderer frames and shades what it is given."""

import numpy as np
import trimesh

from bolt.render import render, save_png


def test_sphere_is_framed_and_shaded(tmp_path):
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    img = render([(np.asarray(s.vertices), np.asarray(s.faces), (0.2, 0.4, 0.9))], height=64)
    assert img.shape == (64, 64, 3)
    assert (img[0, 0] == 255).all() and (img[-1, -1] == 255).all()  # background corners
    centre = img[32, 32].astype(int)
    assert centre[2] > centre[0]  # blue object
    # lit from the upper right: upper-right of the disc brighter than lower-left
    assert img[18, 46].sum() > img[46, 18].sum()
    save_png(tmp_path / "s.png", img)
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"


def test_front_view_shows_plus_x_on_the_right():
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    left = (np.asarray(box.vertices) + [-0.5, 0, 0], np.asarray(box.faces), (1.0, 0.0, 0.0))
    right = (np.asarray(box.vertices) + [0.5, 0, 0], np.asarray(box.faces), (0.0, 0.0, 1.0))
    img = render([left, right], height=40).astype(int)
    row = img[20]
    red = np.flatnonzero((row[:, 0] > row[:, 2] + 40))
    blue = np.flatnonzero((row[:, 2] > row[:, 0] + 40))
    assert red.max() < blue.min()
