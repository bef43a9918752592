"""Bodies: a closed triangle mesh with an optional skeleton and skin weights."""

from __future__ import annotations

from dataclasses import InitVar, dataclass, field
from functools import cached_property
from typing import Any, Mapping

import numpy as np

from . import mesh
from .errors import (
    OrientationError,
    SkeletonError,
    SkinWeightError,
    TopologyMismatchError,
    UnitsError,
)
from .tol import tol
from .units import scale_fix

MAX_INFLUENCES = 8


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint hierarchy in its bind pose.

    Attributes:
        joint_names: unique joint names, shape [J].
        parents: parent joint index per joint, -1 for roots; parents come before children.
        bind_matrices: world transform of each joint in the bind pose, shape [J, 4, 4], metres,
            +Y up; the inverse bind matrix of joint j is ``inv(bind_matrices[j])``.
    """

    joint_names: tuple[str, ...]
    parents: np.ndarray
    bind_matrices: np.ndarray
    file: str | None = None

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.joint_names)
        object.__setattr__(self, "joint_names", names)
        count = len(names)
        if count == 0:
            raise SkeletonError("skeleton has no joints", file=self.file, fix="export the rig with its bones")
        if len(set(names)) != count:
            dup = next(n for n in names if names.count(n) > 1)
            raise SkeletonError(
                f"joint name {dup!r} appears twice", file=self.file, element=f"joint {dup!r}",
                fix="give every joint a unique name",
            )
        parents = np.array(self.parents, dtype=np.int64).reshape(-1)
        if parents.shape != (count,):
            raise SkeletonError(
                f"{len(parents)} parent indices for {count} joints", file=self.file,
                fix="give one parent index per joint (-1 for a root)",
            )
        for j, p in enumerate(parents):
            if p >= j or p < -1:
                raise SkeletonError(
                    f"parent index {int(p)} is not an earlier joint",
                    file=self.file, element=f"joint {j} {names[j]!r}",
                    fix="order joints so that parents come before children",
                )
        bind = np.array(self.bind_matrices, dtype=np.float64)
        if bind.shape != (count, 4, 4):
            raise SkeletonError(
                f"bind matrices have shape {bind.shape}, expected ({count}, 4, 4)", file=self.file,
                fix="give one 4x4 world matrix per joint",
            )
        if not np.isfinite(bind).all():
            j = int(np.flatnonzero(~np.isfinite(bind).all(axis=(1, 2)))[0])
            raise SkeletonError(
                "bind matrix is not finite", file=self.file, element=f"joint {j} {names[j]!r}",
                fix="re-export the rig",
            )
        if np.abs(bind[:, 3] - (0, 0, 0, 1)).max() > 1e-6 or (np.abs(np.linalg.det(bind[:, :3, :3])) < 1e-9).any():
            raise SkeletonError(
                "bind matrices must be invertible affine transforms", file=self.file,
                fix="re-export the rig with proper bone transforms",
            )
        object.__setattr__(self, "parents", _readonly(parents))
        object.__setattr__(self, "bind_matrices", _readonly(bind))

    @property
    def joint_count(self) -> int:
        return len(self.joint_names)

    @cached_property
    def inverse_bind_matrices(self) -> np.ndarray:
        """Inverse of the bind matrices, shape [J, 4, 4]."""
        return _readonly(np.linalg.inv(self.bind_matrices))

    @cached_property
    def local_matrices(self) -> np.ndarray:
        """Bind transform of each joint relative to its parent, shape [J, 4, 4]."""
        local = self.bind_matrices.copy()
        has_parent = self.parents >= 0
        local[has_parent] = np.linalg.inv(self.bind_matrices[self.parents[has_parent]]) @ self.bind_matrices[has_parent]
        return _readonly(local)

    @property
    def joint_positions(self) -> np.ndarray:
        """Bind-pose joint origins [m], shape [J, 3]."""
        return self.bind_matrices[:, :3, 3]

    def index(self, name: str) -> int:
        """Index of the joint called ``name``."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise SkeletonError(
                f"no joint named {name!r}", file=self.file,
                fix=f"use one of {', '.join(self.joint_names[:8])}, ...",
            ) from None


