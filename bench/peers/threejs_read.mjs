// Times three.js's BVHLoader parsing BVH text under Node (the fastest of a few runs).
// Prints one JSON line per file.
import { readFileSync } from 'node:fs';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

const loader = new BVHLoader();
for (const path of process.argv.slice(2)) {
  const text = readFileSync(path, 'utf8');
  const runs = text.length < 10e6 ? 5 : 2;
  let best = Infinity;
  for (let i = 0; i < runs; i++) {
    const t = performance.now();
    loader.parse(text);
    best = Math.min(best, (performance.now() - t) / 1e3);
  }
  const bytes = Buffer.byteLength(text);
  console.log(JSON.stringify({ tool: 'three.js BVHLoader', file: path, bytes, read_s: best, mb_s: bytes / best / 1e6 }));
}
