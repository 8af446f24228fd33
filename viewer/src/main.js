// The osteon viewer page. It asks the server (the Rust core) for scenes, draws each
// character with GPU skinning from the core's palettes, and drives the timeline, the
// joint panel and file drops. No animation math here: a time becomes a frame index,
// and the frame's data come from the core.
import * as THREE from 'three';
import * as api from './api.js';
import { controlTexture, morphTexture, paletteTexture, setControlFrame, setMorphWeights, setPaletteFrame, skinMaterial, skinUniforms, skinnedGeometry } from './skinning.js';
import { SkeletonView } from './skeleton.js';
import { jointTree, jointInfo, plotChannels } from './panel.js';
import { gpuSkin } from './readback.js';
import { Stage } from './stage.js';
import { Posing } from './posing.js';
import { Gizmo } from './gizmo.js';
import { Volumes, clickToPick, pickAt } from './volumes.js';
import { Steering } from './steering.js';

const params = new URLSearchParams(location.search);
const SCREENSHOT = params.get('screenshot') === '1';
if (SCREENSHOT) {
  document.body.classList.add('screenshot');
  const [w, h] = [Number(params.get('width')) || 0, Number(params.get('height')) || 0];
  if (w && h) document.documentElement.style.cssText = `--shot-w: ${w}px; --shot-h: ${h}px`;
}
const $ = (id) => document.getElementById(id);

// ---- the stage ---------------------------------------------------------------------
const stage = new Stage($('view'), { screenshot: SCREENSHOT, quality: params.get('quality') });
const { renderer, world, camera, controls } = stage;
controls.addEventListener('change', () => redraw());

// ---- state -----------------------------------------------------------------------
const state = {
  scenes: [], // see addScene
  selected: 0, // index into scenes
  joint: -1,
  time: 0,
  playing: !SCREENSHOT,
  speed: 1,
  loop: true,
  display: params.get('display') || 'shaded', // shaded | wireframe | both | none
  skeleton: params.get('skeleton') !== '0',
  method: params.get('method') || 'lbs', // lbs | dqs | cor | delta-mush | direct-delta-mush | side
  heat: false,
  wrinkles: false,
  volumes: false,
  springs: false,
  lattice: false,
  follow: false,
  sameSize: false,
  ikMethod: 'fabrik',
  pins: [], // joints of the selected scene the dragged chains stop at
};

function showError(message) {
  const item = document.createElement('div');
  item.className = 'error';
  item.textContent = message;
  const close = document.createElement('button');
  close.textContent = '×';
  close.title = 'dismiss';
  close.onclick = () => item.remove();
  item.prepend(close);
  $('errors').append(item);
}

// ---- scenes ----------------------------------------------------------------------
/** The character's own size: its bind mesh's diagonal (or its skeleton's, in frame 0). */
function characterSize(mesh, clip, joints) {
  const box = new THREE.Box3();
  if (mesh) box.setFromArray(mesh.positions);
  else box.setFromArray(clip.positions.subarray(0, 3 * joints));
  return Math.max(1e-6, box.getSize(new THREE.Vector3()).length());
}

async function addScene(id) {
  // The mesh and the first clip download while the metadata comes, the mesh is set up
  // and its shaders compile.
  const early = api.prefetch(id);
  const meta = await api.meta(id);
  // Frame 0 alone first, to draw at once; the whole clip takes its place when in.
  const firstClip = api.clip(meta, 0, early.first, 1);
  const mesh = meta.mesh ? await api.mesh(meta, early.mesh) : null;
  if (mesh && state.method === 'cor') mesh.centers = await api.centers(meta);
  const morph = meta.mesh?.morph ? await api.morph(meta) : null;
  const sc = {
    id, meta, mesh, size: 1, group: new THREE.Group(), clips: [], clipIndex: 0,
    clip: null, tex: null, views: [], geometry: mesh ? skinnedGeometry(mesh) : null,
    skel: null, frame: -1, track: null,
    // Blend shapes: the targets on the GPU, the weights drawn, and the sliders' overrides.
    morph, morphTex: morphTexture(morph, mesh?.vertices ?? 0), weights: morph ? morph.defaults.slice() : null,
    overrides: new Map(),
    // The lattice (free-form deformation): its control points a frame on the GPU, and
    // its cage drawn.
    lattice: meta.mesh?.lattice ?? null,
    controlTex: controlTexture(meta.mesh?.lattice ? latticeCount(meta.mesh.lattice) : 0),
    cage: null,
  };
  world.add(sc.group);
  if (meta.mesh?.texture) {
    // The picture comes after the first frame; the mesh takes it when it is in.
    loading++;
    fullClips.push(api.texture(meta, THREE)
      .then((map) => { sc.map = map; buildViews(sc, sc.tex.image.width); layout(); })
      .catch((err) => showError(`${meta.name}: texture: ${err.message}`))
      .finally(() => { loading--; }));
  }
  preparePalette(sc, 0);
  showViews(sc);
  renderer.compile(world, camera);
  sc.clips[0] = await firstClip;
  sc.size = characterSize(mesh, sc.clips[0], meta.joints.length);
  sc.skel = new SkeletonView(meta, sc.size);
  sc.group.add(sc.skel.group);
  state.scenes.push(sc);
  await setClip(sc, 0);
  loading++;
  const full = api.clip(meta, 0, early.clip)
    .then((full) => {
      sc.clips[0] = full;
      if (sc.clipIndex === 0) {
        sc.clip = full;
        sc.frame = -1;
        if (sc.skel.selected >= 0) sc.skel.setTrail(full.positions);
        refreshUi();
        redraw();
      }
    })
    .catch((err) => showError(err.message))
    .finally(() => { loading--; });
  fullClips.push(full);
  if (meta.refining) {
    loading++;
    fullClips.push(settleWeights(sc).catch((err) => showError(err.message)).finally(() => { loading--; }));
  }
  return sc;
}

