"""Preset bodies: BMI bands, Bolt's frame conventions, rig validity."""

import numpy as np
import pytest

from bolt.bodies import PRESETS, make_body, make_preset
from bolt.model import BoltInputError, TopologyMismatchError, check_same_topology, skin_weight_problems


@pytest.fixture(scope="module")
def presets():
    return {name: make_preset(name) for name in PRESETS}


def test_every_preset_falls_in_its_bmi_band(presets):
    for name, body in presets.items():
        lo, hi = PRESETS[name].bmi_band
        assert lo <= body.measurements["bmi"] < hi, (name, body.measurements["bmi"])


def test_obesity_classes_follow_the_who_bands(presets):
    for prefix in ("", "female-"):
        assert 30 <= presets[f"{prefix}obese-1"].measurements["bmi"] < 35
        assert 35 <= presets[f"{prefix}obese-2"].measurements["bmi"] < 40
        assert presets[f"{prefix}obese-3"].measurements["bmi"] >= 40


def test_ages_and_heights_are_plausible(presets):
    h = {n: b.measurements["height"] for n, b in presets.items()}
    assert 1.05 < h["child"] < 1.25  # a 6-year-old
    assert 1.50 < h["teen"] < 1.70
    assert 1.55 < h["female-average"] < 1.72 and 1.70 < h["male-average"] < 1.85
    assert h["tall"] > 1.9 and h["short"] < 1.5
    assert presets["pregnant"].measurements["waist"] > presets["female-average"].measurements["waist"]


def test_bodies_follow_bolts_frame(presets):
    for name, b in presets.items():
        v = b.vertices
        assert abs(v[:, 1].min()) < 1e-9, name  # feet on y = 0
        pelvis = b.landmarks["pelvis"]
        assert abs(pelvis[0]) < 1e-9 and abs(pelvis[2]) < 1e-9, name
        # facing +Z: the face is in front of the head joint; the character's left is +X
        head = v[v[:, 1] > b.landmarks["head"][1] + 0.05]
        assert head[:, 2].max() - b.landmarks["head"][2] > 0.06, name
        assert b.landmarks["wrist.L"][0] > 0.2 * b.measurements["height"] > 0 > b.landmarks["wrist.R"][0], name


def test_bodies_share_topology_and_are_closed(presets):
    ref = presets["female-average"]
    for b in presets.values():
        check_same_topology(ref, b)
        assert b.is_closed


def test_rig_is_complete_and_weights_are_valid(presets):
    b = presets["obese-2"]
    assert b.skeleton.joint_count == 104
    assert b.skin_weights.shape == (b.vertex_count, 8)
    assert not skin_weight_problems(b.skin_joints, b.skin_weights, joint_count=104)
    # the bind matrices are rigid: rotation part orthonormal
    r = b.skeleton.bind_matrices[:, :3, :3]
    assert np.allclose(r @ r.transpose(0, 2, 1), np.eye(3), atol=1e-6)


def test_measurements_are_ordered_sensibly(presets):
    avg, ob = presets["male-average"].measurements, presets["obese-3"].measurements
    for key in ("bust", "waist", "hips"):
        assert ob[key] > avg[key] + 0.2
    for b in presets.values():
        m = b.measurements
        assert 0.3 < m["inseam"] / m["height"] < 0.55
        assert 0.15 < m["shoulder_width"] < 0.5
        assert m["waist"] < m["bust"] + 0.25


def test_bad_phenotype_is_rejected():
    with pytest.raises(BoltInputError, match="unknown phenotype parameter 'wieght'"):
        make_body({"wieght": 0.5})
    with pytest.raises(BoltInputError, match="outside \\[0, 1\\]"):
        make_body({"weight": 1.5})
    with pytest.raises(BoltInputError, match="unknown local change"):
        make_body(local_changes={"stomach-huge": 1.0})


def test_unknown_preset_lists_the_names():
    with pytest.raises(BoltInputError, match="female-average"):
        make_preset("female-avg")


