// GPU skinning: the core's LBS, DQS and CoR kernels (crates/osteon/src/skin/{lbs,dqs,cor}.rs)
// written again in GLSL (delta mush and direct delta mush come from the core, a frame at
// a time), and the three.js materials patched to use them. The palette
// comes from the core, one texture row a joint:
//   texels 0-2  rows of the LBS matrix M_j = P_j B_j^-1 (3x4)
//   texels 3-4  M_j's rigid part as a unit dual quaternion (real, dual; x y z w)
//   texels 5-7  M_j's scale/shear part S_j (3x3 rows), only when the clip is not rigid
// The same GLSL runs in the read-back check (readback.js), so what is checked against
// the core's CPU kernels is what is drawn.
import * as THREE from 'three';

export const SKINNING_GLSL = /* glsl */ `
uniform highp sampler2D osteonPalette;
uniform int osteonMethod; // 0 LBS, 1 DQS, 2 CoR, 3 given by the core (osteonGiven)

vec4 osteonTexel(int j, int i) { return texelFetch(osteonPalette, ivec2(i, j), 0); }

// The blends are written out influence by influence (no loop, no dynamic indexing):
// software WebGL (SwiftShader) runs them faster so.

// The normal through a blended 3x3 with columns c0 c1 c2: its cofactor matrix (the
// inverse transpose times the determinant), so shears and scales tilt it correctly.
vec3 osteonCofactor(vec3 c0, vec3 c1, vec3 c2, vec3 n) {
  return cross(c1, c2) * n.x + cross(c2, c0) * n.y + cross(c0, c1) * n.z;
}

#define OSTEON_LBS(w, j) \
  r0 += (w) * osteonTexel(int(j), 0); r1 += (w) * osteonTexel(int(j), 1); r2 += (w) * osteonTexel(int(j), 2);

// v' = sum_i w_i M_i v, normals by the cofactor of the blended matrix.
void osteonLbs(vec3 p, vec3 n, vec4 j0, vec4 w0, vec4 j1, vec4 w1, out vec3 op, out vec3 on) {
  vec4 r0 = vec4(0.0), r1 = vec4(0.0), r2 = vec4(0.0);
  OSTEON_LBS(w0.x, j0.x) OSTEON_LBS(w0.y, j0.y) OSTEON_LBS(w0.z, j0.z) OSTEON_LBS(w0.w, j0.w)
#if OSTEON_K > 4
  OSTEON_LBS(w1.x, j1.x) OSTEON_LBS(w1.y, j1.y) OSTEON_LBS(w1.z, j1.z) OSTEON_LBS(w1.w, j1.w)
#endif
  vec4 ph = vec4(p, 1.0);
  op = vec3(dot(r0, ph), dot(r1, ph), dot(r2, ph));
  vec3 c0 = vec3(r0.x, r1.x, r2.x), c1 = vec3(r0.y, r1.y, r2.y), c2 = vec3(r0.z, r1.z, r2.z);
  on = normalize(osteonCofactor(c0, c1, c2, n));
}

#if OSTEON_SCALED
#define OSTEON_SCALE(w, j) \
  s0 += (w) * osteonTexel(int(j), 5); s1 += (w) * osteonTexel(int(j), 6); s2 += (w) * osteonTexel(int(j), 7);
#else
#define OSTEON_SCALE(w, j)
#endif
#define OSTEON_DQ(w, j) { \
  vec4 r = osteonTexel(int(j), 3); \
  float s = dot(r, pivot) < 0.0 ? -(w) : (w); \
  real += s * r; dual += s * osteonTexel(int(j), 4); OSTEON_SCALE(w, j) }

// Kavan et al. 2008: dual quaternions blended with signs taken from the most
// influential joint's hemisphere, normalised; a non-rigid palette applies the
// linearly blended scale parts first.
void osteonDqs(vec3 p, vec3 n, vec4 j0, vec4 w0, vec4 j1, vec4 w1, out vec3 op, out vec3 on) {
  vec4 pivot = osteonTexel(int(j0.x), 3);
  vec4 real = vec4(0.0), dual = vec4(0.0);
  vec4 s0 = vec4(0.0), s1 = vec4(0.0), s2 = vec4(0.0);
  OSTEON_DQ(w0.x, j0.x) OSTEON_DQ(w0.y, j0.y) OSTEON_DQ(w0.z, j0.z) OSTEON_DQ(w0.w, j0.w)
#if OSTEON_K > 4
  OSTEON_DQ(w1.x, j1.x) OSTEON_DQ(w1.y, j1.y) OSTEON_DQ(w1.z, j1.z) OSTEON_DQ(w1.w, j1.w)
#endif
  float inv = 1.0 / length(real);
  real *= inv;
  dual *= inv;
  vec3 q = p, m = n;
#if OSTEON_SCALED
  q = vec3(dot(s0.xyz, p), dot(s1.xyz, p), dot(s2.xyz, p));
  m = osteonCofactor(vec3(s0.x, s1.x, s2.x), vec3(s0.y, s1.y, s2.y), vec3(s0.z, s1.z, s2.z), n);
#endif
  vec3 r = real.xyz, d = dual.xyz;
  float wr = real.w, e = dual.w;
  op = q + 2.0 * cross(r, cross(r, q) + wr * q) + 2.0 * (wr * d - e * r + cross(r, d));
  on = normalize(m + 2.0 * cross(r, cross(r, m) + wr * m));
}

#define OSTEON_COR(w, j) { \
  vec4 r = osteonTexel(int(j), 3); \
  float s = dot(r, pivot) < 0.0 ? -(w) : (w); \
  q += s * r; OSTEON_LBS(w, j) }

// Le and Hodgins 2016: the blended rotation (quaternions signed toward the first
// joint's hemisphere) about the vertex's centre of rotation osteonCenter, which LBS
// carries: v' = R (v - c) + (sum_i w_i M_i) c, n' = R n (skin/cor.rs).
void osteonCor(vec3 p, vec3 n, vec4 j0, vec4 w0, vec4 j1, vec4 w1, out vec3 op, out vec3 on) {
  vec4 pivot = osteonTexel(int(j0.x), 3);
  vec4 q = vec4(0.0), r0 = vec4(0.0), r1 = vec4(0.0), r2 = vec4(0.0);
  OSTEON_COR(w0.x, j0.x) OSTEON_COR(w0.y, j0.y) OSTEON_COR(w0.z, j0.z) OSTEON_COR(w0.w, j0.w)
#if OSTEON_K > 4
  OSTEON_COR(w1.x, j1.x) OSTEON_COR(w1.y, j1.y) OSTEON_COR(w1.z, j1.z) OSTEON_COR(w1.w, j1.w)
#endif
  vec4 ch = vec4(osteonCenter, 1.0);
  vec3 moved = vec3(dot(r0, ch), dot(r1, ch), dot(r2, ch));
  float s = 2.0 / dot(q, q);
  vec3 d = p - osteonCenter;
  op = d + s * cross(q.xyz, cross(q.xyz, d) + q.w * d) + moved;
  on = n + s * cross(q.xyz, cross(q.xyz, n) + q.w * n);
}

// Method 3: the methods without a shader here (delta mush's smoothing rounds run over
// the whole mesh; direct delta mush's moments would need ten texels a vertex), skinned
// by the core on the CPU and sent a frame at a time (osteonGiven, osteonGivenNormal).
void osteonSkin(vec3 p, vec3 n, vec4 j0, vec4 w0, vec4 j1, vec4 w1, out vec3 op, out vec3 on) {
  if (osteonMethod == 1) osteonDqs(p, n, j0, w0, j1, w1, op, on);
  else if (osteonMethod == 2) osteonCor(p, n, j0, w0, j1, w1, op, on);
  else if (osteonMethod == 3) { op = osteonGiven; on = osteonGivenNormal; }
  else osteonLbs(p, n, j0, w0, j1, w1, op, on);
}

float osteonWeightOf(int joint, vec4 j0, vec4 w0, vec4 j1, vec4 w1) {
  float j = float(joint);
  return dot(w0, vec4(equal(j0, vec4(j)))) + dot(w1, vec4(equal(j1, vec4(j))));
}
`;