/**
 * A generated body comes weighted by distance, to be drawn at once, while the server
 * solves bone heat (a few tenths of a second): when the scene has settled, its mesh
 * comes again and the new weights replace the old on the GPU.
 */
async function settleWeights(sc) {
  let meta = sc.meta;
  while (meta.refining) {
    await new Promise((r) => setTimeout(r, 50));
    meta = await api.meta(sc.id);
  }
  const mesh = await api.mesh(meta);
  // New weights, new centres of rotation.
  if (state.method === 'cor') mesh.centers = await api.centers(meta);
  sc.geometry.dispose();
  sc.meta = meta;
  sc.mesh = mesh;
  sc.geometry = skinnedGeometry(mesh);
  if (meta.mesh.wrinkles) {
    // The wrinkles' amplitudes follow the weights: the clips come again.
    sc.clips = [];
    sc.clip = await clipData(sc, sc.clipIndex);
    sc.frame = -1;
  }
  buildViews(sc, sc.tex.image.width);
  sc.settledAt = performance.now();
  layout();
  refreshUi();
}

/** The downloads of whole first clips and of settled weights: a screenshot waits for them. */
const fullClips = [];

/** Clips still downloading in full, and bodies whose weights are still to settle. */
let loading = 0;

async function clipData(sc, c) {
  // A partial clip (frame 0 of the first) is replaced when its download ends.
  if (!sc.clips[c]) sc.clips[c] = await api.clip(sc.meta, c);
  return sc.clips[c];
}

/** The palette texture (and the materials, whose shaders depend on it) for clip c. */
function preparePalette(sc, c) {
  const texels = sc.meta.clips[c].texels;
  if (sc.tex && sc.tex.image.width === texels) return;
  sc.tex?.dispose();
  sc.tex = paletteTexture(sc.meta.joints.length, texels);
  buildViews(sc, texels);
}

async function setClip(sc, c) {
  sc.clipIndex = c;
  sc.clip = await clipData(sc, c);
  preparePalette(sc, c);
  sc.frame = -1;
  if (state.joint >= 0 && sc === current()) await selectJoint(state.joint);
  layout();
  refreshUi();
}

/** The skinning methods in the shader's order (osteonMethod); the methods the core
 * skins on the CPU for the page (method 3, the positions and normals given). */
const METHODS = ['lbs', 'dqs', 'cor'];
const CPU_METHODS = ['delta-mush', 'direct-delta-mush'];

/** The shader method (and view) that draws skinning method m. */
function viewOf(m) {
  return CPU_METHODS.includes(m) ? 3 : METHODS.indexOf(m);
}

/** Which of a scene's meshes and skeleton the display options show. */
function showViews(sc) {
  const side = state.method === 'side';
  for (const v of sc.views) {
    const shown = side ? v.method < 2 : v.method === viewOf(state.method);
    v.shaded.visible = shown && (state.display === 'shaded' || state.display === 'both');
    v.wire.visible = shown && (state.display === 'wireframe' || state.display === 'both');
    v.wire.material.opacity = state.display === 'wireframe' ? 0.9 : 0.45;
  }
  if (sc.skel) sc.skel.group.visible = state.skeleton;
}

/** The skinned meshes of a scene: one for LBS, DQS, CoR or the core's given positions,
 * LBS and DQS side by side. */
function buildViews(sc, texels) {
  for (const v of sc.views) {
    sc.group.remove(v.shaded, v.wire);
    for (const m of [v.shaded.material, v.shaded.customDepthMaterial, v.wire.material]) m.dispose();
  }
  sc.views = [];
  if (!sc.geometry) return;
  const k = sc.mesh.influences;
  for (const method of [0, 1, 2, 3]) {
    const uniforms = skinUniforms(sc.tex, method, { texture: sc.morphTex, vertices: sc.morph ? sc.mesh.vertices : 0 },
      { texture: sc.controlTex, ...(sc.lattice ?? {}) });
    if (sc.weights) setMorphWeights(uniforms, sc.weights);
    uniforms.osteonHeatMap.value = state.heat;
    uniforms.osteonSelected.value = sc === current() ? state.joint : -1;
    // The file's base colour (texture and factor) when it has one, else clay.
    const look = sc.meta.mesh?.color;
    const surface = new THREE.MeshStandardMaterial({ color: 0xc9b49f, roughness: 0.75, metalness: 0, side: THREE.DoubleSide });
    if (look) {
      surface.color.setRGB(look[0], look[1], look[2]); // glTF factors are linear, as three.js works
      if (sc.map) surface.map = sc.map;
    }
    const shaded = new THREE.Mesh(sc.geometry, skinMaterial(surface, uniforms, k, texels));
    shaded.customDepthMaterial = skinMaterial(new THREE.MeshDepthMaterial({ depthPacking: THREE.RGBADepthPacking }), uniforms, k, texels);
    shaded.castShadow = true;
    const wire = new THREE.Mesh(sc.geometry, skinMaterial(
      new THREE.MeshBasicMaterial({ color: 0x1b1e22, wireframe: true, transparent: true, opacity: 0.45 }),
      uniforms, k, texels));
    for (const m of [shaded, wire]) {
      m.frustumCulled = false; // the bind-pose bounds say nothing of the pose
      sc.group.add(m);
    }
    sc.views.push({ method, uniforms, shaded, wire });
  }
}

