"""three.js r187 (its own GLTFLoader, in Node) loads Bolt's character GLB: the names as written
(three.js drops '.', ':', '/', '[' and ']' from the names it is given, so Bolt's must have none),
Bolt's names in userData, every garment skinned to the one skeleton, and rotating a bone moves
body and garments as Bolt's own linear blend skinning does (three.js skins 4 influences)."""

import json
import os
import shutil
import subprocess
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from bolt.io.names import export_name
from bolt.model import limit_influences
from bolt.model.appearance import garment_materials

ROOT = Path(__file__).resolve().parents[2]
LOADER = ROOT / "tools" / "threejs" / "load.mjs"
BONE, AXIS, DEGREES = "upperarm01.L", (0.0, 0.0, 1.0), -40.0


def in_threejs(path: Path) -> dict:
    node = shutil.which("node")
    if node is None or not (ROOT / "tools" / "threejs" / "node_modules" / "three").is_dir():
        message = "three.js not installed: run `make setup` (needs node and npm)"
        if os.environ.get("BOLT_REQUIRE_VALIDATORS"):
            pytest.fail(message)
        pytest.skip(message)
    run = subprocess.run([node, str(LOADER), str(path), export_name(BONE), *map(str, AXIS), str(DEGREES)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-4000:]
    return json.loads(run.stdout)


def test_threejs_loads_and_poses_the_character_as_bolt_does(tmp_path, female_body):
    from bolt.io import read_garment
    from bolt.io.glb import write_character_glb
    from bolt.rig import transfer_weights
    from bolt.rig.pose import JointRotation, Pose, skin_points, skinning_matrices

    body = female_body
    garments = [read_garment(files("bolt.data") / f"demo-{n}.bolt.json") for n in ("t-shirt", "hi-vis-vest")]
    rigs = [transfer_weights(g, body) for g in garments]
    write_character_glb(tmp_path / "c.glb", body, garments, rigs, max_influences=4)
    found = in_threejs(tmp_path / "c.glb")

    assert [b["name"] for b in found["bones"]] == [export_name(n) for n in body.skeleton.joint_names]
    assert [b["boltName"] or b["name"] for b in found["bones"]] == list(body.skeleton.joint_names)
    mats = skinning_matrices(body.skeleton, Pose("check", (JointRotation(BONE, AXIS, DEGREES),)))
    wanted = [(body.name, body.vertices, body.skin_joints, body.skin_weights, [body.name])] + [
        (g.name, g.vertices, r.joints, r.weights, [m.name for m in garment_materials(g)[0]])
        for g, r in zip(garments, rigs)]
    for name, rest, joints, weights, materials in wanted:
        ours = [m for m in found["meshes"] if export_name(name) in (m["name"], m["parent"])]
        # a garment of several materials is a group of one skinned mesh per material in three.js
        assert [m["material"] for m in ours] == [export_name(x) for x in materials], name
        assert all(m["bones"] == body.skeleton.joint_count and m["boltName"] == name for m in ours), name
        expected = skin_points(rest, *limit_influences(joints, weights, 4), mats)
        for m in ours:
            assert np.abs(np.array(m["rest"]) - rest).max() < 1e-6, name
            theirs = np.array(m["posed"])
            assert np.abs(theirs - rest).max() > 0.02, name                  # the pose moved it
            assert np.abs(theirs - expected).max() < 1e-4, name
