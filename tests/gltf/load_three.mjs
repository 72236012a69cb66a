// Loads each GLB named on the command line with three.js's GLTFLoader (GLTFLoader.parse on the file's
// ArrayBuffer, in node: a GLB without textures needs no DOM) and checks it against <stem>.expect.json
// written next to it by test_gltf: vertex count, every morph target name in order (through
// morphTargetDictionary and userData.targetNames), one morph attribute per target with the vertex
// count, the line primitive, and the animation clip; and, when the expectation names a float file
// ("sameAs") and a tolerance in metres ("within"), that every base position and morph delta three.js
// reads from this (quantized) file, in world units (the node's scale applied), lies within it of the
// float file's. Exits 1 on any mismatch.
import { readFileSync } from 'node:fs';
import { basename, dirname, join } from 'node:path';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { REVISION, Vector3 } from 'three';

let failed = false;
const check = (ok, file, what) => {
  if (!ok) {
    console.log(`  FAIL ${file}: ${what}`);
    failed = true;
  }
};

async function load(file) {
  const bytes = readFileSync(file);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(buffer, '', resolve, reject));
  const meshes = [], lines = [];
  gltf.scene.updateMatrixWorld(true);
  gltf.scene.traverse((o) => {
    if (o.isLineSegments) lines.push(o);
    else if (o.isMesh) meshes.push(o);
  });
  return { gltf, meshes, lines };
}

// The base positions and every morph delta of `mesh` in world units, as one flat array each.
function worldValues(mesh) {
  const scale = new Vector3().setFromMatrixScale(mesh.matrixWorld);
  const read = (a) => Float64Array.from({ length: 3 * a.count }, (_, k) => a.getComponent(Math.floor(k / 3), k % 3) *
                                                                          scale.getComponent(k % 3));
  return [read(mesh.geometry.attributes.position), ...(mesh.geometry.morphAttributes.position ?? []).map(read)];
}

for (const file of process.argv.slice(2)) {
  const expect = JSON.parse(readFileSync(file.replace(/\.glb$/, '.expect.json'), 'utf8'));
  const { gltf, meshes, lines } = await load(file);
  const name = basename(file);
  check(meshes.length === 1, name, `${meshes.length} triangle meshes, expected 1`);
  const mesh = meshes[0];
  const count = mesh.geometry.attributes.position.count;
  const names = Object.entries(mesh.morphTargetDictionary ?? {}).sort((a, b) => a[1] - b[1]).map((e) => e[0]);
  console.log(`${name}: three.js r${REVISION} GLTFLoader: ${count} vertices, ` +
              `${mesh.geometry.index.count / 3} triangles, ${names.length} morph targets [${names.map((n) => JSON.stringify(n)).join(", ")}], ` +
              `${lines.length ? lines[0].geometry.index.count / 2 : 0} lines, ${gltf.animations.length} animations`);
  check(count === expect.vertexCount, name, `${count} vertices, expected ${expect.vertexCount}`);
  check(JSON.stringify(names) === JSON.stringify(expect.targetNames), name,
        `morph target names ${JSON.stringify(names)}, expected ${JSON.stringify(expect.targetNames)}`);
  check(JSON.stringify(mesh.userData.targetNames) === JSON.stringify(expect.targetNames), name,
        'userData.targetNames differ from the expected names');
  const morphs = mesh.geometry.morphAttributes.position ?? [];
  check(morphs.length === expect.targetNames.length, name, `${morphs.length} morph position attributes`);
  check(morphs.every((m) => m.count === expect.vertexCount), name, 'a morph attribute has the wrong vertex count');
  check(mesh.geometry.morphTargetsRelative === true, name, 'morph targets are not relative (deltas)');
  check(mesh.morphTargetInfluences?.length === expect.targetNames.length, name, 'morphTargetInfluences length');
  if (expect.lineCount > 0) {
    check(lines.length === 1, name, `${lines.length} line objects, expected 1`);
    if (lines.length === 1) {
      check(lines[0].geometry.index.count === 2 * expect.lineCount, name, 'line index count');
      check(lines[0].geometry.attributes.position.count === expect.vertexCount, name, 'line vertex count');
      check((lines[0].geometry.morphAttributes.position ?? []).length === expect.targetNames.length, name,
            'the line primitive lacks the morph targets');
    }
  } else {
    check(lines.length === 0, name, 'unexpected line objects');
  }
  if (expect.sameAs) {
    const other = await load(join(dirname(file), expect.sameAs));
    const a = worldValues(mesh), b = worldValues(other.meshes[0]);
    let worst = 0;
    check(a.length === b.length, name, `${a.length - 1} morph targets, ${expect.sameAs} has ${b.length - 1}`);
    for (let t = 0; t < Math.min(a.length, b.length); t++)
      for (let k = 0; k < Math.min(a[t].length, b[t].length); k++)
        worst = Math.max(worst, Math.abs(a[t][k] - b[t][k]));
    console.log(`  largest difference from ${expect.sameAs}: ${worst.toPrecision(3)} m (within ${expect.within} m)`);
    check(worst <= expect.within, name, `${worst} m from ${expect.sameAs}, more than ${expect.within} m`);
  }
  if (expect.frameCount > 0) {
    // One clip; three.js splits a multi-primitive node into one object per primitive, each with a track.
    const clip = gltf.animations[0];
    check(gltf.animations.length === 1 && clip.tracks.length === 1 + (expect.lineCount > 0 ? 1 : 0), name,
          `expected one clip with one track per primitive`);
    for (const track of clip?.tracks ?? []) {
      check(track.name.endsWith('.morphTargetInfluences'), name, `track ${track.name} is not on morph weights`);
      check(track.times.length === expect.frameCount, name, `track ${track.name} has ${track.times.length} keys`);
      check(track.values.length === expect.frameCount * expect.targetNames.length, name,
            `track ${track.name} has ${track.values.length} values`);
    }
  } else {
    check(gltf.animations.length === 0, name, 'unexpected animations');
  }
}
process.exit(failed ? 1 : 0);