function current() {
  return state.scenes[state.selected];
}

/** Shows skinning method `m` (lbs, dqs, cor, delta-mush, direct-delta-mush, side),
 * with what it needs. */
async function setMethod(m) {
  state.method = m;
  $('method').value = m;
  await withCenters();
  await Promise.all(state.scenes.map((sc) => applyGiven(sc, Math.max(0, sc.frame))));
  layout();
  refreshUi();
}

/** Delta mush and direct delta mush: frame f's positions and normals skinned by the
 * core (api.given) into the geometry. One request at a time a scene, the latest frame
 * asked next; resolves once the frame asked last is in (or nothing is to do: another
 * method shown, an error). */
function applyGiven(sc, f) {
  if (!sc.geometry || !sc.clip || !CPU_METHODS.includes(state.method)) return Promise.resolve();
  sc.givenWanted = f;
  const holds = (f) => sc.given?.geometry === sc.geometry && sc.given.clip === sc.clipIndex
    && sc.given.frame === f && sc.given.method === state.method;
  sc.givenLoop ??= (async () => {
    for (;;) {
      const [f, method, geometry, clip] = [sc.givenWanted, state.method, sc.geometry, sc.clipIndex];
      if (!CPU_METHODS.includes(method) || holds(f)) break;
      try {
        const got = await api.given(sc.meta, clip, f, method);
        const [p, n] = [geometry.attributes.osteonGiven, geometry.attributes.osteonGivenNormal];
        if (got.positions.length !== p.array.length) throw new Error(`${sc.meta.name}: ${method}: ${got.positions.length / 3} vertices, the mesh has ${p.array.length / 3}`);
        p.array.set(got.positions);
        n.array.set(got.normals);
        p.needsUpdate = n.needsUpdate = true;
        sc.given = { geometry, clip, frame: f, method, ...got };
      } catch (err) {
        showError(err.message);
        break;
      }
      redraw();
    }
    sc.givenLoop = null;
  })();
  return sc.givenLoop;
}

/** When CoR is shown: every skinned scene's centres of rotation, fetched once into
 * its geometry (the core computes them on the first request). */
async function withCenters() {
  if (state.method !== 'cor') return;
  await Promise.all(state.scenes.map(async (sc) => {
    if (!sc.geometry || sc.mesh.centers) return;
    sc.mesh.centers = await api.centers(sc.meta);
    sc.geometry.setAttribute('osteonCenter', new THREE.BufferAttribute(sc.mesh.centers, 3));
  }));
}

// ---- layout and camera -----------------------------------------------------------
/** The box of the character's joints in frames `from` to `to` of its clip, with room for the flesh. */
function jointBox(sc, from, to) {
  const j = sc.meta.joints.length, p = sc.clip.positions;
  const last = Math.min(to, p.length / (3 * j) - 1);
  const box = new THREE.Box3().setFromArray(p.subarray(3 * j * from, 3 * j * (last + 1)));
  return box.expandByScalar(0.12 * sc.size);
}

/** The frame the camera frames: the one shown in a screenshot, frame 0 live. */
function framedFrame(sc) {
  return SCREENSHOT ? frameAt(sc.clip, state.time) : 0;
}

/**
 * Scenes in a row along x, each as wide as its path over the whole clip, so that
 * characters that start at one place and walk never overlap; in side-by-side mode
 * each has its DQS copy on its right. With "same size", each scene is scaled to the
 * first's size and stood on the floor (files in other units side by side); otherwise
 * the first scene keeps its own units and place. The camera frames every character at
 * the frame shown (a screenshot at 8 s of a walk frames the walker where it is then).
 */
function layout() {
  const seen = new THREE.Box3(), floor = new THREE.Box3();
  const ref = state.scenes[0]?.size ?? 1;
  let x = null;
  for (const sc of state.scenes) {
    const k = state.sameSize ? ref / sc.size : 1;
    const path = jointBox(sc, 0, Infinity);
    const w = Math.max(path.max.x - path.min.x, 0.3 * sc.size), gap = 0.3 * sc.size;
    const side = state.method === 'side' && sc.views.length;
    x ??= k * path.min.x;
    sc.group.scale.setScalar(k);
    sc.group.position.set(x - k * path.min.x, state.sameSize ? -k * sc.meta.bounds.min[1] : 0, 0);
    showViews(sc);
    for (const v of sc.views) v.shaded.position.x = v.wire.position.x = side && v.method === 1 ? w + gap : 0;
    const width = k * (side ? 2 * w + gap : w);
    sc.group.updateMatrixWorld();
    const f = framedFrame(sc);
    const shown = jointBox(sc, f, f).applyMatrix4(sc.group.matrixWorld);
    seen.union(shown);
    if (side) seen.union(shown.clone().translate(new THREE.Vector3(k * (w + gap), 0, 0)));
    const a = sc.meta.bounds.min, b = sc.meta.bounds.max;
    floor.union(new THREE.Box3(new THREE.Vector3(...a), new THREE.Vector3(...b)).applyMatrix4(sc.group.matrixWorld));
    x += width + k * gap;
  }
  if (!seen.isEmpty()) stage.frame(seen, floor);
  redraw();
}

/**
 * Whether a scene's character travels: its joints over the clip cover the floor more
 * than its own size beyond where it stands at the start (a walk, not an idle).
 */
function travels(sc) {
  const b = sc.meta.bounds, j = sc.meta.joints.length;
  const start = new THREE.Box3().setFromArray(sc.clip.positions.subarray(0, 3 * j));
  const reach = Math.max(b.max[0] - b.min[0] - (start.max.x - start.min.x), b.max[2] - b.min[2] - (start.max.z - start.min.z));
  return reach > 0.5 * sc.size;
}