def check_skin_weights(joints, weights, *, vertex_count: int, joint_count: int, file: str | None = None):
    """Validate sparse skin weights and return them as read-only arrays.

    Args:
        joints: joint index per vertex and influence, shape [V, K], K ≤ 8.
        weights: weights, shape [V, K]; unused slots have weight 0.

    Raises:
        SkinWeightError: negative or non-finite weights, sums off one, joint indices out of
            range, the same joint twice with non-zero weight, or more than 8 influences.
    """
    j = np.array(joints)
    w = np.array(weights, dtype=np.float64)
    if j.shape != w.shape or j.ndim != 2 or j.shape[0] != vertex_count:
        raise SkinWeightError(
            f"joint indices {j.shape} and weights {w.shape} must both be ({vertex_count}, K)",
            file=file, fix="give K influences (joint, weight) for every vertex",
        )
    if j.shape[1] > MAX_INFLUENCES or j.shape[1] == 0:
        raise SkinWeightError(
            f"{j.shape[1]} influences per vertex; Bolt accepts 1 to {MAX_INFLUENCES}",
            file=file, fix=f"keep the {MAX_INFLUENCES} largest weights and renormalize",
        )
    j = j.astype(np.int64)
    problems = skin_weight_problems(j, w, joint_count=joint_count)
    if problems:
        vertex, text = problems[0]
        raise SkinWeightError(
            f"{text} ({len(problems)} vertices with bad weights)",
            file=file, element=f"vertex {vertex}",
            fix="normalize the weights to sum to one, non-negative, one entry per joint",
        )
    return _readonly(j), _readonly(w)


def skin_weight_problems(joints: np.ndarray, weights: np.ndarray, *, joint_count: int) -> list[tuple[int, str]]:
    """All vertices whose weights are invalid, as (vertex, reason); empty when valid."""
    out: list[tuple[int, str]] = []
    finite = np.isfinite(weights).all(axis=1)
    negative = (weights < 0).any(axis=1)
    sums = np.where(finite, weights.sum(axis=1), np.nan)
    off = ~(np.abs(sums - 1.0) <= tol.weight_sum)
    used = weights > 0
    out_of_range = ((joints < 0) | (joints >= joint_count)) & used
    srt = np.sort(np.where(used, joints, -1 - np.arange(joints.shape[1])), axis=1)
    duplicate = (srt[:, 1:] == srt[:, :-1]).any(axis=1)
    for v in np.flatnonzero(~finite | negative | off | out_of_range.any(axis=1) | duplicate):
        v = int(v)
        if not finite[v]:
            reason = "weight is not finite"
        elif negative[v]:
            reason = f"negative weight {weights[v].min():.3g}"
        elif out_of_range[v].any():
            reason = f"joint index {int(joints[v][out_of_range[v]][0])} outside 0..{joint_count - 1}"
        elif duplicate[v]:
            reason = "the same joint appears twice"
        else:
            reason = f"weights sum to {sums[v]:.6g}, not 1"
        out.append((v, reason))
    return out


