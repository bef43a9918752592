"""Registration: Anny fitted to a body mesh of any topology (a scan, another body model, a
game avatar), so that Bolt can dress it (beyond the paper, whose bodies share one topology).

Two stages:

1. **Parametric fit.**  Anny's phenotype (gender, age, muscle, weight, height, proportions), the
   rotations of its 33 main bones and a global rotation and translation are fitted by gradient
   descent (Anny is differentiable in torch) to the given surface: the squared distance of
   Anny's vertices to their closest points on it (point to plane) and of the mesh's vertices to
   their closest Anny vertex, both with a robust (Huber) weight, the pose gently held to the
   rest pose.  Closest points are found again at every step.
2. **Offset field.**  A smooth per-vertex offset moves the fitted Anny onto the surface:
   a few rounds of "pull every vertex to its closest point, smoothed by a bi-Laplacian that
   relaxes from stiff to soft".  A vertex whose closest point is far, on a hole's rim (eyes,
   mouth of a scan) or on a surface facing the other way follows its neighbours instead.

The result, :class:`Registration`, holds the given mesh as a rigged :class:`Body` (the fitted
skeleton, skin weights carried from the registered Anny surface to the closest point on it,
landmarks and measurements) and the registered Anny body as its ``reference`` (same topology
as every preset, so a transfer can solve its field between two registered bodies).  Its
``report`` gives the fit: mean and p99 distance both ways, per region (body, hands, feet, head).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..model import Body, BoltInputError, Skeleton, limit_influences
from ..model.mesh import vertex_normals

#: Bones whose rotation the parametric fit solves for (the rest follow their parents).
POSED_BONES = (
    "spine05", "spine04", "spine03", "spine02", "spine01", "neck01", "neck02", "neck03", "head",
    *(f"{b}.{s}" for s in "LR" for b in (
        "upperleg01", "upperleg02", "lowerleg01", "lowerleg02", "foot",
        "clavicle", "shoulder01", "upperarm01", "upperarm02", "lowerarm01", "lowerarm02", "wrist",
    )),
)

#: Steps of the probe that tells which way the mesh faces, and how much better (smaller) the
#: data term of Anny turned round must be to call the mesh turned round [-].  Measured on a man,
#: a woman in a T-pose, a child and a short heavy woman (decimated Anny bodies): turned round /
#: facing +Z after 15 steps was 2.4-7.4 for the bodies facing +Z, 0.19-0.45 for the same bodies
#: turned to face -Z.
FACING_PROBE_STEPS = 15
FACING_MARGIN = 0.7

#: Two separate parts of a mesh, each at least 0.8 × its height, whose centres stand farther
#: apart than this [m] (about a torso's depth) are two people.
SEPARATE_PEOPLE_M = 0.25

#: Regions the report gives apart: an Anny vertex's region is that of its heaviest bone.
REGIONS = ("body", "hands", "feet", "head")


class RegistrationError(BoltInputError):
    """A body mesh Anny cannot be fitted to: not a person, more than one, or badly broken."""


@dataclass(frozen=True)
class RegistrationConfig:
    """Settings of :func:`register_body`.

    Attributes:
        steps: gradient steps of the parametric fit [-].
        pose_from: the step from which bone rotations are solved (before it: the global
            transform and the phenotype only) [-].
        learning_rate: Adam's step for the phenotype and the rotations [-, rad].
        huber: distance [m] beyond which a closest-point pair's pull stops growing.
        pose_weight: weight of the squared rotation of each posed bone [1/rad²], against
            distances measured in centimetres.
        offset_rounds: stiffness levels of the offset field, stiff to soft [-].
        trust: a closest point farther than this [m], or on a surface facing away by more than
            60°, does not pull its vertex.
        sample: vertices of Anny and of the given mesh used by each term of the parametric
            fit (a fixed random sample of each) [-].
        max_mean, max_p99: the registration is refused when the given surface's mean or 99th
            percentile distance to the registered body (outside the hands and head) exceeds
            these [m]: the mesh is then not a body Anny can take, or it is badly broken.
    """

    steps: int = 160
    pose_from: int = 5
    learning_rate: float = 0.03
    phenotype_rate: float = 0.1
    huber: float = 0.03
    pose_weight: float = 0.02
    offset_rounds: tuple[float, ...] = (300.0, 30.0, 3.0, 0.3, 0.03)
    trust: float = 0.04
    sample: int = 6000
    max_mean: float = 0.01
    max_p99: float = 0.05


@dataclass(frozen=True)
class Registration:
    """Anny fitted to a body mesh.

    Attributes:
        body: the given mesh as a rigged body: its own vertices and faces, the fitted skeleton,
            skin weights carried over from the registered Anny surface, landmarks,
            measurements; ``reference`` is :attr:`fitted`.
        fitted: the registered Anny body (Anny's topology) lying on the given surface.
        phenotype: the fitted Anny phenotype values.
        report: the fit: distances both ways (mean, p99, max [m]) per region, seconds, steps.
    """

    body: Body
    fitted: Body
    phenotype: dict[str, float]
    report: dict[str, Any] = field(default_factory=dict)


def is_anny_topology(body: Body) -> bool:
    """True when ``body`` has Anny's vertex count and faces (a preset, or a body Bolt wrote)."""
    from .anny_adapter import anny_faces

    faces = anny_faces()
    return body.vertex_count == int(faces.max()) + 1 and body.faces.shape == faces.shape and \
        bool(np.array_equal(body.faces, faces))


def register_body(given: Body, config: RegistrationConfig = RegistrationConfig(), *,
                  use_cache: bool = True) -> Registration:
    """Fit Anny to ``given`` (any topology, metres, +Y up, facing +Z, in any pose near an A- or
    T-pose) and carry its rig, landmarks and measurements over.

    A registration is kept on disk (:func:`registration_cache_dir`), keyed by the mesh, the
    settings and the code: the next command that reads the same mesh (every job of a batch whose
    outfit was authored on it) takes it from there in under a second (``report["cached"]``).

    Raises:
        RegistrationError: the mesh holds more than one person, or the fitted body stays farther
            from it than ``config.max_mean`` / ``config.max_p99`` (not a humanoid, or broken).
    """
    import time

    from .anny_adapter import anny_faces, anny_skin

    t0 = time.perf_counter()
    key = _cache_key(given, config) if use_cache else None
    hit = _cache_read(key) if key else None
    if hit is not None:
        joints, weights = anny_skin()
        report = {**hit["report"], "cached": True}
        fitted = _fitted_body(hit["vertices"], anny_faces(), hit["bind"], report["phenotype"], joints, weights,
                              given.name, report)
        body = _carry_over(given, fitted, report)
        report["seconds"] = {**report["seconds"], "total": round(time.perf_counter() - t0, 2)}
        return Registration(body=body, fitted=fitted, phenotype=dict(report["phenotype"]), report=report)
    _check_one_person(given)
    target_v = np.asarray(given.vertices, dtype=np.float64)
    target_f = np.asarray(given.faces, dtype=np.int64)
    fit = _parametric_fit(target_v, target_f, config, given)
    t1 = time.perf_counter()
    faces = anny_faces()
    registered, trusted = _offset_field(fit["vertices"], faces, target_v, target_f, _rim_faces(given), config)
    t2 = time.perf_counter()
    joints, weights = anny_skin()
    region = _regions(joints, weights)
    report = _fit_report(registered, faces, region, target_v, target_f)
    report.update(
        vertices=int(len(target_v)), faces=int(len(target_f)), steps=config.steps, cached=False,
        trusted_fraction=float(trusted.mean()),
        seconds={"parametric": round(t1 - t0, 2), "offset": round(t2 - t1, 2)},
        phenotype=fit["phenotype"], rotation_deg=fit["rotation_deg"],
    )
    mean, p99 = report["given_to_registered"]["body"]["mean"], report["given_to_registered"]["body"]["p99"]
    if mean > config.max_mean or p99 > config.max_p99:
        raise RegistrationError(
            f"Anny does not fit this mesh: its surface stays {mean * 1000:.1f} mm on average and "
            f"{p99 * 100:.1f} cm at the 99th percentile from the registered body (bounds "
            f"{config.max_mean * 1000:.0f} mm, {config.max_p99 * 100:.0f} cm)",
            file=given.file, element=f"body {given.name!r}",
            fix="give one person's body, standing, +Y up and facing +Z, in metres, as a surface "
                "without large missing parts",
        )
    bind = _fitted_bind(fit)
    fitted = _fitted_body(registered, faces, bind, fit["phenotype"], joints, weights, given.name, report)
    body = _carry_over(given, fitted, report)
    report["seconds"]["total"] = round(time.perf_counter() - t0, 2)
    if key:
        _cache_write(key, registered, bind, report)
    return Registration(body=body, fitted=fitted, phenotype=fit["phenotype"], report=report)


def registration_cache_dir() -> Path:
    """Where registrations are kept: ``BOLT_CACHE_DIR``/registrations, else
    ``~/.cache/bolt/registrations``."""
    return Path(os.environ.get("BOLT_CACHE_DIR", os.path.expanduser("~/.cache/bolt"))) / "registrations"


def _cache_key(given: Body, config: RegistrationConfig) -> str:
    """A digest of everything the registration depends on: the mesh, the settings, Anny's
    version and this module's code (so a changed method never reads an old result)."""
    import hashlib

    from .anny_adapter import _anny_version

    h = hashlib.sha256()
    for part in (np.ascontiguousarray(given.vertices, np.float64), np.ascontiguousarray(given.faces, np.int64)):
        h.update(part.tobytes())
    h.update(repr(config).encode())
    h.update(_anny_version().encode())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()[:32]


def _cache_read(key: str) -> dict | None:
    import json

    path = registration_cache_dir() / f"{key}.npz"
    try:
        with np.load(path, allow_pickle=False) as data:
            return {"vertices": data["vertices"], "bind": data["bind"], "report": json.loads(str(data["report"]))}
    except (OSError, KeyError, ValueError):
        return None  # none yet, or unreadable: registered again


def _cache_write(key: str, vertices: np.ndarray, bind: np.ndarray, report: dict) -> None:
    """Keep a registration for the next command that reads the same mesh (atomically; a cache
    that cannot be written only costs the next command the registration)."""
    import io
    import json

    from ..io.atomic import write_bytes_atomic

    buffer = io.BytesIO()
    np.savez(buffer, vertices=vertices, bind=bind, report=np.array(json.dumps(report)))
    try:
        registration_cache_dir().mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(registration_cache_dir() / f"{key}.npz", buffer.getvalue())
    except OSError:
        pass


def _check_one_person(given: Body) -> None:
    """Refuse a mesh with two or more separate parts as tall as a person whose centres stand
    apart (a scan of a group); a limb or a head modelled apart, or a shell over the body, pass."""
    from ..model.mesh import connected_groups

    v = given.vertices
    _, label = np.unique(connected_groups(given.topology[0], len(v)), return_inverse=True)
    count = int(label.max()) + 1
    if count < 2:
        return
    height = float(np.ptp(v[:, 1]))
    lo = np.full(count, np.inf)
    hi = np.full(count, -np.inf)
    np.minimum.at(lo, label, v[:, 1])
    np.maximum.at(hi, label, v[:, 1])
    tall = np.flatnonzero(hi - lo > 0.8 * height)  # not a limb or a head modelled apart
    if len(tall) < 2:
        return
    centre = np.stack([v[label == c][:, [0, 2]].mean(axis=0) for c in tall])
    apart = np.linalg.norm(centre[:, None] - centre[None], axis=2) > SEPARATE_PEOPLE_M
    if apart.any():
        raise RegistrationError(
            f"the mesh holds {len(tall)} separate parts as tall as a person, standing "
            f"{float(np.linalg.norm(centre[0] - centre[1:], axis=1).max()):.2f} m apart: more than one person",
            file=given.file, element=f"body {given.name!r}", fix="give one person per body file",
        )


def _closest(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, tree=None):
    """Closest points on a triangle mesh: (squared distance, face, point); ``tree`` is the
    mesh's prebuilt ``igl.AABB`` (:func:`_tree`), for a mesh queried many times."""
    import igl

    points = np.ascontiguousarray(points, dtype=np.float64)
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if tree is None:
        d2, face, point = igl.point_mesh_squared_distance(points, vertices, faces)
    else:
        d2, face, point = tree.squared_distance(vertices, faces, points)
    return np.asarray(d2), np.asarray(face, dtype=np.int64), np.asarray(point)


def _tree(vertices: np.ndarray, faces: np.ndarray):
    import igl

    tree = igl.AABB()
    tree.init(np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, dtype=np.int64))
    return tree


