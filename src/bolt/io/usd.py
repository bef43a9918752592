"""USD (UsdSkel) export of a rigged character: one Skeleton, the body and every garment as
skinned meshes, a material per garment (or per panel), pattern coordinates as ``primvars:st``.

Layout of the stage (``defaultPrim`` = /Character, +Y up, metres)::

    /Character                SkelRoot
        Skeleton              Skeleton (joints as paths, jointNames = Bolt's names, bind/rest transforms)
        Body                  Mesh + SkelBindingAPI (primvars:skel:jointIndices/jointWeights)
        Garments/<name>       Mesh + SkelBindingAPI, primvars:st, GeomSubsets per panel on request
        Materials/<name>      Material with a UsdPreviewSurface
        Poses                 SkelAnimation (optional): one time sample per given frame

USD stores matrices for row vectors (``p' = p M``), so Bolt's column-vector matrices are written
transposed. Joint, mesh and material names follow :mod:`bolt.io.names`, the same as in the GLB
(``upperarm01.L`` → ``upperarm01_L``, in the joint paths and in ``jointNames``); Bolt's own names are
kept in ``customData`` (``boltName`` on a mesh or material, ``boltJointNames`` on the Skeleton)
where they differ, and each garment's layer as ``boltLayer``. Colours are written linear, as UsdPreviewSurface asks.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import Body, FileFormatError, Garment, limit_influences
from ..model.appearance import linear_to_srgb, srgb_to_linear
from ..model.mesh import vertex_normals
from .atomic import atomic_path
from .glb import character_meshes, export_names

_SUFFIXES = (".usda", ".usdc", ".usd")


def _matrices(m: np.ndarray):
    from pxr import Gf, Vt

    return Vt.Matrix4dArray([Gf.Matrix4d(*np.asarray(x, np.float64).T.reshape(-1).tolist()) for x in m])


def joint_paths(skeleton, names: list[str]) -> list[str]:
    """UsdSkel joint tokens: each joint's path from its root through the joints' export
    ``names``, e.g. ``root/spine05/spine04``."""
    paths: list[str] = []
    for leaf, p in zip(names, skeleton.parents):
        paths.append(leaf if p < 0 else f"{paths[p]}/{leaf}")
    return paths


def _keep_name(prim, name: str) -> None:
    """Keep Bolt's ``name`` on a prim whose export name differs from it."""
    if prim.GetName() != name:
        prim.SetCustomDataByKey("boltName", name)


def _surface_color(material) -> tuple[float, float, float]:
    """sRGB diffuse colour of a material's UsdPreviewSurface (grey where it has none)."""

    source = material.ComputeSurfaceSource()[0]
    color = source.GetInput("diffuseColor") if source else None
    value = color.Get() if color else None
    return linear_to_srgb(tuple(value)) if value is not None else (0.6, 0.6, 0.6)


def _bolt_name(prim) -> str:
    """The name Bolt wrote a prim under: ``customData`` ``boltName``, else the prim's name."""
    kept = prim.GetCustomDataByKey("boltName")
    return kept if isinstance(kept, str) else prim.GetName()


def _material(stage, path: str, name: str, color):
    """A UsdPreviewSurface material of sRGB ``color`` (RGBA), written linear."""
    from pxr import Gf, Sdf, UsdShade

    material = UsdShade.Material.Define(stage, path)
    _keep_name(material.GetPrim(), name)
    shader = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*srgb_to_linear(color[:3])))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.8)
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    if len(color) > 3 and color[3] < 1:
        shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(float(color[3]))
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material


