// The character on the page: bones a solver's results drive, whether the body is posefield's
// capsules (the database's character, a BVH) or the skinned mesh of a GLB the user dropped.
//
// The solver gives every joint's world transform in the rig, its rotations relative to the
// rig's rest pose, whose joint axes are the world's (posefield's convention, as BVH's). A bone of
// a glTF skin has axes of its own at bind, B (the inverse bind matrix's rotation), so its world
// rotation is q·B; its position is the solver's; its scale is the bind's.

import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { PropertyBinding } from 'three';

import { makeBody } from './body.js';
import { RigSpace } from './rig.js';

const MATERIAL = new THREE.MeshStandardMaterial({ color: 0x8fa9c4, roughness: 0.55, metalness: 0.05 });

export class Avatar {
  /** `bones[j]`: the object joint j moves (or null); `bind[j]`, `scale[j]`: its bind rotation
   * (relative to world-aligned axes) and scale. */
  constructor(character, group, bones, bind, scale) {
    this.rig = new RigSpace(character);
    this.group = group;
    this.bones = bones;
    this.bind = bind;
    this.scale = scale;
    this.parents = character.parents;
    this.worlds = bones.map(() => new THREE.Matrix4());
    this.p = new THREE.Vector3();
    this.q = new THREE.Quaternion();
    this.m = new THREE.Matrix4();
  }

  /** posefield's capsule body, standing as `transforms` (the solver's world transforms) say. */
  static body(character, transforms) {
    const rig = new RigSpace(character);
    const n = transforms.length / 7;
    const world = Array.from({ length: n }, (_, j) => rig.point(transforms, j, 7, new THREE.Vector3()));
    const rotations = Array.from({ length: n }, (_, j) => rig.rotation(transforms, j, new THREE.Quaternion()));
    const group = new THREE.Group();
    group.name = 'avatar';
    const { bones, mesh } = makeBody(character, world, rotations, group, MATERIAL);
    const avatar = new Avatar(character, group, bones, rotations.map(() => new THREE.Quaternion()), bones.map(() => new THREE.Vector3(1, 1, 1)));
    avatar.mesh = mesh;
    return avatar;
  }

  /** The skinned mesh of a GLB's bytes, its bones found by the joint names posefield read. */
  static async glb(character, bytes) {
    const gltf = await new GLTFLoader().parseAsync(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), '');
    const group = new THREE.Group();
    group.name = 'avatar';
    group.add(gltf.scene);
    group.updateMatrixWorld(true);
    const inverse = new Map();
    gltf.scene.traverse((o) => {
      if (o.isSkinnedMesh) o.skeleton.bones.forEach((bone, i) => inverse.set(bone, o.skeleton.boneInverses[i]));
      if (o.isMesh) o.frustumCulled = false;
    });
    const byName = new Map([...inverse.keys()].map((bone) => [bone.name, bone]));
    const bones = character.jointNames.map((name) => byName.get(PropertyBinding.sanitizeNodeName(name)) ?? null);
    const found = bones.filter(Boolean).length;
    if (found < bones.length / 2) throw new Error(`the GLB's skin has ${found} of posefield's ${bones.length} joints by name`);
    const bind = [];
    const scale = [];
    bones.forEach((bone) => {
      const [p, q, s] = [new THREE.Vector3(), new THREE.Quaternion(), new THREE.Vector3(1, 1, 1)];
      if (bone) inverse.get(bone).clone().invert().decompose(p, q, s);
      bind.push(q);
      scale.push(s);
    });
    bones.forEach((bone) => { if (bone) bone.matrixAutoUpdate = false; });
    return new Avatar(character, group, bones, bind, scale);
  }

  /** Poses every bone as the solver's world transforms (7 numbers a joint) say. */
  pose(transforms) {
    const own = new Map();
    for (let j = 0; j < this.bones.length; j++) {
      const bone = this.bones[j];
      if (!bone) continue;
      this.rig.point(transforms, j, 7, this.p);
      this.rig.rotation(transforms, j, this.q).multiply(this.bind[j]);
      const world = this.worlds[j].compose(this.p, this.q, this.scale[j]);
      own.set(bone, world);
      bone.matrix.copy(this.worldOf(bone.parent, own)).invert().multiply(world);
    }
    this.group.updateMatrixWorld(true);
  }

  /** The world matrix of `object` this frame: a bone's as just posed, others' through their parents. */
  worldOf(object, own) {
    if (!object) return this.m.identity();
    if (own.has(object)) return own.get(object);
    if (object === this.group) return this.group.matrixWorld;
    const world = this.worldOf(object.parent, own).clone().multiply(object.matrix);
    own.set(object, world);
    return world;
  }

  /** Joint `j`'s world position as the rendered bone has it. */
  jointWorld(j, out = new THREE.Vector3()) {
    const bone = this.bones[j];
    return bone ? out.setFromMatrixPosition(bone.matrixWorld) : out.set(NaN, NaN, NaN);
  }
}
