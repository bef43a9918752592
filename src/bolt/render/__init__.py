"""Headless images of bodies, garments and patterns."""

from .raycast import VIEWS, View, render, render_bodies_side_by_side, save_png

__all__ = ["VIEWS", "View", "render", "render_bodies_side_by_side", "save_png"]