def character_stage(body: Body, garments: list[Garment], rigs: list, *, max_influences: int = 4,
                    panel_colors: bool = False, frames=()):
    """An in-memory ``Usd.Stage`` of the rigged character (see the module docstring).

    Args:
        rigs: per garment, a ``bolt.rig.RigResult`` or a (joints, weights) pair [V, k].
        max_influences: 4 or 8 influences per vertex (largest kept, renormalized).
        panel_colors: one material per panel, bound through ``materialBind`` GeomSubsets.
        frames: optional joint transforms relative to the parent joint, each [J, 4, 4]
            (``Skeleton.local_matrices`` is the bind pose), written as a SkelAnimation with frame
            k at time code k.
    """
    from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdSkel, Vt

    if max_influences not in (4, 8):
        raise ValueError("max_influences must be 4 or 8")
    meshes = character_meshes(body, garments, rigs, panel_colors=panel_colors)
    skeleton = body.skeleton
    joint_names, mesh_names, material_names = export_names(skeleton, meshes)
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    root = UsdSkel.Root.Define(stage, "/Character")
    stage.SetDefaultPrim(root.GetPrim())

    skel = UsdSkel.Skeleton.Define(stage, "/Character/Skeleton")
    joints = joint_paths(skeleton, joint_names)
    skel.CreateJointsAttr(Vt.TokenArray(joints))
    skel.CreateJointNamesAttr(Vt.TokenArray(joint_names))
    if tuple(joint_names) != skeleton.joint_names:
        skel.GetPrim().SetCustomDataByKey("boltJointNames", Vt.StringArray(list(skeleton.joint_names)))
    skel.CreateBindTransformsAttr(_matrices(skeleton.bind_matrices))
    skel.CreateRestTransformsAttr(_matrices(skeleton.local_matrices))
    if len(frames):
        _animation(stage, skel, joints, frames)

    UsdGeom.Scope.Define(stage, "/Character/Garments")
    UsdGeom.Scope.Define(stage, "/Character/Materials")
    for k, m in enumerate(meshes):
        mesh = UsdGeom.Mesh.Define(stage, f"/Character/{mesh_names[k]}" if k == 0 else
                                   f"/Character/Garments/{mesh_names[k]}")
        _keep_name(mesh.GetPrim(), m.name)
        if m.layer is not None:
            mesh.GetPrim().SetCustomDataByKey("boltLayer", int(m.layer))
        points = np.asarray(m.vertices, np.float32)
        faces = np.asarray(m.faces, np.int32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.reshape(-1)))
        mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(np.stack([points.min(0), points.max(0)])))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(vertex_normals(m.vertices, m.faces).astype(np.float32)))
        mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        if k > 0:
            mesh.CreateDoubleSidedAttr(True)
        if m.uv is not None:
            st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                         UsdGeom.Tokens.vertex)
            st.Set(Vt.Vec2fArray.FromNumpy(np.asarray(m.uv, np.float32)))

        j, w = limit_influences(np.asarray(m.joints, np.int64), np.asarray(m.weights, np.float64), max_influences)
        binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
        binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
        binding.CreateJointIndicesPrimvar(False, max_influences).Set(Vt.IntArray.FromNumpy(j.astype(np.int32).reshape(-1)))
        binding.CreateJointWeightsPrimvar(False, max_influences).Set(Vt.FloatArray.FromNumpy(w.astype(np.float32).reshape(-1)))
        binding.CreateGeomBindTransformAttr(_matrices(np.eye(4)[None])[0])

        bind_api = UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
        groups = m.groups()
        materials = [_material(stage, f"/Character/Materials/{exported}", name, color)
                     for (name, color, _), exported in zip(groups, material_names[k])]
        if len(groups) == 1:
            bind_api.Bind(materials[0])
        else:
            face_groups = np.asarray(m.face_groups)
            for g, material in enumerate(materials):
                subset = bind_api.CreateMaterialBindSubset(
                    material_names[k][g], Vt.IntArray.FromNumpy(np.flatnonzero(face_groups == g).astype(np.int32)),
                    UsdGeom.Tokens.face)
                UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(material)
            bind_api.SetMaterialBindSubsetsFamilyType(UsdGeom.Tokens.partition)
    return stage


def _animation(stage, skel, joints: list[str], frames) -> None:
    """A SkelAnimation with local joint transforms ``frames[k]`` [J, 4, 4] at time code k."""
    from pxr import Gf, UsdSkel, Vt

    anim = UsdSkel.Animation.Define(stage, "/Character/Poses")
    anim.CreateJointsAttr(Vt.TokenArray(joints))
    translations, rotations, scales = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
    for t, local in enumerate(frames):
        xforms = _matrices(local)
        tr, rot, sc = UsdSkel.DecomposeTransforms(xforms)
        translations.Set(tr, t)
        rotations.Set(Vt.QuatfArray([Gf.Quatf(q) for q in rot]), t)
        scales.Set(Vt.Vec3hArray([Gf.Vec3h(s) for s in sc]), t)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(len(frames) - 1)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])


def _check_suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in _SUFFIXES:
        raise FileFormatError(f"unknown USD file type {path.suffix!r}", file=str(path),
                              fix="name the file .usda (text), .usdc or .usd (binary)")
    return suffix


def write_character_usd(path: str | Path, body: Body, garments: list[Garment], rigs: list, **options) -> None:
    """Write the rigged character as USD atomically (.usda text, .usdc/.usd binary).

    ``options`` are those of :func:`character_stage`.
    """
    path = Path(path)
    suffix = _check_suffix(path)
    stage = character_stage(body, garments, rigs, **options)
    with atomic_path(path) as tmp:
        export = tmp.with_name(tmp.name + suffix)
        try:
            if not stage.GetRootLayer().Export(str(export)):
                raise OSError(f"USD could not write {export}")
            os.replace(export, tmp)
        finally:
            if export.exists():
                export.unlink()