def _face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    n = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)


def _parametric_fit(target_v: np.ndarray, target_f: np.ndarray, config: RegistrationConfig, given: Body) -> dict:
    import roma
    import torch
    from scipy.spatial import cKDTree

    from .anny_adapter import _ANNY_TO_BOLT, PHENOTYPE_DEFAULTS, anny_faces, anny_model

    model = anny_model()
    DT = model.template_vertices.dtype
    faces = anny_faces()
    labels = list(PHENOTYPE_DEFAULTS)
    bones = [model.bone_labels.index(b) for b in POSED_BONES]
    to_bolt = torch.tensor(_ANNY_TO_BOLT, dtype=DT)
    target_n = _face_normals(target_v, target_f)
    tree = _tree(target_v, target_f)
    rng = np.random.default_rng(0)
    sample = target_v[rng.choice(len(target_v), min(config.sample, len(target_v)), replace=False)]
    sample_t = torch.tensor(sample, dtype=DT)
    anny_count = int(faces.max()) + 1
    own = np.sort(rng.choice(anny_count, min(config.sample, anny_count), replace=False))
    own_t = torch.tensor(own)

    def forward(pheno_logit, rotvec, global_rotvec, shift):
        phenotype = {k: torch.sigmoid(pheno_logit[i]).reshape(1) for i, k in enumerate(labels)}
        pose = torch.eye(4, dtype=DT).repeat(1, model.bone_count, 1, 1)
        pose = pose.index_put((torch.zeros(len(bones), dtype=torch.long), torch.tensor(bones)),
                              _homogeneous(roma.rotvec_to_rotmat(rotvec)))
        out = model(pose_parameters=pose, phenotype_kwargs=phenotype)
        rot = roma.rotvec_to_rotmat(global_rotvec) @ to_bolt
        return out["vertices"][0] @ rot.T + shift, out["bone_poses"][0], rot, phenotype

    # start: the height that matches, feet on the mesh's floor, centred on it
    height = float(np.ptp(target_v[:, 1]))
    start = dict(PHENOTYPE_DEFAULTS)
    best = None
    with torch.no_grad():
        for h in np.linspace(0.05, 0.95, 10):
            start["height"] = float(h)
            v = model(phenotype_kwargs={k: torch.tensor([x], dtype=DT) for k, x in start.items()})["vertices"][0]
            err = abs(float(v[:, 2].max() - v[:, 2].min()) - height)
            best = (err, float(h)) if best is None or err < best[0] else best
    start["height"] = best[1]
    scale = 0.01  # distances in centimetres

    def descend(yaw: float, steps: int, check=None):
        """Gradient steps from Anny standing at the mesh's centre turned ``yaw`` about +Y:
        the parameters and the data term of every step; ``check(data)`` is called after each."""
        pheno_logit = torch.tensor([math.log(x / (1 - x)) for x in start.values()], dtype=DT, requires_grad=True)
        rotvec = torch.zeros(len(bones), 3, dtype=DT, requires_grad=True)
        global_rotvec = torch.tensor([0.0, yaw, 0.0], dtype=DT, requires_grad=True)
        shift = torch.zeros(3, dtype=DT, requires_grad=True)
        with torch.no_grad():
            v0 = forward(pheno_logit, rotvec, global_rotvec, shift)[0].numpy()
            c0 = 0.5 * (target_v.min(axis=0) + target_v.max(axis=0))
            cv = 0.5 * (v0.min(axis=0) + v0.max(axis=0))
            shift[:] = torch.tensor([c0[0] - cv[0], target_v[:, 1].min() - v0[:, 1].min(), c0[2] - cv[2]])
        optim = torch.optim.Adam([
            {"params": [pheno_logit], "lr": config.phenotype_rate},
            {"params": [rotvec, global_rotvec], "lr": config.learning_rate},
            {"params": [shift], "lr": 0.003},
        ])
        data = []
        for step in range(steps):
            optim.zero_grad()
            posed = step >= config.pose_from
            v, *_ = forward(pheno_logit, rotvec if posed else rotvec.detach() * 0, global_rotvec, shift)
            vn = v.detach().numpy().astype(np.float64)
            # Anny -> surface (a fixed sample of Anny's vertices), point to plane, facing the same way
            d2, face, point = _closest(vn[own], target_v, target_f, tree)
            normal = target_n[face]
            anny_n = vertex_normals(vn, faces)[own]
            agree = (np.einsum("ij,ij->i", normal, anny_n) > 0.5).astype(np.float64)
            r1 = ((v[own_t] - torch.tensor(point, dtype=DT)) * torch.tensor(normal, dtype=DT)).sum(1)
            # surface -> Anny, point to point
            _, nearest = cKDTree(vn).query(sample)
            r2 = (v[torch.tensor(nearest)] - sample_t).norm(dim=1)
            loss = (torch.tensor(agree) * _huber(r1 / scale, config.huber / scale)).mean() + \
                _huber(r2 / scale, config.huber / scale).mean()
            data.append(float(loss.detach()))
            if posed:
                loss = loss + config.pose_weight * (rotvec ** 2).sum()
            loss.backward()
            optim.step()
            if check is not None:
                check(data)
        return (pheno_logit, rotvec, global_rotvec, shift), data

    # which way the mesh faces: a few steps from Anny turned round tell a body that faces -Z
    _, back = descend(math.pi, FACING_PROBE_STEPS)

    def facing(data):  # decided as soon as the fit facing +Z has made as many steps
        if len(data) == FACING_PROBE_STEPS and back[-1] < FACING_MARGIN * data[-1]:
            raise RegistrationError(
                f"the body faces -Z: Anny turned round fits it better after {FACING_PROBE_STEPS} steps "
                f"(data term {back[-1]:.3g} against {data[-1]:.3g} facing +Z)",
                file=given.file, element=f"body {given.name!r}",
                fix="turn the body 180 degrees about +Y so that it faces +Z (glTF's forward), or export it "
                    "with +Z forward",
            )

    (pheno_logit, rotvec, global_rotvec, shift), _ = descend(0.0, config.steps, facing)
    with torch.no_grad():
        v, bone_poses, rot, phenotype = forward(pheno_logit, rotvec, global_rotvec, shift)
    return {
        "vertices": v.numpy().astype(np.float64),
        "bone_poses": bone_poses.numpy().astype(np.float64),
        "rotation": rot.numpy().astype(np.float64), "shift": shift.detach().numpy().astype(np.float64),
        "phenotype": {k: round(float(p), 4) for k, p in phenotype.items()},
        "rotation_deg": round(math.degrees(float(global_rotvec.detach().norm())), 2),
    }