def test_different_topology_is_rejected(presets):
    from bolt.model import Body

    b = presets["child"]
    cut = Body(vertices=b.vertices, faces=b.faces[:-2], name="cut")
    with pytest.raises(TopologyMismatchError, match="different topology"):
        check_same_topology(b, cut)


def test_anny_model_is_built_once_per_process():
    from bolt.bodies import anny_model

    assert anny_model() is anny_model()


def test_limbs_that_cross_in_the_rest_pose_are_spread_apart_until_they_do_not(presets):
    """Heavy bodies' thighs (and arms and torso) interpenetrate in Anny's rest pose: cloth between
    them would be inside the body whatever the drape did.  Such bodies are built with the legs
    (arms) spread just enough; the others keep the rest pose exactly."""
    import torch

    from bolt.bodies.anny_adapter import _ANNY_TO_BOLT, _limb_of_triangle, _limbs_crossing, anny_model
    from bolt.bodies.presets import preset

    model = anny_model()
    b = presets["obese-3"]
    limb = _limb_of_triangle(b.faces, b.skin_joints, b.skin_weights, model.bone_labels)
    p = preset("obese-3")
    with torch.no_grad():
        rest = model(phenotype_kwargs=b.provenance["phenotype"], local_changes_kwargs=dict(p.local_changes) or None)
    rest_vertices = rest["vertices"][0].double().numpy() @ _ANNY_TO_BOLT.T
    assert _limbs_crossing(rest_vertices, b.faces, limb)["legs"] > 20  # the thighs cross in the rest pose
    assert b.provenance["spread_deg"]["legs"] > 0
    assert _limbs_crossing(b.vertices, b.faces, limb) == {"legs": 0, "arms": 0} == b.provenance["limbs_crossing"]
    # the thighs now stand apart below the crotch, on either side of x = 0
    thigh = (limb == 1) | (limb == 2)
    thigh_v = np.unique(b.faces[thigh])
    assert (np.sign(b.vertices[thigh_v, 0]) == np.where(np.isin(thigh_v, np.unique(b.faces[limb == 1])), 1, -1)).all()
    for name in ("female-average", "male-average", "child"):
        assert presets[name].provenance["spread_deg"] == {"legs": 0.0, "arms": 0.0}, name
    assert presets["female-obese-3"].provenance["limbs_crossing"] == {"legs": 0, "arms": 0}


def test_a_target_whose_legs_cross_is_warned_about_before_the_fit(presets, tmp_path):
    """A body from a file is not re-posed: a fit onto one whose thighs cross says so in its
    report's validate stage, naming the count and the fix."""
    import dataclasses

    import torch

    from bolt.bodies.anny_adapter import _ANNY_TO_BOLT, anny_model, limbs_crossing
    from bolt.bodies.presets import preset
    from bolt.pipeline.demo import DEMO_OUTFIT
    from bolt.pipeline.fit import FitConfig, _Report, _State
    from bolt.pipeline.outfit import load_outfit_items

    spread = presets["obese-3"]
    with torch.no_grad():
        rest = anny_model()(phenotype_kwargs=spread.provenance["phenotype"],
                            local_changes_kwargs=dict(preset("obese-3").local_changes) or None)
    v = rest["vertices"][0].double().numpy() @ _ANNY_TO_BOLT.T
    crossed = dataclasses.replace(spread, vertices=v - [0.0, v[:, 1].min(), 0.0])
    assert limbs_crossing(crossed)["legs"] > 20 and limbs_crossing(spread) == {"legs": 0, "arms": 0}
    for body, expect in ((crossed, 1), (spread, 0)):
        report = _Report(tmp_path, "c")
        _State(body, load_outfit_items(DEMO_OUTFIT), FitConfig()).run_validate(report, None)
        warned = [w for w in report.stage("validate")["warnings"] if "legs cross" in w]
        assert len(warned) == expect and all("triangle pairs" in w and "re-pose" in w for w in warned)