// ---- time ------------------------------------------------------------------------
function period(c) {
  return c.frames * c.frameTime;
}

function frameAt(c, t) {
  const p = period(c);
  const tt = state.loop ? ((t % p) + p) % p : Math.min(Math.max(t, 0), p);
  return Math.min(c.frames - 1, Math.max(0, Math.floor(tt / c.frameTime + 1e-6)));
}

function timelineLength() {
  return Math.max(0, ...state.scenes.filter((s) => s.clip).map((s) => period(s.clip)));
}

function setTime(t) {
  state.time = Math.max(0, t);
  redraw();
}

// Software WebGL pays for every frame: draw only when something changed.
let dirty = true;
function redraw() {
  dirty = true;
}

function updateScene(sc, follow) {
  if (!sc.clip) return;
  const f = frameAt(sc.clip, state.time);
  if (f === sc.frame) return;
  const prevRoot = sc.frame >= 0 ? rootPosition(sc, sc.frame) : null;
  sc.frame = f;
  setPaletteFrame(sc.tex, sc.clip.palette, sc.meta.joints.length, sc.clip.texels, f);
  applyMorph(sc, f);
  applyWrinkles(sc, f);
  applyLattice(sc, f);
  volumes.update(sc, state.volumes, redraw);
  applySprings(sc, f);
  applyGiven(sc, f);
  sc.skel.update(sc.clip.positions, f);
  if (follow && prevRoot) {
    const d = rootPosition(sc, f).sub(prevRoot);
    camera.position.add(d);
    controls.target.add(d);
  }
}

/** Frame f's morph weights (the clip's, else the mesh's defaults; a slider moved by
 * hand holds its value) on the GPU and in the sliders. */
function applyMorph(sc, f) {
  if (!sc.morph) return;
  const t = sc.morph.targets;
  const w = sc.clip.weights ? sc.clip.weights.slice(t * f, t * (f + 1)) : sc.morph.defaults.slice();
  for (const [k, v] of sc.overrides) w[k] = v;
  sc.weights = w;
  for (const v of sc.views) setMorphWeights(v.uniforms, w);
  if (sc === current()) showWeights(sc);
}

function latticeCount(l) {
  return l.divisions.reduce((a, d) => a * (d + 1), 1);
}

/** Frame f's lattice control points on the GPU and in the cage, when the lattice box
 * is ticked: the mesh follows the lattice instead of its skin. */
function applyLattice(sc, f) {
  if (!sc.lattice || !sc.clip.control) return;
  const on = state.lattice;
  for (const v of sc.views) v.uniforms.osteonFfd.value = on;
  const count = latticeCount(sc.lattice);
  setControlFrame(sc.controlTex, sc.clip.control, count, f);
  if (!sc.cage) {
    const [a, b, c] = sc.lattice.divisions.map((d) => d + 1);
    const edges = [];
    const id = (i, j, k) => (i * b + j) * c + k;
    for (let i = 0; i < a; i++) for (let j = 0; j < b; j++) for (let k = 0; k < c; k++) {
      if (i + 1 < a) edges.push(id(i, j, k), id(i + 1, j, k));
      if (j + 1 < b) edges.push(id(i, j, k), id(i, j + 1, k));
      if (k + 1 < c) edges.push(id(i, j, k), id(i, j, k + 1));
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * count), 3));
    g.setIndex(edges);
    sc.cage = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0xe0913a }));
    sc.cage.frustumCulled = false;
    sc.group.add(sc.cage);
  }
  sc.cage.visible = on;
  const pos = sc.cage.geometry.attributes.position;
  pos.array.set(sc.clip.control.subarray(3 * count * f, 3 * count * (f + 1)));
  pos.needsUpdate = true;
}

/** Skin on springs: frame f's offsets from the core (stepped through the clip there)
 * into the geometry, zero when the box is unticked. One request at a time; the frame
 * shown when it comes back is asked next. */
function applySprings(sc, f) {
  if (!sc.geometry || !sc.clip) return;
  const attr = sc.geometry.attributes.osteonSpring;
  if (!state.springs) {
    if (sc.springFrame !== undefined) { attr.array.fill(0); attr.needsUpdate = true; sc.springFrame = undefined; sc.springs = null; }
    return;
  }
  if (sc.springFrame === f || sc.springBusy) return;
  sc.springBusy = true;
  api.springs(sc.meta, sc.clipIndex, f).then((off) => {
    if (!state.springs || off.length !== attr.array.length) return;
    attr.array.set(off);
    attr.needsUpdate = true;
    sc.springs = off;
    sc.springFrame = f;
  }).catch((err) => console.warn(err)).finally(() => {
    sc.springBusy = false;
    if (state.springs && Math.max(0, sc.frame) !== sc.springFrame) applySprings(sc, Math.max(0, sc.frame));
    redraw();
  });
}

/** Frame f's wrinkle amplitudes on the GPU, raised when the wrinkles box is ticked. */
function applyWrinkles(sc, f) {
  const w = sc.meta.mesh?.wrinkles ?? 0;
  sc.amplitudes = w && sc.clip.amplitudes ? sc.clip.amplitudes.subarray(w * f, w * (f + 1)) : null;
  for (const v of sc.views) {
    v.uniforms.osteonWrinkles.value = state.wrinkles && !!sc.amplitudes;
    if (sc.amplitudes) v.uniforms.osteonWrinkleAmp.value.set(sc.amplitudes.subarray(0, 16));
  }
}