// Blend shapes before skinning (glTF's order), on the GPU: every target's deltas in one
// float texture (texel (2 t + a) V + v, a = 0 positions, 1 normals, in rows of 4096),
// and the weights that are not zero as (target, weight) pairs, the largest first: at
// most MORPH_ACTIVE at a time, so that a mesh sequence (a target a frame, two weights
// at a time) costs two fetches, not one a target.
export const MORPH_ACTIVE = 64;
export const MORPH_ROW = 4096;
export const MORPH_GLSL = /* glsl */ `
uniform highp sampler2D osteonMorph;
uniform int osteonMorphVertices;
uniform int osteonMorphCount;
uniform vec4 osteonMorphActive[${MORPH_ACTIVE / 2}];
vec3 osteonMorphTexel(int i) { return texelFetch(osteonMorph, ivec2(i % ${MORPH_ROW}, i / ${MORPH_ROW}), 0).xyz; }
// v' = v + sum_t w_t dv_t, n' = normalize(n + sum_t w_t dn_t).
void osteonMorphed(int vertex, inout vec3 p, inout vec3 n) {
  if (osteonMorphCount == 0) return;
  for (int k = 0; k < ${MORPH_ACTIVE}; k++) {
    if (k >= osteonMorphCount) break;
    vec4 pair = osteonMorphActive[k / 2];
    vec2 tw = (k % 2 == 0) ? pair.xy : pair.zw;
    int t = int(tw.x);
    p += tw.y * osteonMorphTexel(2 * t * osteonMorphVertices + vertex);
    n += tw.y * osteonMorphTexel((2 * t + 1) * osteonMorphVertices + vertex);
  }
  n = normalize(n);
}
`;

