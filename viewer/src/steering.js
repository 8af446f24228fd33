// A character steered with the keyboard (osteon view --steer): W, A, S, D push a stick
// relative to the camera (W away from it), Shift runs. The page sends the stick and
// the frames elapsed (at 60 a second) to the core, which runs motion matching, and
// draws the pose it gets back; one request in flight, the camera follows the root.
// The page holds no animation math: the stick is a direction in the view.
import * as THREE from 'three';

const KEYS = { KeyW: 'w', KeyA: 'a', KeyS: 's', KeyD: 'd', ArrowUp: 'w', ArrowLeft: 'a', ArrowDown: 's', ArrowRight: 'd' };

export class Steering {
  /** `ask(stick, run, frames)` returns the posed frame; `show(posed)` draws it. */
  constructor(stage, ask, show) {
    this.stage = stage;
    this.ask = ask;
    this.show = show;
    this.held = new Set();
    this.run = false;
    this.owed = 0; // seconds of motion not yet asked for
    this.inFlight = false;
    this.steps = 0; // answers drawn (tests wait on them)
    this.frames = 0; // frames of motion drawn: the steered clock (a busy machine runs it slow)
    const key = (down) => (e) => {
      if (e.target instanceof HTMLInputElement) return;
      if (e.key === 'Shift') this.run = down;
      const k = KEYS[e.code];
      if (!k) return;
      if (down) this.held.add(k); else this.held.delete(k);
      e.preventDefault();
    };
    window.addEventListener('keydown', key(true));
    window.addEventListener('keyup', key(false));
    window.addEventListener('blur', () => { this.held.clear(); this.run = false; });
  }

  /** The stick on the floor: forward is the camera's view direction, flattened. */
  stick() {
    const fwd = new THREE.Vector3();
    this.stage.camera.getWorldDirection(fwd);
    fwd.y = 0;
    if (fwd.lengthSq() < 1e-9) fwd.set(0, 0, -1);
    fwd.normalize();
    const right = new THREE.Vector3(-fwd.z, 0, fwd.x);
    const f = (this.held.has('w') ? 1 : 0) - (this.held.has('s') ? 1 : 0);
    const r = (this.held.has('d') ? 1 : 0) - (this.held.has('a') ? 1 : 0);
    const v = fwd.multiplyScalar(f).add(right.multiplyScalar(r));
    if (v.lengthSq() > 1) v.normalize();
    return [v.x, v.z];
  }

  /** Called every animation frame with the seconds since the last. */
  tick(dt) {
    this.owed = Math.min(0.5, this.owed + dt);
    const frames = Math.min(30, Math.floor(this.owed * 60));
    if (this.inFlight || frames < 1) return;
    this.owed -= frames / 60;
    this.inFlight = true;
    this.ask(this.stick(), this.run, frames)
      .then((posed) => { this.show(posed); this.steps++; this.frames += frames; })
      .catch((err) => console.warn(err))
      .finally(() => { this.inFlight = false; });
  }
}
