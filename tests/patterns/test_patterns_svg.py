"""Pattern SVGs: valid XML, one group per panel with its labels, both sides of every seam drawn in
the seam's colour with matching numbers, at the pattern's real size in millimetres."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image, ImageDraw

from bolt.io.pattern_export import pattern_svg
from bolt.model import PatternError
from bolt.patterns import build_pattern
from bolt.patterns.svg import pattern_to_svg, write_pattern_svg
from conftest import tube_garment

NS = {"s": "http://www.w3.org/2000/svg"}


def _points(element) -> np.ndarray:
    """Vertices [n, 2] (mm) of a <polyline points=...> or <path d="M ... L ... Z">."""
    text = element.get("points") or element.get("d")
    return np.array([[float(a), float(b)] for a, b in re.findall(r"(-?[\d.]+),(-?[\d.]+)", text)])


def rasterize(svg_text: str, width: int = 1400) -> Image.Image:
    """A PIL drawing of the SVG subset the writer uses (paths, polylines, lines; stroke colours),
    to look at the SVG itself and to check its colours (no SVG rasterizer is installed)."""
    root = ET.fromstring(svg_text)
    x0, y0, w, h = map(float, root.get("viewBox").split())
    s = width / w
    img = Image.new("RGB", (width, int(h * s) + 1), "white")
    draw = ImageDraw.Draw(img)
    px = lambda pts: [((a - x0) * s, (b - y0) * s) for a, b in pts]
    for el in root.iter():
        tag = el.tag.split("}")[-1]
        if tag == "path" and el.get("class") in ("refit", "source"):
            draw.polygon(px(_points(el)), fill=(223, 232, 245), outline=(31, 78, 156))
        elif tag == "polyline":
            draw.line(px(_points(el)), fill=el.get("stroke", "#2a8a2a"), width=3)
        elif tag == "line":
            p = [(float(el.get("x1")), float(el.get("y1"))), (float(el.get("x2")), float(el.get("y2")))]
            draw.line(px(p), fill="#b03030" if el.get("class") == "grain" else "#000000", width=2)
        elif tag == "text" and el.text:
            draw.text(((float(el.get("x")) - x0) * s, (float(el.get("y")) - y0) * s), el.text,
                      fill=el.get("fill", "#222222"), anchor="mm")
    return img


@pytest.mark.parametrize("name", ["t-shirt", "hi-vis-vest"])
def test_pattern_svg_has_every_panel_and_both_sides_of_every_seam(female_body, tmp_path, name):
    pattern = build_pattern(name, female_body)
    path = tmp_path / f"{name}.svg"
    write_pattern_svg(path, pattern)
    text = path.read_text()
    root = ET.fromstring(text)  # valid XML
    assert root.tag == "{http://www.w3.org/2000/svg}svg" and root.get("width").endswith("mm")
    panels = root.findall("s:g[@class='panel']", NS)
    assert [g.find("s:title", NS).text for g in panels] == [p.name for p in pattern.panels]
    for g, p in zip(panels, pattern.panels):
        sub = g.find("s:text[@class='sublabel']", NS).text
        assert p.label in sub and pattern.panel_fabric(p).name in sub
        # the outline is drawn at real size: its area in mm² is the panel's area in m² × 1e6
        pts = _points(g.find("s:path[@class='refit']", NS))
        area = 0.5 * abs(np.dot(pts[:, 0], np.roll(pts[:, 1], -1)) - np.dot(pts[:, 1], np.roll(pts[:, 0], -1)))
        assert area == pytest.approx(p.area * 1e6, rel=0.01)
    seams = root.findall("s:g[@class='seam']", NS)
    assert len(seams) == len(pattern.seams)
    for k, (g, seam) in enumerate(zip(seams, pattern.seams)):
        sides = g.findall("s:polyline", NS)
        marks = g.findall("s:text", NS)
        assert len(sides) == 2 and len(marks) == 2
        assert {m.text for m in marks} == {str(k + 1)}
        assert len({el.get("stroke") for el in sides} | {el.get("fill") for el in marks}) == 1
        # the drawn sides are the seam's two edges: lengths in mm as in the pattern
        la, lb = (float(np.linalg.norm(np.diff(_points(el), axis=0), axis=1).sum()) for el in sides)
        assert la == pytest.approx(pattern.side_length(seam.a) * 1000, rel=0.01)
        assert lb == pytest.approx(pattern.side_length(seam.b) * 1000, rel=0.01)
    # every seam colour is visible in a drawing of the SVG itself
    image = rasterize(text)
    image.save(tmp_path / f"{name}.png")
    colours = {tuple(c) for c in np.asarray(image).reshape(-1, 3)}
    for g in seams:
        hexcol = g.find("s:polyline", NS).get("stroke")
        assert tuple(int(hexcol[i:i + 2], 16) for i in (1, 3, 5)) in colours


def test_garment_svg_with_source_pattern_draws_both(tmp_path):
    garment = tube_garment()
    text = pattern_to_svg(garment, source_pattern=garment.pattern * 0.95)
    root = ET.fromstring(text)
    assert len(root.findall(".//s:path[@class='source']", NS)) == len(garment.panels)
    assert len(root.findall(".//s:g[@class='seam']", NS)) == len(garment.seams)


def test_the_refit_export_svg_is_unchanged_without_marks():
    garment = tube_garment()
    plain = pattern_svg(garment)
    assert "seam-side" not in plain and "sublabel" not in plain
    assert "seam-side" in pattern_svg(garment, marks=True)


def test_only_patterns_and_garments_are_drawn(tmp_path):
    with pytest.raises(PatternError, match="cannot draw"):
        write_pattern_svg(tmp_path / "x.svg", {"panels": []})
    assert not (tmp_path / "x.svg").exists()


def test_every_library_pattern_gets_a_valid_svg(female_body, tmp_path):
    from bolt.patterns import garment_names
    from bolt.patterns.svg import write_library_svgs

    paths = write_library_svgs(tmp_path, "female-average")
    assert [p.name for p in paths] == [f"pattern_{n}.svg" for n in garment_names()]
    for path, name in zip(paths, garment_names()):
        root = ET.parse(path).getroot()
        pattern = build_pattern(name, female_body)
        assert len(root.findall("s:g[@class='panel']", NS)) == len(pattern.panels)
        assert len(root.findall("s:g[@class='seam']", NS)) == len(pattern.seams)
