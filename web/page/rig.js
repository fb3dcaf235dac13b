// Between a character's rig (its units, its up axis: what the solver takes and gives) and the
// page's world (three.js: metres, +Y up). glTF characters are metres and +Y up already; a BVH or
// database rig may be centimetres, or +Z up (turned by the rotation taking +Z to +Y).

import * as THREE from 'three';

const Z_TO_Y = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(1, 0, 0), -Math.PI / 2);

export class RigSpace {
  constructor(character) {
    this.metresPerUnit = character.cmPerUnit / 100;
    this.turn = character.upAxis === 'z' ? Z_TO_Y.clone() : new THREE.Quaternion();
    this.unturn = this.turn.clone().invert();
    this.q = new THREE.Quaternion();
  }

  /** Point `i` of a flat rig array (3 or 7 numbers a point, `stride`) into `out`, world. */
  point(values, i, stride, out) {
    const k = i * stride;
    return out.set(values[k], values[k + 1], values[k + 2]).multiplyScalar(this.metresPerUnit).applyQuaternion(this.turn);
  }

  /** The rotation of transform `i` of a flat array of transforms (7 numbers) into `out`, world. */
  rotation(values, i, out) {
    const k = 7 * i + 3;
    this.q.set(values[k], values[k + 1], values[k + 2], values[k + 3]);
    return out.copy(this.turn).multiply(this.q).multiply(this.unturn);
  }

  /** A world point into the rig's units and axes, at `k` of `out` (a Float64Array). */
  toRig(v, out, k = 0) {
    const p = v.clone().applyQuaternion(this.unturn).divideScalar(this.metresPerUnit);
    out[k] = p.x; out[k + 1] = p.y; out[k + 2] = p.z;
    return out;
  }

  /** A world transform (position, quaternion) as the rig's 7 numbers. */
  transformToRig(position, quaternion) {
    const out = new Float64Array(7);
    this.toRig(position, out);
    const q = this.unturn.clone().multiply(quaternion).multiply(this.turn);
    out.set([q.x, q.y, q.z, q.w], 3);
    return out;
  }
}
