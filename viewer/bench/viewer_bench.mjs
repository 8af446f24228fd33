// Viewer benchmark (not a test): time from `osteon view` to the first rendered frame of
// cmu_01_03.bvh with its generated body, and frames per second while playing a
// ~100k-vertex character, in headless Chromium with software WebGL (SwiftShader).
//   node viewer/bench/viewer_bench.mjs [first]    (make bench-viewer; `first`: the
//                                                 first-frame figure only)
import { spawn } from 'node:child_process';
import path from 'node:path';
import { existsSync } from 'node:fs';
import { BIN, data, tempDir, osteon, launch } from '../test/harness.mjs';

const cmu = data('bvh', 'cmu_01_03.bvh');
if (!cmu || !existsSync(BIN)) {
  console.log('needs the real data (OSTEON_DATA) and the built osteon (make build)');
  process.exit(1);
}
const median = (a) => [...a].sort((x, y) => x - y)[Math.floor(a.length / 2)];

/**
 * ms from spawning `osteon view` to the page's first frame with the character drawn,
 * in a browser tab already open (as a user's is); and from the page's navigation.
 */
async function firstFrame(browser, file) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  const t0 = Date.now();
  const child = spawn(BIN, ['view', '--no-open', file], { stdio: ['ignore', 'pipe', 'ignore'] });
  const url = await new Promise((resolve) => {
    let out = '';
    child.stdout.on('data', (d) => { out += d; const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//); if (m) resolve(m[0]); });
  });
  await page.goto(url);
  await page.waitForFunction(() => window.osteon?.firstFrame !== null, null, { timeout: 60000 });
  const [at, origin] = await page.evaluate(() => [window.osteon.firstFrame, performance.timeOrigin]);
  await page.close();
  child.kill('SIGINT');
  return [at - t0, at - origin];
}

async function fps(browser, file, seconds) {
  const child = spawn(BIN, ['view', '--no-open', file], { stdio: ['ignore', 'pipe', 'ignore'] });
  const url = await new Promise((resolve) => {
    let out = '';
    child.stdout.on('data', (d) => { out += d; const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//); if (m) resolve(m[0]); });
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
  await page.goto(url);
  await page.waitForFunction(() => window.osteon?.firstFrame !== null, null, { timeout: 120000 });
  const vertices = await page.evaluate(() => window.osteon.state.scenes[0].meta.mesh.vertices);
  await page.waitForTimeout(1000);
  const n0 = await page.evaluate(() => window.osteon.frames());
  await page.waitForTimeout(seconds * 1000);
  const n1 = await page.evaluate(() => window.osteon.frames());
  await page.close();
  child.kill('SIGINT');
  return { vertices, fps: (n1 - n0) / seconds };
}

const browser = await launch();
const runs = [];
for (let i = 0; i < 7; i++) runs.push(await firstFrame(browser, cmu));
const total = runs.map((r) => r[0]), page = runs.map((r) => r[1]);
console.log(`first frame, cmu_01_03.bvh + generated body, from \`osteon view\`: median ${median(total).toFixed(0)} ms, best ${Math.min(...total).toFixed(0)} ms; from the page's navigation: median ${median(page).toFixed(0)} ms (${runs.length} runs, browser already open)`);

if (process.argv[2] === 'first') {
  await browser.close();
  process.exit(0);
}

// A ~100k-vertex character: a fine body around the CMU skeleton, rigged by bone heat.
const dir = tempDir();
const body = path.join(dir, 'body.obj'), big = path.join(dir, 'big.glb');
osteon('body', cmu, '--resolution', '200', '-o', body);
osteon('rig', body, cmu, '--method', 'heat', '-o', big);
for (const [name, file] of [['cmu_01_03.bvh + generated body', cmu], ['fine body', big]]) {
  const r = await fps(browser, file, 5);
  console.log(`playing ${name} (${r.vertices} vertices, 1280x720, shadows): ${r.fps.toFixed(1)} frames/s`);
}
await browser.close();
