// `osteon view --screenshot` and `osteon demo`: pictures made with headless Chromium.
import { it } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readFileSync } from 'node:fs';
import path from 'node:path';
import { execFileSync, spawn } from 'node:child_process';
import { inflateSync } from 'node:zlib';
import { missing, data, tempDir, osteon, BIN, CHROMIUM } from './harness.mjs';

const skip = missing();

/** Width, height, and the number of distinct RGB colours of an 8-bit RGBA/RGB PNG. */
function png(file) {
  const b = readFileSync(file);
  assert.equal(b.subarray(0, 8).toString('hex'), '89504e470d0a1a0a');
  let at = 8, w = 0, h = 0, type = 0;
  const idat = [];
  while (at < b.length) {
    const len = b.readUInt32BE(at), kind = b.toString('ascii', at + 4, at + 8), d = b.subarray(at + 8, at + 8 + len);
    if (kind === 'IHDR') { w = d.readUInt32BE(0); h = d.readUInt32BE(4); assert.equal(d[8], 8); type = d[9]; }
    if (kind === 'IDAT') idat.push(d);
    at += 12 + len;
  }
  const bpp = type === 6 ? 4 : 3, stride = w * bpp;
  const raw = inflateSync(Buffer.concat(idat));
  const img = Buffer.alloc(h * stride);
  for (let y = 0; y < h; y++) {
    const f = raw[y * (stride + 1)], row = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? img[y * stride + x - bpp] : 0, up = y ? img[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y ? img[(y - 1) * stride + x - bpp] : 0;
      const p = a + up - c, pa = Math.abs(p - a), pb = Math.abs(p - up), pc = Math.abs(p - c);
      const pred = [0, a, up, (a + up) >> 1, pa <= pb && pa <= pc ? a : pb <= pc ? up : c][f];
      img[y * stride + x] = (row[x] + pred) & 255;
    }
  }
  const colours = new Set();
  // Pixels of the clay body and the skeleton: red well above blue (the floor and the
  // background are grey-blue), and where their centre is.
  let warm = 0, cx = 0, cy = 0;
  for (let i = 0; i < img.length; i += bpp) {
    colours.add(img.readUIntBE(i, 3));
    if (img[i] > img[i + 2] + 20 && img[i] > 60) {
      warm++;
      cx += (i / bpp) % w;
      cy += Math.floor(i / bpp / w);
    }
  }
  return { w, h, colours: colours.size, warm, centre: warm ? [cx / warm / w, cy / warm / h] : null };
}

it('osteon view --screenshot draws delta mush as the core skins the frame shown', { skip: skip || false }, () => {
  // The twist at 0.9 s: LBS and delta mush pinch the middle (the core's delta mush
  // does not undo the collapse), DQS keeps it round: fewer body pixels.
  const dir = tempDir();
  const twist = path.join(dir, 'twist.glb');
  osteon('example', 'twist', twist);
  const body = (method) => {
    const out = path.join(dir, `${method}.png`);
    execFileSync(BIN, ['view', twist, '--screenshot', out, '--time', '0.9', '--size', '480x320', '--method', method], { stdio: 'pipe', env: { ...process.env, OSTEON_CHROMIUM: CHROMIUM } });
    return png(out).warm;
  };
  const [dqs, mush, direct] = [body('dqs'), body('delta-mush'), body('direct-delta-mush')];
  assert.ok(mush < 0.93 * dqs && direct < 0.93 * dqs, `body pixels: delta mush ${mush}, direct ${direct}, DQS ${dqs}`);
  assert.ok(mush > 0.5 * dqs, `delta mush ${mush} against DQS ${dqs}: the body is drawn`);
});

it('osteon view --screenshot renders a frame into a PNG', { skip: skip || false }, () => {
  const dir = tempDir();
  const twist = path.join(dir, 'twist.glb'), out = path.join(dir, 'shot.png');
  osteon('example', 'twist', twist);
  execFileSync(BIN, ['view', twist, '--screenshot', out, '--time', '0.5', '--size', '640x360', '--method', 'side'], { stdio: 'pipe', env: { ...process.env, OSTEON_CHROMIUM: CHROMIUM } });
  const p = png(out);
  assert.deepEqual([p.w, p.h], [640, 360]);
  assert.ok(p.colours > 100, `${p.colours} colours`);
  assert.ok(!existsSync(`${out}.tmp`));
  // The time is the frame shown: the bind pose and the full twist differ.
  const shotAt = (t) => {
    const f = path.join(dir, `t${t}.png`);
    execFileSync(BIN, ['view', twist, '--screenshot', f, '--time', String(t), '--size', '320x200'], { stdio: 'pipe', env: { ...process.env, OSTEON_CHROMIUM: CHROMIUM } });
    return readFileSync(f);
  };
  assert.ok(!shotAt(0).equals(shotAt(1)), 'the screenshots at 0 s and 1 s are the same');
});

