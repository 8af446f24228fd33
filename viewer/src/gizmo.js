// Rotating a joint directly (forward kinematics editing): three.js's rotation gizmo
// sits on the selected joint; as it turns, the turn since the press (a rotation in the
// scene's frame) goes to the core, which turns the joint about itself within its
// degrees of freedom and sends back the pose. The page composes no rotations.
import * as THREE from 'three';
import { TransformControls } from 'three/addons/controls/TransformControls.js';

export class Gizmo {
  /**
   * `target()` gives {sc, joint, f, position} (the selected joint, scene coordinates)
   * or null; `begin(sc, joint, f)` starts an edit, `turn(sc, joint, f, by)` asks the
   * core for the joint turned by `by` ([x, y, z, w], scene frame) since the press;
   * `redraw()` asks for a frame.
   */
  constructor(stage, target, begin, turn, redraw) {
    this.stage = stage;
    this.target = target;
    this.handle = new THREE.Object3D();
    stage.world.add(this.handle);
    this.controls = new TransformControls(stage.camera, stage.renderer.domElement);
    this.controls.setMode('rotate');
    this.controls.setSpace('world');
    this.controls.setSize(0.8);
    this.helper = this.controls.getHelper();
    stage.world.add(this.helper);
    this.enabled = false;
    this.held = null;
    this.controls.addEventListener('dragging-changed', (e) => {
      stage.controls.enabled = !e.value;
      if (e.value) {
        const t = this.target();
        if (!t) return;
        this.held = t;
        this.handle.quaternion.identity();
        begin(t.sc, t.joint, t.f);
      } else {
        this.held = null;
        this.handle.quaternion.identity();
      }
    });
    this.controls.addEventListener('objectChange', () => {
      const t = this.held;
      if (!t) return;
      // The handle's world turn in the scene group's frame.
      const g = new THREE.Quaternion();
      t.sc.group.getWorldQuaternion(g);
      const by = g.clone().invert().multiply(this.handle.quaternion).multiply(g);
      turn(t.sc, t.joint, t.f, by.toArray());
    });
    this.controls.addEventListener('change', () => redraw());
  }

  /** Shows the gizmo (on the selected joint) or hides it. */
  setEnabled(on) {
    this.enabled = on;
    this.place();
  }

  /** Puts the gizmo on the selected joint (each frame drawn). */
  place() {
    const t = this.enabled ? this.target() : null;
    if (!t) {
      this.controls.detach();
      return;
    }
    if (!this.held) {
      t.sc.group.updateMatrixWorld();
      this.handle.position.copy(new THREE.Vector3(...t.position).applyMatrix4(t.sc.group.matrixWorld));
    }
    if (this.controls.object !== this.handle) this.controls.attach(this.handle);
  }

  /** Whether the pointer is on one of the gizmo's rings (it takes the press then). */
  hovered() {
    return this.enabled && this.controls.axis !== null;
  }
}
