// The stage the characters stand on: renderer, camera and orbit controls, lights with
// a shadow-casting sun, the floor and its grid, and the framing of a box of interest.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

/**
 * The renderer. On WebGL that runs on the CPU (SwiftShader, llvmpipe) every pixel
 * counts: no multisampling and a smaller, harder shadow map. The context is made first
 * without multisampling to ask what it runs on, and kept when that is software
 * (`quality`: 'low' or 'high' forces the choice).
 */
function makeRenderer(screenshot, quality) {
  const canvas = document.createElement('canvas');
  const gl = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: screenshot });
  const info = gl?.getExtension('WEBGL_debug_renderer_info');
  const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : '';
  const software = quality ? quality === 'low' : /swiftshader|llvmpipe|software/i.test(name);
  if (software) return [new THREE.WebGLRenderer({ canvas, context: gl }), true];
  gl?.getExtension('WEBGL_lose_context')?.loseContext();
  return [new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: screenshot }), false];
}

/**
 * The floor's grid, drawn by the fragment shader of a plane: lines of one `step` and
 * heavier ones every ten, a pixel wide at any distance (screen-space derivatives), fading
 * out towards the edge. (Line segments crossing the camera's plane vanish under
 * SwiftShader; a shaded plane has no such edge case.)
 */
function gridMaterial() {
  return new THREE.ShaderMaterial({
    uniforms: {
      step: { value: 1 },
      reach: { value: 10 },
      centre: { value: new THREE.Vector2() },
      minor: { value: new THREE.Color(0x444c56) },
      major: { value: new THREE.Color(0x68737f) },
    },
    vertexShader: /* glsl */ `
      varying vec3 vWorld;
      void main() {
        vec4 w = modelMatrix * vec4(position, 1.0);
        vWorld = w.xyz;
        gl_Position = projectionMatrix * viewMatrix * w;
      }`,
    fragmentShader: /* glsl */ `
      uniform float step;
      uniform float reach;
      uniform vec2 centre;
      uniform vec3 minor;
      uniform vec3 major;
      varying vec3 vWorld;
      float lines(vec2 p) {
        vec2 g = abs(fract(p - 0.5) - 0.5) / fwidth(p);
        return 1.0 - min(min(g.x, g.y), 1.0);
      }
      void main() {
        float a = lines(vWorld.xz / step), b = lines(vWorld.xz / (10.0 * step));
        float fade = 1.0 - smoothstep(0.6 * reach, reach, length(vWorld.xz - centre));
        float alpha = max(0.7 * a, b) * fade;
        if (alpha < 0.01) discard;
        gl_FragColor = vec4(mix(minor, major, b), alpha);
      }`,
    transparent: true,
    depthWrite: false,
  });
}

export class Stage {
  constructor(container, { screenshot = false, quality = null } = {}) {
    this.container = container;
    const [renderer, software] = makeRenderer(screenshot, quality);
    this.renderer = renderer;
    this.software = software;
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.shadowMap.enabled = true;
    renderer.shadowMap.type = software ? THREE.PCFShadowMap : THREE.PCFSoftShadowMap;
    container.append(renderer.domElement);
    this.world = new THREE.Scene();
    this.world.background = new THREE.Color(0x24282e);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
    this.controls = new OrbitControls(this.camera, renderer.domElement);
    this.controls.enableDamping = false;
    this.world.add(new THREE.HemisphereLight(0xdde6ff, 0x4a4238, 1.6));
    this.sun = new THREE.DirectionalLight(0xffffff, 2.2);
    this.sun.castShadow = true;
    this.sun.shadow.mapSize.setScalar(software ? 1024 : 2048);
    this.world.add(this.sun, this.sun.target);
    // The floor takes shadows but writes no depth, so the grid on it never fights it.
    this.ground = new THREE.Mesh(
      new THREE.PlaneGeometry(1, 1),
      new THREE.ShadowMaterial({ opacity: 0.35, depthWrite: false }),
    );
    this.ground.renderOrder = -2;
    this.ground.rotation.x = -Math.PI / 2;
    this.ground.receiveShadow = true;
    this.world.add(this.ground);
    this.grid = new THREE.Mesh(new THREE.PlaneGeometry(1, 1), gridMaterial());
    this.grid.rotation.x = -Math.PI / 2;
    this.grid.renderOrder = -3;
    this.world.add(this.grid);
    this.framed = null;
    this.lightRadius = 1;
  }

  /**
   * Points the camera at `box` (the characters) and lays the floor and its grid under
   * `everything` (where they go), at its lowest point. Nothing moves when the box is
   * the one already framed, so that the user's orbit stays.
   */
  frame(box, everything) {
    const { camera, controls, ground, sun } = this;
    const size = box.getSize(new THREE.Vector3());
    const center = box.getCenter(new THREE.Vector3());
    const radius = Math.max(1e-6, 0.5 * size.length());
    const key = `${center.toArray().map((v) => v.toFixed(4))}|${radius.toFixed(4)}`;
    if (key === this.framed) return;
    this.framed = key;
    const dist = (radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2))) * 1.05;
    camera.near = dist / 200;
    camera.far = dist * 50;
    camera.position.copy(center).add(new THREE.Vector3(0.35, 0.3, 1).normalize().multiplyScalar(dist));
    camera.updateProjectionMatrix();
    controls.target.copy(center);
    controls.update();
    const floorY = everything.min.y;
    const reach = Math.max(radius * 4, 0.6 * everything.getSize(new THREE.Vector3()).length());
    const c = everything.getCenter(new THREE.Vector3());
    ground.position.set(c.x, floorY, c.z);
    ground.scale.setScalar(reach * 3);
    const g = this.grid.material.uniforms;
    g.step.value = Math.pow(10, Math.round(Math.log10(radius / 3)));
    g.reach.value = reach * 1.2;
    g.centre.value.set(c.x, c.z);
    this.grid.position.set(c.x, floorY, c.z);
    this.grid.scale.setScalar(reach * 2.4);
    this.lightRadius = radius;
    const s = sun.shadow.camera;
    s.left = s.bottom = -radius * 1.6;
    s.right = s.top = radius * 1.6;
    s.near = radius * 0.1;
    s.far = radius * 8;
    s.updateProjectionMatrix();
  }

  /** The canvas follows its container's size. */
  resize() {
    const { renderer, camera, container } = this;
    const w = container.clientWidth, h = container.clientHeight;
    const c = renderer.domElement, r = renderer.getPixelRatio();
    if (c.width !== Math.round(w * r) || c.height !== Math.round(h * r)) {
      renderer.setSize(w, h, true);
      camera.aspect = w / Math.max(1, h);
      camera.updateProjectionMatrix();
    }
  }

  /** Draws a frame; the sun and its shadow camera stay over what the camera looks at. */
  render() {
    const { sun, controls } = this;
    sun.target.position.copy(controls.target);
    sun.position.copy(controls.target).add(new THREE.Vector3(0.5, 1.2, 0.7).multiplyScalar(this.lightRadius * 2.5));
    this.renderer.render(this.world, this.camera);
  }
}