/** Vectors (3 floats each) into RGBA texels from texel `first` of `data`. */
function putTexels(data, vectors, first) {
  for (let i = 0; i < vectors.length / 3; i++) {
    const o = 4 * (first + i);
    data[o] = vectors[3 * i]; data[o + 1] = vectors[3 * i + 1]; data[o + 2] = vectors[3 * i + 2];
  }
}

/** A mesh's morph targets (api.morph) as RGBA texels in the shader's layout, and the
 * texture's size (a 1x1 stand-in without targets): the page's and the read-back's. */
export function morphTexels(morph, vertices) {
  const texels = morph ? 2 * morph.targets * vertices : 1;
  const rows = Math.max(1, Math.ceil(texels / MORPH_ROW));
  const width = morph ? MORPH_ROW : 1;
  const data = new Float32Array(width * rows * 4);
  for (let t = 0; morph && t < morph.targets; t++) {
    putTexels(data, morph.positions.subarray(3 * t * vertices, 3 * (t + 1) * vertices), 2 * t * vertices);
    putTexels(data, morph.normals.subarray(3 * t * vertices, 3 * (t + 1) * vertices), (2 * t + 1) * vertices);
  }
  return { data, width, rows };
}

/** A float RGBA texture read texel by texel (no filtering, no mipmaps). */
function floatTexture(data, width, height) {
  const tex = new THREE.DataTexture(data, width, height, THREE.RGBAFormat, THREE.FloatType);
  tex.magFilter = THREE.NearestFilter;
  tex.minFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.needsUpdate = true;
  return tex;
}

/** The texture of a mesh's morph targets (api.morph), or a 1x1 stand-in without. */
export function morphTexture(morph, vertices) {
  const { data, width, rows } = morphTexels(morph, vertices);
  return floatTexture(data, width, rows);
}

/**
 * The weights that are not zero as the shader takes them: [t0, w0, t1, w1, ...] (the
 * MORPH_ACTIVE largest), and their count.
 */
export function activeWeights(weights) {
  const idx = [];
  for (let t = 0; t < weights.length; t++) if (weights[t] !== 0) idx.push(t);
  idx.sort((a, b) => Math.abs(weights[b]) - Math.abs(weights[a]) || a - b);
  const pairs = new Float32Array(MORPH_ACTIVE * 2);
  const n = Math.min(idx.length, MORPH_ACTIVE);
  for (let k = 0; k < n; k++) {
    pairs[2 * k] = idx[k];
    pairs[2 * k + 1] = weights[idx[k]];
  }
  return { pairs, count: n };
}

/** Sets the morph uniforms of `uniforms` to `weights` (one per target). */
export function setMorphWeights(uniforms, weights) {
  const { pairs, count } = activeWeights(weights);
  uniforms.osteonMorphCount.value = count;
  const v = uniforms.osteonMorphActive.value;
  for (let k = 0; k < v.length; k++) v[k].set(pairs[4 * k], pairs[4 * k + 1], pairs[4 * k + 2], pairs[4 * k + 3]);
}

