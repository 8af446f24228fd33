// The server's API (crates/osteon-viewer/src/server.rs): scene lists and metadata as
// JSON, meshes, clips and joint tracks as little-endian binary arrays.

async function ok(res, what) {
  if (!res.ok) throw new Error(`${what}: ${(await res.text()).trim() || res.status}`);
  return res;
}

export async function scenes() {
  return (await ok(await fetch('/api/scenes'), 'scene list')).json();
}

export async function meta(id) {
  return (await ok(await fetch(`/api/scene/${id}`), `scene ${id}`)).json();
}

async function bytes(url, what) {
  return (await ok(await fetch(url), what)).arrayBuffer();
}

/**
 * Starts downloading scene `id`'s mesh and first clip before its metadata is known
 * (they are the big parts); `mesh` and `clip` take the result. A download that fails
 * (the scene still loading, or without a mesh) resolves to null: they then ask again.
 */
export function prefetch(id) {
  const start = (url) => bytes(url, url).catch(() => null);
  return {
    mesh: start(`/api/scene/${id}/mesh`),
    first: start(`/api/scene/${id}/clip/0?from=0&count=1`),
    clip: start(`/api/scene/${id}/clip/0`),
  };
}

/** positions, normals (3V), joints, weights (KV), indices (3T), uvs (2V) when the mesh has them. */
export async function mesh(m, early = null) {
  const buf = (await early) ?? (await bytes(`/api/scene/${m.id}/mesh`, `${m.name}: mesh`));
  const v = m.mesh.vertices, t = m.mesh.triangles, k = m.mesh.influences;
  let at = 0;
  const f32 = (n) => { const a = new Float32Array(buf, at, n); at += 4 * n; return a; };
  const positions = f32(3 * v), normals = f32(3 * v), joints = f32(k * v), weights = f32(k * v);
  const indices = new Uint32Array(buf, at, 3 * t);
  at += 12 * t;
  const uvs = m.mesh.uvs ? f32(2 * v) : null;
  // Each vertex's strongest wrinkle and weight, when the scene has wrinkles.
  const wrinkles = m.mesh.wrinkles ? f32(2 * v) : null;
  return { vertices: v, triangles: t, influences: k, positions, normals, joints, weights, indices, uvs, wrinkles };
}

/** The mesh's base colour texture (glTF conventions: no flip, sRGB), loaded. */
export async function texture(m, THREE) {
  const tex = await new THREE.TextureLoader().loadAsync(`/api/scene/${m.id}/texture`);
  tex.flipY = false;
  tex.colorSpace = THREE.SRGBColorSpace;
  return tex;
}

/**
 * World joint positions (3JF) and palettes (4 texels J F) of clip `c`, or of its
 * first `frames` frames (`early`: the download started by `prefetch`).
 */
export async function clip(m, c, early = null, frames = m.clips[c].frames) {
  const info = m.clips[c];
  const range = frames < info.frames ? `?from=0&count=${frames}` : '';
  const buf = (await early) ?? (await bytes(`/api/scene/${m.id}/clip/${c}${range}`, `${m.name}: clip ${info.name}`));
  const j = m.joints.length, f = frames;
  const positions = new Float32Array(buf, 0, 3 * j * f);
  const palette = new Float32Array(buf, 12 * j * f, 4 * info.texels * j * f);
  const t = m.mesh?.morph?.targets ?? 0;
  const after = 12 * j * f + 16 * info.texels * j * f;
  const weights = info.weights && t ? new Float32Array(buf, after, t * f) : null;
  const w = m.mesh?.wrinkles ?? 0;
  const at2 = after + (weights ? 4 * t * f : 0);
  const amplitudes = info.wrinkles && w ? new Float32Array(buf, at2, w * f) : null;
  const l = m.mesh?.lattice ? m.mesh.lattice.divisions.reduce((a, d) => a * (d + 1), 1) : 0;
  const control = info.lattice && l ? new Float32Array(buf, at2 + (amplitudes ? 4 * w * f : 0), 3 * l * f) : null;
  return { ...info, frames: f, partial: f < info.frames, positions, palette, weights, amplitudes, control };
}

/** The mesh's morph targets: position deltas then normal deltas, T x 3V floats each. */
export async function morph(m) {
  const buf = await bytes(`/api/scene/${m.id}/morph`, `${m.name}: morph targets`);
  const t = m.mesh.morph.targets, v = m.mesh.vertices;
  return {
    targets: t,
    names: m.mesh.morph.names,
    defaults: Float32Array.from(m.mesh.morph.defaults),
    positions: new Float32Array(buf, 0, 3 * t * v),
    normals: new Float32Array(buf, 12 * t * v, 3 * t * v),
  };
}

/** Each vertex's centre of rotation (the core computes them on the first request):
 * 3V floats. */
export async function centers(m) {
  return new Float32Array(await bytes(`/api/scene/${m.id}/centers`, `${m.name}: centres of rotation`));
}

