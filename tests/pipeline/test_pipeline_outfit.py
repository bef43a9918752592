"""The OUTFIT YAML of ``bolt fit``: what it accepts, and every bad input it refuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from bolt.model import FileFormatError
from bolt.pipeline.outfit import OutfitEntry, OutfitSpec, parse_outfit, read_outfit, write_outfit


def test_round_trip_and_relative_paths(tmp_path):
    spec = OutfitSpec(name="office", source="female-average", garments=(
        OutfitEntry("shirt.bolt.json", layer=1), OutfitEntry("skirt.bolt.json", layer=0, source="b/model.glb")))
    write_outfit(tmp_path / "o.yaml", spec)
    back = read_outfit(tmp_path / "o.yaml")
    assert back.name == "office" and back.garments == spec.garments and back.folder == tmp_path
    assert back.garment_path(back.garments[0]) == tmp_path / "shirt.bolt.json"
    # per-garment source wins, paths relative to the YAML; presets stay names; default fills in
    assert back.source_spec(back.garments[1], None) == str(tmp_path / "b" / "model.glb")
    assert back.source_spec(back.garments[0], "male-average") == "female-average"
    plain = parse_outfit({"garments": ["a.bolt.json"]}, file="x.yaml")
    assert plain.source_spec(plain.garments[0], "child") == "child"
    assert plain.garments[0].layer is None and plain.name == "x"


BAD = [
    ("not a mapping", ["a.bolt.json"], "not a mapping"),
    ("unknown top key", {"garments": ["a"], "colour": "red"}, "unknown key 'colour'"),
    ("no garments", {"name": "x"}, "missing or empty"),
    ("empty garments", {"garments": []}, "missing or empty"),
    ("entry not a mapping", {"garments": [3]}, "not a mapping"),
    ("unknown entry key", {"garments": [{"file": "a", "layr": 1}]}, "unknown key 'layr'"),
    ("entry without file", {"garments": [{"layer": 1}]}, "no `file:`"),
    ("negative layer", {"garments": [{"file": "a", "layer": -1}]}, "not a non-negative integer"),
    ("layer not integer", {"garments": [{"file": "a", "layer": "top"}]}, "not a non-negative integer"),
    ("layer a bool", {"garments": [{"file": "a", "layer": True}]}, "not a non-negative integer"),
    ("source not a string", {"garments": [{"file": "a", "source": 5}]}, "not a body name or path"),
    ("top source not a string", {"source": [], "garments": ["a"]}, "not a body name or path"),
    ("name not a string", {"name": 3, "garments": ["a"]}, "is not a string"),
    ("file twice", {"garments": ["a", {"file": "a"}]}, "listed twice"),
]


@pytest.mark.parametrize("case, data, message", BAD, ids=[b[0] for b in BAD])
def test_bad_outfit_is_rejected_naming_the_problem(case, data, message):
    with pytest.raises(FileFormatError, match=message) as info:
        parse_outfit(data, file="bad.yaml")
    assert "bad.yaml" in str(info.value) and "Fix:" in str(info.value)


def test_garment_without_any_source_is_rejected():
    spec = parse_outfit({"garments": ["a.bolt.json"]}, file="o.yaml")
    with pytest.raises(Exception, match="no source body"):
        spec.source_spec(spec.garments[0], None)


def test_unreadable_outfit_files_are_rejected(tmp_path):
    with pytest.raises(FileFormatError, match="no such outfit file"):
        read_outfit(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("garments:\n  - file: a\n   layer: [\n")
    with pytest.raises(FileFormatError, match="not valid YAML"):
        read_outfit(bad)


def test_shipped_demo_outfit_is_valid():
    path = Path(__file__).resolve().parents[2] / "src" / "bolt" / "data" / "demo-outfit.yaml"
    spec = read_outfit(path)
    assert [e.layer for e in spec.garments] == [0, 1, 2]
    assert all(spec.garment_path(e).is_file() for e in spec.garments)
