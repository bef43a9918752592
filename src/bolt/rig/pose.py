"""Posing the skeleton and skinning body and garments by linear blend skinning (the posed check).

A pose is a list of joint rotations about axes given in the *bind-pose world frame* (metres,
+Y up, +Z forward, character's left = +X) through the joint's origin. Children follow their
parents, so a rotation of ``upperarm01.L`` moves the whole arm, and a rotation further down the
chain turns about its own (already moved) axis.

Skinning: x' = Σ_k w_k M_{j_k} x with M_j = W_j' B_j⁻¹ (posed world matrix times inverse bind).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from ..model import Body, Garment, Skeleton, SkeletonError, SkinWeightError
from . import kernels


@dataclass(frozen=True)
class JointRotation:
    """Rotate ``joint`` by ``degrees`` about ``axis`` (bind-pose world frame, right-hand rule)."""

    joint: str
    axis: tuple[float, float, float]
    degrees: float


@dataclass(frozen=True)
class Pose:
    """A named pose: rotations of named joints (Anny's joint names for the built-in poses)."""

    name: str
    rotations: tuple[JointRotation, ...]


_Z, _X = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)

#: Both upper arms lowered 40° toward the body (about the forward axis).
ARMS_DOWN = Pose("arms-down-40", (
    JointRotation("upperarm01.L", _Z, -40.0), JointRotation("upperarm01.R", _Z, 40.0),
))

#: A walking frame: left leg forward, right leg back with a bent knee, arms lowered and swung
#: opposite to the legs, elbows bent a little.
WALK = Pose("walk", (
    JointRotation("upperleg01.L", _X, -25.0), JointRotation("lowerleg01.L", _X, 10.0),
    JointRotation("upperleg01.R", _X, 15.0), JointRotation("lowerleg01.R", _X, 30.0),
    JointRotation("upperarm01.L", _Z, -40.0), JointRotation("upperarm01.L", _X, 20.0),
    JointRotation("upperarm01.R", _Z, 40.0), JointRotation("upperarm01.R", _X, -20.0),
    JointRotation("lowerarm01.L", _X, -15.0), JointRotation("lowerarm01.R", _X, -15.0),
))

POSES = {p.name: p for p in (ARMS_DOWN, WALK)}


def axis_angle_matrix(axis, degrees: float) -> np.ndarray:
    """Rotation matrix [3, 3] of ``degrees`` about the unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, np.float64)
    a = a / np.linalg.norm(a)
    t = np.radians(degrees)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)


def posed_world_matrices(skeleton: Skeleton, pose: Pose) -> np.ndarray:
    """World matrix of every joint in ``pose``, shape [J, 4, 4].

    Raises:
        SkeletonError: a rotation names a joint the skeleton does not have.
    """
    bind = skeleton.bind_matrices
    local = skeleton.local_matrices.copy()
    for rot in pose.rotations:
        j = skeleton.index(rot.joint)
        b = bind[j, :3, :3]
        delta = np.eye(4)
        delta[:3, :3] = np.linalg.solve(b, axis_angle_matrix(rot.axis, rot.degrees) @ b)
        local[j] = local[j] @ delta
    world = np.empty_like(local)
    for j, p in enumerate(skeleton.parents):
        world[j] = local[j] if p < 0 else world[p] @ local[j]
    return world


def posed_local_matrices(skeleton: Skeleton, pose: Pose) -> np.ndarray:
    """Joint transforms relative to the parent joint in ``pose``, shape [J, 4, 4] (for animation files)."""
    world = posed_world_matrices(skeleton, pose)
    local = world.copy()
    has_parent = skeleton.parents >= 0
    local[has_parent] = np.linalg.inv(world[skeleton.parents[has_parent]]) @ world[has_parent]
    return local


def skinning_matrices(skeleton: Skeleton, pose: Pose | None) -> np.ndarray:
    """M_j = W_j' B_j⁻¹ for every joint [J, 4, 4]; identities for ``pose`` None (the bind pose)."""
    if pose is None:
        return np.repeat(np.eye(4)[None], skeleton.joint_count, axis=0)
    return posed_world_matrices(skeleton, pose) @ skeleton.inverse_bind_matrices