/** 26 floats a frame: local t (3), local q (4), Euler degrees (3), world matrix (16). */
export async function joint(m, c, j) {
  return new Float32Array(await bytes(`/api/scene/${m.id}/clip/${c}/joint/${j}`, `${m.name}: joint ${j}`));
}

/** The core's CPU skinning of frame `f`: 3V floats. */
export async function skinned(m, c, f, method) {
  return new Float32Array(await bytes(`/api/scene/${m.id}/clip/${c}/skinned/${f}?method=${method}`, 'skinned'));
}

/** The core's CPU skinning of frame `f` with its normals: { positions, normals }, 3V
 * floats each (what the page draws for delta mush and direct delta mush). */
export async function given(m, c, f, method) {
  const all = new Float32Array(await bytes(`/api/scene/${m.id}/clip/${c}/skinned/${f}?method=${method}&normals=1`, `${m.name}: ${method}`));
  const half = all.length / 2;
  return { positions: all.subarray(0, half), normals: all.subarray(half) };
}

/** Sends a dropped file; resolves to the new scene id or throws the reader's error. */
export async function upload(file) {
  const res = await fetch(`/api/upload?name=${encodeURIComponent(file.name)}`, {
    method: 'POST',
    body: file,
  });
  let body;
  try { body = await res.json(); } catch { body = null; }
  if (!res.ok) {
    if (res.status === 413) throw new Error(`${file.name}: larger than the server accepts`);
    throw new Error(body?.error || `${file.name}: upload failed (${res.status})`);
  }
  return body.id;
}

/**
 * Frame `frame` of clip `c` edited (scene coordinates): `edit.turns` ([{joint, by:
 * [x, y, z, w]}]) turn joints about themselves, then `edit.drags` ([{joint, at: [x, y,
 * z]}]) pull joints with the chain up to the nearest of `edit.pins`, by `edit.method`;
 * from `edit.start` (4J local rotations of an edit in progress) or the clip's frame.
 * Returns the core's local rotations (4J), joint positions (3J) and palette (4 texels J).
 */
export async function pose(m, c, frame, edit) {
  const { drags = [], turns = [], start = null, pins = [], method } = edit;
  const body = { frame, drags, turns, pins, method };
  if (start) body.start = rows4(start);
  return posed(m, `/api/scene/${m.id}/clip/${c}/pose`, body, 'pose');
}

/**
 * The steered character of scene `m` (`osteon view --steer`) `frames` frames of 1/60 s
 * on, the stick at [x, z] (the floor of the page's world, length up to 1): the last
 * frame, as `pose` answers.
 */
export async function steer(m, stick, run, frames) {
  return posed(m, `/api/scene/${m.id}/steer`, { stick, run, frames }, 'steer');
}

/** POSTs `body` as JSON to `url`; the answer's rotations, positions and palette. */
async function posed(m, url, body, what) {
  const res = await fetch(url, {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify(body),
  });
  const buf = await (await ok(res, `${m.name}: ${what}`)).arrayBuffer();
  const j = m.joints.length;
  return {
    rotations: new Float32Array(buf, 0, 4 * j),
    positions: new Float32Array(buf, 16 * j, 3 * j),
    palette: new Float32Array(buf, 28 * j),
  };
}

/** Rows of four of a flat array (quaternions as JSON). */
function rows4(flat) {
  const rows = [];
  for (let i = 0; i < flat.length; i += 4) rows.push(Array.from(flat.subarray(i, i + 4)));
  return rows;
}

/** Takes back the last key set on scene `m` (the server keeps the versions). */
export async function undoKey(m) {
  await ok(await fetch(`/api/scene/${m.id}/undo`, { method: 'POST' }), `${m.name}: undo`);
}

/** Sets `rotations` (4J) as a key of clip `c` at `frame`, blended over `span` frames. */
export async function key(m, c, frame, rotations, span) {
  const rows = rows4(rotations);
  const res = await fetch(`/api/scene/${m.id}/clip/${c}/key`, {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ frame, rotations: rows, span }),
  });
  await ok(res, `${m.name}: key`);
}

/**
 * The joint of scene `m` under a click at frame `frame` of clip `c`: the ray (scene
 * coordinates: origin, direction) against the core's posed bounding volumes.
 * Resolves to { joint, name, t } or { joint: null }.
 */
export async function pick(m, c, frame, origin, direction) {
  const res = await fetch(`/api/scene/${m.id}/clip/${c}/pick`, {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ frame, origin, direction }),
  });
  return (await ok(res, `${m.name}: pick`)).json();
}

/** Scene `m`'s bounding capsules at frame `f` of clip `c`: [[joint, ax, ay, az, bx, by, bz, r], ...]. */
export async function volumes(m, c, f) {
  const res = await fetch(`/api/scene/${m.id}/clip/${c}/volumes/${f}`);
  return (await (await ok(res, `${m.name}: volumes`)).json()).capsules;
}

/** Skin on springs at frame `f` of clip `c`: each vertex's offset from its skinned position (3V f32). */
export async function springs(m, c, f) {
  return new Float32Array(await bytes(`/api/scene/${m.id}/clip/${c}/springs/${f}`, `${m.name}: springs`));
}