it('a screenshot late in a walk shows the walker where it is then', { skip: skip || !data('bvh', 'cmu_01_03.bvh') }, () => {
  const dir = tempDir();
  const cmu = data('bvh', 'cmu_01_03.bvh');
  for (const t of ['0', '8', '37']) {
    const out = path.join(dir, `walk${t}.png`);
    execFileSync(BIN, ['view', cmu, '--screenshot', out, '--time', t, '--size', '320x200'], { stdio: 'pipe', env: { ...process.env, OSTEON_CHROMIUM: CHROMIUM } });
    const p = png(out);
    assert.ok(p.warm > 300, `t = ${t} s: ${p.warm} pixels of the body in the picture`);
    // Framed where it is at that time: in the middle of the picture, not at an edge.
    const [x, y] = p.centre;
    assert.ok(x > 0.3 && x < 0.7 && y > 0.3 && y < 0.7, `t = ${t} s: the body's centre at ${p.centre}`);
  }
  // Past the end of the clip: an error, as fk and skin say, and no picture.
  const late = path.join(dir, 'late.png');
  let err = '';
  try {
    execFileSync(BIN, ['view', cmu, '--screenshot', late, '--time', '99'], { stdio: 'pipe', env: { ...process.env, OSTEON_CHROMIUM: CHROMIUM } });
  } catch (e) { err = String(e.stderr); }
  assert.match(err, /outside the clip/);
  assert.ok(!existsSync(late));
});

it('osteon view --screenshot without Chromium says so and writes nothing', { skip: skip || false }, () => {
  const dir = tempDir();
  const twist = path.join(dir, 'twist.glb'), out = path.join(dir, 'shot.png');
  osteon('example', 'twist', twist);
  let err = '';
  try {
    execFileSync(BIN, ['view', twist, '--screenshot', out], { stdio: 'pipe', env: { ...process.env, OSTEON_CHROMIUM: path.join(dir, 'no-such-chromium') } });
  } catch (e) { err = String(e.stderr); }
  assert.match(err, /no-such-chromium/);
  assert.ok(!existsSync(out));
});

it('osteon demo writes a rigged walker and its picture', { skip: skip || false }, () => {
  const dir = tempDir();
  execFileSync(BIN, ['demo', '--dir', dir, '--no-serve', '--no-open'], { stdio: 'pipe', env: { ...process.env, OSTEON_CHROMIUM: CHROMIUM } });
  const info = osteon('info', path.join(dir, 'demo.glb'));
  assert.match(info, /walk/);
  const p = png(path.join(dir, 'demo.png'));
  assert.deepEqual([p.w, p.h], [1280, 720]);
  assert.ok(p.colours > 100);
});

it('osteon demo prints its URL, serves the demo, and stops on Ctrl-C', { skip: skip || false }, async () => {
  const dir = tempDir();
  const child = spawn(BIN, ['demo', '--dir', dir, '--no-open'], { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, OSTEON_CHROMIUM: CHROMIUM } });
  const url = await new Promise((resolve, reject) => {
    let out = '';
    child.stdout.on('data', (d) => { out += d; const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//); if (m) resolve(m[0]); });
    child.on('exit', (code) => reject(new Error(`osteon demo exited (${code}) before printing its URL`)));
  });
  let scenes = [];
  for (let i = 0; i < 200 && !(scenes[0]?.status === 'ready'); i++) {
    scenes = await (await fetch(`${url}api/scenes`)).json();
    await new Promise((r) => setTimeout(r, 50));
  }
  assert.equal(scenes[0].name, 'demo.glb');
  assert.equal(scenes[0].status, 'ready');
  // Serving once its picture is written; Ctrl-C then stops it cleanly.
  for (let i = 0; i < 600 && !existsSync(path.join(dir, 'demo.png')); i++) await new Promise((r) => setTimeout(r, 50));
  assert.ok(existsSync(path.join(dir, 'demo.png')));
  await new Promise((r) => setTimeout(r, 300));
  const code = await new Promise((resolve) => { child.on('exit', (c) => resolve(c)); child.kill('SIGINT'); });
  assert.equal(code, 0);
});
