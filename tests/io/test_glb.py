"""GLB: the Khronos validator passes, reading back gives the same rig and weights."""

import numpy as np
import pytest

from bolt.io import read_body_glb, read_glb, write_body_glb
from bolt.model import FileFormatError
from tests.validators import assert_gltf_clean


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
