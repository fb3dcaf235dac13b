// The page: a character (the database's own, or a GLB or BVH dropped on the page) reaching for
// the targets a person drags, one hand or the three-point body of a headset and two controllers,
// or, in WebXR, worn. Every solve runs here, in the page's WebAssembly module.

import * as THREE from 'three';

import { Avatar } from './avatar.js';
import { Gizmos } from './gizmos.js';
import { RigSpace } from './rig.js';
import { makeStage, placeMirror } from './scene.js';
import { HEAD_FROM_VIEWER, WRIST_FROM_GRIP, enterVR, jointOf, trackers } from './xr.js';

/** The modes: the effectors a solver moves, its settings, and the gizmo of each effector. */
export const MODES = {
  reach: { gizmos: ['hand'], roles: ['right_hand'], settings: { effectors: ['right_hand'] } },
  three: {
    gizmos: ['right', 'left', 'head'], roles: ['right_hand', 'left_hand', 'head'],
    settings: { effectors: ['right_hand', 'left_hand', 'head'], full_body: true, free_root: true },
  },
};

/** The character's forward direction (world, on the floor) in a pose: its left minus its right,
 * crossed with up. */
function forwardOf(avatar, character) {
  const pick = (a, b) => (character.roleJoint(a) >= 0 ? character.roleJoint(a) : character.roleJoint(b));
  const left = avatar.jointWorld(pick('left_thigh', 'left_upper_arm'));
  const right = avatar.jointWorld(pick('right_thigh', 'right_upper_arm'));
  const f = new THREE.Vector3().subVectors(left, right).cross(new THREE.Vector3(0, 1, 0));
  f.y = 0;
  return f.lengthSq() > 0 ? f.normalize() : new THREE.Vector3(0, 0, 1);
}

export class App {
  constructor(pf, canvas, ui, { light = false } = {}) {
    this.pf = pf;
    this.ui = ui;
    this.stage = makeStage(canvas, { light });
    this.gizmos = new Gizmos(this.stage.scene, this.stage.camera, canvas, this.stage.controls);
    this.mode = 'reach';
    this.solvers = {};
    this.times = [];
    this.xr = { session: null, log: [], tag: null, afterFrame: [], resetPending: false, emulator: null };
    this.frames = 0;
    this.THREE = THREE;
  }

  /** A new database: the character becomes its own. */
  setDatabase(db, name) {
    this.db?.free();
    this.db = db;
    this.dbName = name;
  }

  /** A character (a posefield Character) and its avatar (null: the database's own, with a
   * capsule body); `glb` the bytes of a GLB whose mesh to show. */
  async setCharacter(character, name, glb = null) {
    const own = character ?? this.db.character();
    const solver = this.pf.createSolver(this.db, { character: own });
    let avatar;
    try {
      avatar = glb ? await Avatar.glb(own, glb) : Avatar.body(own, solver.transforms('world'));
    } finally {
      solver.free();
    }
    this.dropSolvers();
    if (this.avatar) this.stage.scene.remove(this.avatar.group);
    this.character?.free();
    [this.character, this.characterName, this.avatar, this.rig] = [own, name, avatar, new RigSpace(own)];
    this.stage.scene.add(avatar.group);
    this.setMode(this.modes().includes(this.mode) ? this.mode : this.modes()[0] ?? this.mode);
  }

  dropSolvers() {
    Object.values(this.solvers).forEach((s) => s.free());
    this.solvers = {};
  }

  /** The modes this database and character can do (three-point needs both hands and the head). */
  modes() {
    const have = new Set(this.db.effectors);
    return Object.keys(MODES).filter((m) => MODES[m].roles.every((r) => have.has(r) && this.character.roleJoint(r) >= 0));
  }

  /** `extra` settings on top of the mode's (the XR frame time). */
  setMode(mode, extra = {}) {
    if (!this.modes().includes(mode)) throw new Error(`mode '${mode}' needs a database with ${MODES[mode].roles.join(', ')}; this one has ${this.db.effectors.join(', ')}`);
    this.mode = mode;
    this.solvers[mode]?.free();
    const solver = this.pf.createSolver(this.db, { character: this.character, settings: { ...MODES[mode].settings, ...extra } });
    this.solvers[mode] = solver;
    this.transforms = new Float64Array(7 * solver.jointCount);
    this.targets = new Float64Array(3 * solver.effectorCount);
    this.effectorJoints = MODES[mode].roles.map((r) => this.character.roleJoint(r));
    solver.transforms('world', this.transforms);
    this.avatar.pose(this.transforms);
    this.forward = forwardOf(this.avatar, this.character);
    this.placeGizmos(solver);
    this.frameCamera();
    this.times = [];
    this.ui.mode(mode, this.modes());
  }

