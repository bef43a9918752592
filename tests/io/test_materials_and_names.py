"""Materials come from fabrics and panel labels, the same in GLB, USD and the renders; every
exported name follows one rule that the clients keep, the same in GLB and USD."""

import dataclasses
import json
import re
from importlib.resources import files

import numpy as np
import pytest

from bolt.io import read_garment, read_glb
from bolt.io.garment_file import garment_from_dict, garment_to_dict
from bolt.io.names import MAX_LENGTH, ExportNames, export_name
from bolt.model import FABRICS, BoltInputError, Fabric
from bolt.model.appearance import TRIM_SHADE, garment_materials, hex_to_rgb, linear_to_srgb, srgb_to_linear

#: what every exported name must look like (bolt.io.names)
SAFE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,62}")


def three_js_node_name(name: str) -> str:
    """three.js's PropertyBinding.sanitizeNodeName: whitespace to '_', '[', ']', '.', ':', '/' dropped."""
    return re.sub(r"[\[\]\.:/]", "", re.sub(r"\s", "_", name))


def glb_json(path) -> dict:
    data = path.read_bytes()
    length = int.from_bytes(data[12:16], "little")
    return json.loads(data[20:20 + length])


@pytest.fixture(scope="module")
def dressed(female_body):
    from bolt.rig import transfer_weights

    garments = [read_garment(files("bolt.data") / f"demo-{n}.bolt.json") for n in ("t-shirt", "hi-vis-vest")]
    return female_body, garments, [transfer_weights(g, female_body) for g in garments]


def test_export_name_rule():
    assert export_name("upperarm01.L") == "upperarm01_L"
    assert export_name("hi-vis-vest/strap") == "hi_vis_vest_strap"
    assert export_name("3d-top") == "_3d_top" and export_name("") == "_"
    assert export_name("pantalón corto") == "pantal_n_corto"
    assert len(export_name("x" * 200)) == MAX_LENGTH
    names = ExportNames(reserved=("Skeleton",))
    assert [names(n) for n in ("a.b", "a_b", "a-b", "Skeleton", "x" * 70, "x" * 80)] == [
        "a_b", "a_b_2", "a_b_3", "Skeleton_2", "x" * 63, "x" * 61 + "_2"]


def test_fabric_colour_is_validated_and_kept_in_the_file(dressed):
    with pytest.raises(BoltInputError, match="not an sRGB hex colour") as err:
        Fabric("red-cloth", 1, 1, 1, 1, 1, 1, 0.1, 0.001, color="red")
    assert "#rrggbb" in err.value.fix
    vest = dressed[1][1]
    d = garment_to_dict(vest)
    assert d["fabrics"]["polyester"]["color"] == "#d7ef1e" and "color" in d["fabrics"]["reflective-tape"]
    d["fabrics"]["polyester"]["color"] = "#12345"
    with pytest.raises(BoltInputError, match="not an sRGB hex colour") as err:
        garment_from_dict(d, file="vest.bolt.json")
    assert err.value.file == "vest.bolt.json" and "polyester" in err.value.element
    del d["fabrics"]["polyester"]["color"]  # no colour: the preset's
    plain = garment_from_dict(d)
    assert garment_materials(plain)[0][0].color == hex_to_rgb(FABRICS["polyester"].color)


def test_vest_materials_from_fabric_and_labels(dressed):
    vest = dressed[1][1]
    materials, triangle_material = garment_materials(vest)
    assert [m.name for m in materials] == ["hi-vis-vest/polyester", "hi-vis-vest/strap", "hi-vis-vest/pocket"]
    yellow = hex_to_rgb("#d7ef1e")
    assert materials[0].color == yellow
    assert materials[1].color == hex_to_rgb(FABRICS["reflective-tape"].color)
    assert np.allclose(materials[2].color, np.array(yellow) * TRIM_SHADE)   # a pocket of the vest's own cloth
    for k, m in enumerate(materials):
        assert set(m.panels) == set(np.unique(vest.triangle_panel[triangle_material == k]))
        assert {vest.panels[p].label for p in m.panels} == ({"front", "back"} if k == 0 else {m.name.split("/")[1]})
    # a decorative label over two fabrics: one material per fabric, named apart
    denim = FABRICS["denim"]
    panels = tuple(dataclasses.replace(p, fabric=denim) if p.name == "pocket.R" else p for p in vest.panels)
    names = [m.name for m in garment_materials(dataclasses.replace(vest, panels=panels))[0]]
    assert names == ["hi-vis-vest/polyester", "hi-vis-vest/strap", "hi-vis-vest/pocket-polyester",
                     "hi-vis-vest/pocket-denim"]


def test_colour_space_round_trip():
    rgb = np.random.default_rng(0).random((50, 3))
    back = np.array([linear_to_srgb(srgb_to_linear(c)) for c in rgb])
    assert np.abs(back - rgb).max() < 1e-12
    assert srgb_to_linear((0.5, 0.5, 0.5))[0] == pytest.approx(0.2140, abs=1e-4)


