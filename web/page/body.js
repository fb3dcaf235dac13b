// A body for a character that brings no mesh of its own (the database's character, a BVH): a
// capsule along each bone, sized by the body part it belongs to, and a head, skinned rigidly to
// the joints in the pose the solver starts from.

import * as THREE from 'three';
import { mergeGeometries } from 'three/addons/utils/BufferGeometryUtils.js';

/** Radii (metres, for a body 1.7 m tall) of the capsules below a joint of each role. */
const RADIUS = {
  root: 0.085, spine: 0.11, neck: 0.05, shoulder: 0.05, upper_arm: 0.045, forearm: 0.037, hand: 0.011,
  thigh: 0.07, shin: 0.052, foot: 0.045, toe: 0.04,
};
const ROLES = ['root', 'neck', 'head', ...['left', 'right'].flatMap((side) =>
  ['shoulder', 'upper_arm', 'forearm', 'hand', 'thigh', 'shin', 'foot', 'toe'].map((part) => `${side}_${part}`))];

/** Each joint's body part: the role of the nearest joint at or above it that has one ('spine'
 * for the joints between the root and the neck); and the joints that have one themselves (the
 * body's frame, not a helper bone such as a twist, a breast or a toe's joints). */
function bodyParts(character) {
  const parents = character.parents;
  const part = new Array(parents.length).fill(null);
  const roleOf = new Map();
  for (const role of ROLES) {
    const j = character.roleJoint(role);
    if (j >= 0) roleOf.set(j, role.replace(/^(left|right)_/, ''));
  }
  const neck = character.roleJoint('neck');
  for (let j = parents[neck]; neck >= 0 && j >= 0 && !roleOf.has(j); j = parents[j]) roleOf.set(j, 'spine');
  for (let j = 0; j < parents.length; j++) part[j] = roleOf.get(j) ?? (parents[j] >= 0 ? part[parents[j]] : null);
  return { part, framed: new Set(roleOf.keys()) };
}

/** A capsule from `a` to `b` (world), its vertices following joint `joint`. */
function capsule(a, b, radius, joint) {
  const axis = new THREE.Vector3().subVectors(b, a);
  const length = axis.length();
  const geometry = new THREE.CapsuleGeometry(radius, Math.max(length - radius, 1e-4), 4, 12);
  const turn = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 1, 0), axis.divideScalar(length));
  geometry.applyMatrix4(new THREE.Matrix4().compose(a.clone().lerp(b, 0.5), turn, new THREE.Vector3(1, 1, 1)));
  return skinned(geometry, joint);
}

function skinned(geometry, joint) {
  const n = geometry.attributes.position.count;
  geometry.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(new Uint16Array(4 * n).map((_, i) => (i % 4 ? 0 : joint)), 4));
  geometry.setAttribute('skinWeight', new THREE.Float32BufferAttribute(new Float32Array(4 * n).map((_, i) => (i % 4 ? 0 : 1)), 4));
  return geometry;
}

/** Whether the bone from joint `p` to its child `j` gets a capsule: not above the root or in
 * the head (the head is one shape), not from the torso to a helper bone, not among a toe's joints. */
function drawn(p, j, part, framed) {
  if (p < 0 || !part[p] || part[p] === 'head') return false;
  if ((part[p] === 'root' || part[p] === 'spine') && !framed.has(j)) return false;
  return part[p] !== 'toe';
}

/** The shapes of a body standing at `world` (each joint's world position), for `character`. */
function shapes(character, world) {
  const parents = Array.from(character.parents);
  const { part, framed } = bodyParts(character);
  const head = character.roleJoint('head');
  const neck = character.roleJoint('neck');
  const height = Math.max(...world.map((p) => p.y)) - Math.min(...world.map((p) => p.y));
  const size = THREE.MathUtils.clamp(height / 1.55, 0.5, 1.5);
  const children = parents.reduce((c, p, j) => (p >= 0 && c[p].push(j), c), parents.map(() => []));
  const out = [];
  for (let j = 0; j < parents.length; j++) {
    const p = parents[j];
    if (drawn(p, j, part, framed) && world[p].distanceTo(world[j]) > 0.01 * size) {
      const radius = (part[p] === 'root' && part[j] === 'thigh' ? RADIUS.thigh : RADIUS[part[p]] ?? 0.02) * size;
      out.push(capsule(world[p], world[j], radius, p));
    }
    const end = children[j].length === 0 || (part[j] === 'toe' && framed.has(j));
    if (end && p >= 0 && drawn(p, j, part, framed) && j !== head) {
      const along = new THREE.Vector3().subVectors(world[j], world[p]).normalize();
      const [length, radius] = { hand: [0.08, 0.03], toe: [0.06, 0.038] }[part[j]] ?? [0.05, 0.03];
      out.push(capsule(world[j], world[j].clone().addScaledVector(along, length * size), radius * size, j));
    }
  }
  if (head >= 0) {
    const up = neck >= 0 ? new THREE.Vector3().subVectors(world[head], world[neck]).normalize() : new THREE.Vector3(0, 1, 0);
    const radius = 0.105 * size;
    const sphere = new THREE.SphereGeometry(radius, 20, 14);
    sphere.scale(0.9, 1.1, 1);
    sphere.translate(...world[head].clone().addScaledVector(up, 0.85 * radius).toArray());
    out.push(skinned(sphere, head));
  }
  return out;
}

/** A skinned body for `character` standing at `world` (each joint's world position and
 * rotation), under `group`: its bones (one a joint, in the character's order) and its mesh. */
export function makeBody(character, world, rotations, group, material) {
  const parents = Array.from(character.parents);
  const bones = world.map(() => new THREE.Bone());
  const matrices = world.map((p, j) => new THREE.Matrix4().compose(p, rotations[j], new THREE.Vector3(1, 1, 1)));
  bones.forEach((bone, j) => {
    const p = parents[j];
    (p >= 0 ? bones[p] : group).add(bone);
    bone.matrixAutoUpdate = false;
    bone.matrix.copy(p >= 0 ? matrices[p].clone().invert().multiply(matrices[j]) : matrices[j]);
  });
  group.updateMatrixWorld(true);
  const geometry = mergeGeometries(shapes(character, world));
  geometry.computeVertexNormals();
  const mesh = new THREE.SkinnedMesh(geometry, material);
  mesh.frustumCulled = false;
  group.add(mesh);
  const skeleton = new THREE.Skeleton(bones);
  skeleton.calculateInverses();
  mesh.bind(skeleton, new THREE.Matrix4());
  return { bones, mesh };
}
