// three.js as the reference for glTF skins (tests/skins.rs): loads a GLB
// with GLTFLoader, plays each animation with an AnimationMixer at each
// time, and writes every skin's joints' world matrices (bone.matrixWorld)
// and skinning matrices (matrixWorld × boneInverse, as Skeleton.update
// forms boneMatrices, here in three's f64 Matrix4 instead of its
// Float32Array) as JSON.
//
// node three_skin.mjs MODULES FILE.glb TIMES.json OUT.json
//   MODULES: the node_modules folder that holds `three`.
//
// Two adjustments, both to what the glTF specification means rather than
// to three.js's rules: keyframe tracks keep f64 values (three's default
// Float32Array would round every interpolated value to f32), and unit
// quaternions are normalised in f64 where the file's f32 keys and rest
// rotations are unit only to f32 rounding (three composes them as given;
// a CUBICSPLINE track's keys are left as written, its result normalised
// by three's own interpolant, as the specification says).
import { readFileSync, writeFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';

const [, , modules, file, timesPath, outPath] = process.argv;
// (three's FileLoader, which reads a .gltf's data: URIs, reports progress
// with the browser's ProgressEvent)
globalThis.ProgressEvent ||= class ProgressEvent extends Event {
  constructor(type, init = {}) {
    super(type);
    Object.assign(this, init);
  }
};
const THREE = await import(pathToFileURL(`${modules}/three/build/three.module.js`).href);
const { GLTFLoader } = await import(
  pathToFileURL(`${modules}/three/examples/jsm/loaders/GLTFLoader.js`).href
);

THREE.KeyframeTrack.prototype.TimeBufferType = Float64Array;
THREE.KeyframeTrack.prototype.ValueBufferType = Float64Array;

const times = JSON.parse(readFileSync(timesPath, 'utf8'));
const data = readFileSync(file);
const ab = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(ab, '', resolve, reject)
);
const parser = gltf.parser;
const json = parser.json;
const nodes = await parser.getDependencies('node');

// every root (scene or not) under one group, so that the mixer binds the
// animations of joints outside the scene too and their world matrices
// are updated
const root = new THREE.Group();
root.add(gltf.scene);
for (const n of nodes) {
  if (n.parent === null) root.add(n);
}
root.traverse((o) => o.quaternion.normalize());
for (const clip of gltf.animations) {
  for (const track of clip.tracks) {
    if (!(track instanceof THREE.QuaternionKeyframeTrack)) continue;
    if (track.values.length !== track.times.length * 4) continue; // CUBICSPLINE
    for (let i = 0; i < track.values.length; i += 4) {
      const v = track.values;
      const l = Math.hypot(v[i], v[i + 1], v[i + 2], v[i + 3]);
      for (let k = 0; k < 4; k++) v[i + k] /= l;
    }
  }
}

const skins = [];
for (let s = 0; s < (json.skins || []).length; s++) {
  skins.push(await parser.getDependency('skin', s));
}
const mixer = new THREE.AnimationMixer(root);
const out = { skins: skins.map((sk) => ({ joints: sk.bones.map((b) => b.name), animations: {} })) };
const m = new THREE.Matrix4();
gltf.animations.forEach((clip, ai) => {
  mixer.stopAllAction();
  const action = mixer.clipAction(clip);
  action.play();
  for (const t of times) {
    mixer.setTime(t);
    root.updateMatrixWorld(true);
    skins.forEach((sk, si) => {
      const world = [];
      const skin = [];
      sk.bones.forEach((b, j) => {
        world.push(...b.matrixWorld.elements);
        m.multiplyMatrices(b.matrixWorld, sk.boneInverses[j]);
        skin.push(...m.elements);
      });
      const a = (out.skins[si].animations[ai] ||= { world: [], skin: [] });
      a.world.push(world);
      a.skin.push(skin);
    });
  }
  action.stop();
});
writeFileSync(outPath, JSON.stringify(out));
