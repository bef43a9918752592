"""Posing by linear blend skinning, and the posed check that catches a rig tearing layers apart."""

import numpy as np
import pytest
from tests.rig.arm_sleeves import PINCH, arm_sleeve

from bolt.model import Skeleton
from bolt.rig import (
    ARMS_DOWN,
    WALK,
    JointRotation,
    Pose,
    RigConfig,
    pose_character,
    posed_report,
    transfer_weights,
)
from bolt.rig.pose import (
    axis_angle_matrix,
    posed_world_matrices,
    rebind,
    skin_points,
    skinning_matrices,
)


@pytest.fixture(scope="module")
def pinched(female_body):
    return rebind(female_body, PINCH)


@pytest.fixture(scope="module")
def layers(pinched):
    return [arm_sleeve(pinched, 0.01, start=0.3, end=0.9, name="inner"),
            arm_sleeve(pinched, 0.02, start=0.3, end=0.9, name="outer", layer=1)]


def test_bind_pose_skins_to_the_bind_mesh(female_body):
    v, _ = pose_character(female_body, [], [], None)
    assert np.abs(v - female_body.vertices).max() < 1e-6


def test_root_rotation_turns_the_whole_body_rigidly(female_body):
    root = female_body.skeleton.joint_names[0]
    pose = Pose("turn", (JointRotation(root, (0, 1, 0), 30.0),))
    v, _ = pose_character(female_body, [], [], pose)
    centre = female_body.skeleton.joint_positions[0]
    expected = (female_body.vertices - centre) @ axis_angle_matrix((0, 1, 0), 30.0).T + centre
    assert np.abs(v - expected).max() < 1e-5


def test_arms_down_lowers_each_upper_arm_by_40_degrees(female_body):
    sk = female_body.skeleton
    world = posed_world_matrices(sk, ARMS_DOWN)
    for side in "LR":
        s, e = sk.index(f"upperarm01.{side}"), sk.index(f"lowerarm01.{side}")
        before = sk.joint_positions[e] - sk.joint_positions[s]
        after = world[e, :3, 3] - world[s, :3, 3]
        # the elbow turns about the forward axis through the shoulder joint, 40° toward the body
        turn = axis_angle_matrix((0, 0, 1), -40.0 if side == "L" else 40.0)
        assert np.abs(after - turn @ before).max() < 1e-9
        assert after[1] < before[1]                    # lower
        assert abs(after[0]) < abs(before[0])          # closer to the body
        assert np.linalg.norm(after) == pytest.approx(np.linalg.norm(before))


def test_walk_moves_left_knee_forward_and_right_knee_back(female_body):
    sk = female_body.skeleton
    world = posed_world_matrices(sk, WALK)
    knee_l, knee_r = sk.index("lowerleg01.L"), sk.index("lowerleg01.R")
    assert world[knee_l, 2, 3] > sk.joint_positions[knee_l, 2] + 0.05
    assert world[knee_r, 2, 3] < sk.joint_positions[knee_r, 2] - 0.03
    foot_r = sk.index("foot.R")
    assert world[foot_r, 1, 3] > sk.joint_positions[foot_r, 1]  # the bent back leg lifts its foot


def test_skinning_is_a_blend_of_the_joint_transforms():
    # two joints, a point weighted half/half: it lands at the mean of the two transformed copies
    sk = Skeleton(("a", "b"), np.array([-1, 0]), np.stack([np.eye(4), np.eye(4)]))
    m = skinning_matrices(sk, Pose("p", (JointRotation("b", (0, 0, 1), 90.0),)))
    p = np.array([[1.0, 0.0, 0.0]])
    out = skin_points(p, np.array([[0, 1]]), np.array([[0.5, 0.5]]), m)
    assert np.allclose(out, [[0.5, 0.5, 0.0]], atol=1e-6)


def test_rebound_body_is_the_posed_mesh_with_the_posed_joints(female_body, pinched):
    v, _ = pose_character(female_body, [], [], PINCH)
    assert np.abs(pinched.vertices - v).max() < 1e-9
    assert np.allclose(pinched.skeleton.bind_matrices, posed_world_matrices(female_body.skeleton, PINCH))
    back, _ = pose_character(pinched, [], [], None)
    assert np.abs(back - pinched.vertices).max() < 1e-6


def test_posed_check_shows_the_closest_point_rig_tearing_the_layers_apart(pinched, layers):
    rigs = {m: [transfer_weights(g, pinched, RigConfig(method=m)) for g in layers] for m in ("normal", "closest")}
    reports = {m: posed_report(pinched, layers, r) for m, r in rigs.items()}
    for m, rep in reports.items():
        assert set(rep) == {"bind", "arms-down-40", "walk"}
        assert rep["bind"]["layer_intersections"] == {"inner/outer": 0}
        print(m, {p: e["layer_intersections"]["inner/outer"] for p, e in rep.items()})
    for pose in ("arms-down-40", "walk"):
        assert reports["normal"][pose]["layer_intersections"]["inner/outer"] == 0
        assert reports["closest"][pose]["layer_intersections"]["inner/outer"] > 20   # measured 93 and 126
        for g in ("inner", "outer"):
            assert reports["normal"][pose]["garments"][g]["self_intersections"] == 0
    entry = reports["normal"]["walk"]["garments"]["inner"]["body_penetration"]
    assert set(entry) == {"count", "percent", "max_depth_m"}


def test_a_pose_on_joints_the_skeleton_lacks_is_reported_as_skipped(pinched, layers):
    rig = [transfer_weights(layers[0], pinched)]
    rep = posed_report(pinched, layers[:1], rig, (Pose("x", (JointRotation("no-such-joint", (1, 0, 0), 10.0),)),))
    assert "no joint named 'no-such-joint'" in rep["x"]["skipped"]
    assert rep["bind"]["garments"]["inner"]["self_intersections"] == 0
