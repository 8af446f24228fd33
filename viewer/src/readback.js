// GPU read-back: runs the page's skinning GLSL (skinning.js) over a mesh with WebGL2
// transform feedback and returns the skinned positions, so that the tests can compare
// what the GPU draws with the core's CPU kernels.
import { SKINNING_GLSL, MORPH_GLSL, WRINKLE_GLSL, FFD_GLSL, activeWeights, morphTexels } from './skinning.js';

function compile(gl, type, src) {
  const s = gl.createShader(type);
  gl.shaderSource(s, src);
  gl.compileShader(s);
  if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
  return s;
}

/**
 * Skins `mesh` (api.js arrays) with one frame's palette (4 texels J floats) on the GPU;
 * method 0 LBS, 1 DQS, 2 CoR (about `mesh.centers`), 3 the core's positions and normals
 * `given` ({ positions, normals }, 3V floats each); morphed first by `morph` (api.morph) at `weights` when given,
 * wrinkled after by `amplitudes` (one a wrinkle) when given; through `lattice`
 * ({ control: 3C floats, divisions, min, max }) instead of skinned when given.
 * Returns 3V floats.
 */
export function gpuSkin(mesh, palette, joints, texels, method, morph = null, weights = null, amplitudes = null, lattice = null, springs = null, given = null) {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) throw new Error('no WebGL2');
  const k = mesh.influences;
  const vs = `#version 300 es
#define OSTEON_K ${k}
#define OSTEON_SCALED ${texels > 5 ? 1 : 0}
precision highp float;
precision highp int;
in vec3 position;
in vec3 normal;
in vec4 osteonJoints0;
in vec4 osteonWeights0;
in vec2 osteonWrinkle;
in vec3 osteonCenter;
in vec3 osteonGiven;
in vec3 osteonGivenNormal;
in vec3 osteonSpring;
${k > 4 ? 'in vec4 osteonJoints1;\nin vec4 osteonWeights1;' : '#define osteonJoints1 vec4(0.0)\n#define osteonWeights1 vec4(0.0)'}
out vec3 skinnedPosition;
out vec3 skinnedNormal;
${SKINNING_GLSL}
${MORPH_GLSL}
${WRINKLE_GLSL}
${FFD_GLSL}
void main() {
  vec3 p = position, n = normal;
  osteonMorphed(gl_VertexID, p, n);
  if (osteonFfd) osteonLattice(p, n, skinnedPosition, skinnedNormal);
  else osteonSkin(p, n, osteonJoints0, osteonWeights0, osteonJoints1, osteonWeights1, skinnedPosition, skinnedNormal);
  osteonWrinkled(osteonWrinkle, skinnedNormal, skinnedPosition);
  skinnedPosition += osteonSpring;
  gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}`;
  const fs = `#version 300 es
precision highp float;
out vec4 color;
void main() { color = vec4(0.0); }`;
  const prog = gl.createProgram();
  gl.attachShader(prog, compile(gl, gl.VERTEX_SHADER, vs));
  gl.attachShader(prog, compile(gl, gl.FRAGMENT_SHADER, fs));
  gl.transformFeedbackVaryings(prog, ['skinnedPosition', 'skinnedNormal'], gl.SEPARATE_ATTRIBS);
  gl.linkProgram(prog);
  if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
  gl.useProgram(prog);

  const v = mesh.vertices;
  const attribute = (name, data, size) => {
    const loc = gl.getAttribLocation(prog, name);
    if (loc < 0) return;
    const b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    gl.enableVertexAttribArray(loc);
    gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
  };
  const part = (a, first) => {
    const out = new Float32Array(4 * v);
    for (let i = 0; i < v; i++) for (let c = 0; c < 4; c++) out[4 * i + c] = a[k * i + (first ? 0 : 4) + c];
    return out;
  };
  attribute('position', mesh.positions, 3);
  attribute('normal', mesh.normals, 3);
  attribute('osteonJoints0', part(mesh.joints, true), 4);
  attribute('osteonWeights0', part(mesh.weights, true), 4);
  attribute('osteonWrinkle', mesh.wrinkles ?? new Float32Array(2 * v), 2);
  attribute('osteonCenter', mesh.centers ?? new Float32Array(3 * v), 3);
  attribute('osteonSpring', springs ?? new Float32Array(3 * v), 3);
  attribute('osteonGiven', given?.positions ?? new Float32Array(3 * v), 3);
  attribute('osteonGivenNormal', given?.normals ?? new Float32Array(3 * v), 3);
  if (k > 4) {
    attribute('osteonJoints1', part(mesh.joints, false), 4);
    attribute('osteonWeights1', part(mesh.weights, false), 4);
  }

  // A float texture on texture unit `unit`, bound to the sampler `name`.
  const texture = (unit, name, width, height, data) => {
    const tex = gl.createTexture();
    gl.activeTexture(gl.TEXTURE0 + unit);
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, width, height, 0, gl.RGBA, gl.FLOAT, data);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    gl.uniform1i(gl.getUniformLocation(prog, name), unit);
  };
  texture(0, 'osteonPalette', texels, joints, palette);
  gl.uniform1i(gl.getUniformLocation(prog, 'osteonMethod'), method);
  // The morph targets in the page's layout (skinning.js).
  const m = morphTexels(morph, v);
  texture(1, 'osteonMorph', m.width, m.rows, m.data);
  gl.uniform1i(gl.getUniformLocation(prog, 'osteonMorphVertices'), v);
  const active = activeWeights(morph && weights ? weights : []);
  gl.uniform1i(gl.getUniformLocation(prog, 'osteonMorphCount'), active.count);
  gl.uniform4fv(gl.getUniformLocation(prog, 'osteonMorphActive'), active.pairs);
  gl.uniform1i(gl.getUniformLocation(prog, 'osteonWrinkles'), amplitudes ? 1 : 0);
  const count = lattice ? lattice.control.length / 3 : 1;
  const cdata = new Float32Array(4 * count);
  for (let c = 0; lattice && c < count; c++) for (let k = 0; k < 3; k++) cdata[4 * c + k] = lattice.control[3 * c + k];
  texture(2, 'osteonControl', count, 1, cdata);
  gl.uniform1i(gl.getUniformLocation(prog, 'osteonFfd'), lattice ? 1 : 0);
  if (lattice) {
    gl.uniform3iv(gl.getUniformLocation(prog, 'osteonDivisions'), Int32Array.from(lattice.divisions));
    gl.uniform3fv(gl.getUniformLocation(prog, 'osteonBoxMin'), Float32Array.from(lattice.min));
    gl.uniform3fv(gl.getUniformLocation(prog, 'osteonBoxMax'), Float32Array.from(lattice.max));
  }
  if (amplitudes) gl.uniform1fv(gl.getUniformLocation(prog, 'osteonWrinkleAmp'), Float32Array.from({ length: 16 }, (_, i) => amplitudes[i] ?? 0));

  const outputs = [0, 1].map((i) => {
    const b = gl.createBuffer();
    gl.bindBuffer(gl.TRANSFORM_FEEDBACK_BUFFER, b);
    gl.bufferData(gl.TRANSFORM_FEEDBACK_BUFFER, 12 * v, gl.STREAM_READ);
    gl.bindBufferBase(gl.TRANSFORM_FEEDBACK_BUFFER, i, b);
    return b;
  });
  gl.enable(gl.RASTERIZER_DISCARD);
  gl.beginTransformFeedback(gl.POINTS);
  gl.drawArrays(gl.POINTS, 0, v);
  gl.endTransformFeedback();
  gl.disable(gl.RASTERIZER_DISCARD);
  const out = new Float32Array(3 * v);
  gl.bindBufferBase(gl.TRANSFORM_FEEDBACK_BUFFER, 0, null);
  gl.bindBuffer(gl.COPY_READ_BUFFER, outputs[0]);
  gl.getBufferSubData(gl.COPY_READ_BUFFER, 0, out);
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return out;
}
