"""Import a character into Blender (the ``bpy`` module), pose one bone, report what Blender made.

Run with the Python that has ``bpy`` (``make setup`` puts it in ``.venv-blender``), not Bolt's:

    .venv-blender/bin/python tests/clients/blender_check.py CHARACTER.glb|.usd OUT.json \\
        --bone upperarm01_L --axis 0 0 1 --degrees -40

With ``--fbx F.fbx`` the imported scene is also exported as FBX, imported afresh and its
armature, bone, mesh and material names reported under ``fbx``.

The rotation turns the bone about ``axis`` (Bolt's frame: +Y up, +Z forward) through its head,
in world space, as ``bolt.rig.pose.JointRotation`` does. OUT.json holds, in Bolt's frame:
the armatures and their bone names, and per mesh object its name, the armature its Armature
modifier uses, its vertex-group count, its materials (name, base colour), its rest and its
posed world vertex positions.
"""

from __future__ import annotations

import argparse
import json

import bpy
import numpy as np
from mathutils import Matrix

#: Bolt's frame (+Y up) into Blender's (+Z up): (x, y, z) -> (x, -z, y)
TO_BLENDER = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])


def rotation(axis, degrees: float) -> np.ndarray:
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    t = np.radians(degrees)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)


def world_points(obj, mesh) -> np.ndarray:
    m = np.array(obj.matrix_world)
    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    return (co @ m[:3, :3].T + m[:3, 3]) @ TO_BLENDER   # back to Bolt's frame (TO_BLENDER is orthogonal)


def base_color(material) -> list[float] | None:
    if material is None or not material.use_nodes:
        return None
    node = next((n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    return list(node.inputs["Base Color"].default_value)[:3] if node else None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("character")
    ap.add_argument("out")
    ap.add_argument("--bone", required=True)
    ap.add_argument("--axis", type=float, nargs=3, required=True)
    ap.add_argument("--degrees", type=float, required=True)
    ap.add_argument("--fbx", help="also export the scene as this FBX, import it afresh and report its names")
    args = ap.parse_args()

    bpy.ops.wm.read_factory_settings(use_empty=True)
    if args.character.lower().endswith(".glb"):
        bpy.ops.import_scene.gltf(filepath=args.character)
    else:
        bpy.ops.wm.usd_import(filepath=args.character)
    armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    out = {"armatures": [{"name": a.name, "bones": [b.name for b in a.data.bones]} for a in armatures],
           "meshes": []}
    rest = {o.name: world_points(o, o.data) for o in meshes}

    if armatures and args.bone in armatures[0].pose.bones:
        arm = armatures[0]
        bone = arm.pose.bones[args.bone]
        a = np.array(arm.matrix_world)
        head = a[:3, :3] @ np.array(bone.head) + a[:3, 3]
        turn = np.eye(4)
        turn[:3, :3] = TO_BLENDER @ rotation(args.axis, args.degrees) @ TO_BLENDER.T
        turn[:3, 3] = head - turn[:3, :3] @ head
        bone.matrix = Matrix((np.linalg.inv(a) @ turn @ a @ np.array(bone.matrix)).tolist())
        bpy.context.view_layer.update()
        out["posed_bone"] = args.bone
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for o in meshes:
        evaluated = o.evaluated_get(depsgraph)
        posed = world_points(o, evaluated.to_mesh())
        evaluated.to_mesh_clear()
        modifiers = [m.object.name for m in o.modifiers if m.type == "ARMATURE" and m.object is not None]
        out["meshes"].append({
            "name": o.name, "armature": modifiers, "vertex_groups": len(o.vertex_groups),
            "materials": [{"name": s.material.name if s.material else None, "color": base_color(s.material)}
                          for s in o.material_slots],
            "rest": rest[o.name].tolist(), "posed": posed.tolist()})
    if args.fbx:
        for o in armatures:  # the FBX of the rest pose
            for bone in o.pose.bones:
                bone.matrix_basis = Matrix.Identity(4)
        bpy.ops.export_scene.fbx(filepath=args.fbx, add_leaf_bones=False)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_scene.fbx(filepath=args.fbx)
        objects = bpy.context.scene.objects
        out["fbx"] = {
            "armatures": [{"name": a.name, "bones": [b.name for b in a.data.bones]}
                          for a in objects if a.type == "ARMATURE"],
            "meshes": [{"name": o.name, "materials": [s.material.name if s.material else None
                                                      for s in o.material_slots]}
                       for o in objects if o.type == "MESH"]}
    with open(args.out, "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
