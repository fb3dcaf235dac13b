// posefield in the browser and in Node: the core as WebAssembly (posefield's C ABI), with
// typed arrays in and out. Every failure throws a PosefieldError carrying the ABI's status and
// message; every object has free(), and one that is dropped without it is freed when it is
// garbage-collected (a FinalizationRegistry).
//
//   const pf = await loadPosefield();
//   const db = pf.loadDatabase(bytes);
//   const solver = pf.createSolver(db, { settings: { effectors: ['right_hand'] } });
//   const report = solver.step([x, y, z]);
//   const bones = solver.transforms('world');   // 7 numbers a joint: x, y, z, qx, qy, qz, qw

import { Abi, PosefieldError, Status } from './abi.js';

export { PosefieldError, Status };

/** Spaces results are given in, as the ABI numbers them. */
export const Space = Object.freeze({ world: 0, model: 1, local: 2 });
/** What a step does with the root: keep it, take it as given, or take its ground (full body). */
export const RootMode = Object.freeze({ keep: 0, given: 1, ground: 2 });

/** Loads the module: `source` is the .wasm's URL (default: dist/posefield.wasm beside this
 * package), its bytes, a Response, or a compiled WebAssembly.Module. */
export async function loadPosefield(source) {
  const instance = await instantiate(source ?? new URL('../dist/posefield.wasm', import.meta.url));
  return new Posefield(instance);
}

async function instantiate(source) {
  if (source instanceof WebAssembly.Module) return WebAssembly.instantiate(source, {});
  if (source instanceof ArrayBuffer || ArrayBuffer.isView(source)) return (await WebAssembly.instantiate(source, {})).instance;
  if (typeof Response !== 'undefined' && source instanceof Response) return (await WebAssembly.instantiate(await source.arrayBuffer(), {})).instance;
  const url = source instanceof URL ? source : new URL(String(source), globalThis.location?.href);
  if (url.protocol === 'file:') {
    const { readFile } = await import('node:fs/promises');
    return (await WebAssembly.instantiate(await readFile(url), {})).instance;
  }
  const response = await fetch(url);
  if (!response.ok) throw new PosefieldError(Status.IO, `${url}: ${response.status} ${response.statusText}`);
  // Any static server: instantiateStreaming needs the application/wasm type, the bytes do not.
  return (await WebAssembly.instantiate(await response.arrayBuffer(), {})).instance;
}

/** Bytes from a Uint8Array, another typed array, an ArrayBuffer or an array of numbers. */
function asBytes(bytes, what) {
  if (bytes instanceof Uint8Array) return bytes;
  if (bytes instanceof ArrayBuffer) return new Uint8Array(bytes);
  if (ArrayBuffer.isView(bytes)) return new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  throw new PosefieldError(Status.INVALID_ARGUMENT, `${what} must be a Uint8Array or an ArrayBuffer, not ${typeof bytes}`);
}

/** Numbers from an array or a typed array (the ABI checks the count and that each is finite). */
function asNumbers(values, what) {
  if (values == null) return null;
  if (ArrayBuffer.isView(values) || Array.isArray(values)) return values;
  throw new PosefieldError(Status.INVALID_ARGUMENT, `${what} must be an array of numbers (or a Float64Array), not ${typeof values}`);
}

/** A whole number for a count or an index (the module would truncate 3.5 to 3 silently). */
function asInteger(value, what) {
  if (Number.isSafeInteger(value)) return value;
  throw new PosefieldError(Status.INVALID_ARGUMENT, `${what} must be a whole number, not ${value}`);
}

/** One loaded module and what lives in it. */
export class Posefield {
  constructor(instance) {
    this.abi = new Abi(instance);
    this.registry = new FinalizationRegistry(({ kind, handle }) => {
      try { this.abi.free(kind, handle); } catch { /* the module trapped: nothing to free */ }
    });
    this.version = this.abi.abiVersion();
  }

  /** Handles live in the module (databases, characters, solvers, batches). */
  liveHandles() { return this.abi.liveHandles(); }

  /** Bytes of the module's memory (it grows, never shrinks). */
  memoryBytes() { return this.abi.memory.buffer.byteLength; }

  /** A pose database from a file's bytes (checked: version, checksum, shapes). */
  loadDatabase(bytes) {
    return new Database(this, this.abi.databaseFromBytes(asBytes(bytes, 'the database bytes')));
  }

  /** A character from a BVH file's text. */
  characterFromBVH(text, { name = 'character.bvh', mapping } = {}) {
    if (typeof text !== 'string') throw new PosefieldError(Status.INVALID_ARGUMENT, `the BVH text must be a string, not ${typeof text}`);
    return this.characterFromBytes(new TextEncoder().encode(text), { name, mapping });
  }

  /** A character from a glTF file's bytes (.glb, or a .gltf with embedded buffers): its skin. */
  characterFromGLB(bytes, { name = 'character.glb', mapping } = {}) {
    return this.characterFromBytes(bytes, { name, mapping });
  }

