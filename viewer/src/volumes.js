// Bounding volumes per bone, drawn and clicked: the core fits a capsule a joint (in
// its frame, holding every vertex it carries) and poses them; the page asks for the
// capsules of the frame it shows and draws them as wireframes, and sends a click's
// ray to the server, which answers the joint whose volume it meets first. The page
// holds no geometry of its own: it places what it is given.
import * as THREE from 'three';
import * as api from './api.js';

const material = new THREE.MeshBasicMaterial({ color: 0x2f7fd8, wireframe: true, transparent: true, opacity: 0.45 });
const up = new THREE.Vector3(0, 1, 0);

export class Volumes {
  constructor() {
    this.shown = new Map(); // scene -> { frame, group }
    this.inFlight = new Set();
  }

  /** Draws scene sc's capsules at its frame (fetched once a frame), or hides them. */
  update(sc, on, redraw) {
    let s = this.shown.get(sc);
    if (!on || !sc.clip || !sc.meta.mesh) {
      if (s) s.group.visible = false;
      return;
    }
    const f = Math.max(0, sc.frame);
    if (s && s.frame === f) { s.group.visible = true; return; }
    if (this.inFlight.has(sc)) return;
    this.inFlight.add(sc);
    api.volumes(sc.meta, sc.clipIndex, f).then((rows) => {
      if (!s) {
        s = { frame: -1, group: new THREE.Group() };
        sc.group.add(s.group);
        this.shown.set(sc, s);
      }
      s.group.clear();
      for (const [, ax, ay, az, bx, by, bz, r] of rows) {
        const a = new THREE.Vector3(ax, ay, az), b = new THREE.Vector3(bx, by, bz);
        const axis = b.clone().sub(a);
        const len = axis.length();
        const m = new THREE.Mesh(new THREE.CapsuleGeometry(r, len, 4, 12), material);
        m.position.copy(a).add(b).multiplyScalar(0.5);
        if (len > 0) m.quaternion.setFromUnitVectors(up, axis.divideScalar(len));
        s.group.add(m);
      }
      s.frame = f;
      s.count = rows.length;
      s.group.visible = true;
    }).catch((err) => console.warn(err))
      .finally(() => { this.inFlight.delete(sc); redraw(); });
  }

  /** Capsules drawn for scene sc now (tests). */
  count(sc) {
    const s = this.shown.get(sc);
    return s && s.group.visible ? s.count : 0;
  }
}

/**
 * A click (press and release within 4 pixels, not a drag) on the canvas: the ray
 * under the pointer in scene sc's coordinates goes to the server; `chosen(joint)` is
 * called with the joint it meets (or nothing when it meets none).
 */
export function clickToPick(stage, scene, chosen) {
  const el = stage.renderer.domElement;
  let down = null;
  el.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
  el.addEventListener('pointerup', (e) => {
    if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4) return;
    down = null;
    const sc = scene();
    if (!sc?.clip || !sc.meta.mesh) return;
    const r = el.getBoundingClientRect();
    pickAt(stage, sc, e.clientX - r.left, e.clientY - r.top).then((hit) => {
      if (hit.joint !== null) chosen(hit.joint);
    }).catch((err) => console.warn(err));
  });
}

/** The server's answer for the ray under CSS pixel (x, y) of the canvas, in sc. */
export function pickAt(stage, sc, x, y) {
  const { camera, container } = stage;
  const ndc = new THREE.Vector2((x / container.clientWidth) * 2 - 1, -(y / container.clientHeight) * 2 + 1);
  const ray = new THREE.Raycaster();
  ray.setFromCamera(ndc, camera);
  sc.group.updateMatrixWorld();
  const o = sc.group.worldToLocal(ray.ray.origin.clone());
  const d = sc.group.worldToLocal(ray.ray.origin.clone().add(ray.ray.direction)).sub(o);
  return api.pick(sc.meta, sc.clipIndex, Math.max(0, sc.frame), o.toArray(), d.toArray());
}
