"""Pattern pictures: every panel drawn, every seam in its colour, PNGs written atomically."""

from __future__ import annotations

import numpy as np
from PIL import Image

from bolt.patterns import build_pattern, mesh_pattern, render_pattern, save_pattern_png
from bolt.patterns.pictures import _seam_colour, render_placed


def test_pattern_picture_shows_every_seam_colour(female_body, tmp_path):
    pattern = build_pattern("hi-vis-vest", female_body)
    image = render_pattern(pattern, pixels_per_metre=300)
    assert image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
    # the layout is as wide as the panels side by side, at the requested scale
    width = sum(np.ptp(p.outline[:, 0]) + 0.05 for p in pattern.panels) + 0.05
    assert abs(image.shape[1] - width * 300) <= 2
    colours = {tuple(c) for c in image.reshape(-1, 3)[::3]}
    for k in range(len(pattern.seams)):
        assert _seam_colour(k, len(pattern.seams)) in colours, f"seam {k} is not drawn"
    path = tmp_path / "vest.png"
    save_pattern_png(path, pattern, pixels_per_metre=300)
    assert Image.open(path).size == (image.shape[1], image.shape[0])


def test_placed_picture_has_three_views(female_body):
    garment, _ = mesh_pattern(build_pattern("skirt", female_body), edge_length=0.04, body=female_body)
    image = render_placed(garment, female_body, height=160)
    assert image.shape[0] == 160 and image.shape[1] > 2 * 160 * 0.3
    assert (image < 250).any(axis=2).mean() > 0.05  # something is drawn