// Dynamic wrinkles after skinning (crates/osteon/src/deform/wrinkles.rs): the core
// gives each wrinkle's amplitude a frame, a vertex rises along its skinned normal by
// its strongest wrinkle's amplitude times its weight there (attribute osteonWrinkle).
export const MAX_WRINKLES = 16;
export const WRINKLE_GLSL = /* glsl */ `
uniform bool osteonWrinkles;
uniform float osteonWrinkleAmp[${MAX_WRINKLES}];
void osteonWrinkled(vec2 wrinkle, vec3 n, inout vec3 p) {
  if (osteonWrinkles && wrinkle.y > 0.0) p += n * (osteonWrinkleAmp[int(wrinkle.x)] * wrinkle.y);
}
`;

// Free-form deformation driven by the skeleton (crates/osteon/src/deform/ffd.rs and
// skinned_lattice.rs): the core skins the lattice's control points each frame
// (osteonControl, texel (i (m+1) + j) (n+1) + k), the shader evaluates the trivariate
// Bernstein sum at each vertex's place in the box (clamped onto it, as the core does),
// and turns the normal by the cofactor of the sum's Jacobian.
export const FFD_MAX = 6;
export const FFD_GLSL = /* glsl */ `
uniform bool osteonFfd;
uniform highp sampler2D osteonControl;
uniform ivec3 osteonDivisions;
uniform vec3 osteonBoxMin;
uniform vec3 osteonBoxMax;
// B_i^d(s) and its derivative d (B_{i-1}^{d-1} - B_i^{d-1}), by raising the degree.
void osteonBasis(int d, float s, out float b[${FFD_MAX + 1}], out float db[${FFD_MAX + 1}]) {
  float p[${FFD_MAX + 1}];
  for (int i = 0; i <= ${FFD_MAX}; i++) { p[i] = 0.0; b[i] = 0.0; db[i] = 0.0; }
  p[0] = 1.0;
  for (int r = 1; r < ${FFD_MAX}; r++) {
    if (r > d - 1) break;
    for (int i = ${FFD_MAX}; i >= 1; i--) p[i] = (1.0 - s) * p[i] + s * p[i - 1];
    p[0] = (1.0 - s) * p[0];
  }
  for (int i = 0; i <= ${FFD_MAX}; i++) {
    if (i > d) break;
    float a = i <= d - 1 ? p[i] : 0.0;
    float c = i >= 1 ? p[i - 1] : 0.0;
    b[i] = (1.0 - s) * a + s * c;
    db[i] = float(d) * (c - a);
  }
}
void osteonLattice(vec3 p, vec3 n, out vec3 op, out vec3 on) {
  vec3 size = osteonBoxMax - osteonBoxMin;
  vec3 s = clamp((p - osteonBoxMin) / size, 0.0, 1.0);
  float bx[${FFD_MAX + 1}], dbx[${FFD_MAX + 1}], by[${FFD_MAX + 1}], dby[${FFD_MAX + 1}], bz[${FFD_MAX + 1}], dbz[${FFD_MAX + 1}];
  osteonBasis(osteonDivisions.x, s.x, bx, dbx);
  osteonBasis(osteonDivisions.y, s.y, by, dby);
  osteonBasis(osteonDivisions.z, s.z, bz, dbz);
  vec3 q = vec3(0.0), ds = vec3(0.0), dt = vec3(0.0), du = vec3(0.0);
  int m1 = osteonDivisions.y + 1, n1 = osteonDivisions.z + 1;
  for (int i = 0; i <= ${FFD_MAX}; i++) {
    if (i > osteonDivisions.x) break;
    for (int j = 0; j <= ${FFD_MAX}; j++) {
      if (j > osteonDivisions.y) break;
      for (int k = 0; k <= ${FFD_MAX}; k++) {
        if (k > osteonDivisions.z) break;
        vec3 c = texelFetch(osteonControl, ivec2((i * m1 + j) * n1 + k, 0), 0).xyz;
        float w = bx[i] * by[j];
        q += w * bz[k] * c;
        ds += dbx[i] * by[j] * bz[k] * c;
        dt += bx[i] * dby[j] * bz[k] * c;
        du += w * dbz[k] * c;
      }
    }
  }
  op = q;
  on = normalize(osteonCofactor(ds / size.x, dt / size.y, du / size.z, n));
}
`;