/** The blend shape sliders of the selected scene (the first MORPH_SLIDERS targets). */
const MORPH_SLIDERS = 64;
function morphPanel() {
  const sc = current(), box = $('morphs');
  $('morph-section').hidden = !sc?.morph;
  box.replaceChildren();
  if (!sc?.morph) return;
  const n = Math.min(sc.morph.targets, MORPH_SLIDERS);
  for (let t = 0; t < n; t++) {
    const label = document.createElement('label');
    label.className = 'morph';
    const input = document.createElement('input');
    Object.assign(input, { type: 'range', min: '0', max: '1', step: '0.01' });
    input.dataset.target = String(t);
    input.oninput = () => setOverride(sc, t, Number(input.value));
    input.ondblclick = () => setOverride(sc, t, null);
    label.append(sc.morph.names[t] || `target ${t}`, input);
    box.append(label);
  }
  if (sc.morph.targets > n) box.append(`(${sc.morph.targets - n} more targets without a slider)`);
  showWeights(sc);
}

function showWeights(sc) {
  for (const input of $('morphs').querySelectorAll('input')) {
    const t = Number(input.dataset.target);
    input.value = String(sc.weights[t]);
    input.classList.toggle('held', sc.overrides.has(t));
  }
}

/** Target t of scene sc held at w (null: back to the clip's weights). */
function setOverride(sc, t, w) {
  if (w === null) sc.overrides.delete(t);
  else sc.overrides.set(t, w);
  sc.frame = -1;
  redraw();
}

function rootPosition(sc, f) {
  const j = sc.meta.joints.length, p = sc.clip.positions;
  return new THREE.Vector3(p[3 * j * f], p[3 * j * f + 1], p[3 * j * f + 2]);
}

// ---- posing by dragging ------------------------------------------------------------
/** The pose the core solved for a scene's current frame: drawn instead of the clip's. */
function showPose(sc, f, posed) {
  const j = sc.meta.joints.length, n = 4 * sc.clip.texels * j;
  sc.clip.positions.set(posed.positions, 3 * j * f);
  sc.clip.palette.set(posed.palette.subarray(0, n), n * f);
  sc.edit = { frame: f, rotations: posed.rotations };
  sc.frame = -1;
  $('set-key').disabled = false;
  redraw();
}

// ---- steering (osteon view --steer) -------------------------------------------------
let steering = null;

/** The steered character's new pose, drawn as its one frame; the camera follows. */
function showSteered(sc, posed) {
  const j = sc.meta.joints.length, n = 4 * sc.clip.texels * j;
  const before = rootPosition(sc, 0);
  sc.clip.positions.set(posed.positions, 0);
  sc.clip.palette.set(posed.palette.subarray(0, n), 0);
  sc.frame = -1;
  const after = rootPosition(sc, 0);
  sc.group.updateMatrixWorld();
  const d = sc.group.localToWorld(after).sub(sc.group.localToWorld(before));
  camera.position.add(d);
  controls.target.add(d);
  redraw();
}

/** The local rotations of an edit in progress at frame f of sc, or null (the clip's). */
function editAt(sc, f) {
  return sc.edit?.frame === f ? sc.edit.rotations : null;
}

/** An edit starts (a drag or a turn): what to go back to is kept for undo. */
function beginEdit(sc, joint, f) {
  state.playing = false;
  (sc.undo ??= []).push({ frame: f, rotations: editAt(sc, f)?.slice() ?? null });
  sc.base = editAt(sc, f)?.slice() ?? null;
  $('undo').disabled = false;
  if (sc === current() && joint !== state.joint) selectJoint(joint);
}

// Bounding volumes drawn on demand; a click on the body selects the joint under it.
const volumes = new Volumes();
if (!SCREENSHOT) clickToPick(stage, () => current(), (j) => selectJoint(j));

const posing = SCREENSHOT ? null : new Posing(
  stage,
  () => state.scenes.filter((sc) => sc.clip && state.skeleton).map((sc) => {
    const j = sc.meta.joints.length, f = Math.max(0, sc.frame);
    return { sc, f, positions: sc.clip.positions.subarray(3 * j * f, 3 * j * (f + 1)) };
  }),
  async (sc, joint, at, f) => {
    const pins = sc === current() ? state.pins : [];
    // From the edit so far: the drag goes on from the pose it left.
    const posed = await api.pose(sc.meta, sc.clipIndex, f, {
      drags: [{ joint, at }], pins, method: state.ikMethod, start: editAt(sc, f),
    });
    showPose(sc, f, posed);
  },
  { begin: beginEdit, busyElsewhere: () => gizmo?.hovered() ?? false },
);

/** Scene sc's joint turned by `by` (scene frame) from the pose the turn started at. */
function turnJoint(sc, joint, f, by) {
  return new Promise((resolve) => posing.queue(async () => {
    try {
      const posed = await api.pose(sc.meta, sc.clipIndex, f, { turns: [{ joint, by }], start: sc.base });
      showPose(sc, f, posed);
    } finally {
      resolve();
    }
  }));
}

const gizmo = SCREENSHOT ? null : new Gizmo(
  stage,
  () => {
    const sc = current();
    if (!sc?.clip || state.joint < 0) return null;
    const j = sc.meta.joints.length, f = Math.max(0, sc.frame);
    return { sc, joint: state.joint, f, position: Array.from(sc.clip.positions.subarray(3 * (j * f + state.joint), 3 * (j * f + state.joint) + 3)) };
  },
  beginEdit,
  (sc, joint, f, by) => { turnJoint(sc, joint, f, by); },
  () => redraw(),
);