def test_materials_agree_in_glb_usd_and_renders(tmp_path, dressed):
    from bolt.io.glb import write_character_glb
    from bolt.io.usd import read_character_usd, write_character_usd
    from bolt.pipeline.fit import garment_colors

    body, garments, rigs = dressed
    write_character_glb(tmp_path / "c.glb", body, garments, rigs)
    write_character_usd(tmp_path / "c.usda", body, garments, rigs)
    glb = {m.name: m for m in read_glb(tmp_path / "c.glb").meshes}
    usd = {m.name: m for m in read_character_usd(tmp_path / "c.usda").meshes}
    doc = glb_json(tmp_path / "c.glb")
    primitives = {mesh["name"]: [doc["materials"][p["material"]] for p in mesh["primitives"]] for mesh in doc["meshes"]}
    for g, render in zip(garments, garment_colors(garments)):
        materials, triangle_material = garment_materials(g)
        expected = np.array([m.color for m in materials])
        # the render colours each triangle by its material
        assert np.array_equal(render, expected[triangle_material])
        # the GLB: one primitive per material, linear base colour, triangles as assigned
        names = [m.name for m in materials]
        written = primitives[export_name(g.name)]
        assert [w["name"] for w in written] == [export_name(n) for n in names]
        for w, material in zip(written, materials):
            factor = w["pbrMetallicRoughness"]["baseColorFactor"]
            assert np.abs(np.array(factor[:3]) - srgb_to_linear(material.color)).max() < 1e-12 and factor[3] == 1
        m = glb[g.name]
        colors = np.array([c[:3] for c in (m.group_colors or (m.color,))])
        assert np.abs(colors - expected).max() < 1e-6
        if len(materials) > 1:
            assert list(m.group_names) == names
            for k in range(len(materials)):
                ours = {tuple(t) for t in g.triangles[triangle_material == k]}
                assert ours == {tuple(t) for t in m.faces[m.face_groups == k]}
        # the USD: the same materials bound to the same faces, the same colours
        u = usd[g.name]
        assert list(u.materials) == names
        assert np.abs(np.array(u.material_colors) - expected).max() < 1e-6
        for k, faces in enumerate(u.material_faces):
            assert np.array_equal(np.sort(faces), np.flatnonzero(triangle_material == k))
    vest = [m for m in glb["hi-vis-vest"].group_colors]
    r, g, b = vest[0][:3]
    assert g > 0.8 and r > 0.7 and b < 0.3          # fluorescent yellow, not green


def test_names_are_one_rule_in_glb_and_usd_and_read_back_as_bolt_names(tmp_path, dressed):
    from bolt.io.glb import write_character_glb
    from bolt.io.usd import read_character_usd, write_character_usd

    body, garments, rigs = dressed
    write_character_glb(tmp_path / "c.glb", body, garments, rigs)
    write_character_usd(tmp_path / "c.usdc", body, garments, rigs)
    doc = glb_json(tmp_path / "c.glb")
    for kind in ("nodes", "meshes", "materials"):
        names = [item["name"] for item in doc[kind]]
        assert all(SAFE.fullmatch(n) for n in names), kind
        assert all(three_js_node_name(n) == n for n in names), kind
    node_names = [n["name"] for n in doc["nodes"]]
    assert len(set(node_names)) == len(node_names)
    assert len({m["name"] for m in doc["materials"]}) == len(doc["materials"])
    joints = node_names[:body.skeleton.joint_count]
    assert joints == [export_name(n) for n in body.skeleton.joint_names]
    assert "upperarm01_L" in joints and set(node_names[body.skeleton.joint_count:]) == {
        "female_average", "t_shirt", "hi_vis_vest"}
    assert {m["name"] for m in doc["materials"]} >= {"hi_vis_vest_polyester", "hi_vis_vest_strap"}

    from pxr import Usd, UsdSkel

    stage = Usd.Stage.Open(str(tmp_path / "c.usdc"))
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Character/Skeleton"))
    assert list(skel.GetJointNamesAttr().Get()) == joints                        # identical to the GLB
    assert [str(t).rsplit("/", 1)[-1] for t in skel.GetJointsAttr().Get()] == joints
    prims = {p.GetName() for p in stage.Traverse()}
    assert {"female_average", "t_shirt", "hi_vis_vest", "hi_vis_vest_strap"} <= prims

    # Bolt's readers give Bolt's names back
    scene = read_glb(tmp_path / "c.glb")
    assert scene.skeleton.joint_names == body.skeleton.joint_names
    assert [m.name for m in scene.meshes] == ["female-average", "t-shirt", "hi-vis-vest"]
    assert scene.meshes[2].group_names[1] == "hi-vis-vest/strap"
    usd = read_character_usd(tmp_path / "c.usdc")
    assert usd.joint_names == body.skeleton.joint_names
    assert sorted(m.name for m in usd.meshes) == ["female-average", "hi-vis-vest", "t-shirt"]


def test_fabric_colour_table_in_the_docs_is_the_presets():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "fabrics.md").read_text()
    table = dict(re.findall(r"^\| ([a-z-]+) \| `(#[0-9a-f]{6})` \|", text, flags=re.M))
    assert table == {name: f.color for name, f in FABRICS.items()}