/** A texture for one frame of a lattice's control points (C texels), or a stand-in. */
export function controlTexture(count) {
  return floatTexture(new Float32Array(Math.max(1, count) * 4), Math.max(1, count), 1);
}

/** Points `tex` at frame f's control points of `control` (3C floats a frame). */
export function setControlFrame(tex, control, count, f) {
  putTexels(tex.image.data, control.subarray(3 * count * f, 3 * count * (f + 1)), 0);
  tex.needsUpdate = true;
}

// What a three.js vertex shader gets: the attributes, the skinned position and normal,
// and the weight of the selected joint for the heat map.
const VERTEX_PARS = /* glsl */ `
attribute vec4 osteonJoints0;
attribute vec4 osteonWeights0;
attribute vec2 osteonWrinkle;
attribute vec3 osteonCenter;
attribute vec3 osteonGiven;
attribute vec3 osteonGivenNormal;
// Skin on springs (crates/osteon/src/deform/jiggle.rs): the core steps the springs and
// sends each vertex's offset from its skinned position a frame; zero when off.
attribute vec3 osteonSpring;
#if OSTEON_K > 4
attribute vec4 osteonJoints1;
attribute vec4 osteonWeights1;
#else
#define osteonJoints1 vec4(0.0)
#define osteonWeights1 vec4(0.0)
#endif
uniform int osteonSelected;
varying float osteonHeat;
${SKINNING_GLSL}
${MORPH_GLSL}
${WRINKLE_GLSL}
${FFD_GLSL}
// Position and normal are morphed then skinned together, once, whichever three.js asks
// for first.
vec3 osteonPosition, osteonNormal;
bool osteonSkinned = false;
void osteonRun() {
  if (osteonSkinned) return;
  vec3 p = position, n = normal;
  osteonMorphed(gl_VertexID, p, n);
  if (osteonFfd) osteonLattice(p, n, osteonPosition, osteonNormal);
  else osteonSkin(p, n, osteonJoints0, osteonWeights0, osteonJoints1, osteonWeights1, osteonPosition, osteonNormal);
  osteonWrinkled(osteonWrinkle, osteonNormal, osteonPosition);
  osteonPosition += osteonSpring;
  osteonSkinned = true;
}
`;

const HEAT_FRAGMENT = /* glsl */ `
varying float osteonHeat;
uniform bool osteonHeatMap;
vec3 osteonHeatColor(float w) {
  // Blue (0) through green to red (1), in linear light.
  vec3 c = clamp(vec3(1.5 - abs(4.0 * w - vec3(3.0, 2.0, 1.0))), 0.0, 1.0);
  return w < 1e-3 ? vec3(0.02, 0.02, 0.12) : c * c;
}
`;

/** The palette texture of a scene: `texels` wide, one row a joint. */
export function paletteTexture(joints, texels) {
  return floatTexture(new Float32Array(joints * texels * 4), texels, joints);
}

/** Points the texture at frame `f` of a clip's palette array. */
export function setPaletteFrame(tex, palette, joints, texels, f) {
  const n = joints * texels * 4;
  tex.image.data = palette.subarray(f * n, (f + 1) * n);
  tex.needsUpdate = true;
}

/**
 * Patches a three.js material (standard, basic, depth or distance) to skin with the
 * core's palette. `uniforms` may be shared between materials: `osteonPalette`,
 * `osteonMethod`, `osteonSelected`, `osteonHeatMap`.
 */
