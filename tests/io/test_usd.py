"""USD (UsdSkel) export: usd-core's validators pass, the rig reads back, UsdSkel skins like Bolt does."""

import numpy as np
import pytest

from bolt.io.usd import (
    joint_paths,
    read_character_usd,
    usd_compliance_problems,
    write_character_usd,
)
from bolt.model import FileFormatError


@pytest.fixture(scope="module")
def character(female_body):
    from tests.conftest import tube_garment
    from tests.rig.arm_sleeves import arm_sleeve

    from bolt.rig import transfer_weights

    garments = [tube_garment(radius=0.19, height=0.3, nu=17, nv=9, y0=1.0, name="top"),
                arm_sleeve(female_body, 0.02, start=0.3, end=0.9, name="sleeve", layer=1)]
    return female_body, garments, [transfer_weights(g, female_body) for g in garments]


def _frames(body):
    from bolt.rig import ARMS_DOWN, WALK
    from bolt.rig.pose import posed_local_matrices

    return [body.skeleton.local_matrices, posed_local_matrices(body.skeleton, ARMS_DOWN),
            posed_local_matrices(body.skeleton, WALK)]


@pytest.mark.parametrize("suffix,panels,influences", [(".usda", False, 4), (".usdc", True, 8)])
def test_character_usd_passes_the_usd_validators(tmp_path, character, suffix, panels, influences):
    body, garments, rigs = character
    path = tmp_path / f"character{suffix}"
    write_character_usd(path, body, garments, rigs, panel_colors=panels, max_influences=influences,
                        frames=_frames(body))
    assert usd_compliance_problems(path) == []
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left


def test_validators_do_report_a_broken_stage(tmp_path, character):
    from pxr import Usd

    body, garments, rigs = character
    path = tmp_path / "c.usda"
    write_character_usd(path, body, garments, rigs)
    stage = Usd.Stage.Open(str(path))
    stage.ClearMetadata("upAxis")
    stage.GetRootLayer().ClearDefaultPrim()
    stage.GetRootLayer().Save()
    problems = usd_compliance_problems(path)
    assert any("DefaultPrim" in p for p in problems) and any("UpAxis" in p for p in problems)


def test_character_usd_reads_back_the_rig_weights_and_pattern(tmp_path, character):
    body, garments, rigs = character
    path = tmp_path / "c.usdc"
    write_character_usd(path, body, garments, rigs, max_influences=8)
    back = read_character_usd(path)
    assert back.joint_names == body.skeleton.joint_names
    assert np.abs(back.bind_matrices - body.skeleton.bind_matrices).max() < 1e-12
    meshes = {m.name: m for m in back.meshes}
    assert set(meshes) == {"female-average", "top", "sleeve"}                  # Bolt's names back
    J = body.skeleton.joint_count
    for g, rig in zip(garments, rigs):
        m = meshes[g.name]
        assert np.abs(m.vertices - g.vertices).max() < 1e-6
        assert np.array_equal(m.faces, g.triangles)
        assert np.abs(_dense(m.joints, m.weights, J) - rig.dense(J)).max() < 1e-6
        assert np.abs(m.uv - g.pattern).max() < 1e-6
    assert np.abs(_dense(meshes["female-average"].joints, meshes["female-average"].weights, J)
                  - _dense(body.skin_joints, body.skin_weights, J)).max() < 1e-6


def _dense(joints, weights, joint_count):
    out = np.zeros((len(joints), joint_count))
    np.add.at(out, (np.arange(len(joints))[:, None], joints), weights)
    return out


def test_usdskel_skins_the_posed_frames_as_bolt_does(tmp_path, character):
    from pxr import Usd, UsdSkel

    from bolt.rig import ARMS_DOWN, WALK, pose_character

    body, garments, rigs = character
    path = tmp_path / "c.usda"
    write_character_usd(path, body, garments, rigs, frames=_frames(body))
    stage = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/Character"))
    cache.Populate(root, Usd.PrimDefaultPredicate)
    binding = cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)[0]
    skel_query = cache.GetSkelQuery(binding.GetSkeleton())
    targets = {q.GetPrim().GetName(): q for q in binding.GetSkinningTargets()}
    for time, pose in ((1, ARMS_DOWN), (2, WALK)):
        xforms = skel_query.ComputeSkinningTransforms(time)
        _, ours = pose_character(body, garments, rigs, pose)
        for g, expected in zip(garments, ours):
            points = stage.GetPrimAtPath(f"/Character/Garments/{g.name}").GetAttribute("points").Get()
            query = targets[g.name]
            assert query.ComputeSkinnedPoints(xforms, points, time)
            assert np.abs(np.array(points) - expected).max() < 1e-5


def test_joint_paths_are_valid_usd_paths(female_body):
    from pxr import Sdf

    from bolt.io.glb import export_names

    paths = joint_paths(female_body.skeleton, export_names(female_body.skeleton, [])[0])
    assert len(set(paths)) == len(paths)
    assert all(Sdf.Path(p) != Sdf.Path.emptyPath and Sdf.Path(p).IsPrimPath() for p in paths)
    assert paths[female_body.skeleton.index("upperarm01.L")].endswith("/shoulder01_L/upperarm01_L")


def test_unknown_usd_suffix_is_rejected(tmp_path, character):
    body, garments, rigs = character
    with pytest.raises(FileFormatError, match="unknown USD file type"):
        write_character_usd(tmp_path / "c.fbx", body, garments, rigs)