def _homogeneous(r):
    import torch

    out = torch.zeros(r.shape[0], 4, 4, dtype=r.dtype)
    out[:, :3, :3] = r
    out[:, 3, 3] = 1.0
    return out


def _huber(r, delta: float):
    a = r.abs()
    return (a <= delta) * 0.5 * r ** 2 + (a > delta) * delta * (a - 0.5 * delta)


def _laplacian(faces: np.ndarray, n: int):
    """The uniform graph Laplacian I - D⁻¹A of a triangle mesh (sparse, n × n)."""
    from scipy.sparse import coo_matrix, diags, identity

    i = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2], faces[:, 1], faces[:, 2], faces[:, 0]])
    j = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0], faces[:, 0], faces[:, 1], faces[:, 2]])
    a = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)).tocsr()
    a.data[:] = 1.0
    degree = np.asarray(a.sum(axis=1)).ravel()
    return (identity(n) - diags(1.0 / np.maximum(degree, 1)) @ a).tocsr()


def _offset_field(vertices: np.ndarray, faces: np.ndarray, target_v: np.ndarray, target_f: np.ndarray,
                  rim: np.ndarray, config: RegistrationConfig):
    """Anny's fitted vertices moved onto the given surface by a smooth offset field.

    Returns:
        (registered vertices, trusted mask): the mask tells which vertices were pulled by their
        own closest point in the last round (the others followed their neighbours).
    """
    from scipy.sparse import diags
    from scipy.sparse.linalg import splu

    n = len(vertices)
    lap = _laplacian(faces, n)
    smooth = (lap.T @ lap).tocsc()
    target_n = _face_normals(target_v, target_f)
    tree = _tree(target_v, target_f)
    x = vertices.copy()
    trusted = np.zeros(n, dtype=bool)
    for stiffness in config.offset_rounds:
        d2, face, point = _closest(x, target_v, target_f, tree)
        gap = point - x
        dist = np.sqrt(d2)
        along = np.abs(np.einsum("ij,ij->i", gap, target_n[face])) >= 0.9 * np.maximum(dist, 1e-12)
        facing = np.einsum("ij,ij->i", vertex_normals(x, faces), target_n[face]) > 0.5
        trusted = (dist < config.trust) & facing & (~rim[face] | along | (dist < 1e-4))
        w = diags(trusted.astype(np.float64))
        solve = splu((w + stiffness * smooth).tocsc())
        x = x + np.stack([solve.solve(w @ gap[:, k]) for k in range(3)], axis=1)
    return x, trusted


