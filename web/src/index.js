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

import { ALL_STATES, Abi, PosefieldError, Status } from './abi.js';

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

  /** A rig: `db` retargeted onto `character` (default: the database's own) once, under
   * `settings`, those every character of it shares (`effectors`, `full_body`, ...). Solvers
   * and batches made on it share it; each character's own settings go to them. */
  createRig(db, { character = null, settings = null } = {}) {
    const json = settings == null ? null : JSON.stringify(settings);
    return new Rig(this, this.abi.rigNew(handleOf(db, Database), handleOf(character, Character), json));
  }

  /** A solver on a rig of its own: `db` animating `character` (default: the database's own),
   * with `method` ('apf', 'dls', 'nearest') and `settings` by name, the rig's and the
   * character's together, as Python's keyword settings. */
  createSolver(db, { character = null, method = null, settings = null } = {}) {
    return this.onOwnRig(db, character, settings, (rig, own) => rig.createSolver({ method, settings: own }));
  }

  /** `count` characters stepped together on a rig of their own (one after another: the module
   * has no threads); options as for `createSolver`. */
  createBatch(db, count, { character = null, method = null, settings = null } = {}) {
    return this.onOwnRig(db, character, settings, (rig, own) => rig.createBatch(count, { method, settings: own }));
  }

  /** `make(rig, own)` on a rig made from the rig's part of `settings`, `own` the rest; what it
   * makes owns the rig (freed with it). */
  onOwnRig(db, character, settings, make) {
    const names = this.rigSettingNames(db, character, settings);
    const [shared, own] = [{}, {}];
    for (const [name, value] of Object.entries(settings ?? {})) (names.has(name) ? shared : own)[name] = value;
    const rig = this.createRig(db, { character, settings: shared });
    try {
      const made = make(rig, own);
      made.ownsRig = true;
      return made;
    } catch (e) {
      rig.free();
      throw e;
    }
  }

  /** The names of a rig's settings (the module's, read once from a rig made on `db`). */
  rigSettingNames(db, character, settings) {
    if (!this.rigNames) {
      // The effectors asked for, where given: a character may lack the database's others.
      const effectors = settings?.effectors == null ? null : { effectors: settings.effectors };
      const rig = this.createRig(db, { character, settings: effectors });
      try {
        this.rigNames = new Set(Object.keys(rig.settings));
      } finally {
        rig.free();
      }
    }
    return this.rigNames;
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

/** A database retargeted onto a character once, read only: solvers and batches made on it
 * share it (it may be freed before them: they keep what they need). */
export class Rig extends Owned {
  static kind = 'rig';

  /** { joints, effectors }. */
  get sizes() { return (this.sizesCached ??= this.abi.rigSizes(this.handle)); }

  get jointCount() { return this.sizes.joints; }

  /** The effectors' joint names, in target order. */
  get effectorNames() {
    return Array.from({ length: this.sizes.effectors }, (_, i) => this.abi.rigEffectorName(this.handle, i));
  }

  /** The settings every character of the rig shares, by name. */
  get settings() { return JSON.parse(this.abi.rigSettingsJson(this.handle)); }

  /** One character on the rig: `method` and `settings`, the character's own, by name. */
  createSolver({ method = null, settings = null } = {}) {
    const json = settings == null ? null : JSON.stringify(settings);
    return new Solver(this, this.abi.statesNew(this.handle, method, json, 1));
  }

  /** `count` characters on the rig, stepped together; options as for `createSolver`. */
  createBatch(count, { method = null, settings = null } = {}) {
    const json = settings == null ? null : JSON.stringify(settings);
    return new Batch(this, this.abi.statesNew(this.handle, method, json, asInteger(count, 'count')));
  }
}

/** Character states on a rig (the ABI's PosefieldStates): what a solver and a batch are. */
class States extends Owned {
  static kind = 'states';

  constructor(rig, handle) {
    super(rig.pf, handle);
    this.rig = rig;
    this.ownsRig = false;
    // What the rig says, kept: a rig may be freed before the states made on it.
    this.rigSettings = rig.settings;
    this.effectorNames = rig.effectorNames;
  }

  /** { characters, joints, effectors }. */
  get sizes() { return (this.sizesCached ??= this.abi.statesSizes(this.handle)); }

  /** The effectors' joint names, in target order: `effectorNames`, a list kept from the rig. */

  /** Frees the states now, and the rig when they were made on a rig of their own. */
  free() {
    const first = !this.freed;
    super.free();
    if (first && this.ownsRig) this.rig.free();
  }

  /** `n` per state of `name`'s result, of state `index` (or every state). */
  read(name, index, before, perState, out) {
    const n = perState * (index === ALL_STATES ? this.sizes.characters : 1);
    return this.abi.results(`states_${name}`, this.handle, [index, ...before], n, out);
  }
}

export class Solver extends States {
  get jointCount() { return this.sizes.joints; }

  get effectorCount() { return this.sizes.effectors; }

  /** Every setting by name: the rig's and the character's own. */
  get settings() {
    return { ...this.rigSettings, ...JSON.parse(this.abi.statesSettingsJson(this.handle, 0)) };
  }

  /** One time step toward `targets` (3 numbers an effector, world, rig units). Options:
   * `orientations` (4 a effector, x y z w; 4 zeros: none), `orientationWeight`, `lookAt` (a
   * point), `root` (7 numbers) with `rootMode` 'given' (default with a root) or 'ground'.
   * Returns the step's report; a bad input throws and changes nothing. */
  step(targets, options) {
    const { root, ...args } = stepArgs(targets, options);
    this.abi.statesStep(this.handle, { ...args, roots: root });
    return this.abi.statesReports(this.handle, 0, 1)[0];
  }

  /** Local rotations of every joint (x, y, z, w), into `out` when given. */
  rotations(out) { return this.read('rotations', 0, [], 4 * this.jointCount, out); }

  /** Local translations of every joint (rig units). */
  translations(out) { return this.read('translations', 0, [], 3 * this.jointCount, out); }

  /** Every joint's transform in `space` ('world', 'model', 'local'): x, y, z, qx, qy, qz, qw. */
  transforms(space = 'world', out) { return this.read('transforms', 0, [spaceOf(space)], 7 * this.jointCount, out); }

  /** Each effector's distance to its target after the last step, cm. */
  residuals(out) { return this.read('residuals', 0, [], this.effectorCount, out); }

  /** Each effector's world position now (where targets that hold the pose would be). */
  effectorPositions(out) { return this.read('effector_positions', 0, [], 3 * this.effectorCount, out); }

  /** The root's world transform (7 numbers). */
  root(out) { return this.read('roots', 0, [], 7, out); }

  /** Back to the neutral pose, at `root` (7 numbers) or the default root. */
  reset(root = null) { this.abi.statesReset(this.handle, 0, asNumbers(root, 'root')); }
}

export class Batch extends States {
  /** One step of every character: `targets` 3 × effectors × characters; `roots` (7 a character)
   * or none to keep them; `orientations`, `orientationWeight` and `lookAt` as for a solver. */
  step(targets, { roots = null, orientations = null, orientationWeight = 1, lookAt = null } = {}) {
    const args = stepArgs(targets, { orientations, orientationWeight, lookAt, root: roots });
    const { root, ...rest } = args;
    this.abi.statesStep(this.handle, { ...rest, roots: root });
  }

  rotations(out) { return this.read('rotations', ALL_STATES, [], 4 * this.sizes.joints, out); }

  transforms(space = 'world', out) {
    return this.read('transforms', ALL_STATES, [spaceOf(space)], 7 * this.sizes.joints, out);
  }

  residuals(out) { return this.read('residuals', ALL_STATES, [], this.sizes.effectors, out); }

  /** Each character's last step report. */
  reports() { return this.abi.statesReports(this.handle, ALL_STATES, this.sizes.characters); }

  /** Back to the neutral pose: every character, or character `index`. */
  reset(index = -1) {
    const i = asInteger(index, 'index');
    this.abi.statesReset(this.handle, i < 0 ? ALL_STATES : i, null);
  }

  /** Character `index`'s own settings (the rig's cannot change). */
  setSettings(index, settings) { this.abi.statesSetSettings(this.handle, asInteger(index, 'index'), JSON.stringify(settings)); }
}
