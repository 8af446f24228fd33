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

// Textures: three.js decodes images with the browser's createImageBitmap, which Node
// lacks; a stand-in that reads the PNG/JPEG size keeps the loader's path (blob, fetch,
// texture) and reports how many textures each material got.
globalThis.self ??= globalThis;
globalThis.createImageBitmap ??= async (blob) => {
  const b = new Uint8Array(await blob.arrayBuffer());
  const png = b[0] === 0x89 && b[1] === 0x50;
  const width = png ? (b[16] << 24) | (b[17] << 16) | (b[18] << 8) | b[19] : 1;
  const height = png ? (b[20] << 24) | (b[21] << 16) | (b[22] << 8) | b[23] : 1;
  return { width, height, bytes: b.length, close() {} };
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
    let textured = 0;
    gltf.scene.traverse((o) => {
      if (o.isSkinnedMesh) { skinned += 1; bones = o.skeleton.bones.length; }
      if (o.isMesh && o.material?.map?.image?.bytes > 0) textured += 1;
    });
    result.three = { animations: gltf.animations.length, skinnedMeshes: skinned, bones, tracks: gltf.animations.map((a) => a.tracks.length), texturedMeshes: textured };
  } catch (e) {
    result.three = { error: String(e) };
    failed = true;
  }
  if (result.errors > 0) failed = true;
  console.log(JSON.stringify(result));
}
process.exit(failed ? 1 : 0);
