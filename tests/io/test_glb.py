"""GLB: the Khronos validator passes, reading back gives the same rig and weights."""

import numpy as np
import pytest
from tests.validators import assert_gltf_clean

from bolt.io import read_body_glb, read_glb, write_body_glb
from bolt.model import FileFormatError


def dense_weights(body):
    out = np.zeros((body.vertex_count, body.skeleton.joint_count))
    np.add.at(out, (np.arange(body.vertex_count)[:, None], body.skin_joints), body.skin_weights)
    return out


@pytest.mark.parametrize("influences", [4, 8])
def test_body_glb_passes_the_khronos_validator(tmp_path, obese_body, influences):
    path = tmp_path / f"body{influences}.glb"
    write_body_glb(path, obese_body, max_influences=influences)
    report = assert_gltf_clean(path)
    assert report["info"]["hasSkins"] and report["info"]["maxInfluences"] == influences
    assert report["info"]["totalVertexCount"] == obese_body.vertex_count


def test_glb_reads_back_the_same_rig_and_weights(tmp_path, obese_body):
    path = tmp_path / "body.glb"
    write_body_glb(path, obese_body, max_influences=8)
    back = read_body_glb(path)
    assert np.abs(back.vertices - obese_body.vertices).max() < 1e-6
    assert np.array_equal(back.faces, obese_body.faces)
    assert back.skeleton.joint_names == obese_body.skeleton.joint_names
    assert np.array_equal(back.skeleton.parents, obese_body.skeleton.parents)
    assert np.abs(back.skeleton.bind_matrices - obese_body.skeleton.bind_matrices).max() < 1e-5
    # dense weight matrices agree to float32 precision
    assert np.abs(dense_weights(back) - dense_weights(obese_body)).max() < 1e-6


def test_four_influence_glb_keeps_the_largest_weights_renormalized(tmp_path, obese_body):
    path = tmp_path / "b4.glb"
    write_body_glb(path, obese_body, max_influences=4)
    m = read_glb(path).meshes[0]
    assert m.weights.shape[1] == 4
    assert np.allclose(m.weights.sum(1), 1, atol=1e-6)
    order = np.argsort(-obese_body.skin_weights, axis=1)[:, 0]
    top = obese_body.skin_joints[np.arange(obese_body.vertex_count), order]
    assert np.mean(m.joints[:, 0] == top) > 0.99


@pytest.mark.parametrize("cut", [5, 100, -10])
def test_truncated_glb_is_rejected(tmp_path, obese_body, cut):
    path = tmp_path / "b.glb"
    write_body_glb(path, obese_body)
    data = path.read_bytes()
    (tmp_path / "cut.glb").write_bytes(data[:cut])
    with pytest.raises(FileFormatError, match="truncated") as err:
        read_body_glb(tmp_path / "cut.glb")
    assert "cut.glb" in str(err.value)


def test_non_glb_is_rejected(tmp_path):
    (tmp_path / "x.glb").write_bytes(b"PK\x03\x04" + b"\0" * 40)
    with pytest.raises(FileFormatError, match="bad magic"):
        read_body_glb(tmp_path / "x.glb")


# -- rigged characters: body + garments on one skeleton -----------------------------------------


@pytest.fixture(scope="module")
def outfit(female_body):
    from tests.conftest import tube_garment
    from tests.rig.arm_sleeves import arm_sleeve

    from bolt.rig import transfer_weights

    garments = [tube_garment(radius=0.19, height=0.3, nu=17, nv=9, y0=1.0, name="top"),
                arm_sleeve(female_body, 0.02, start=0.3, end=0.9, name="sleeve", layer=1)]
    return garments, [transfer_weights(g, female_body) for g in garments]


