// three.js's CCDIKSolver on the workload of osteon's `ik_timing` example: a chain of
// 10 unit bones along X, at most 100 iterations, the chain reset straight before each
// solve, targets near (0.5 to 5 from the root) and far (5 to 9.5) from the same
// generator (mulberry32, the same seeds). Success: the effector within 0.01 of the
// target. Prints `RESULT threejs_ccd_{near,far} solves_per_s success_percent`.
//
//     node viewer/bench/ik_three.mjs [SOLVES]     (the pinned three.js of viewer/)
import { Bone, Skeleton, Vector3 } from 'three';
import { CCDIKSolver } from 'three/examples/jsm/animation/CCDIKSolver.js';

function mulberry32(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return Math.fround(((t ^ (t >>> 14)) >>> 0) / 4294967296);
  };
}

function targets(seed, n, lo, hi) {
  const r = mulberry32(seed), out = [];
  for (let i = 0; i < n; i++) {
    const z = Math.fround(2 * r() - 1), a = Math.fround(2 * Math.PI * r());
    const s = Math.sqrt(Math.max(0, 1 - z * z)), d = lo + (hi - lo) * r();
    out.push(new Vector3(s * Math.cos(a) * d, z * d, s * Math.sin(a) * d));
  }
  return out;
}

const n = Number(process.argv[2] || 20000);
const bones = [new Bone()];
for (let k = 1; k <= 10; k++) {
  const b = new Bone();
  b.position.set(1, 0, 0);
  bones[k - 1].add(b);
  bones.push(b);
}
const target = new Bone();
bones.push(target);
const mesh = { skeleton: new Skeleton(bones) };
const links = [];
for (let k = 9; k >= 0; k--) links.push({ index: k });
const solver = new CCDIKSolver(mesh, [{ target: 11, effector: 10, links, iteration: 100 }]);
const tip = new Vector3();
for (const [set, seed, lo, hi] of [['near', 1, 0.5, 5], ['far', 2, 5, 9.5]]) {
  const ts = targets(seed, n, lo, hi);
  let best = Infinity, ok = 0;
  for (let pass = 0; pass < 3; pass++) {
    ok = 0;
    const t0 = process.hrtime.bigint();
    for (const t of ts) {
      for (let k = 0; k <= 10; k++) bones[k].quaternion.identity();
      bones[0].updateMatrixWorld(true);
      target.position.copy(t);
      target.updateMatrixWorld(true);
      solver.update();
      tip.setFromMatrixPosition(bones[10].matrixWorld);
      if (tip.distanceTo(t) < 0.01) ok++;
    }
    best = Math.min(best, Number(process.hrtime.bigint() - t0) / 1e9);
  }
  console.log(`RESULT threejs_ccd_${set} ${(n / best).toFixed(0)} ${(100 * ok / n).toFixed(2)}`);
}