  /** A character from a file's bytes: glTF when `name` ends in .glb/.gltf (or GLB's magic), else BVH. */
  characterFromBytes(bytes, { name = 'character.bvh', mapping } = {}) {
    const json = mapping == null ? null : JSON.stringify(mapping);
    return new Character(this, this.abi.characterFromBytes(asBytes(bytes, 'the character bytes'), name, json));
  }

  /** A character from a joint table (parents before children), as posefield_character_from_joints:
   * `offsets` 3 numbers a joint, its rest position from its parent's in world axes; metres and
   * +Y up by default, as three.js has them. */
  characterFromJoints({ names, parents, offsets, units = 'm', up = 'y', mapping } = {}) {
    if (!Array.isArray(names) || !names.every((n) => typeof n === 'string')) {
      throw new PosefieldError(Status.INVALID_ARGUMENT, 'names must be an array of strings, one a joint');
    }
    const table = Int32Array.from(asNumbers(parents, 'parents') ?? []);
    const rest = Float64Array.from(asNumbers(offsets, 'offsets') ?? []);
    if (table.length !== names.length) {
      throw new PosefieldError(Status.WRONG_LENGTH, `parents: ${table.length} given, ${names.length} (one a joint) expected`);
    }
    const json = mapping == null ? null : JSON.stringify(mapping);
    return new Character(this, this.abi.characterFromJoints(names, table, rest, units, up, json));
  }

  /** A solver on `db` animating `character` (default: the database's own), with `method`
   * ('apf', 'dls', 'nearest') and `settings` by name, as Python's keyword settings. */
  createSolver(db, { character = null, method = null, settings = null } = {}) {
    const json = settings == null ? null : JSON.stringify(settings);
    return new Solver(this, this.abi.solverNew(handleOf(db, Database), handleOf(character, Character), method, json));
  }

  /** `count` characters stepped together (one after another: the module has no threads). */
  createBatch(db, count, { character = null, method = null, settings = null } = {}) {
    const json = settings == null ? null : JSON.stringify(settings);
    const n = asInteger(count, 'count');
    return new Batch(this, this.abi.batchNew(handleOf(db, Database), handleOf(character, Character), method, json, n));
  }
}

/** The handle of `object` (a `type`, or null for none). */
function handleOf(object, type) {
  if (object == null) return 0;
  if (!(object instanceof type)) throw new PosefieldError(Status.INVALID_HANDLE, `expected a ${type.kind}, got ${object?.constructor?.kind ?? typeof object}`);
  return object.handle;
}

/** What every object shares: its handle, free(), and the finalizer. */
class Owned {
  constructor(pf, handle) {
    this.pf = pf;
    this.handle = handle;
    this.freed = false;
    pf.registry.register(this, { kind: this.constructor.kind, handle }, this);
  }

  get abi() { return this.pf.abi; }

  /** Frees the object now; calls after this throw (the ABI's INVALID_HANDLE); free() again does nothing. */
  free() {
    if (this.freed) return;
    this.freed = true;
    this.pf.registry.unregister(this);
    this.abi.free(this.constructor.kind, this.handle);
  }
}

export class Database extends Owned {
  static kind = 'database';

  get poseCount() { return this.abi.count('database_pose_count', this.handle); }

  /** The effectors it was built for, as role names. */
  get effectors() {
    const n = this.abi.count('database_effector_count', this.handle);
    return Array.from({ length: n }, (_, i) => this.abi.databaseEffectorName(this.handle, i));
  }

  /** Its own character (the median rig of its library). */
  character() { return new Character(this.pf, this.abi.characterOfDatabase(this.handle)); }
}

export class Character extends Owned {
  static kind = 'character';

  get jointCount() { return this.abi.count('character_joint_count', this.handle); }

  get jointNames() {
    return Array.from({ length: this.jointCount }, (_, i) => this.abi.characterJointName(this.handle, i));
  }

  /** Each joint's parent (-1 for a top joint). */
  get parents() {
    return Int32Array.from({ length: this.jointCount }, (_, i) => this.abi.characterJointParent(this.handle, i));
  }

  /** The joint of `role` ('right_hand', 'head', ...), or -1 where the rig has none. */
  roleJoint(role) { return this.abi.characterRoleJoint(this.handle, role); }

  /** Centimetres per rig unit: targets and results are in rig units, reports in cm. */
  get cmPerUnit() { return this.abi.characterCmPerUnit(this.handle); }

  /** 'y' or 'z'. */
  get upAxis() { return this.abi.characterUpAxis(this.handle) === 2 ? 'z' : 'y'; }
}

