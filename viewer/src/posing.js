// Posing by dragging: press on a joint of the skeleton, drag, and the core solves the
// chain above it (inverse kinematics) so that the joint follows the pointer in the
// plane facing the camera; a round trip on loopback takes a few milliseconds, and one
// request at a time is in flight (the latest pointer position wins). The page holds no
// IK: it sends the point and draws the pose it gets back.
import * as THREE from 'three';

export class Posing {
  /**
   * `pickable()` lists [{sc, positions, f}] (a scene, its joint positions, the frame);
   * `solve(sc, joint, at, f)` asks the server for frame f and draws the answer.
   */
  constructor(stage, pickable, solve, { begin = () => {}, busyElsewhere = () => false } = {}) {
    this.stage = stage;
    this.pickable = pickable;
    this.solve = solve;
    this.begin = begin; // called with (sc, joint, f) as a drag starts (undo, selection)
    this.busyElsewhere = busyElsewhere; // true while the pointer is on the gizmo
    this.drag = null;
    this.inFlight = 0;
    this.pending = null;
    const el = stage.renderer.domElement;
    el.addEventListener('pointerdown', (e) => this.down(e), { capture: true });
    el.addEventListener('pointermove', (e) => this.move(e));
    el.addEventListener('pointerup', (e) => this.up(e));
  }

  /** The joint under CSS pixel (x, y), within 12 pixels, or null. */
  pick(x, y) {
    const { camera, container } = this.stage;
    const w = container.clientWidth, h = container.clientHeight;
    let best = null, bestD = 12;
    const v = new THREE.Vector3();
    for (const { sc, positions, f } of this.pickable()) {
      const j = positions.length / 3;
      sc.group.updateMatrixWorld();
      for (let i = 0; i < j; i++) {
        v.fromArray(positions, 3 * i).applyMatrix4(sc.group.matrixWorld).project(camera);
        if (v.z > 1) continue;
        const px = (v.x + 1) / 2 * w, py = (1 - v.y) / 2 * h;
        const d = Math.hypot(px - x, py - y);
        if (d < bestD) { bestD = d; best = { sc, joint: i, f }; }
      }
    }
    return best;
  }

  down(e) {
    if (this.busyElsewhere()) return;
    const r = this.stage.renderer.domElement.getBoundingClientRect();
    const hit = this.pick(e.clientX - r.left, e.clientY - r.top);
    if (!hit) return;
    e.stopImmediatePropagation();
    this.begin(hit.sc, hit.joint, hit.f);
    this.stage.controls.enabled = false;
    const { sc, joint } = hit;
    const p = new THREE.Vector3().fromArray(this.pickable().find((x) => x.sc === sc).positions, 3 * joint);
    const world = p.clone().applyMatrix4(sc.group.matrixWorld);
    const normal = new THREE.Vector3();
    this.stage.camera.getWorldDirection(normal);
    this.drag = { ...hit, plane: new THREE.Plane().setFromNormalAndCoplanarPoint(normal, world) };
    this.stage.renderer.domElement.setPointerCapture?.(e.pointerId);
  }

  move(e) {
    if (!this.drag) return;
    const r = this.stage.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.stage.camera);
    const hit = new THREE.Vector3();
    if (!ray.ray.intersectPlane(this.drag.plane, hit)) return;
    const { sc, joint, f } = this.drag;
    const at = sc.group.worldToLocal(hit.clone()).toArray();
    this.request(sc, joint, at, f);
  }

  up() {
    if (!this.drag) return;
    this.drag = null;
    this.stage.controls.enabled = true;
  }

  /** One request in flight; the last point asked while it runs goes next. */
  request(sc, joint, at, f) {
    this.queue(() => this.solve(sc, joint, at, f));
  }

  /** Runs `job` (returns a promise) now, or after the one in flight if the last asked. */
  queue(job) {
    if (this.inFlight) { this.pending = job; return; }
    this.inFlight++;
    job()
      .catch((err) => console.warn(err))
      .finally(() => {
        this.inFlight--;
        if (this.pending) { const p = this.pending; this.pending = null; this.queue(p); }
      });
  }

  /** Whether a drag is under way (the gizmo leaves the pointer alone then). */
  dragging() {
    return this.drag !== null;
  }

  /** Requests still to answer (tests wait for none). */
  busy() {
    return this.inFlight + (this.pending ? 1 : 0);
  }
}