/** Takes back the last edit of the selected scene: a drag, a turn, or a key. */
async function undo() {
  const sc = current();
  const last = sc?.undo?.pop();
  if (!last) return;
  if (last.key) {
    await api.undoKey(sc.meta);
    sc.clips[sc.clipIndex] = await api.clip(sc.meta, sc.clipIndex);
    sc.clip = sc.clips[sc.clipIndex];
    sc.edit = last.edit;
    sc.frame = -1;
  } else {
    const posed = await api.pose(sc.meta, sc.clipIndex, last.frame, { start: last.rotations });
    showPose(sc, last.frame, posed);
    if (!last.rotations) sc.edit = null;
  }
  $('set-key').disabled = !sc.edit;
  $('undo').disabled = sc.undo.length === 0;
  refreshUi();
  redraw();
}

/** Sets the selected scene's posed frame as a key, blended into its neighbours. */
async function setKey() {
  const sc = current();
  if (!sc?.edit) return;
  const span = Math.max(0, Math.round(Number($('key-span').value) || 0));
  await api.key(sc.meta, sc.clipIndex, sc.edit.frame, sc.edit.rotations, span);
  (sc.undo ??= []).push({ key: true, edit: sc.edit });
  $('undo').disabled = false;
  sc.clips[sc.clipIndex] = await api.clip(sc.meta, sc.clipIndex);
  sc.clip = sc.clips[sc.clipIndex];
  sc.edit = null;
  sc.frame = -1;
  $('set-key').disabled = true;
  refreshUi();
  redraw();
}

// ---- joint selection -------------------------------------------------------------
async function selectJoint(j) {
  const sc = current();
  if (!sc) return;
  state.joint = j;
  for (const s of state.scenes) {
    s.skel.select(s === sc ? j : -1, s.clip?.positions);
    for (const v of s.views) v.uniforms.osteonSelected.value = s === sc ? j : -1;
  }
  sc.track = j >= 0 ? await api.joint(sc.meta, sc.clipIndex, j) : null;
  jointTree($('tree'), sc.meta, j, (i) => selectJoint(i));
  refreshPanel();
  redraw();
}

function refreshPanel() {
  const sc = current();
  if (!sc) return;
  const f = Math.max(0, sc.frame);
  jointInfo($('joint-info'), sc.meta, state.joint, sc.track, f);
  plotChannels($('plot'), sc.meta, state.joint, sc.track, f);
}

// ---- UI --------------------------------------------------------------------------
function refreshUi() {
  const list = $('scenes');
  list.replaceChildren();
  state.scenes.forEach((sc, i) => {
    const row = document.createElement('div');
    row.className = 'scene' + (i === state.selected ? ' selected' : '');
    const name = document.createElement('button');
    name.className = 'scene-name';
    name.textContent = sc.meta.name;
    name.title = sc.meta.notes.join('\n');
    name.onclick = () => { state.selected = i; state.joint = -1; selectJoint(-1); refreshUi(); };
    const menu = document.createElement('select');
    menu.className = 'clip-menu';
    menu.title = 'clip';
    sc.meta.clips.forEach((c, k) => menu.add(new Option(`${c.name} (${c.frames} frames)`, String(k), false, k === sc.clipIndex)));
    menu.onchange = () => setClip(sc, Number(menu.value));
    row.append(name, menu);
    list.append(row);
  });
  const sc = current();
  if (sc) jointTree($('tree'), sc.meta, state.joint, (i) => selectJoint(i));
  $('download').href = sc ? `/api/scene/${sc.id}/clip/${sc.clipIndex}/bvh` : '#';
  $('download-glb').href = sc ? `/api/scene/${sc.id}/clip/${sc.clipIndex}/glb` : '#';
  $('pin').checked = state.pins.includes(state.joint);
  const len = timelineLength();
  const slider = $('time');
  slider.max = String(len);
  slider.step = String(sc?.clip ? sc.clip.frameTime : 0.01);
  $('side-note').hidden = state.method !== 'side';
  $('wrinkles-label').hidden = !state.scenes.some((s) => s.meta.mesh?.wrinkles);
  $('lattice-label').hidden = !state.scenes.some((s) => s.meta.mesh?.lattice);
  morphPanel();
}

function refreshTimeline() {
  const sc = current();
  $('time').value = String(state.time);
  $('play').textContent = state.playing ? '❚❚' : '▶';
  const f = sc?.clip ? sc.frame : 0;
  $('clock').textContent = sc?.clip
    ? `${(f * sc.clip.frameTime).toFixed(3)} s  frame ${f} / ${sc.clip.frames - 1}`
    : '';
}

