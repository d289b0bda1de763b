// Optional cross-check of vkxform's glTF loading and skinning against three.js (not part of
// `make test`). See README.md in this folder.
import fs from 'node:fs';
import path from 'node:path';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const dir = process.argv[2];
const glb = fs.readFileSync(path.join(dir, 'model.glb'));
const expected = JSON.parse(fs.readFileSync(path.join(dir, 'expected.json'), 'utf8'));
const buffer = glb.buffer.slice(glb.byteOffset, glb.byteOffset + glb.byteLength);

new GLTFLoader().parse(buffer, '', (gltf) => {
  const clip = gltf.animations.find((a) => a.name === 'test');
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const action = mixer.clipAction(clip);
  // vkxform clamps like glTF; three.js loops unless told otherwise.
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const meshes = [];
  gltf.scene.traverse((o) => { if (o.isSkinnedMesh) meshes.push(o); });
  let worst = 0, extent = 0, count = 0;
  const v = new THREE.Vector3();
  for (let k = 0; k < expected.times.length; k++) {
    // A finished LoopOnce action stays paused, and setTime would then hold it at 0: reset it.
    action.reset().play();
    mixer.setTime(expected.times[k]);
    gltf.scene.updateMatrixWorld(true);
    let base = k * expected.vertices;
    for (const m of meshes) {
      m.skeleton.update();
      const pos = m.geometry.attributes.position;
      for (let i = 0; i < pos.count; i++, base++) {
        // applyBoneTransform gives the skinned vertex in the mesh's own space (its bind
        // matrix inverse is the mesh's inverse world matrix in three.js's attached bind mode):
        // back to world space, it is the glTF result, the mesh node's transform cancelled as
        // the spec says.
        v.fromBufferAttribute(pos, i);
        m.applyBoneTransform(i, v).applyMatrix4(m.matrixWorld);
        const e = expected.positions.slice(3 * base, 3 * base + 3);
        worst = Math.max(worst, Math.abs(v.x - e[0]), Math.abs(v.y - e[1]), Math.abs(v.z - e[2]));
        extent = Math.max(extent, Math.abs(e[0]), Math.abs(e[1]), Math.abs(e[2]));
        count++;
      }
    }
  }
  const bind = meshes.map((m) => m.bindMatrix.equals(new THREE.Matrix4()));
  console.log(JSON.stringify({
    three: THREE.REVISION, meshes: meshes.length, vertices_compared: count,
    times: expected.times.length, bind_matrix_identity: bind,
    max_abs_difference: worst, extent, relative: worst / extent,
  }, null, 1));
}, (e) => { console.error(e); process.exit(1); });