def usd_compliance_problems(path: str | Path) -> list[str]:
    """Every error and warning of usd-core's validators (``UsdValidation``, what ``usdchecker`` runs)
    on the stage at ``path``, plus UsdSkel's own binding checks; empty when the file is clean."""
    from pxr import Usd, UsdSkel, UsdValidation

    stage = Usd.Stage.Open(str(path))
    if stage is None:
        return [f"{path}: USD cannot open the file"]
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    out = [f"{e.GetType().displayName}: {e.GetName()}: {e.GetMessage()}" for e in context.Validate(stage)
           if e.GetType() in (UsdValidation.ValidationErrorType.Error, UsdValidation.ValidationErrorType.Warn)]
    cache = UsdSkel.Cache()
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Root):
            cache.Populate(UsdSkel.Root(prim), Usd.PrimDefaultPredicate)
            for binding in cache.ComputeSkelBindings(UsdSkel.Root(prim), Usd.PrimDefaultPredicate):
                if not cache.GetSkelQuery(binding.GetSkeleton()):
                    out.append(f"Error: skeleton {binding.GetSkeleton().GetPath()} is not valid for UsdSkel")
                for query in binding.GetSkinningTargets():
                    if not query.HasJointInfluences():
                        out.append(f"Error: {query.GetPrim().GetPath()} has no joint influences")
    return out


@dataclass
class UsdMesh:
    """A skinned mesh read back from USD (bind pose)."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    uv: np.ndarray | None = None
    path: str = ""
    materials: tuple[str, ...] = ()
    material_colors: tuple[tuple[float, float, float], ...] = ()
    material_faces: tuple[np.ndarray, ...] = ()
    layer: int | None = None


@dataclass
class UsdCharacter:
    joint_names: tuple[str, ...]
    bind_matrices: np.ndarray
    meshes: list[UsdMesh] = field(default_factory=list)


def read_character_usd(path: str | Path) -> UsdCharacter:
    """The skeleton and skinned meshes of a USD file written by :func:`write_character_usd`, each
    mesh with its prim path and, for each material bound to it (or to its subsets), the name,
    the sRGB colour of its UsdPreviewSurface and the faces it covers."""
    from pxr import Usd, UsdGeom, UsdShade, UsdSkel

    stage = Usd.Stage.Open(str(path))
    if stage is None:
        raise FileFormatError("USD cannot open the file", file=str(path), fix="give a .usda/.usdc file")
    skel = next((UsdSkel.Skeleton(p) for p in stage.Traverse() if p.IsA(UsdSkel.Skeleton)), None)
    if skel is None:
        raise FileFormatError("no Skeleton prim", file=str(path), fix="export the character with its skeleton")
    names = skel.GetPrim().GetCustomDataByKey("boltJointNames") or skel.GetJointNamesAttr().Get() or [
        str(token).rsplit("/", 1)[-1] for token in skel.GetJointsAttr().Get()]
    bind = np.array([np.array(m).reshape(4, 4).T for m in skel.GetBindTransformsAttr().Get()])
    out = UsdCharacter(joint_names=tuple(names), bind_matrices=bind)
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        binding = UsdSkel.BindingAPI(prim)
        k = binding.GetJointIndicesPrimvar().GetElementSize()
        st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
        subsets = [c for c in prim.GetChildren() if c.IsA(UsdGeom.Subset)]
        bound = [UsdShade.MaterialBindingAPI(q).ComputeBoundMaterial()[0] for q in subsets or [prim]]
        faces = np.array(mesh.GetFaceVertexIndicesAttr().Get(), np.int64).reshape(-1, 3)
        covered = [np.array(UsdGeom.Subset(q).GetIndicesAttr().Get(), np.int64) for q in subsets] or [
            np.arange(len(faces))]
        out.meshes.append(UsdMesh(
            name=_bolt_name(prim), vertices=np.array(mesh.GetPointsAttr().Get(), np.float64),
            faces=faces,
            joints=np.array(binding.GetJointIndicesPrimvar().Get(), np.int64).reshape(-1, k),
            weights=np.array(binding.GetJointWeightsPrimvar().Get(), np.float64).reshape(-1, k),
            uv=np.array(st.Get(), np.float64) if st and st.HasValue() else None,
            path=str(prim.GetPath()), materials=tuple(_bolt_name(m.GetPrim()) for m in bound if m),
            material_colors=tuple(_surface_color(m) for m, _ in zip(bound, covered) if m),
            material_faces=tuple(f for m, f in zip(bound, covered) if m),
            layer=prim.GetCustomDataByKey("boltLayer")))
    return out