function bindUi() {
  $('play').onclick = () => { state.playing = !state.playing; redraw(); };
  $('time').oninput = (e) => { state.playing = false; setTime(Number(e.target.value)); };
  $('speed').onchange = (e) => { state.speed = Number(e.target.value); };
  $('loop').onchange = (e) => { state.loop = e.target.checked; };
  $('display').value = state.display;
  $('display').onchange = (e) => { state.display = e.target.value; layout(); };
  $('show-skeleton').checked = state.skeleton;
  $('show-skeleton').onchange = (e) => { state.skeleton = e.target.checked; layout(); };
  $('method').value = state.method;
  $('method').onchange = (e) => setMethod(e.target.value);
  $('heat').onchange = (e) => {
    state.heat = e.target.checked;
    for (const s of state.scenes) for (const v of s.views) v.uniforms.osteonHeatMap.value = state.heat;
    redraw();
  };
  $('springs').onchange = (e) => {
    state.springs = e.target.checked;
    for (const s of state.scenes) applySprings(s, Math.max(0, s.frame));
    redraw();
  };
  $('volumes').onchange = (e) => {
    state.volumes = e.target.checked;
    for (const s of state.scenes) volumes.update(s, state.volumes, redraw);
    redraw();
  };
  $('lattice').onchange = (e) => {
    state.lattice = e.target.checked;
    for (const s of state.scenes) s.frame = -1;
    redraw();
  };
  $('wrinkles').onchange = (e) => {
    state.wrinkles = e.target.checked;
    for (const s of state.scenes) s.frame = -1;
    redraw();
  };
  $('follow').onchange = (e) => { state.follow = e.target.checked; };
  $('ik-method').onchange = (e) => { state.ikMethod = e.target.value; };
  $('pin').onchange = (e) => {
    const j = state.joint;
    state.pins = state.pins.filter((p) => p !== j);
    if (e.target.checked && j >= 0) state.pins.push(j);
  };
  $('set-key').onclick = () => { setKey().catch((err) => showError(err.message)); };
  $('rotate').onchange = (e) => { gizmo?.setEnabled(e.target.checked); redraw(); };
  $('undo').onclick = () => { undo().catch((err) => showError(err.message)); };
  $('same-size').onchange = (e) => { state.sameSize = e.target.checked; layout(); };
  $('open').onchange = (e) => { for (const f of e.target.files) uploadFile(f); e.target.value = ''; };
  window.addEventListener('resize', () => redraw());
  window.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement && e.target.type !== 'range' && e.target.type !== 'checkbox') return;
    if (e.target instanceof HTMLSelectElement) return;
    const sc = current();
    const ft = sc?.clip ? sc.clip.frameTime : 1 / 60;
    const step = (n) => { state.playing = false; setTime(((sc?.frame ?? 0) + n) * ft + 1e-9); };
    if ((e.ctrlKey || e.metaKey) && e.code === 'KeyZ') { undo().catch((err) => showError(err.message)); e.preventDefault(); }
    else if (e.code === 'Space') { state.playing = !state.playing; redraw(); e.preventDefault(); }
    else if (e.code === 'ArrowRight') { step(e.shiftKey ? 10 : 1); e.preventDefault(); }
    else if (e.code === 'ArrowLeft') { step(e.shiftKey ? -10 : -1); e.preventDefault(); }
    else if (e.code === 'Home') { setTime(0); e.preventDefault(); }
  });
  document.addEventListener('dragover', (e) => { e.preventDefault(); document.body.classList.add('dropping'); });
  document.addEventListener('dragleave', () => document.body.classList.remove('dropping'));
  document.addEventListener('drop', (e) => {
    e.preventDefault();
    document.body.classList.remove('dropping');
    for (const f of e.dataTransfer?.files ?? []) uploadFile(f);
  });
}

async function uploadFile(file) {
  $('status').textContent = `reading ${file.name}…`;
  try {
    const id = await api.upload(file);
    const sc = await addScene(id);
    state.selected = state.scenes.indexOf(sc);
    refreshUi();
    $('status').textContent = `${file.name}: loaded`;
  } catch (err) {
    showError(err.message);
    $('status').textContent = '';
  }
}

// ---- loop ------------------------------------------------------------------------
function renderNow() {
  dirty = false;
  stage.resize();
  const sel = current();
  for (const sc of state.scenes) {
    const before = sc.frame;
    updateScene(sc, state.follow && sc === sel);
    if (sc === sel && before !== sc.frame) refreshPanel();
  }
  gizmo?.place();
  stage.render();
  refreshTimeline();
}

let frames = 0;
let last = performance.now();
function tick(now) {
  const dt = Math.min(0.1, (now - last) / 1000);
  last = now;
  steering?.tick(dt);
  if (state.playing) {
    setTime(state.time + dt * state.speed);
    const len = timelineLength();
    if (!state.loop && state.time >= len) { setTime(len); state.playing = false; }
  }
  if (dirty || state.playing) {
    renderNow();
    frames++;
  }
  requestAnimationFrame(tick);
}

async function loadInitial() {
  for (;;) {
    const list = await api.scenes();
    if (list.every((s) => s.status !== 'loading')) return list;
    $('status').textContent = `loading ${list.filter((s) => s.status === 'loading').map((s) => s.name).join(', ')}…`;
    await new Promise((r) => setTimeout(r, 50));
  }
}

// Marks for the benchmark's breakdown of the first frame (viewer/bench).
async function start() {
  performance.mark('osteon:start');
  bindUi();
  const list = await loadInitial();
  performance.mark('osteon:listed');
  $('status').textContent = '';
  for (const s of list) {
    if (s.status === 'error') showError(s.error);
    else {
      try { await addScene(s.id); } catch (err) { showError(err.message); }
    }
  }
  if (params.has('time')) setTime(Number(params.get('time')));
  // Follow is on for a character that walks away from its start.
  if (!SCREENSHOT && !params.has('follow') && state.scenes.some(travels)) {
    state.follow = true;
    $('follow').checked = true;
  }
  const steered = state.scenes.find((sc) => sc.meta.steer);
  if (steered && !SCREENSHOT) {
    steering = new Steering(stage, (stick, run, n) => api.steer(steered.meta, stick, run, n), (posed) => showSteered(steered, posed));
    $('status').textContent = 'W A S D to walk, Shift to run';
  }
  refreshUi();
  performance.mark('osteon:built');
  renderNow();
  performance.mark('osteon:rendered');
  window.osteon.firstFrame = performance.timeOrigin + performance.now();
  // The server holds back slower work (bone heat for generated bodies) until now.
  fetch('/api/drawn', { method: 'POST' }).catch(() => {});
  if (SCREENSHOT) {
    await Promise.allSettled(fullClips);
    // The core's positions for the frame shown (the scenes take it at the render).
    await Promise.all(state.scenes.map((sc) => sc.clip && applyGiven(sc, frameAt(sc.clip, state.time))));
    layout(); // framed on the frame shown, now that whole clips are in
    renderNow();
    const png = await new Promise((r) => renderer.domElement.toBlob(r, 'image/png'));
    await fetch('/api/screenshot', { method: 'POST', body: png });
    return;
  }
  requestAnimationFrame(tick);
}