def skin_points(points: np.ndarray, joints: np.ndarray, weights: np.ndarray, matrices: np.ndarray, *,
                device=None) -> np.ndarray:
    """Linear blend skinning of ``points`` [N, 3] by influences [N, k] and matrices [J, 4, 4] → [N, 3]."""
    device = wp.get_device(device)
    out = wp.empty(len(points), dtype=wp.vec3, device=device)
    wp.launch(kernels.skin_points_kernel, dim=len(points),
              inputs=[wp.array(np.asarray(points, np.float32), dtype=wp.vec3, device=device),
                      wp.array(np.asarray(joints, np.int32), dtype=wp.int32, device=device),
                      wp.array(np.asarray(weights, np.float32), dtype=float, device=device),
                      wp.array(np.asarray(matrices, np.float32), dtype=wp.mat44, device=device)],
              outputs=[out], device=device)
    return out.numpy().astype(np.float64)


def _influences(rig) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(rig, "joints"):
        return rig.joints, rig.weights
    joints, weights = rig
    return joints, weights


def pose_character(body: Body, garments: list[Garment], rigs: list, pose: Pose | None, *,
                   device=None) -> tuple[np.ndarray, list[np.ndarray]]:
    """Body and garment vertices [m] skinned into ``pose`` (None = bind pose).

    ``rigs[i]`` is a :class:`~bolt.rig.RigResult` or a (joints, weights) pair for ``garments[i]``.
    """
    if not body.is_rigged:
        raise SkinWeightError("the body has no rig to pose", file=body.file, element=f"body {body.name!r}",
                              fix="use a rigged body")
    mats = skinning_matrices(body.skeleton, pose)
    body_v = skin_points(body.vertices, body.skin_joints, body.skin_weights, mats, device=device)
    posed = []
    for g, rig in zip(garments, rigs):
        joints, weights = _influences(rig)
        posed.append(skin_points(g.vertices, joints, weights, mats, device=device))
    return body_v, posed


def posed_report(body: Body, garments: list[Garment], rigs: list, poses=(ARMS_DOWN, WALK), *,
                 device=None) -> dict:
    """Penetration and intersections of the skinned outfit in the bind pose and every pose.

    For each pose: the body's self-intersecting triangle pairs; per garment, the body
    penetration (points inside the posed body, winding number > 0.5) and self-intersecting
    triangle pairs (seam neighbours excepted); per pair of
    garments, intersecting triangle pairs between them ("inner/outer"). A rig that tears layers
    apart shows up as intersections that the bind pose does not have. A pose naming joints the
    skeleton lacks is reported as skipped.
    """
    from ..metrics import body_penetration, mesh_intersections, self_intersections

    out = {}
    for pose in (None, *poses):
        name = "bind" if pose is None else pose.name
        try:
            body_v, posed = pose_character(body, garments, rigs, pose, device=device)
        except SkeletonError as err:
            out[name] = {"skipped": str(err)}
            continue
        # the body's own skinning may fold it into itself (an arm pressed into the torso): its
        # self-intersections put the garment numbers in context (Anny's bind mesh has some already)
        entry = {"body_self_intersections": len(self_intersections(body_v, body.faces, device=device)),
                 "garments": {}, "layer_intersections": {}}
        for g, v in zip(garments, posed):
            entry["garments"][g.name] = {
                "body_penetration": body_penetration(body_v, body.faces, v, device=device).summary(),
                "self_intersections": len(self_intersections(v, g.triangles, vertex_group=g.seam_group_of,
                                                                 device=device)),
            }
        order = sorted(range(len(garments)), key=lambda i: (garments[i].layer, i))
        for a_pos, a in enumerate(order):
            for b in order[a_pos + 1:]:
                key = f"{garments[a].name}/{garments[b].name}"
                entry["layer_intersections"][key] = len(mesh_intersections(
                    posed[a], garments[a].triangles, posed[b], garments[b].triangles, device=device))
        out[name] = entry
    return out


def rebind(body: Body, pose: Pose, *, name: str | None = None) -> Body:
    """The body skinned into ``pose`` and re-bound there: the posed mesh becomes the bind mesh,
    the posed joint matrices the bind matrices, with the same skin weights."""
    world = posed_world_matrices(body.skeleton, pose)
    vertices, _ = pose_character(body, [], [], pose)
    sk = body.skeleton
    skeleton = Skeleton(joint_names=sk.joint_names, parents=sk.parents, bind_matrices=world, file=sk.file)
    return body.with_vertices(vertices, skeleton=skeleton, name=name or f"{body.name}-{pose.name}",
                              landmarks={}, measurements={})
