"""Blender (the ``bpy`` module, a real client) imports Bolt's GLB and USD characters: one
armature, every garment skinned to it, names and material colours as written, and posing a bone
moves body and garments as Bolt's own linear blend skinning does; Blender's FBX of the imported
GLB, imported afresh, keeps the same names.

``bpy`` 5.0.1 pins numpy < 2, so it lives in its own environment (``make setup`` makes
``.venv-blender``) and runs ``tests/clients/blender_check.py`` in a subprocess.
"""

import json
import os
import subprocess
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from bolt.io.names import export_name
from bolt.model.appearance import garment_materials, srgb_to_linear

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "tests" / "clients" / "blender_check.py"
#: the pose checked: the left upper arm lowered by 40 degrees (as ARMS_DOWN does)
BONE, AXIS, DEGREES = "upperarm01.L", (0.0, 0.0, 1.0), -40.0


def blender_python() -> Path:
    python = Path(os.environ.get("BOLT_BLENDER_PYTHON", ROOT / ".venv-blender" / "bin" / "python"))
    if not python.exists():
        message = f"Blender's bpy is not installed ({python} is missing): run `make setup`"
        if os.environ.get("BOLT_REQUIRE_VALIDATORS"):
            pytest.fail(message)
        pytest.skip(message)
    return python


@pytest.fixture(scope="module")
def dressed(female_body):
    from bolt.io import read_garment
    from bolt.rig import transfer_weights
    from bolt.rig.pose import JointRotation, Pose, pose_character

    garments = [read_garment(files("bolt.data") / f"demo-{n}.bolt.json") for n in ("t-shirt", "hi-vis-vest")]
    rigs = [transfer_weights(g, female_body) for g in garments]
    pose = Pose("check", (JointRotation(BONE, AXIS, DEGREES),))
    posed_body, posed = pose_character(female_body, garments, rigs, pose)
    return female_body, garments, rigs, posed_body, posed


def in_blender(path: Path, *, fbx: Path | None = None) -> dict:
    out = path.with_suffix(".blender.json")
    run = subprocess.run([str(blender_python()), str(SCRIPT), str(path), str(out), "--bone", export_name(BONE),
                          "--axis", *map(str, AXIS), "--degrees", str(DEGREES)] + (["--fbx", str(fbx)] if fbx else []),
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-4000:]
    return json.loads(out.read_text())


@pytest.mark.parametrize("suffix", [".glb", ".usdc"])
def test_blender_imports_and_poses_the_character_as_bolt_does(tmp_path, dressed, suffix):
    from bolt.io.glb import write_character_glb
    from bolt.io.usd import write_character_usd

    body, garments, rigs, posed_body, posed = dressed
    path = tmp_path / f"character{suffix}"
    # 8 influences: all of the body's, so Blender and Bolt skin with the same weights
    (write_character_glb if suffix == ".glb" else write_character_usd)(path, body, garments, rigs, max_influences=8)
    found = in_blender(path, fbx=tmp_path / "character.fbx" if suffix == ".glb" else None)

    assert len(found["armatures"]) == 1
    armature = found["armatures"][0]
    assert sorted(armature["bones"]) == sorted(export_name(n) for n in body.skeleton.joint_names)
    assert found.get("posed_bone") == export_name(BONE)
    meshes = {m["name"]: m for m in found["meshes"]}
    for name, rest, faces_posed, materials in [(body.name, body.vertices, posed_body, None)] + [
            (g.name, g.vertices, p, garment_materials(g)[0]) for g, p in zip(garments, posed)]:
        m = meshes[export_name(name)]                                  # the name as written
        assert m["armature"] == [armature["name"]] and m["vertex_groups"] > 0, name
        theirs_rest, theirs = np.array(m["rest"]), np.array(m["posed"])
        assert len(theirs_rest) == len(rest), name
        assert cKDTree(rest).query(theirs_rest)[0].max() < 1e-5, name
        # posing a bone moves the mesh as Bolt's LBS does, to 0.1 mm
        assert np.abs(theirs - theirs_rest).max() > 0.02, name         # the pose moved it
        assert cKDTree(faces_posed).query(theirs)[0].max() < 1e-4, name
        assert cKDTree(theirs).query(faces_posed)[0].max() < 1e-4, name
        if materials is not None:
            assert [s["name"] for s in m["materials"]] == [export_name(x.name) for x in materials], name
            for slot, x in zip(m["materials"], materials):
                assert np.abs(np.array(slot["color"]) - srgb_to_linear(x.color)).max() < 1e-5, (name, slot)
    if suffix == ".glb":
        # Blender's FBX export of the import, imported afresh, keeps every name as written
        fbx = found["fbx"]
        assert [sorted(a["bones"]) for a in fbx["armatures"]] == [sorted(armature["bones"])]
        written = {m["name"]: [s["name"] for s in m["materials"]] for m in found["meshes"] if m["armature"]}
        assert {m["name"]: m["materials"] for m in fbx["meshes"] if m["name"] in written} == written