  get solver() { return this.solvers[this.mode]; }

  /** Gizmos where the effectors are: the hand's ball in front of the body at the chest; the
   * headset and controllers where a wearer's would be (the head and wrists their offsets from
   * them, as in WebXR), facing forward. */
  placeGizmos(solver) {
    const names = MODES[this.mode].gizmos;
    this.gizmos.show(names);
    const at = solver.effectorPositions();
    const facing = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), Math.atan2(-this.forward.x, -this.forward.z));
    names.forEach((name, i) => {
      const gizmo = this.gizmos.get(name);
      const joint = this.rig.point(at, i, 3, new THREE.Vector3());
      gizmo.quaternion.copy(facing);
      const offset = name === 'head' ? HEAD_FROM_VIEWER : name === 'hand' ? new THREE.Vector3() : WRIST_FROM_GRIP;
      gizmo.position.copy(joint).sub(offset.clone().applyQuaternion(facing));
    });
    if (this.mode === 'reach') {
      const shoulder = this.avatar.jointWorld(this.character.roleJoint('right_upper_arm'));
      this.gizmos.get('hand').position.copy(shoulder).addScaledVector(this.forward, 0.36).add(new THREE.Vector3(0, -0.1, 0));
    }
  }

  /** The targets the gizmos make (world, in effector order) and the point the headset looks at. */
  gizmoTargets() {
    if (this.mode === 'reach') return { points: [this.gizmos.get('hand').position], lookAt: null };
    const [right, left, head] = ['right', 'left', 'head'].map((n) => this.gizmos.get(n));
    const points = [jointOf(right.position, right.quaternion, WRIST_FROM_GRIP), jointOf(left.position, left.quaternion, WRIST_FROM_GRIP),
      jointOf(head.position, head.quaternion, HEAD_FROM_VIEWER)];
    return { points, lookAt: jointOf(head.position, head.quaternion, new THREE.Vector3(0, 0, -1)) };
  }

  /** The camera in front of the body, a little to its side, the body right of the panel. */
  frameCamera() {
    const root = this.avatar.jointWorld(this.character.roleJoint('root'));
    const { camera, controls } = this.stage;
    const side = new THREE.Vector3(0.9, 0.35, 0).applyAxisAngle(new THREE.Vector3(0, 1, 0), Math.atan2(this.forward.x, this.forward.z));
    controls.target.set(root.x, root.y + 0.1, root.z);
    camera.position.copy(controls.target).addScaledVector(this.forward, 3.2).add(side);
    camera.lookAt(controls.target);
    const right = new THREE.Vector3(1, 0, 0).applyQuaternion(camera.quaternion).multiplyScalar(-0.35);
    camera.position.add(right);
    controls.target.add(right);
    controls.update();
  }

  /** One animation frame: the targets (the gizmos, or the headset and controllers), a step, the
   * avatar posed, the picture drawn. */
  frame(time, xrFrame) {
    this.frames++;
    if (this.solver) {
      if (xrFrame && this.xr.session) this.xrStep(xrFrame);
      else {
        const { points, lookAt } = this.gizmoTargets();
        this.step(points, lookAt);
      }
    }
    this.stage.renderer.render(this.stage.scene, this.stage.camera);
    if (xrFrame) this.xr.afterFrame.forEach((fn) => fn(this));
    if (this.frames % 10 === 0) this.ui.stats(this.stats());
  }

  /** A step toward world points (in effector order), the avatar posed. */
  step(points, lookAt = null) {
    points.forEach((p, i) => this.rig.toRig(p, this.targets, 3 * i));
    const look = lookAt ? this.rig.toRig(lookAt, new Float64Array(3)) : null;
    const began = performance.now();
    this.lastStep = this.solver.step(this.targets, { lookAt: look });
    this.times.push(performance.now() - began);
    if (this.times.length > 240) this.times.shift();
    this.solver.transforms('world', this.transforms);
    this.avatar.pose(this.transforms);
  }

  stats() {
    const n = this.times.length;
    const mean = n ? this.times.reduce((a, b) => a + b, 0) / n : NaN;
    return { meanStepMs: mean, steps: n, lastStep: this.lastStep ?? null, mode: this.mode, character: this.characterName };
  }

  /** Where a world point is on the page, in CSS pixels (for a test's mouse). */
  screenOf(point) {
    const v = new THREE.Vector3(...point).project(this.stage.camera);
    const rect = this.stage.renderer.domElement.getBoundingClientRect();
    return { x: rect.left + ((v.x + 1) / 2) * rect.width, y: rect.top + ((1 - v.y) / 2) * rect.height };
  }

  /** The character's joints now (world, metres), as the rendered bones have them. */
  jointsWorld() {
    return this.avatar.bones.map((_, j) => this.avatar.jointWorld(j).toArray());
  }

  /** The targets now (world, effector order): what the avatar's effectors are to meet. */
  targetWorld() {
    return this.gizmoTargets().points.map((p) => p.toArray());
  }

  /** The rendered avatar's effector joints, world: what a test checks against the targets. */
  effectorWorld() {
    return this.effectorJoints.map((j) => this.avatar.jointWorld(j).toArray());
  }

  /** Into WebXR: the three-point body, stepped once a headset frame (its frame time the
   * session's frame rate's), placed under the headset on the first frame. */
  async enterVR() {
    const session = await enterVR(this.stage.renderer, () => this.exitVR());
    this.setMode('three', { frame_time_s: 1 / (session.frameRate || 72) });
    this.xr.session = session;
    this.xr.resetPending = true;
    this.gizmos.show([]);
  }

  exitVR() {
    this.xr.session = null;
    placeMirror(this.stage.mirror, new THREE.Vector3(), this.forward, false);
    this.setMode(this.mode);
  }

  /** An XR frame: the trackers' targets, the body placed under the headset on the first one. */
  xrStep(xrFrame) {
    const space = this.stage.renderer.xr.getReferenceSpace();
    const t = trackers(xrFrame, space, this.xr.session);
    if (!t) return;
    if (this.xr.resetPending) this.standUnder(t);
    const held = this.solver.effectorPositions();
    const points = [t.right, t.left, t.head].map((p, i) => p ?? this.rig.point(held, i, 3, new THREE.Vector3()));
    this.step(points, t.lookAt);
    this.xr.log.push({
      tag: this.xr.tag, targets: points.map((p) => p.toArray()), avatar: this.effectorWorld(),
      residualCm: this.lastStep.residualCm, stepMs: this.times[this.times.length - 1],
    });
  }

  /** The body at the default root turned to face where the headset looks, under it; the mirror
   * in front. */
  standUnder(t) {
    this.xr.resetPending = false;
    this.solver.reset();
    this.solver.transforms('world', this.transforms);
    this.avatar.pose(this.transforms);
    const rig = this.rig;
    const root = this.solver.root();
    const position = rig.point(root, 0, 7, new THREE.Vector3());
    const rotation = rig.rotation(root, 0, new THREE.Quaternion());
    const look = new THREE.Vector3(0, 0, -1).applyQuaternion(t.viewer.quaternion).setY(0).normalize();
    const yaw = new THREE.Quaternion().setFromUnitVectors(forwardOf(this.avatar, this.character), look);
    position.set(t.head.x, position.y, t.head.z);
    this.solver.reset(rig.transformToRig(position, yaw.multiply(rotation)));
    placeMirror(this.stage.mirror, t.head, look, true);
  }

  /** Steps a scratch solver of each mode a while, so that the browser compiles the module's hot
   * code fully before a person drags anything (WebAssembly starts in a baseline compiler: the
   * first thousand steps or so run several times slower). */
  warmUp() {
    const began = performance.now();
    for (const mode of this.modes()) this.benchmark({ settings: MODES[mode].settings, steps: mode === 'reach' ? 1500 : 400, rounds: 1 });
    return performance.now() - began;
  }

  /** The step's time in this page: `rounds` of `steps` steps along a figure-eight (as
   * crates/posefield-wasm/examples/native_steps.rs makes it), on the database's own character. */
  benchmark({ settings = MODES.reach.settings, steps = 2000, rounds = 5 } = {}) {
    const solver = this.pf.createSolver(this.db, { settings });
    const cm = this.db.character();
    const perUnit = cm.cmPerUnit;
    cm.free();
    const start = solver.effectorPositions();
    const targets = new Float64Array(start.length);
    const times = [];
    for (let r = 0; r < rounds; r++) {
      solver.reset();
      const began = performance.now();
      for (let i = 0; i < steps; i++) {
        const t = 2 * Math.PI * (i % 120) / 120;
        for (let k = 0; k < targets.length / 3; k++) {
          targets[3 * k] = start[3 * k] + 12 * Math.sin(t + k) / perUnit;
          targets[3 * k + 1] = start[3 * k + 1] + 8 * Math.sin(2 * (t + k)) / perUnit;
          targets[3 * k + 2] = start[3 * k + 2];
        }
        solver.step(targets);
      }
      times.push((1000 * (performance.now() - began)) / steps);
    }
    solver.free();
    return { us_per_step: times };
  }
}
