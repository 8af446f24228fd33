// The viewer in a real browser: Debian's headless Chromium with SwiftShader WebGL,
// driven by playwright-core, against `osteon view` on real files and on the built-in
// twisted cylinder. Joint positions are checked against `osteon fk` (the CLI), GPU
// skinning against the core's CPU kernels.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { missing, data, tempDir, osteon, launch, withPage, shot, scrub } from './harness.mjs';

const skip = missing();
if (skip) console.log(`# viewer tests skipped: ${skip}`);
const cmu = data('bvh', 'cmu_01_03.bvh');
const meshes = data('mesh');
const games105 = ['walk_forward', 'walk_and_turn_left', 'run_forward', 'idle'].map((n) => data('bvh', `games105_${n}.bvh`));
if (!skip && !cmu) console.log('# real data missing (OSTEON_DATA): the real-file viewer tests are skipped');

const JOINT_RGB = [0xff, 0x88, 0x00];
const near = (px, rgb, tol) => rgb.every((c, i) => Math.abs(px[i] - c) <= tol);

/** Waits until scene s shows clip c (named `name`) in full: its index is set before
 * its data has come. */
function clipShown(page, s, c, name) {
  return page.waitForFunction(([s, c, name]) => {
    const sc = window.osteon.state.scenes[s];
    return sc.clipIndex === c && sc.clip?.name === name && !sc.clip.partial;
  }, [s, c, name]);
}

/** How far apart two vertex arrays (3V) are at worst, one coordinate at a time, and the
 * diagonal of the second's box. */
function apart(gpu, cpu) {
  assert.equal(gpu.length, cpu.length);
  const b = [Infinity, Infinity, Infinity, -Infinity, -Infinity, -Infinity];
  for (let i = 0; i < cpu.length; i++) { b[i % 3] = Math.min(b[i % 3], cpu[i]); b[3 + (i % 3)] = Math.max(b[3 + (i % 3)], cpu[i]); }
  let worst = 0;
  for (let i = 0; i < cpu.length; i++) worst = Math.max(worst, Math.abs(gpu[i] - cpu[i]));
  return { worst, diag: Math.hypot(b[3] - b[0], b[4] - b[1], b[5] - b[2]) };
}