def _rim_faces(body: Body) -> np.ndarray:
    """Faces of ``body`` with an edge on an open boundary (the rim of a hole)."""
    edge_faces = body.topology[1]
    rim = np.zeros(len(body.faces), dtype=bool)
    rim[edge_faces[edge_faces[:, 1] < 0, 0]] = True
    return rim


def _regions(joints: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Per Anny vertex: 0 body, 1 hands, 2 feet, 3 head (from its heaviest bone)."""
    from .anny_adapter import anny_model

    names = np.asarray(anny_model().bone_labels)[joints[np.arange(len(joints)), np.argmax(weights, axis=1)]]
    region = np.zeros(len(names), dtype=np.int8)
    for code, prefixes in ((1, ("wrist", "finger", "metacarpal")), (2, ("foot", "toe")), (3, ("head", "eye"))):
        region[np.array([n.startswith(prefixes) for n in names])] = code
    return region


def _stats(d: np.ndarray) -> dict[str, float]:
    if not len(d):
        return {"mean": 0.0, "p99": 0.0, "max": 0.0, "count": 0}
    return {"mean": round(float(d.mean()), 5), "p99": round(float(np.percentile(d, 99)), 5),
            "max": round(float(d.max()), 5), "count": int(len(d))}


def _fit_report(registered, faces, region, target_v, target_f) -> dict:
    """Distances of the registered body to the given surface and back, per region."""
    from scipy.spatial import cKDTree

    d_reg = np.sqrt(_closest(registered, target_v, target_f)[0])
    d_given = np.sqrt(_closest(target_v, registered, faces)[0])
    given_region = region[cKDTree(registered).query(target_v)[1]]
    out = {"registered_to_given": {}, "given_to_registered": {}}
    for k, name in enumerate(REGIONS):
        out["registered_to_given"][name] = _stats(d_reg[region == k])
        out["given_to_registered"][name] = _stats(d_given[given_region == k])
    out["registered_to_given"]["all"] = _stats(d_reg)
    out["given_to_registered"]["all"] = _stats(d_given)
    return out


def _fitted_bind(fit: dict) -> np.ndarray:
    """The fitted skeleton's bind matrices in Bolt's frame [J, 4, 4]."""
    to_bolt = np.eye(4)
    to_bolt[:3, :3] = fit["rotation"]
    to_bolt[:3, 3] = fit["shift"]
    return to_bolt @ fit["bone_poses"]


def _fitted_body(vertices, faces, bind, phenotype, joints, weights, name, report) -> Body:
    """The registered Anny body: Anny's topology and rig, posed as fitted, on the given surface."""
    from .anny_adapter import _anny_version, anny_model, skeleton_landmarks
    from .measurements import measure_body

    model = anny_model()
    skeleton = Skeleton(joint_names=tuple(model.bone_labels), parents=np.asarray(model.bone_parents, dtype=np.int64),
                        bind_matrices=bind)
    landmarks = skeleton_landmarks(skeleton)
    measurements, extra = measure_body(vertices, faces, landmarks)
    provenance = {"model": "anny-registered", "anny_version": _anny_version(), "phenotype": phenotype,
                  "registration": report, "frame": "the given mesh's (metres, +Y up, facing +Z)"}
    return Body(vertices=vertices, faces=faces, skeleton=skeleton, skin_joints=joints, skin_weights=weights,
                landmarks={**landmarks, **extra}, measurements=measurements, provenance=provenance,
                name=f"{name} (registered Anny)")


def _carry_over(given: Body, fitted: Body, report: dict) -> Body:
    """The given mesh with the fitted body's landmarks and measurements, and, unless it has a
    rig of its own (which it keeps), the fitted skeleton with skin weights interpolated at each
    vertex's closest point on the fitted surface."""
    import dataclasses

    from scipy.sparse import coo_matrix

    provenance = {**dict(given.provenance), "model": "registered", "registration": report,
                  "phenotype": dict(fitted.provenance["phenotype"]), "rig": "own" if given.is_rigged else "anny"}
    if given.is_rigged:
        return dataclasses.replace(given, landmarks=dict(fitted.landmarks), measurements=dict(fitted.measurements),
                                   provenance=provenance, reference=fitted)

    _, face, point = _closest(given.vertices, fitted.vertices, fitted.faces)
    tri = fitted.faces[face]
    bary = _barycentric(point, *(fitted.vertices[tri[:, k]] for k in range(3)))
    n, m, joints = len(given.vertices), fitted.vertex_count, fitted.skeleton.joint_count
    carry = coo_matrix((bary.ravel(), (np.repeat(np.arange(n), 3), tri.ravel())), shape=(n, m)).tocsr()
    k = fitted.skin_joints.shape[1]
    dense = coo_matrix((fitted.skin_weights.ravel(), (np.repeat(np.arange(m), k), fitted.skin_joints.ravel())),
                       shape=(m, joints)).tocsr()
    w = np.asarray((carry @ dense).todense())
    sk_j, sk_w = limit_influences(np.tile(np.arange(joints), (n, 1)), np.clip(w, 0.0, None), k)
    return dataclasses.replace(
        given, skeleton=fitted.skeleton, skin_joints=sk_j, skin_weights=sk_w, landmarks=dict(fitted.landmarks),
        measurements=dict(fitted.measurements), provenance=provenance, reference=fitted,
    )


def _barycentric(p, a, b, c) -> np.ndarray:
    """Barycentric coordinates of points ``p`` in triangles (a, b, c), clipped to the triangle."""
    v0, v1, v2 = b - a, c - a, p - a
    d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
    d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
    den = np.maximum(d00 * d11 - d01 * d01, 1e-30)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    out = np.clip(np.stack([1 - v - w, v, w], axis=1), 0.0, None)
    return out / np.maximum(out.sum(1, keepdims=True), 1e-30)
