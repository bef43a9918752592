"""Headless images of bodies, garments and patterns."""

from .raycast import BODY_COLOR, GARMENT_COLOR, VIEWS, View, render, render_bodies_side_by_side, save_png

__all__ = ["BODY_COLOR", "GARMENT_COLOR", "VIEWS", "View", "render", "render_bodies_side_by_side", "save_png"]