@pytest.mark.parametrize("influences,panels", [(4, False), (8, True)])
def test_character_glb_passes_the_khronos_validator(tmp_path, female_body, outfit, influences, panels):
    from bolt.io.glb import write_character_glb

    garments, rigs = outfit
    path = tmp_path / "character.glb"
    write_character_glb(path, female_body, garments, rigs, max_influences=influences, panel_colors=panels)
    report = assert_gltf_clean(path)
    info = report["info"]
    assert info["hasSkins"] and info["maxInfluences"] == influences
    # the validator counts a garment's shared vertices once per primitive (one primitive per panel)
    per_primitive = [len(g.panels) if panels else 1 for g in garments]
    assert info["totalVertexCount"] == female_body.vertex_count + sum(
        g.vertex_count * k for g, k in zip(garments, per_primitive))
    assert info["materialCount"] == 1 + (sum(len(g.panels) for g in garments) if panels else len(garments))


def test_character_glb_reads_back_weights_pattern_and_materials(tmp_path, female_body, outfit):
    from bolt.io.glb import write_character_glb

    garments, rigs = outfit
    path = tmp_path / "character.glb"
    write_character_glb(path, female_body, garments, rigs, panel_colors=True)
    scene = read_glb(path)
    assert scene.skeleton.joint_names == female_body.skeleton.joint_names
    assert [m.name for m in scene.meshes] == [female_body.name, "top", "sleeve"]
    J = female_body.skeleton.joint_count
    for g, rig, m in zip(garments, rigs, scene.meshes[1:]):
        assert np.abs(m.vertices - g.vertices).max() < 1e-6
        assert sorted(map(tuple, m.faces)) == sorted(map(tuple, g.triangles))
        assert np.abs(dense_weights_of(m.joints, m.weights, J) - rig.dense(J)).max() < 1e-6
        assert np.abs(m.uv - g.pattern).max() < 1e-6                      # TEXCOORD_0 = pattern [m]
        if len(g.panels) == 1:  # one primitive reads back as a mesh without face groups
            assert m.face_groups is None
            continue
        assert m.group_names == tuple(f"{g.name}/{p.name}" for p in g.panels)
        # each primitive holds exactly the triangles of its panel
        for k in range(len(g.panels)):
            ours = {tuple(sorted(t)) for t in g.triangles[g.triangle_panel == k]}
            theirs = {tuple(sorted(t)) for t in m.faces[m.face_groups == k]}
            assert ours == theirs
        assert len(set(m.group_colors)) == len(g.panels)                   # distinguishable panel colours
    body = scene.meshes[0]
    assert body.face_groups is None and body.group_names == (female_body.name,)   # its one material


def dense_weights_of(joints, weights, joint_count):
    out = np.zeros((len(joints), joint_count))
    np.add.at(out, (np.arange(len(joints))[:, None], joints), weights)
    return out


def test_character_glb_rejects_mismatched_or_invalid_rigs(tmp_path, female_body, outfit):
    from bolt.io.glb import write_character_glb
    from bolt.model import SkinWeightError

    garments, rigs = outfit
    with pytest.raises(FileFormatError, match="1 rigs for 2 garments"):
        write_character_glb(tmp_path / "a.glb", female_body, garments, rigs[:1])
    bad = (rigs[0].joints, rigs[0].weights * 2)
    with pytest.raises(SkinWeightError, match="sum to"):
        write_character_glb(tmp_path / "b.glb", female_body, garments, [bad, rigs[1]])
    wrong_size = (rigs[1].joints, rigs[1].weights)
    with pytest.raises(SkinWeightError, match=r"must both be \(306, K\)"):
        write_character_glb(tmp_path / "c.glb", female_body, garments[:1], [wrong_size])
    assert not list(tmp_path.iterdir())  # nothing written


def test_face_groups_must_cover_their_names(female_body):
    from bolt.io.glb import SkinnedMesh

    m = SkinnedMesh("m", female_body.vertices, female_body.faces, female_body.skin_joints, female_body.skin_weights,
                    face_groups=np.zeros(len(female_body.faces), int), group_names=("a", "b"),
                    group_colors=((1, 0, 0, 1), (0, 1, 0, 1)))
    with pytest.raises(FileFormatError, match="every index"):
        m.groups()
    m.group_colors = ((1, 0, 0, 1),)
    with pytest.raises(FileFormatError, match="one name and colour per group"):
        m.groups()