def limit_influences(joints: np.ndarray, weights: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Keep the ``count`` largest weights per vertex and renormalize to sum one.

    Returns (joints, weights), shapes [V, count], sorted by decreasing weight; empty slots
    hold joint 0 with weight 0.
    """
    if count < 1 or count > MAX_INFLUENCES:
        raise ValueError(f"influence count must be 1..{MAX_INFLUENCES}, got {count}")
    order = np.argsort(-weights, axis=1, kind="stable")[:, :count]
    j = np.take_along_axis(joints, order, axis=1)
    w = np.take_along_axis(weights, order, axis=1)
    if w.shape[1] < count:
        pad = count - w.shape[1]
        j = np.pad(j, ((0, 0), (0, pad)))
        w = np.pad(w, ((0, 0), (0, pad)))
    w = w / w.sum(axis=1, keepdims=True)
    j = np.where(w > 0, j, 0)
    return j, w


@dataclass(frozen=True, eq=False)
class Body:
    """A body mesh in Bolt's frame: metres, +Y up, facing +Z, standing on y = 0.

    Attributes:
        vertices: [m], shape [V, 3].
        faces: triangles, shape [F, 3], outward (counter-clockwise) orientation.
        skeleton: the rig's joints in bind pose, or None for an unrigged body.
        skin_joints, skin_weights: sparse skin weights, shape [V, K] (K ≤ 8), or None.
        measurements: named measurements [m] (height, girths, ...), see ``bolt.bodies``.
        landmarks: named 3D points [m].
        provenance: how the body was made (e.g. body-model parameters), JSON-serialisable;
            ``provenance["repairs"]`` lists the repairs made on loading, if any were asked for.
        name: a short name for reports.
        file: the file the body was read from, for messages.
        reference: for a body of another topology (a scan, another body model), the Anny body
            registered onto its surface (:func:`bolt.bodies.register.register_body`): a transfer
            solves its field between two bodies' references; None for an Anny body.
        flip_inverted: (init only) reverse the winding of closed surfaces that are inside out
            (negative signed volume) instead of refusing them, and record that in
            ``provenance["repairs"]``. Off by default: Bolt repairs nothing unless asked.
        split_nonmanifold: (init only) split edges shared by more than two faces (common in
            scans) by giving the third and later faces their own vertex copies, instead of
            refusing them; the surface is unchanged and the repair is recorded in
            ``provenance["repairs"]``. Off by default.

    Raises:
        OrientationError: a closed surface is inside out (unless ``flip_inverted``), or a face
            is wound against its neighbours (always).
        UnitsError: a height that is not a body's in metres, or a body lying down (not +Y up).
    """

    vertices: np.ndarray
    faces: np.ndarray
    skeleton: Skeleton | None = None
    skin_joints: np.ndarray | None = None
    skin_weights: np.ndarray | None = None
    measurements: Mapping[str, float] = field(default_factory=dict)
    landmarks: Mapping[str, np.ndarray] = field(default_factory=dict)
    provenance: Mapping[str, Any] = field(default_factory=dict)
    name: str = "body"
    file: str | None = None
    reference: "Body | None" = None

    flip_inverted: InitVar[bool] = False
    split_nonmanifold: InitVar[bool] = False

    def __post_init__(self, flip_inverted: bool = False, split_nonmanifold: bool = False) -> None:
        v = mesh.as_points(self.vertices, 3, what="vertex", file=self.file)
        if len(v):
            _check_body_units(v, self.file)
        f = mesh.as_triangles(self.faces, len(v), file=self.file)
        mesh.check_areas(v, f, what="3D", file=self.file)
        repairs = []
        if split_nonmanifold:
            f, source, split = mesh.split_nonmanifold(f, len(v))
            if split:
                repairs.append({
                    "repair": "split_nonmanifold", "edges": split, "vertices_added": int(len(source) - len(v)),
                    "detail": f"{split} edges were shared by more than two faces; the third and later faces "
                              f"got their own copies of their corners ({len(source) - len(v)} vertices added), "
                              "the surface is unchanged",
                })
                v = v[source]
                v.setflags(write=False)
                if self.skin_joints is not None and self.skin_weights is not None:
                    object.__setattr__(self, "skin_joints", np.asarray(self.skin_joints)[source])
                    object.__setattr__(self, "skin_weights", np.asarray(self.skin_weights)[source])
        object.__setattr__(self, "vertices", v)
        topology = mesh.edge_topology(f, file=self.file)
        f, topology, repair = _check_orientation(v, f, topology, self.file, flip_inverted=flip_inverted)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "topology", topology)  # the cached property's value
        if repair is not None:
            repairs.append(repair)
        if repairs:
            provenance = dict(self.provenance)
            provenance["repairs"] = [*provenance.get("repairs", ()), *repairs]
            object.__setattr__(self, "provenance", provenance)
        if (self.skin_joints is None) != (self.skin_weights is None):
            raise SkinWeightError(
                "skin joint indices and weights must be given together", file=self.file,
                fix="pass both skin_joints and skin_weights, or neither",
            )
        if self.skin_joints is not None:
            if self.skeleton is None:
                raise SkinWeightError(
                    "skin weights without a skeleton", file=self.file,
                    fix="attach the skeleton the weights refer to",
                )
            j, w = check_skin_weights(
                self.skin_joints, self.skin_weights, vertex_count=len(v),
                joint_count=self.skeleton.joint_count, file=self.file,
            )
            object.__setattr__(self, "skin_joints", j)
            object.__setattr__(self, "skin_weights", w)
        object.__setattr__(self, "measurements", dict(self.measurements))
        object.__setattr__(
            self, "landmarks",
            {k: _readonly(np.array(p, dtype=np.float64).reshape(3)) for k, p in self.landmarks.items()},
        )

    @property
    def vertex_count(self) -> int:
        return len(self.vertices)

    @property
    def is_rigged(self) -> bool:
        return self.skeleton is not None and self.skin_joints is not None

    @cached_property
    def topology(self):
        """(edges, edge_faces, face_edges), see :func:`bolt.model.mesh.edge_topology`."""
        return mesh.edge_topology(self.faces, file=self.file)

    @cached_property
    def is_closed(self) -> bool:
        """True when every edge borders two triangles (a watertight surface)."""
        return bool((self.topology[1][:, 1] >= 0).all())

    @cached_property
    def volume(self) -> float:
        """Enclosed volume [m³] (meaningful for a closed body)."""
        return abs(mesh.signed_volume(self.vertices, self.faces))

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        return _readonly(mesh.vertex_normals(self.vertices, self.faces))

    def with_vertices(self, vertices: np.ndarray, **changes) -> "Body":
        """The same body (topology, rig weights) with new vertex positions."""
        import dataclasses

        return dataclasses.replace(self, vertices=vertices, **changes)


_AXES = "XYZ"


def floor_height(body_vertices: np.ndarray) -> float:
    """The height [m] of the ground a body stands on: its lowest point (the soles).  The floor
    the drape and the sewing collide with (:func:`bolt.drape.field.floor_slab`), the ``on_floor``
    metric and the renders' floor all stand here."""
    return float(np.asarray(body_vertices, dtype=np.float64)[:, 1].min())


def _check_body_units(v: np.ndarray, file: str | None) -> None:
    """Raise UnitsError for a body that is not in metres or not +Y up, with the factor to apply."""
    extent = v.max(axis=0) - v.min(axis=0)
    height = float(extent[1])
    fix_args = dict(noun="tall body", lo=tol.min_body_height, hi=tol.max_body_height, typical=1.7,
                    penalty={"inches": 0.5, "feet": 0.5})
    if height > tol.max_body_height:
        raise UnitsError(
            f"body is {height:.4g} units tall; Bolt works in metres",
            file=file, element="vertices", fix=scale_fix(height, what="the mesh", **fix_args),
        )
    lying = int(np.argmax(extent))
    if lying != 1 and extent[lying] > tol.max_up_ratio * max(height, 1e-30):
        axis = _AXES[lying]
        raise UnitsError(
            f"body is {height:.3g} units tall along +Y but {float(extent[lying]):.3g} along {axis}: "
            f"it lies along {axis}",
            file=file, element="vertices",
            fix=f"give the body +Y up (a {axis}-up mesh must be rotated so that {axis} becomes +Y), "
            "standing on y = 0",
        )
    if height < tol.min_body_height:
        raise UnitsError(
            f"body is {height:.3g} units tall along +Y; Bolt works in metres",
            file=file, element="vertices",
            fix=f"give the body in metres: a factor of about {1.7 / max(height, 1e-30):.3g} would make it "
            "1.7 m tall; check the exporter's unit setting",
        )


def _check_orientation(v: np.ndarray, f: np.ndarray, topology, file: str | None, *, flip_inverted: bool):
    """Refuse inconsistent windings and inside-out closed surfaces (or flip those, if asked).

    Returns:
        (faces, topology, repair): the faces (flipped where repaired), their topology, and the
        provenance record of the repair, or None.
    """
    edges, edge_faces, face_edges = topology
    same = mesh.same_direction_edges(f, edges, edge_faces, face_edges)
    if same.any():
        _, flipped, orientable = mesh.orientation_classes(edge_faces, same, len(f))
        e = int(np.flatnonzero(same)[0])
        if not orientable.all():
            bad = int(np.flatnonzero(~orientable)[0])
            raise OrientationError(
                f"the surface is not orientable (a Möbius-like strip): no winding of its faces is "
                f"consistent; faces {edge_faces[e].tolist()} both run along edge {edges[e].tolist()} "
                "the same way",
                file=file, element=f"face {bad} {f[bad].tolist()}",
                fix="rebuild that part of the mesh as an orientable (two-sided) surface",
            )
        bad = np.flatnonzero(flipped)
        first = int(bad[0])
        raise OrientationError(
            f"face is wound against its neighbours: {len(bad)} of {len(f)} faces turn the other way "
            f"({int(same.sum())} edges are walked the same way by both of their faces)",
            file=file, element=f"face {first} {f[first].tolist()}",
            fix="make the winding consistent and outward (e.g. 'recalculate normals outside' in the "
            "modelling tool) and export again; Bolt does not reorient single faces",
        )
    component = mesh.face_components(edge_faces, len(f))
    open_faces = np.unique(edge_faces[edge_faces[:, 1] < 0, 0])
    closed = np.ones(len(f), dtype=bool)
    closed[np.isin(component, component[open_faces])] = False
    volume = mesh.component_signed_volumes(v, f, component)
    inside_out = closed & (volume[component] < 0)
    if not inside_out.any():
        return f, topology, None
    labels = np.unique(component[inside_out])
    count = int(inside_out.sum())
    total = float(volume[labels].sum())
    which = "the closed surface" if count == len(f) else \
        f"{len(labels)} closed part(s) of the mesh ({count} of {len(f)} faces)"
    if not flip_inverted:
        first = int(np.flatnonzero(inside_out)[0])
        raise OrientationError(
            f"the faces are inside out: {which} has a negative signed volume ({total:.4g} m³), "
            "so its normals point inwards",
            file=file, element=f"face {first} {f[first].tolist()}",
            fix="flip the faces (reverse their winding) in the modelling tool and export again, or "
            "load the body with flip_inverted=True (bolt.io.load_asset / read_body_obj / Body), "
            "which flips them and records the repair in the body's provenance",
        )
    f = f.copy()
    f[inside_out] = f[inside_out][:, [0, 2, 1]]
    f.setflags(write=False)
    repair = {
        "repair": "flip_inverted",
        "faces": count,
        "signed_volume_before": total,
        "detail": f"{which} was inside out (signed volume {total:.4g} m³); the winding of its "
                  f"{count} faces was reversed on loading",
    }
    return f, mesh.edge_topology(f, file=file), repair


def transfer_body(body: Body) -> Body:
    """The body a transfer solves its field on: the Anny body registered onto ``body``'s
    surface when it has another topology (``body.reference``), else ``body`` itself."""
    return body.reference if body.reference is not None else body


def check_same_topology(source: Body, target: Body) -> None:
    """Raise TopologyMismatchError unless the two bodies share vertex count and faces."""
    if source.vertex_count != target.vertex_count or source.faces.shape != target.faces.shape or not np.array_equal(source.faces, target.faces):
        raise TopologyMismatchError(
            f"source body {source.name!r} ({source.vertex_count} vertices, {len(source.faces)} faces) "
            f"and target body {target.name!r} ({target.vertex_count} vertices, {len(target.faces)} faces) "
            "have different topology",
            file=target.file, element=f"body {target.name!r}",
            fix="make both bodies with the same body model (e.g. both from Anny), or register a body "
            "of another topology first (bolt.bodies.register.register_body; the command line does it "
            "for any body file that is not an Anny mesh)",
        )