export function skinMaterial(material, uniforms, influences, texels) {
  const scaled = texels > 5 ? 1 : 0;
  material.defines = { ...(material.defines || {}), OSTEON_K: influences, OSTEON_SCALED: scaled };
  material.onBeforeCompile = (shader) => {
    Object.assign(shader.uniforms, uniforms);
    shader.vertexShader = shader.vertexShader
      .replace('#include <skinning_pars_vertex>', VERTEX_PARS)
      .replace('#include <skinnormal_vertex>', 'osteonRun();\nobjectNormal = osteonNormal;')
      .replace(
        '#include <skinning_vertex>',
        `osteonRun();
         transformed = osteonPosition;
         osteonHeat = osteonWeightOf(osteonSelected, osteonJoints0, osteonWeights0, osteonJoints1, osteonWeights1);`,
      );
    if (shader.fragmentShader.includes('#include <color_fragment>')) {
      shader.fragmentShader = HEAT_FRAGMENT + shader.fragmentShader.replace(
        '#include <color_fragment>',
        '#include <color_fragment>\nif (osteonHeatMap) diffuseColor.rgb = osteonHeatColor(osteonHeat);',
      );
    }
  };
  material.customProgramCacheKey = () => `osteon-${material.type}-${influences}-${scaled}`;
  return material;
}

/** Uniforms for one skinned mesh instance (method 0 LBS, 1 DQS, 2 CoR, 3 given by the
 * core); `morph` the
 * texture of its targets and its vertex count (none: no morphs). */
export function skinUniforms(texture, method, morph = null, lattice = null) {
  return {
    osteonPalette: { value: texture },
    osteonMethod: { value: method },
    osteonSelected: { value: -1 },
    osteonHeatMap: { value: false },
    osteonMorph: { value: morph?.texture ?? null },
    osteonMorphVertices: { value: morph?.vertices ?? 0 },
    osteonMorphCount: { value: 0 },
    osteonMorphActive: { value: Array.from({ length: MORPH_ACTIVE / 2 }, () => new THREE.Vector4()) },
    osteonWrinkles: { value: false },
    osteonWrinkleAmp: { value: new Float32Array(MAX_WRINKLES) },
    osteonFfd: { value: false },
    osteonControl: { value: lattice?.texture ?? null },
    osteonDivisions: { value: Int32Array.from(lattice?.divisions ?? [1, 1, 1]) },
    osteonBoxMin: { value: new THREE.Vector3(...(lattice?.min ?? [0, 0, 0])) },
    osteonBoxMax: { value: new THREE.Vector3(...(lattice?.max ?? [1, 1, 1])) },
  };
}

/** three.js geometry for a scene's mesh arrays (see api.js). */
export function skinnedGeometry(mesh) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(mesh.positions, 3));
  g.setAttribute('normal', new THREE.BufferAttribute(mesh.normals, 3));
  const k = mesh.influences;
  const split = (a, first) => {
    const v = mesh.vertices;
    const out = new Float32Array(v * 4);
    for (let i = 0; i < v; i++) for (let c = 0; c < 4; c++) out[4 * i + c] = a[k * i + (first ? c : 4 + c)];
    return new THREE.BufferAttribute(out, 4);
  };
  if (k === 4) {
    g.setAttribute('osteonJoints0', new THREE.BufferAttribute(mesh.joints, 4));
    g.setAttribute('osteonWeights0', new THREE.BufferAttribute(mesh.weights, 4));
  } else {
    g.setAttribute('osteonJoints0', split(mesh.joints, true));
    g.setAttribute('osteonWeights0', split(mesh.weights, true));
    g.setAttribute('osteonJoints1', split(mesh.joints, false));
    g.setAttribute('osteonWeights1', split(mesh.weights, false));
  }
  g.setAttribute('osteonWrinkle', new THREE.BufferAttribute(mesh.wrinkles ?? new Float32Array(2 * mesh.vertices), 2));
  // The centres of rotation come later (api.centers), when CoR is first shown.
  g.setAttribute('osteonCenter', new THREE.BufferAttribute(mesh.centers ?? new Float32Array(3 * mesh.vertices), 3));
  g.setAttribute('osteonSpring', new THREE.BufferAttribute(new Float32Array(3 * mesh.vertices), 3));
  // Delta mush and direct delta mush: the core's positions and normals a frame (api.given).
  g.setAttribute('osteonGiven', new THREE.BufferAttribute(new Float32Array(3 * mesh.vertices), 3));
  g.setAttribute('osteonGivenNormal', new THREE.BufferAttribute(new Float32Array(3 * mesh.vertices), 3));
  g.setIndex(new THREE.BufferAttribute(mesh.indices, 1));
  if (mesh.uvs) g.setAttribute('uv', new THREE.BufferAttribute(mesh.uvs, 2));
  return g;
}