/** A step's aims and root, checked and in the ABI's terms. */
function stepArgs(targets, { orientations = null, orientationWeight = 1, lookAt = null, root = null, rootMode } = {}) {
  const mode = rootMode ?? (root == null ? 'keep' : 'given');
  if (!(mode in RootMode)) throw new PosefieldError(Status.INVALID_ARGUMENT, `rootMode '${mode}' unknown; modes are: keep, given, ground`);
  if (targets == null) throw new PosefieldError(Status.NULL_POINTER, 'targets are missing (3 numbers an effector)');
  return {
    targets: asNumbers(targets, 'targets'), orientations: asNumbers(orientations, 'orientations'),
    orientationWeight: Number(orientationWeight), lookAt: asNumbers(lookAt, 'lookAt'), root: asNumbers(root, 'root'),
    rootMode: RootMode[mode],
  };
}

function spaceOf(space) {
  if (!(space in Space)) throw new PosefieldError(Status.INVALID_ARGUMENT, `space '${space}' unknown; spaces are: world, model, local`);
  return Space[space];
}

export class Solver extends Owned {
  static kind = 'solver';

  get jointCount() { return this.abi.count('solver_joint_count', this.handle); }

  get effectorCount() { return this.abi.count('solver_effector_count', this.handle); }

  /** The effectors' joint names, in target order. */
  get effectorNames() {
    return Array.from({ length: this.effectorCount }, (_, i) => this.abi.solverEffectorName(this.handle, i));
  }

  /** Every setting by name. */
  get settings() { return JSON.parse(this.abi.solverSettingsJson(this.handle)); }

  /** One time step toward `targets` (3 numbers an effector, world, rig units). Options:
   * `orientations` (4 a effector, x y z w; 4 zeros: none), `orientationWeight`, `lookAt` (a
   * point), `root` (7 numbers) with `rootMode` 'given' (default with a root) or 'ground'.
   * Returns the step's report; a bad input throws and changes nothing. */
  step(targets, options) {
    return this.abi.solverStep(this.handle, stepArgs(targets, options));
  }

  /** Local rotations of every joint (x, y, z, w), into `out` when given. */
  rotations(out) { return this.abi.results('solver_rotations', this.handle, [], 4 * this.joints(), out); }

  /** Local translations of every joint (rig units). */
  translations(out) { return this.abi.results('solver_translations', this.handle, [], 3 * this.joints(), out); }

  /** Every joint's transform in `space` ('world', 'model', 'local'): x, y, z, qx, qy, qz, qw. */
  transforms(space = 'world', out) {
    return this.abi.results('solver_transforms', this.handle, [spaceOf(space)], 7 * this.joints(), out);
  }

  /** Each effector's distance to its target after the last step, cm. */
  residuals(out) { return this.abi.results('solver_residuals', this.handle, [], this.effectors(), out); }

  /** Each effector's world position now (where targets that hold the pose would be). */
  effectorPositions(out) { return this.abi.results('solver_effector_positions', this.handle, [], 3 * this.effectors(), out); }

  /** The root's world transform (7 numbers). */
  root(out) { return this.abi.results('solver_root', this.handle, [], 7, out); }

  /** Back to the neutral pose, at `root` (7 numbers) or the default root. */
  reset(root = null) { this.abi.solverReset(this.handle, asNumbers(root, 'root')); }

  joints() { return (this.jointsCached ??= this.jointCount); }

  effectors() { return (this.effectorsCached ??= this.effectorCount); }
}

export class Batch extends Owned {
  static kind = 'batch';

  /** { characters, joints, effectors }. */
  get sizes() { return (this.sizesCached ??= this.abi.batchSizes(this.handle)); }

  /** One step of every character: `targets` 3 × effectors × characters; `roots` (7 a character)
   * or none to keep them; `orientations`, `orientationWeight` and `lookAt` as for a solver. */
  step(targets, { roots = null, orientations = null, orientationWeight = 1, lookAt = null } = {}) {
    const args = stepArgs(targets, { orientations, orientationWeight, lookAt });
    this.abi.batchStep(this.handle, { ...args, roots: asNumbers(roots, 'roots') });
  }

  rotations(out) { const s = this.sizes; return this.abi.results('batch_rotations', this.handle, [], 4 * s.joints * s.characters, out); }

  transforms(space = 'world', out) {
    const s = this.sizes;
    return this.abi.results('batch_transforms', this.handle, [spaceOf(space)], 7 * s.joints * s.characters, out);
  }

  residuals(out) { const s = this.sizes; return this.abi.results('batch_residuals', this.handle, [], s.effectors * s.characters, out); }

  /** Each character's last step report. */
  reports() { return this.abi.batchReports(this.handle, this.sizes.characters); }

  /** Back to the neutral pose: every character, or character `index`. */
  reset(index = -1) { this.abi.batchReset(this.handle, asInteger(index, 'index')); }

  /** Character `index`'s own settings (the shared ones cannot change). */
  setSettings(index, settings) { this.abi.batchSetSettings(this.handle, asInteger(index, 'index'), JSON.stringify(settings)); }
}