describe('viewer', { skip: skip || false }, () => {
  let browser, dir, twist;
  before(async () => {
    browser = await launch();
    dir = tempDir();
    twist = path.join(dir, 'twist.glb');
    osteon('example', 'twist', twist);
  });
  after(async () => { await browser?.close(); });

  it('loads with no console error, draws something, and the skeleton where the core says the joints are', { skip: !cmu }, async () => {
    await withPage(browser, [cmu], async ({ v, page }) => {
      // Not blank: many colours over a grid of samples.
      const { width, height } = await page.evaluate(() => window.osteon.camera());
      const grid = [];
      for (let y = 5; y < height; y += 10) for (let x = 5; x < width; x += 10) grid.push([x, y]);
      const colours = new Set((await page.evaluate((g) => window.osteon.pixels(g), grid)).map((p) => p.join(',')));
      assert.ok(colours.size > 20, `only ${colours.size} colours: a blank canvas?`);

      // Joints only, at t = 2 s: the frame the page shows, its joints from `osteon fk`.
      await page.selectOption('#display', 'none');
      await scrub(page, 2.0);
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      const f = await page.evaluate(() => window.osteon.frameOf(0));
      assert.equal(f, Math.floor(2.0 / meta.clips[0].frameTime + 1e-6));
      const rows = osteon('fk', cmu, '--frame', String(f), '--format', 'csv').trim().split('\n').slice(1);
      const fk = new Map(rows.map((r) => { const [n, x, y, z] = r.split(','); return [n, [Number(x), Number(y), Number(z)]]; }));
      const cam = await page.evaluate(() => window.osteon.camera());
      const off = await page.evaluate(() => window.osteon.offset(0));
      const m = cam.viewProjection;
      const project = ([x, y, z]) => {
        const p = [x + off[0], y + off[1], z + off[2]];
        const c = [0, 1, 2, 3].map((r) => m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
        return [(c[0] / c[3] * 0.5 + 0.5) * cam.width, (1 - (c[1] / c[3] * 0.5 + 0.5)) * cam.height];
      };
      const joints = meta.joints.filter((j) => !j.endSite);
      assert.equal(joints.length, 31);
      const screen = joints.map((j) => project(fk.get(j.name)));
      for (const [i, [sx, sy]] of screen.entries()) {
        assert.ok(sx > 0 && sy > 0 && sx < cam.width && sy < cam.height, `${joints[i].name} off screen`);
      }
      // The same check must fail away from the joints: beside the root, above the head.
      const [rx, ry] = project(fk.get('Hips'));
      const px = await page.evaluate((p) => window.osteon.pixels(p), [...screen, [rx + 40, ry - 200]]);
      for (const [i, p] of screen.entries()) {
        assert.ok(near(px[i], JOINT_RGB, 40), `${joints[i].name} at (${p[0].toFixed(1)}, ${p[1].toFixed(1)}): ${px[i]}, not the joint colour`);
      }
      const away = px[screen.length];
      assert.ok(!near(away, JOINT_RGB, 40), `joint colour away from every joint: ${away}`);
    });
  });

  it('plays, and shows the same picture for the same time', { skip: !cmu }, async () => {
    await withPage(browser, [cmu], async ({ v, page }) => {
      await scrub(page, 1.0);
      const a = await shot(page);
      await page.click('#play');
      await page.waitForTimeout(600);
      await page.click('#play');
      const t = await page.evaluate(() => window.osteon.state.time);
      assert.ok(t > 1.1, `time ${t} after playing 0.6 s`);
      const b = await shot(page);
      assert.notDeepEqual(a, b, 'playing did not change the picture');
      await scrub(page, 2.5);
      const c1 = await shot(page);
      await scrub(page, 0.3);
      await scrub(page, 2.5);
      const c2 = await shot(page);
      assert.ok(c1.equals(c2), 'two pictures at t = 2.5 s differ');
      assert.ok(!c1.equals(a));
      assert.match(await page.locator('#clock').textContent(), /frame 300 \/ 4510/);
      // Keyboard: an arrow steps one frame.
      await page.locator('#view canvas').click({ position: { x: 5, y: 5 } });
      await page.keyboard.press('ArrowRight');
      await page.evaluate(() => window.osteon.render());
      assert.equal(await page.evaluate(() => window.osteon.frameOf(0)), 301);
    });
  });

  it('LBS and DQS agree in the bind pose and differ on the twisted cylinder', async () => {
    await withPage(browser, [twist], async ({ v, page }) => {
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      assert.equal(meta.clips[0].name, 'twist');
      const end = meta.clips[0].duration, last = meta.clips[0].frames - 1;
      const pictures = {};
      for (const method of ['lbs', 'dqs']) {
        await page.selectOption('#method', method);
        for (const t of [0, end]) {
          await scrub(page, t);
          pictures[`${method}${t}`] = await shot(page);
        }
      }
      assert.ok(pictures.lbs0.equals(pictures.dqs0), 'LBS and DQS differ in the bind pose');
      assert.ok(!pictures[`lbs${end}`].equals(pictures[`dqs${end}`]), 'LBS and DQS look the same twisted 180 degrees');
      // The middle ring on the GPU: LBS collapses it to the axis, DQS keeps its radius.
      const rest = new Float32Array(await (await fetch(`${v.url}api/scene/0/mesh`)).arrayBuffer(), 0, 3 * meta.mesh.vertices);
      const radius = (p) => {
        let r = 0, n = 0;
        for (let i = 0; i < p.length / 3; i++) if (Math.abs(rest[3 * i + 1] - 1) < 1e-4 && Math.hypot(rest[3 * i], rest[3 * i + 2]) > 0.1) {
          r += Math.hypot(p[3 * i], p[3 * i + 2]); n++;
        }
        assert.ok(n >= 16);
        return r / n;
      };
      await scrub(page, end);
      assert.equal(await page.evaluate(() => window.osteon.frameOf(0)), last);
      const lbs = await page.evaluate(() => window.osteon.readback(0, 0));
      const dqs = await page.evaluate(() => window.osteon.readback(0, 1));
      assert.ok(radius(lbs) < 1e-3, `LBS middle radius ${radius(lbs)}`);
      assert.ok(Math.abs(radius(dqs) - 0.25) < 1e-3, `DQS middle radius ${radius(dqs)}`);
      await scrub(page, 0);
      const lbs0 = await page.evaluate(() => window.osteon.readback(0, 0));
      const dqs0 = await page.evaluate(() => window.osteon.readback(0, 1));
      for (let i = 0; i < rest.length; i++) {
        assert.ok(Math.abs(lbs0[i] - rest[i]) < 1e-5 && Math.abs(dqs0[i] - rest[i]) < 1e-5, `bind pose moved at ${i}`);
      }
    });
  });

  it('skins on the GPU as the core does on the CPU, within 1e-4 of the diagonal', async () => {
    const files = [twist];
    if (meshes) files.push(path.join(meshes, 'Fox.glb'), path.join(meshes, 'RiggedFigure.glb'), path.join(meshes, 'SimpleSkin.gltf'), cmu);
    await withPage(browser, files, async ({ v, page }) => {
      const list = await (await fetch(`${v.url}api/scenes`)).json();
      assert.equal(list.length, files.length);
      // CoR shown: the page fetches the centres of rotation it needs.
      await page.evaluate(() => window.osteon.setMethod('cor'));
      let compared = 0;
      for (let s = 0; s < files.length; s++) {
        const meta = await (await fetch(`${v.url}api/scene/${s}`)).json();
        for (let c = 0; c < meta.clips.length; c++) {
          if (c > 0) await page.locator('.clip-menu').nth(s).selectOption(String(c));
          await clipShown(page, s, c, meta.clips[c].name);
          const clip = meta.clips[c];
          for (const frac of [0, 0.37, 0.81]) {
            const t = frac * clip.duration;
            await scrub(page, t);
            const f = await page.evaluate((s) => window.osteon.frameOf(s), s);
            for (const [method, name] of [[0, 'lbs'], [1, 'dqs'], [2, 'cor']]) {
              const gpu = await page.evaluate(([s, m]) => window.osteon.readback(s, m), [s, method]);
              const cpu = new Float32Array(await (await fetch(`${v.url}api/scene/${s}/clip/${c}/skinned/${f}?method=${name}`)).arrayBuffer());
              assert.equal(gpu.length, cpu.length);
              // The diagonal of this frame's skinned mesh.
              const b = [Infinity, Infinity, Infinity, -Infinity, -Infinity, -Infinity];
              for (let i = 0; i < cpu.length; i++) { b[i % 3] = Math.min(b[i % 3], cpu[i]); b[3 + (i % 3)] = Math.max(b[3 + (i % 3)], cpu[i]); }
              const diag = Math.hypot(b[3] - b[0], b[4] - b[1], b[5] - b[2]);
              let worst = 0;
              for (let i = 0; i < cpu.length; i += 3) {
                worst = Math.max(worst, Math.hypot(gpu[i] - cpu[i], gpu[i + 1] - cpu[i + 1], gpu[i + 2] - cpu[i + 2]));
              }
              assert.ok(worst <= 1e-4 * diag, `${meta.name} ${clip.name} frame ${f} ${name}: ${worst} > 1e-4 of ${diag}`);
              compared++;
            }
          }
        }
      }
      assert.ok(compared >= 18, `${compared} comparisons`);
    });
  });

  it('morphs on the GPU before skinning as the core does, plays the weights, and holds a slider', async () => {
    const shapes = path.join(dir, 'blendshapes.glb');
    osteon('example', 'blendshapes', shapes);
    const files = [shapes];
    if (meshes) {
      const seq = path.join(dir, 'fox_walk_sequence.glb');
      osteon('bake', path.join(meshes, 'Fox.glb'), '--clip', 'Walk', '-o', seq);
      // And a folder of OBJ files: a sequence too.
      const objs = path.join(dir, 'fox_walk_obj');
      osteon('bake', path.join(meshes, 'Fox.glb'), '--clip', 'Walk', '--fps', '12', '-o', objs);
      // And a PC2 point cache, its rest mesh (the Fox unposed) beside it as x.obj.
      const pc2 = path.join(dir, 'fox_walk.pc2');
      osteon('bake', path.join(meshes, 'Fox.glb'), '--clip', 'Walk', '--fps', '12', '-o', pc2);
      osteon('skin', path.join(meshes, 'Fox.glb'), '--clip', 'none', '-o', path.join(dir, 'fox_walk.obj'));
      files.push(path.join(meshes, 'SimpleMorph.gltf'), seq, objs, pc2);
    }
    // The sequences were sampled at 12 fps, and play at that rate.
    await withPage(browser, [...files, '--fps', '12'], async ({ v, page }) => {
      let compared = 0;
      for (let s = 0; s < files.length; s++) {
        const meta = await (await fetch(`${v.url}api/scene/${s}`)).json();
        assert.ok(meta.mesh.morph, `${meta.name}: morph targets served`);
        const c = meta.clips.findIndex((x) => x.weights);
        assert.ok(c >= 0, `${meta.name}: a clip with weights`);
        if (c > 0) await page.locator('.clip-menu').nth(s).selectOption(String(c));
        await clipShown(page, s, c, meta.clips[c].name);
        for (const frac of [0.2, 0.55, 1]) {
          await scrub(page, frac * meta.clips[c].duration);
          const f = await page.evaluate((s) => window.osteon.frameOf(s), s);
          const gpu = await page.evaluate((s) => window.osteon.readback(s, 0), s);
          const cpu = new Float32Array(await (await fetch(`${v.url}api/scene/${s}/clip/${c}/skinned/${f}?method=lbs`)).arrayBuffer());
          const { worst, diag } = apart(gpu, cpu);
          assert.ok(worst <= 1e-4 * diag, `${meta.name} frame ${f}: ${worst} > 1e-4 of ${diag}`);
          compared++;
        }
      }
      assert.ok(compared >= 3);
      if (meshes) {
        // The PC2 plays its own points at 12 fps (--fps): sample k at k / 12 s, read
        // from the file here.
        const s = files.length - 1;
        const meta = await (await fetch(`${v.url}api/scene/${s}`)).json();
        const bytes = readFileSync(files[s]);
        const points = bytes.readInt32LE(16);
        const c = meta.clips.findIndex((x) => x.weights);
        for (const k of [0, 3, 7]) {
          const f = Math.round(k / 12 / meta.clips[c].frameTime);
          assert.ok(Math.abs(f * meta.clips[c].frameTime - k / 12) < 1e-9, `frame ${f} is sample ${k}`);
          const cpu = new Float32Array(await (await fetch(`${v.url}api/scene/${s}/clip/${c}/skinned/${f}?method=lbs`)).arrayBuffer());
          assert.equal(cpu.length, 3 * points);
          const file = new Float32Array(bytes.buffer.slice(bytes.byteOffset + 32 + 12 * points * k, bytes.byteOffset + 32 + 12 * points * (k + 1)));
          const { worst, diag } = apart(file, cpu);
          assert.ok(worst <= 1e-5 * diag, `PC2 sample ${k}: ${worst} > 1e-5 of ${diag}`);
        }
      }
      // The sliders: one a target, following the clip; one moved holds its target.
      await page.locator('.scene-name').nth(0).click();
      assert.equal(await page.locator('#morphs input').count(), 2);
      await scrub(page, 1);
      const before = await page.evaluate(() => window.osteon.morph(0));
      assert.deepEqual(before.names, ['bulge', 'taper']);
      assert.ok(Math.abs(before.weights[0] - 1) < 1e-6, `bulge at the end of the bend: ${before.weights}`);
      await page.locator('#morphs input').nth(1).fill('0.8');
      await page.evaluate(() => window.osteon.render());
      const held = await page.evaluate(() => window.osteon.morph(0));
      assert.ok(Math.abs(held.weights[1] - 0.8) < 1e-6, `taper held: ${held.weights}`);
      await scrub(page, 0.5);
      assert.ok(Math.abs((await page.evaluate(() => window.osteon.morph(0))).weights[1] - 0.8) < 1e-6);
      if (meshes) {
        // SimpleMorph (no skin): what is drawn is base + sum w_t dv_t, computed here
        // from the served targets, with a target held by hand.
        await page.evaluate(() => window.osteon.setMorph(1, 0, 0.25));
        const meta = await (await fetch(`${v.url}api/scene/1`)).json();
        const w = (await page.evaluate(() => window.osteon.morph(1))).weights;
        assert.equal(w[0], 0.25);
        const vcount = meta.mesh.vertices;
        const base = new Float32Array(await (await fetch(`${v.url}api/scene/1/mesh`)).arrayBuffer(), 0, 3 * vcount);
        const deltas = new Float32Array(await (await fetch(`${v.url}api/scene/1/morph`)).arrayBuffer(), 0, 3 * vcount * w.length);
        const gpu = await page.evaluate(() => window.osteon.readback(1, 0));
        for (let i = 0; i < 3 * vcount; i++) {
          let want = base[i];
          for (let t = 0; t < w.length; t++) want += w[t] * deltas[3 * vcount * t + i];
          assert.ok(Math.abs(gpu[i] - want) < 1e-5, `SimpleMorph ${i}: ${gpu[i]} vs ${want}`);
        }
      }
    });
  });

  it('deforms the mesh through a skinned lattice as the core does, and draws the lattice', async () => {
    const files = [twist];
    if (meshes) files.push(path.join(meshes, 'Fox.glb'));
    await withPage(browser, files, async ({ v, page }) => {
      assert.ok(await page.locator('#lattice-label').isVisible());
      await page.locator('#lattice').check();
      let compared = 0;
      for (let s = 0; s < files.length; s++) {
        const meta = await (await fetch(`${v.url}api/scene/${s}`)).json();
        assert.ok(meta.mesh.lattice, `${meta.name}: a lattice`);
        const c = meta.clips.length - 1;
        if (c > 0) await page.locator('.clip-menu').nth(s).selectOption(String(c));
        await clipShown(page, s, c, meta.clips[c].name);
        for (const frac of [0.3, 0.9]) {
          await scrub(page, frac * meta.clips[c].duration);
          const f = await page.evaluate((s) => window.osteon.frameOf(s), s);
          const gpu = await page.evaluate((s) => window.osteon.readback(s, 0), s);
          const cpu = new Float32Array(await (await fetch(`${v.url}api/scene/${s}/clip/${c}/skinned/${f}?method=lbs&lattice=1`)).arrayBuffer());
          const { worst, diag } = apart(gpu, cpu);
          assert.ok(worst <= 1e-4 * diag, `${meta.name} frame ${f}: ${worst} > 1e-4 of ${diag}`);
          compared++;
        }
        assert.ok(await page.evaluate((s) => window.osteon.state.scenes[s].cage.visible, s));
      }
      assert.ok(compared >= 2);
    });
  });

  it('raises wrinkles inside the bends of a walking body as the core does', async () => {
    const walker = path.join(dir, 'wrinkle_walker.bvh');
    osteon('example', 'walker', walker);
    await withPage(browser, [walker], async ({ v, page }) => {
      await page.waitForFunction(() => !window.osteon.state.scenes[0].meta.refining && window.osteon.loading() === 0, null, { timeout: 60000 });
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      assert.ok(meta.mesh.wrinkles >= 2, `${meta.mesh.wrinkles} wrinkles`);
      assert.ok(await page.locator('#wrinkles-label').isVisible());
      await page.locator('#wrinkles').check();
      let raised = 0;
      for (const frac of [0.1, 0.3, 0.5, 0.7, 0.9]) {
        await scrub(page, frac * meta.clips[0].duration);
        const f = await page.evaluate(() => window.osteon.frameOf(0));
        const gpu = await page.evaluate(() => window.osteon.readback(0, 0));
        const cpu = new Float32Array(await (await fetch(`${v.url}api/scene/0/clip/0/skinned/${f}?method=lbs&wrinkles=1`)).arrayBuffer());
        const plain = new Float32Array(await (await fetch(`${v.url}api/scene/0/clip/0/skinned/${f}?method=lbs`)).arrayBuffer());
        let worst = 0, moved = 0;
        for (let i = 0; i < cpu.length; i++) {
          worst = Math.max(worst, Math.abs(gpu[i] - cpu[i]));
          moved = Math.max(moved, Math.abs(cpu[i] - plain[i]));
        }
        assert.ok(worst <= 1e-4 * meta.bounds.max[1], `frame ${f}: ${worst}`);
        if (moved > 1e-3 * meta.bounds.max[1]) raised++;
      }
      assert.ok(raised >= 1, 'the folds rise somewhere in the walk');
    });
  });

  it('draws a generated body at once, weighted by distance, then settles on bone heat', async () => {
    const walker = path.join(dir, 'walker.bvh');
    osteon('example', 'walker', walker);
    await withPage(browser, [walker], async ({ v, page }) => {
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      assert.equal(meta.refining, false);
      assert.ok(meta.notes.some((n) => n.startsWith('weights by bone heat')), meta.notes.join('; '));
      const [first, settled, weights] = await page.evaluate(() => {
        const sc = window.osteon.state.scenes[0];
        return [window.osteon.firstFrame, performance.timeOrigin + sc.settledAt, Array.from(sc.mesh.weights)];
      });
      // The server starts bone heat when the page has drawn: the first frame had the
      // distance weights, and the page has the final ones now.
      assert.ok(settled > first, `${settled} <= ${first}`);
      const buf = await (await fetch(`${v.url}api/scene/0/mesh`)).arrayBuffer();
      const n = meta.mesh.vertices, k = meta.mesh.influences;
      assert.deepEqual(weights, Array.from(new Float32Array(buf, 4 * (6 + k) * n, k * n)));
    });
  });

  it('shows the error of a bad file dropped on the page, and goes on working', async () => {
    await withPage(browser, [twist], async ({ v, page }) => {
      const drop = (name, text) => page.evaluate(([name, text]) => {
        const dt = new DataTransfer();
        dt.items.add(new File([text], name));
        document.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
      }, [name, text]);
      await drop('bad.bvh', 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n');
      await page.waitForFunction(() => window.osteon.errors().length > 0);
      const shown = await page.evaluate(() => window.osteon.errors());
      assert.match(shown[0], /^bad\.bvh:4:\d+: /);
      assert.match(shown[0], /expected/);
      // Still working: a good file drops in as a second scene, and the timeline moves.
      const robot = path.join(tempDir(), 'robot.bvh');
      osteon('example', 'robot', robot);
      await drop('robot.bvh', readFileSync(robot, 'utf8'));
      await page.waitForFunction(() => window.osteon.state.scenes.length === 2, null, { timeout: 30000 });
      await scrub(page, 0.5);
      assert.ok(await page.evaluate(() => window.osteon.frameOf(1)) > 0);
      assert.ok(await page.locator('.scene-name', { hasText: 'robot.bvh' }).isVisible());
      // The server is alive and lists both.
      assert.equal((await (await fetch(`${v.url}api/scenes`)).json()).length, 2);
    }, (e) => /422/.test(e)); // the browser logs the refused upload
  });

  it('shows the joint tree, a joint\'s transforms and curves, and its weights', async () => {
    await withPage(browser, [twist], async ({ v, page }) => {
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      await scrub(page, meta.clips[0].duration);
      await page.click('.joint[data-joint="1"]');
      await page.waitForFunction(() => document.querySelector('#joint-info h3')?.textContent === 'bone1');
      const info = await page.locator('#joint-info').textContent();
      // Twisted 180 degrees about Y in the last frame: the local quaternion is (0, 1, 0, 0) up to sign.
      assert.match(info, /local rotation \(x y z w\)\s*0\.0000\s+-?1\.0000\s+0\.0000\s+-?0\.0000/);
      const before = await shot(page);
      await page.check('#heat');
      const after = await shot(page);
      assert.ok(!before.equals(after), 'the heat map changed nothing');
    });
  });

  it('shows files in other units at one size on demand', async () => {
    const robot = path.join(tempDir(), 'robot.bvh');
    osteon('example', 'robot', robot);
    await withPage(browser, [twist, robot], async ({ page }) => {
      const sizes = await page.evaluate(() => window.osteon.state.scenes.map((s) => s.size));
      assert.ok(Math.abs(sizes[0] / sizes[1] - 1) > 0.2, `sizes ${sizes}`);
      const before = await shot(page);
      assert.deepEqual(await page.evaluate(() => [window.osteon.scale(0), window.osteon.scale(1)]), [1, 1]);
      await page.check('#same-size');
      const k = await page.evaluate(() => window.osteon.scale(1));
      assert.ok(Math.abs(k - sizes[0] / sizes[1]) < 1e-9, `scale ${k}`);
      assert.equal(await page.evaluate(() => window.osteon.scale(0)), 1);
      assert.ok(!before.equals(await shot(page)));
    });
  });
  it('draws a glTF material\'s base colour texture', { skip: !meshes }, async () => {
    await withPage(browser, [path.join(meshes, 'Fox.glb')], async ({ page }) => {
      assert.ok(await page.evaluate(() => !!window.osteon.state.scenes[0].map), 'no texture on the Fox');
      await page.evaluate(() => { window.osteon.state.skeleton = false; });
      await page.selectOption('#display', 'shaded');
      const { width, height } = await page.evaluate(() => window.osteon.camera());
      const grid = [];
      for (let y = 3; y < height; y += 6) for (let x = 3; x < width; x += 6) grid.push([x, y]);
      const px = await page.evaluate((g) => window.osteon.pixels(g), grid);
      // The Fox's fur is orange: far redder than the viewer's clay (201, 180, 159).
      const orange = px.filter(([r, g, b]) => r > 1.35 * g && r > 2 * b && r > 60).length;
      assert.ok(orange > 30, `${orange} orange samples of ${px.length}`);
    });
  });

  it('follows a character that walks away, and lays walkers side by side by their paths', { skip: !cmu }, async () => {
    await withPage(browser, [cmu, cmu], async ({ v, page }) => {
      assert.equal(await page.evaluate(() => window.osteon.state.follow), true);
      assert.equal(await page.locator('#follow').isChecked(), true);
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      const [a, b] = await page.evaluate(() => [window.osteon.offset(0), window.osteon.offset(1)]);
      // The second walker starts past the whole path of the first along x.
      assert.ok(b[0] - a[0] >= meta.bounds.max[0] - meta.bounds.min[0], `offsets ${a} ${b}`);
    });
    await withPage(browser, [twist], async ({ page }) => {
      assert.equal(await page.evaluate(() => window.osteon.state.follow), false);
    });
  });
  it('selects the joint under a click by the core\'s bounding volumes, and draws them', async () => {
    const dir2 = tempDir();
    const walker = path.join(dir2, 'walker.bvh');
    osteon('example', 'walker', walker);
    await withPage(browser, [walker], async ({ v, page }) => {
      await page.selectOption('#display', 'none');
      await scrub(page, 0.5);
      await page.waitForFunction(() => window.osteon.loading() === 0);
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      // The top of the head and the lowest point of the feet, as the GPU skins them.
      const [head, foot] = await page.evaluate(() => {
        const o = window.osteon, p = o.readback(0, 0), c = o.camera(), off = o.offset(0), k = o.scale(0);
        let top = 0, low = 0;
        for (let i = 0; i < p.length / 3; i++) {
          if (p[3 * i + 1] > p[3 * top + 1]) top = i;
          if (p[3 * i + 1] < p[3 * low + 1]) low = i;
        }
        const m = c.viewProjection;
        return [top, low].map((i) => {
          const x = p[3 * i] * k + off[0], y = p[3 * i + 1] * k + off[1], z = p[3 * i + 2] * k + off[2];
          const w = m[3] * x + m[7] * y + m[11] * z + m[15];
          return [((m[0] * x + m[4] * y + m[8] * z + m[12]) / w + 1) / 2 * c.width, (1 - (m[1] * x + m[5] * y + m[9] * z + m[13]) / w) / 2 * c.height];
        });
      });
      const box = await page.locator('#view canvas').boundingBox();
      for (const [[x, y], names] of [[head, ['Head', 'Neck']], [foot, ['LeftFoot', 'LeftToe', 'LeftLeg', 'RightFoot', 'RightToe', 'RightLeg']]]) {
        // A pixel inside the silhouette, just below the topmost vertex / above the lowest.
        const py = names[0] === 'Head' ? y + 3 : y - 3;
        await page.evaluate(() => { window.osteon.state.joint = -1; });
        await page.mouse.click(box.x + x, box.y + py);
        await page.waitForFunction(() => window.osteon.state.joint >= 0, null, { timeout: 10000 });
        const j = await page.evaluate(() => window.osteon.state.joint);
        // The joint or its end site (heat gives end sites the tips of the body).
        assert.ok(names.some((n) => meta.joints[j].name.startsWith(n)), `clicked at ${names[0]}, selected ${meta.joints[j].name}`);
      }
      // Far off the body: nothing.
      const miss = await page.evaluate(() => window.osteon.pickAt(0, 2, 2));
      assert.equal(miss.joint, null);
      // The volumes drawn: a capsule for every joint that carries vertices.
      await page.check('#volumes');
      await page.waitForFunction(() => window.osteon.volumeCount(0) > 0, null, { timeout: 20000 });
      const drawn = await page.evaluate(() => window.osteon.volumeCount(0));
      assert.ok(drawn >= 15 && drawn <= meta.joints.length, `${drawn} capsules`);
    });
  });

  it('shows delta mush and direct delta mush as the core skins them on the CPU', async () => {
    const files = [twist];
    if (meshes) files.push(path.join(meshes, 'Fox.glb'));
    await withPage(browser, files, async ({ v, page }) => {
      await page.waitForFunction(() => window.osteon.loading() === 0);
      for (const [name, t] of [['delta-mush', 0.7], ['direct-delta-mush', 1.3]]) {
        await page.selectOption('#method', name);
        await scrub(page, t);
        for (let s = 0; s < files.length; s++) {
          await page.waitForFunction(([s, name]) => {
            const o = window.osteon, g = o.given(s);
            return g && g.method === name && g.frame === o.frameOf(s);
          }, [s, name], { timeout: 30000 });
          const f = await page.evaluate((s) => window.osteon.frameOf(s), s);
          const shown = await page.evaluate((s) => window.osteon.state.scenes[s].views.filter((v) => v.shaded.visible).map((v) => v.method), s);
          assert.deepEqual(shown, [3], `${name}: the view of the core's positions is the one drawn`);
          const gpu = await page.evaluate((s) => window.osteon.readback(s, 3), s);
          const url = (m) => `${v.url}api/scene/${s}/clip/0/skinned/${f}?method=${m}`;
          const cpu = new Float32Array(await (await fetch(url(name))).arrayBuffer());
          const { worst, diag } = apart(gpu, Array.from(cpu));
          assert.ok(worst < 1e-5 * diag, `${name}, scene ${s}, frame ${f}: the page ${worst} from the core (diagonal ${diag})`);
          // And it is not LBS: the smoothing moved the mesh.
          const lbs = new Float32Array(await (await fetch(url('lbs'))).arrayBuffer());
          assert.ok(apart(gpu, Array.from(lbs)).worst > 1e-3 * diag, `${name}, scene ${s}: drawn as LBS`);
        }
      }
      // With normals: positions then normals, unit length.
      const both = new Float32Array(await (await fetch(`${v.url}api/scene/0/clip/0/skinned/0?method=delta-mush&normals=1`)).arrayBuffer());
      const half = both.length / 2;
      for (let i = half; i < both.length; i += 3) {
        assert.ok(Math.abs(Math.hypot(both[i], both[i + 1], both[i + 2]) - 1) < 1e-3, `normal ${(i - half) / 3}`);
      }
      assert.equal((await fetch(`${v.url}api/scene/0/clip/0/skinned/0?method=mush`)).status, 400);
    });
  });

  it('puts the skin on springs as the core steps them, and takes them off', async () => {
    const dir2 = tempDir();
    const walker = path.join(dir2, 'walker.bvh');
    osteon('example', 'walker', walker);
    await withPage(browser, [walker], async ({ v, page }) => {
      await page.waitForFunction(() => window.osteon.loading() === 0);
      await page.check('#springs');
      await scrub(page, 1.0);
      await page.waitForFunction(() => window.osteon.springFrame(0) === window.osteon.frameOf(0), null, { timeout: 20000 });
      const f = await page.evaluate(() => window.osteon.frameOf(0));
      const gpu = await page.evaluate(() => window.osteon.readback(0, 0));
      // The core's LBS of the frame plus its springs' offsets (fetched anew: the server
      // keeps stepping from where it is).
      const lbs = new Float32Array(await (await fetch(`${v.url}api/scene/0/clip/0/skinned/${f}?method=lbs`)).arrayBuffer());
      const off = new Float32Array(await (await fetch(`${v.url}api/scene/0/clip/0/springs/${f}`)).arrayBuffer());
      const cpu = lbs.map((x, i) => x + off[i]);
      const { worst, diag } = apart(gpu, Array.from(cpu));
      assert.ok(worst < 1e-4 * diag, `GPU ${worst} from the core (diagonal ${diag})`);
      const moved = off.reduce((m, x) => Math.max(m, Math.abs(x)), 0);
      assert.ok(moved > 1e-5 * diag, `the walker's belly does not move on its springs (${moved})`);
      // Off: the plain skinning again.
      await page.uncheck('#springs');
      await page.evaluate(() => window.osteon.render());
      const plain = await page.evaluate(() => window.osteon.readback(0, 0));
      assert.ok(apart(plain, Array.from(lbs)).worst < 1e-4 * diag);
    });
  });

  it('drags a hand to a pixel by IK, keys the pose and downloads the clip as BVH', async () => {
    const dir2 = tempDir();
    const walker = path.join(dir2, 'walker.bvh');
    osteon('example', 'walker', walker);
    await withPage(browser, [walker], async ({ v, page }) => {
      await page.selectOption('#display', 'none');
      await scrub(page, 0.5);
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      const hand = meta.joints.findIndex((j) => j.name === 'LeftHand');
      const project = async () => page.evaluate((h) => {
        const o = window.osteon, c = o.camera(), p = o.joints(0), off = o.offset(0), k = o.scale(0);
        const m = c.viewProjection, x = p[3 * h] * k + off[0], y = p[3 * h + 1] * k + off[1], z = p[3 * h + 2] * k + off[2];
        const w = m[3] * x + m[7] * y + m[11] * z + m[15];
        return [((m[0] * x + m[4] * y + m[8] * z + m[12]) / w + 1) / 2 * c.width, (1 - (m[1] * x + m[5] * y + m[9] * z + m[13]) / w) / 2 * c.height];
      }, hand);
      const box = await page.locator('#view canvas').boundingBox();
      const [x0, y0] = await project();
      const goal = [x0 + 35, y0 - 25];
      await page.mouse.move(box.x + x0, box.y + y0);
      await page.mouse.down();
      await page.mouse.move(box.x + goal[0], box.y + goal[1], { steps: 6 });
      await page.mouse.up();
      await page.waitForFunction(() => window.osteon.posing() === 0);
      await page.evaluate(() => window.osteon.render());
      const [x1, y1] = await project();
      assert.ok(Math.hypot(x1 - goal[0], y1 - goal[1]) < 3, `the hand is at ${[x1, y1]}, the pointer at ${goal}`);
      // Set as a key, download the clip, read it back with the core.
      const f = await page.evaluate(() => window.osteon.frameOf(0));
      const shown = await page.evaluate((h) => window.osteon.joints(0).slice(3 * h, 3 * h + 3), hand);
      await page.fill('#key-span', '5');
      await page.click('#set-key');
      await page.waitForFunction(() => document.getElementById('set-key').disabled);
      const bvh = await (await fetch(`${v.url}api/scene/0/clip/0/bvh`)).text();
      const file = path.join(dir2, 'edited.bvh');
      writeFileSync(file, bvh);
      const rows = osteon('fk', file, '--frame', String(f), '--format', 'json');
      const got = JSON.parse(rows).positions[hand];
      for (let c = 0; c < 3; c++) assert.ok(Math.abs(got[c] - shown[c]) < 0.05, `frame ${f}: ${got} vs ${shown}`);
      // The character with the edited clip as GLB: the same hand, through glTF.
      const glb = Buffer.from(await (await fetch(`${v.url}api/scene/0/clip/0/glb`)).arrayBuffer());
      assert.equal(glb.subarray(0, 4).toString(), 'glTF');
      const gfile = path.join(dir2, 'edited.glb');
      writeFileSync(gfile, glb);
      const gpos = JSON.parse(osteon('fk', gfile, '--frame', String(f), '--format', 'json')).positions[hand];
      for (let c = 0; c < 3; c++) assert.ok(Math.abs(gpos[c] - shown[c]) < 0.05, `glTF frame ${f}: ${gpos} vs ${shown}`);
    });
  });

  it('turns a joint with the gizmo, and undoes turns, drags and keys', async () => {
    const dir2 = tempDir();
    const walker = path.join(dir2, 'walker.bvh');
    osteon('example', 'walker', walker);
    await withPage(browser, [walker], async ({ v, page }) => {
      await page.selectOption('#display', 'none');
      await scrub(page, 0.5);
      const meta = await (await fetch(`${v.url}api/scene/0`)).json();
      const arm = meta.joints.findIndex((j) => j.name === 'LeftArm');
      const hand = meta.joints.findIndex((j) => j.name === 'LeftHand');
      const joints = () => page.evaluate(() => window.osteon.joints(0));
      const at = (p, j) => [p[3 * j], p[3 * j + 1], p[3 * j + 2]];
      const near = (a, b, tol, what) => {
        for (let c = 0; c < 3; c++) assert.ok(Math.abs(a[c] - b[c]) < tol, `${what}: ${a} vs ${b}`);
      };
      const p0 = await joints();
      // 60 degrees about the scene's Z axis at the shoulder: the hand swings about it.
      const s = Math.sin(Math.PI / 6), c = Math.cos(Math.PI / 6);
      await page.evaluate(([j, q]) => window.osteon.turn(j, q), [arm, [0, 0, s, c]]);
      const p1 = await joints();
      const [sx, sy, sz] = at(p0, arm), [hx, hy, hz] = at(p0, hand);
      const d = [hx - sx, hy - sy, hz - sz];
      const want = [sx + (c * c - s * s) * d[0] - 2 * s * c * d[1], sy + 2 * s * c * d[0] + (c * c - s * s) * d[1], sz + d[2]];
      near(at(p1, hand), want, 1e-3, 'the turned hand');
      near(at(p1, arm), at(p0, arm), 1e-5, 'the shoulder stays');
      // The gizmo sits on the selected joint (the turn selected it).
      await page.check('#rotate');
      await page.evaluate(() => window.osteon.render());
      const g = await page.evaluate(() => window.osteon.gizmo());
      const off = await page.evaluate(() => window.osteon.offset(0)), k = await page.evaluate(() => window.osteon.scale(0));
      near(g, at(p1, arm).map((x, i) => x * k + off[i]), 1e-3, 'the gizmo');
      // A second turn goes on from the first: twice 60 degrees.
      await page.evaluate(([j, q]) => window.osteon.turn(j, q), [arm, [0, 0, s, c]]);
      const p2 = await joints();
      const want2 = [sx + Math.cos(2 * Math.PI / 3) * d[0] - Math.sin(2 * Math.PI / 3) * d[1], sy + Math.sin(2 * Math.PI / 3) * d[0] + Math.cos(2 * Math.PI / 3) * d[1], sz + d[2]];
      near(at(p2, hand), want2, 2e-3, 'two turns');
      // Undo, undo: the first turn, then the clip's own frame.
      await page.evaluate(() => window.osteon.undo());
      near(at(await joints(), hand), at(p1, hand), 1e-4, 'one undo');
      await page.evaluate(() => window.osteon.undo());
      const back = await joints();
      for (let j = 0; j < p0.length / 3; j++) near(at(back, j), at(p0, j), 1e-4, `joint ${j} after two undos`);
      assert.ok(await page.locator('#set-key').isDisabled());
      // A key set, then taken back: the served clip is the file's again.
      await page.evaluate(([j, q]) => window.osteon.turn(j, q), [arm, [0, 0, s, c]]);
      const f = await page.evaluate(() => window.osteon.frameOf(0));
      assert.ok(f >= 0);
      await page.click('#set-key');
      await page.waitForFunction(() => document.getElementById('set-key').disabled);
      const served = async () => {
        const file = path.join(dir2, `served-${Math.random()}.bvh`);
        writeFileSync(file, await (await fetch(`${v.url}api/scene/0/clip/0/bvh`)).text());
        return JSON.parse(osteon('fk', file, '--frame', String(f), '--format', 'json')).positions[hand];
      };
      near(await served(), at(p1, hand), 0.05, 'the key');
      await page.keyboard.press('Control+KeyZ');
      await page.waitForFunction(() => !document.getElementById('set-key').disabled);
      near(await served(), at(p0, hand), 0.05, 'the key taken back');
    });
  });

  it('steers a character by motion matching: W walks away from the camera, D goes right, Shift runs', { skip: !games105[0] }, async () => {
    await withPage(browser, ['--steer', ...games105], async ({ page }) => {
      await page.waitForFunction(() => window.osteon.steps() > 3, null, { timeout: 30000 });
      const root = async () => (await page.evaluate(() => window.osteon.joints(0))).slice(0, 3);
      const fwd = await page.evaluate(() => window.osteon.forward());
      const flat = (v) => { const l = Math.hypot(v[0], v[2]); return [v[0] / l, v[2] / l]; };
      const [fx, fz] = flat(fwd);
      // Keys held for `seconds` of the steered clock (frames drawn at 60 a second), not
      // of the wall's: a busy machine draws fewer frames a second and gives up motion
      // it falls behind on (a wall-clock hold once moved the root 0.39 m for 2.5 s).
      const hold = async (keys, seconds) => {
        const a = await root();
        const f0 = await page.evaluate(() => window.osteon.steeredFrames());
        for (const k of keys) await page.keyboard.down(k);
        await page.waitForFunction((f) => window.osteon.steeredFrames() >= f,
          f0 + Math.round(seconds * 60), { timeout: 180000 });
        for (const k of keys) await page.keyboard.up(k);
        const b = await root();
        return [b[0] - a[0], b[2] - a[2]];
      };
      // W: away from the camera, at a walk (games105 is in metres: about 1.3 m/s).
      const w = await hold(['w'], 2.5);
      const dw = Math.hypot(...w);
      assert.ok(dw > 0.8, `W moved the root ${dw.toFixed(2)} m`);
      assert.ok((w[0] * fx + w[1] * fz) / dw > 0.8, `W went ${w}, the camera looks along ${[fx, fz]}`);
      // D: to the right of the view (the captures only turn left: the right turns are
      // their mirror images).
      const d = await hold(['d'], 3);
      const dd = Math.hypot(...d);
      assert.ok(dd > 0.8 && (d[0] * -fz + d[1] * fx) / dd > 0.5, `D went ${d}`);
      // Shift+W runs: further in the same time than walking.
      await hold(['w'], 1.5);
      const walked = Math.hypot(...(await hold(['w'], 1.5)));
      await hold(['Shift', 'w'], 1.5);
      const ran = Math.hypot(...(await hold(['Shift', 'w'], 1.5)));
      assert.ok(ran > 1.3 * walked, `ran ${ran.toFixed(2)} m, walked ${walked.toFixed(2)} m in 1.5 s`);
      // The camera followed: the character is still in view.
      assert.ok(await page.evaluate(() => window.osteon.steps()) > 20);
    });
  });
});
