// Checks glTF files as other tools see them: the Khronos validator's report, then
// three.js's GLTFLoader parsing the file (skins, meshes, animations counted).
// Usage: node check_gltf.mjs FILE...   Prints one JSON line per file; exits 1 when a
// file has validator errors or does not load.
import { readFileSync } from 'node:fs';
import { basename } from 'node:path';
import validator from 'gltf-validator';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

// three.js's FileLoader (data: URIs of .gltf buffers) reports progress with a
// browser class that Node lacks.
globalThis.ProgressEvent ??= class ProgressEvent extends Event {
  constructor(type, init = {}) { super(type); Object.assign(this, init); }
};

let failed = false;
for (const path of process.argv.slice(2)) {
  const data = new Uint8Array(readFileSync(path));
  const report = await validator.validateBytes(data, { uri: basename(path), maxIssues: 50 });
  const errors = report.issues.messages.filter((m) => m.severity === 0);
  const result = { file: path, errors: report.issues.numErrors, warnings: report.issues.numWarnings, messages: errors.slice(0, 5).map((m) => `${m.code} ${m.pointer ?? ''}: ${m.message}`) };
  try {
    const buf = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
    const gltf = await new Promise((ok, fail) => new GLTFLoader().parse(buf, '', ok, fail));
    let skinned = 0, bones = 0;
    gltf.scene.traverse((o) => { if (o.isSkinnedMesh) { skinned += 1; bones = o.skeleton.bones.length; } });
    result.three = { animations: gltf.animations.length, skinnedMeshes: skinned, bones, tracks: gltf.animations.map((a) => a.tracks.length) };
  } catch (e) {
    result.three = { error: String(e) };
    failed = true;
  }
  if (result.errors > 0) failed = true;
  console.log(JSON.stringify(result));
}
process.exit(failed ? 1 : 0);
