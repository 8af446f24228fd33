// The skeleton as the course draws it: a ball at each joint, a tapered bone from each
// parent to each child. Joint positions come from the core, one array a frame; only
// the drawing (placing each instance) happens here. Drawn over the mesh.
import * as THREE from 'three';

export const JOINT_COLOR = new THREE.Color(0xff8800);
export const SELECTED_COLOR = new THREE.Color(0x00d8ff);
const BONE_COLOR = new THREE.Color(0xe8e8e8);

/** A bone shape along +Y from 0 to 1: a thin double pyramid, widest near its root. */
function boneGeometry() {
  const w = 0.08, neck = 0.15;
  const v = [
    0, 0, 0, w, neck, 0, 0, neck, w, -w, neck, 0, 0, neck, -w, 0, 1, 0,
  ];
  const idx = [0, 2, 1, 0, 3, 2, 0, 4, 3, 0, 1, 4, 5, 1, 2, 5, 2, 3, 5, 3, 4, 5, 4, 1];
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(v, 3));
  g.setIndex(idx);
  g.computeVertexNormals();
  return g;
}

export class SkeletonView {
  constructor(meta, size) {
    this.joints = meta.joints;
    this.group = new THREE.Group();
    const j = this.joints.length;
    this.bones = this.joints.map((jt, i) => [jt.parent, i]).filter(([p]) => p >= 0);
    const overlay = (color) => new THREE.MeshBasicMaterial({ color, depthTest: false, transparent: true });
    this.boneMesh = new THREE.InstancedMesh(boneGeometry(), overlay(BONE_COLOR), Math.max(1, this.bones.length));
    this.boneMesh.count = this.bones.length;
    this.boneMesh.renderOrder = 10;
    this.radius = size * 0.008;
    this.boneGirth = size * 0.12;
    // White material: the instance colours (joint or selected) give the colour.
    this.jointMesh = new THREE.InstancedMesh(new THREE.SphereGeometry(1, 16, 12), overlay(0xffffff), j);
    this.jointMesh.renderOrder = 11;
    for (const m of [this.boneMesh, this.jointMesh]) {
      m.frustumCulled = false;
      this.group.add(m);
    }
    for (let i = 0; i < j; i++) this.jointMesh.setColorAt(i, JOINT_COLOR);
    this.selected = -1;
    this.trail = null;
    this._m = new THREE.Matrix4();
    this._q = new THREE.Quaternion();
    this._a = new THREE.Vector3();
    this._b = new THREE.Vector3();
    this._s = new THREE.Vector3();
    this._up = new THREE.Vector3(0, 1, 0);
  }

  /** Places joints and bones at frame `f` of `positions` (3J floats a frame). */
  update(positions, f) {
    const j = this.joints.length, base = 3 * j * f;
    const at = (i, v) => v.set(positions[base + 3 * i], positions[base + 3 * i + 1], positions[base + 3 * i + 2]);
    for (let i = 0; i < j; i++) {
      const r = this.joints[i].endSite ? this.radius * 0.6 : this.radius;
      this._m.makeScale(r, r, r).setPosition(at(i, this._a));
      if (i === this.selected) this._m.scale(this._s.set(1.6, 1.6, 1.6));
      this.jointMesh.setMatrixAt(i, this._m);
    }
    this.bones.forEach(([p, c], k) => {
      at(p, this._a);
      at(c, this._b).sub(this._a);
      const len = this._b.length();
      if (len < 1e-9) {
        this._m.makeScale(0, 0, 0);
      } else {
        this._q.setFromUnitVectors(this._up, this._b.divideScalar(len));
        const girth = Math.min(len, this.boneGirth);
        this._m.compose(this._a, this._q, this._s.set(girth, len, girth));
      }
      this.boneMesh.setMatrixAt(k, this._m);
    });
    this.jointMesh.instanceMatrix.needsUpdate = true;
    this.boneMesh.instanceMatrix.needsUpdate = true;
  }

  select(joint, positions) {
    if (this.selected >= 0) this.jointMesh.setColorAt(this.selected, JOINT_COLOR);
    this.selected = joint;
    if (joint >= 0) this.jointMesh.setColorAt(joint, SELECTED_COLOR);
    this.jointMesh.instanceColor.needsUpdate = true;
    this.setTrail(positions);
  }

  /** The selected joint's path over the whole clip. */
  setTrail(positions) {
    if (this.trail) {
      this.group.remove(this.trail);
      this.trail.geometry.dispose();
      this.trail = null;
    }
    if (this.selected < 0 || !positions) return;
    const j = this.joints.length, f = positions.length / (3 * j);
    const pts = new Float32Array(3 * f);
    for (let i = 0; i < f; i++) for (let c = 0; c < 3; c++) pts[3 * i + c] = positions[3 * (j * i + this.selected) + c];
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pts, 3));
    this.trail = new THREE.Line(g, new THREE.LineBasicMaterial({ color: SELECTED_COLOR, depthTest: false, transparent: true }));
    this.trail.renderOrder = 9;
    this.trail.frustumCulled = false;
    this.group.add(this.trail);
  }
}
