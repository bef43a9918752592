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


def test_shading_follows_the_vertex_normals_not_the_facets():
    """A coarse sphere (80 triangles) shades smoothly: along a row, neighbouring pixels differ by
    a few levels, where the same triangles unwelded (each face its own vertices: flat shading)
    jump by tens at every edge."""
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    v, f = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    unwelded = (v[f].reshape(-1, 3), np.arange(3 * len(f)).reshape(-1, 3))

    def largest_step(mesh):
        row = render([(*mesh, (0.8, 0.8, 0.8))], height=200).astype(float).mean(axis=2)[100]
        return np.abs(np.diff(row[row < 250])).max()

    smooth, flat = largest_step((v, f)), largest_step(unwelded)
    assert smooth <= 8 and flat >= 30, (smooth, flat)


def _floor_scene(lift: float):
    """A 20 cm box standing ``lift`` [m] above the floor at y = 0."""
    box = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    v = np.asarray(box.vertices) + [0.0, 0.1 + lift, 0.0]
    return [(v, np.asarray(box.faces), (0.8, 0.3, 0.3))]


def _floor_pixels(img: np.ndarray) -> np.ndarray:
    """Brightness of the grey floor's pixels (not the background's white, not the red box)."""
    img = img.astype(float)
    grey = (np.ptp(img, axis=2) < 12) & (img.mean(axis=2) < 250)
    return np.where(grey, img.mean(axis=2), np.nan)


def test_ground_draws_the_floor_with_a_contact_shadow():
    """With ``ground`` the camera looks down on a floor disc.  A box lifted beyond the shadow's
    reach leaves it evenly lit (its rim fades into the background, so only lighter there); the
    same box standing on it darkens the floor just in front of its bottom edge well below that."""
    from bolt.render.raycast import SHADOW_REACH

    assert (render(_floor_scene(0.0), height=200)[-1] == 255).all()  # no floor without ``ground``
    lifted = _floor_pixels(render(_floor_scene(SHADOW_REACH + 0.3), height=400, ground=0.0))
    assert np.isfinite(lifted).sum() > 100
    unshaded = np.nanmin(lifted)
    assert np.nanpercentile(lifted, 25) - unshaded < 2  # most of the disc at one level: no shadow

    img = render(_floor_scene(0.0), height=200, ground=0.0).astype(int)
    floor = _floor_pixels(img)
    w = img.shape[1]
    red = np.flatnonzero(img[:, w // 2, 0] > img[:, w // 2, 2] + 60)
    column = floor[red.max():, w // 2]
    near = column[np.isfinite(column)][0]  # the floor just in front of the box's bottom edge
    assert near < unshaded - 20, (near, unshaded)
    assert np.nanmax(floor) > unshaded - 2  # and the floor farther out is unshaded
