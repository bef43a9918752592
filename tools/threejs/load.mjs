// Load a character GLB with three.js's own GLTFLoader (no browser needed), optionally rotate one
// bone, and print what three.js made as JSON: bones (name, userData.boltName), every skinned mesh
// (object and parent names, material, bone count) with its world vertex positions at rest and
// after the rotation (three.js's own skinning, SkinnedMesh.applyBoneTransform).
// Usage: node load.mjs FILE.glb [BONE AX AY AZ DEGREES]   (the axis in the glTF frame, through
// the bone's head, in world space)
import fs from "fs";
import { Matrix4, Vector3 } from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";

const [file, boneName, ax, ay, az, degrees] = process.argv.slice(2);
const data = fs.readFileSync(file);
const bytes = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);

function worldPositions(mesh, skinned) {
  const pos = mesh.geometry.attributes.position;
  const out = [];
  const v = new Vector3();
  for (let i = 0; i < pos.count; i++) {
    v.fromBufferAttribute(pos, i);
    if (skinned) mesh.applyBoneTransform(i, v);
    v.applyMatrix4(mesh.matrixWorld);
    out.push([v.x, v.y, v.z]);
  }
  return out;
}

new GLTFLoader().parse(bytes, "", (gltf) => {
  const scene = gltf.scene;
  scene.updateMatrixWorld(true);
  const bones = [], meshes = [];
  scene.traverse((o) => {
    if (o.isBone) bones.push({ name: o.name, boltName: o.userData.boltName ?? null });
    if (o.isSkinnedMesh) meshes.push(o);
  });
  const rest = meshes.map((m) => worldPositions(m, false));
  let posed = null;
  if (boneName) {
    const bone = scene.getObjectByName(boneName);
    if (!bone) { console.error(`no bone ${boneName}`); process.exit(2); }
    const head = new Vector3().setFromMatrixPosition(bone.matrixWorld);
    const turn = new Matrix4().makeTranslation(head.x, head.y, head.z)
      .multiply(new Matrix4().makeRotationAxis(new Vector3(+ax, +ay, +az).normalize(), (+degrees * Math.PI) / 180))
      .multiply(new Matrix4().makeTranslation(-head.x, -head.y, -head.z));
    const local = bone.parent.matrixWorld.clone().invert().multiply(turn.multiply(bone.matrixWorld));
    local.decompose(bone.position, bone.quaternion, bone.scale);
    scene.updateMatrixWorld(true);
    meshes.forEach((m) => m.skeleton.update());
    posed = meshes.map((m) => worldPositions(m, true));
  }
  console.log(JSON.stringify({
    bones,
    meshes: meshes.map((m, k) => ({
      name: m.name, parent: m.parent.name, material: m.material.name, bones: m.skeleton.bones.length,
      boltName: m.userData.boltName ?? m.parent.userData.boltName ?? null, rest: rest[k], posed: posed && posed[k],
    })),
  }));
}, (error) => { console.error(error); process.exit(2); });