// ---- hooks for tests and benchmarks (viewer/test) ------------------------------------
window.osteon = {
  state,
  frames: () => frames,
  /** Clips still downloading in full and weights still to settle (the first frame is drawn before). */
  loading: () => loading,
  setTime: (t) => { setTime(t); renderNow(); },
  render: renderNow,
  /** camera.projectionMatrix * camera.matrixWorldInverse, and the canvas in CSS pixels. */
  camera: () => ({
    viewProjection: new THREE.Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).toArray(),
    width: stage.container.clientWidth,
    height: stage.container.clientHeight,
  }),
  offset: (i) => state.scenes[i].group.position.toArray(),
  scale: (i) => state.scenes[i].group.scale.x,
  frameOf: (i) => state.scenes[i].frame,
  /** The camera's view direction in the world. */
  forward: () => camera.getWorldDirection(new THREE.Vector3()).toArray(),
  /** Steered frames drawn so far (osteon view --steer). */
  steps: () => steering?.steps ?? 0,
  steeredFrames: () => steering?.frames ?? 0,
  /** Posing requests not yet answered. */
  posing: () => posing?.busy() ?? 0,
  /** Turns joint `joint` of the selected scene by `by` ([x, y, z, w], scene frame), as
   * the gizmo does at the end of a turn; resolves once drawn. */
  turn: (joint, by) => {
    const sc = current(), f = Math.max(0, sc.frame);
    beginEdit(sc, joint, f);
    return turnJoint(sc, joint, f, by).then(() => renderNow());
  },
  undo: () => undo().then(() => renderNow()),
  /** Where the gizmo is (scene 0's coordinates), null when hidden. */
  gizmo: () => (gizmo?.controls.object ? gizmo.handle.position.toArray() : null),
  /** Scene i's joint positions (scene coordinates) at its current frame. */
  joints: (i) => {
    const sc = state.scenes[i], j = sc.meta.joints.length, f = Math.max(0, sc.frame);
    return Array.from(sc.clip.positions.subarray(3 * j * f, 3 * j * (f + 1)));
  },
  /** The skinned positions of scene i's current frame, computed by the GPU. */
  /** Shows skinning method m (lbs, dqs, cor, delta-mush, direct-delta-mush, side);
   * resolves once it is drawable. */
  setMethod,
  readback: (i, method) => {
    const sc = state.scenes[i];
    const wrinkled = state.wrinkles ? sc.amplitudes : null;
    const count = sc.lattice ? latticeCount(sc.lattice) : 0, f = Math.max(0, sc.frame);
    const lattice = state.lattice && sc.lattice && sc.clip.control
      ? { ...sc.lattice, control: sc.clip.control.subarray(3 * count * f, 3 * count * (f + 1)) } : null;
    const springs = state.springs && sc.springFrame === f ? sc.springs : null;
    const given = method === 3 && sc.given?.frame === f && sc.given.clip === sc.clipIndex ? sc.given : null;
    return Array.from(gpuSkin(sc.mesh, sc.tex.image.data, sc.meta.joints.length, sc.clip.texels, method, sc.morph, sc.weights, wrinkled, lattice, springs, given));
  },
  /** The frame and method of the core's positions scene i holds (null: none). */
  given: (i) => {
    const g = state.scenes[i].given;
    return g ? { clip: g.clip, frame: g.frame, method: g.method } : null;
  },
  /** Scene i's blend shapes: names and the weights drawn now (null without). */
  morph: (i) => {
    const sc = state.scenes[i];
    return sc.morph ? { names: sc.morph.names, weights: Array.from(sc.weights) } : null;
  },
  /** Holds target t of scene i at weight w (null: the clip's weights again); drawn. */
  setMorph: (i, t, w) => {
    setOverride(state.scenes[i], t, w);
    renderNow();
  },
  /** RGBA of the pixels at CSS coordinates [[x, y], ...], from one frame rendered now. */
  pixels: (points) => {
    renderNow();
    const gl = renderer.getContext(), r = renderer.getPixelRatio();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const all = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, all);
    return points.map(([x, y]) => {
      const px = Math.min(w - 1, Math.max(0, Math.floor(x * r))), py = Math.min(h - 1, Math.max(0, h - 1 - Math.floor(y * r)));
      return Array.from(all.subarray(4 * (py * w + px), 4 * (py * w + px) + 4));
    });
  },
  /** The frame whose spring offsets scene i shows (undefined: none). */
  springFrame: (i) => state.scenes[i].springFrame,
  /** Capsules drawn for scene i now. */
  volumeCount: (i) => volumes.count(state.scenes[i]),
  /** The server's pick under CSS pixel (x, y) in scene i. */
  pickAt: (i, x, y) => pickAt(stage, state.scenes[i], x, y),
  errors: () => Array.from(document.querySelectorAll('#errors .error')).map((e) => e.textContent.replace(/^×/, '')),
  ready: null,
  firstFrame: null,
};
window.osteon.ready = start().catch((err) => { showError(err.message); throw err; });
