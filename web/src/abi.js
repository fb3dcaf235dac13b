// The one module that calls the WebAssembly exports (posefield's C ABI, crates/posefield-ffi,
// compiled by crates/posefield-wasm): memory, strings, statuses and the last error. Everything
// above it (index.js) speaks in typed arrays and objects; switching to new ABI functions is a
// change here and in the few lines of index.js that name them.

/** Status codes, as crates/posefield-ffi/include/posefield.h numbers them. */
export const Status = Object.freeze({
  OK: 0, NULL_POINTER: 1, INVALID_HANDLE: 2, WRONG_LENGTH: 3, INVALID_ARGUMENT: 4, IO: 5, BVH: 6,
  GLTF: 7, RIG: 8, DATABASE: 9, MISMATCH: 10, BUSY: 11, PANIC: 12,
});
const STATUS_NAMES = Object.fromEntries(Object.entries(Status).map(([k, v]) => [v, `POSEFIELD_STATUS_${k}`]));

/** Every failure of the package: `status` (a `Status` code), `statusName`
 * (`"POSEFIELD_STATUS_WRONG_LENGTH"`) and the ABI's one-line message. */
export class PosefieldError extends Error {
  constructor(status, message) {
    super(message);
    this.name = 'PosefieldError';
    this.status = status;
    this.statusName = STATUS_NAMES[status] ?? 'POSEFIELD_STATUS_UNKNOWN';
  }
}

/** `POSEFIELD_ALL_STATES` (SIZE_MAX on wasm32): a call about every state of a handle. */
export const ALL_STATES = 0xffffffff;

/** `PosefieldStepReport` as the module lays it out (wasm32: 8-byte aligned, 48 bytes). */
const REPORT_BYTES = 48;

/** The module instance: its exports and memory, and a scratch arena for each call's arrays. */
export class Abi {
  constructor(instance) {
    this.x = instance.exports;
    this.memory = this.x.memory;
    this.arena = 0;
    this.arenaBytes = 0;
    this.trapped = null;
    this.encoder = new TextEncoder();
    this.decoder = new TextDecoder('utf-8', { fatal: false });
    this.x.posefield_wasm_init();
  }

  /** The module's memory as bytes, doubles and a DataView (remade after the memory grew). */
  views() {
    if (this.buffer !== this.memory.buffer) {
      this.buffer = this.memory.buffer;
      this.u8 = new Uint8Array(this.buffer);
      this.f64 = new Float64Array(this.buffer);
      this.dv = new DataView(this.buffer);
    }
    return this;
  }

  /** A pointer to at least `bytes` bytes of scratch, valid until the next call to `scratch`. */
  scratch(bytes) {
    if (bytes > this.arenaBytes) {
      if (this.arena) this.x.posefield_wasm_free(this.arena, this.arenaBytes);
      const size = Math.max(4096, 2 ** Math.ceil(Math.log2(bytes)));
      this.arena = this.x.posefield_wasm_alloc(size) >>> 0;
      if (!this.arena) throw new PosefieldError(Status.INVALID_ARGUMENT, `out of memory for ${bytes} bytes`);
      this.arenaBytes = size;
    }
    return this.arena;
  }

  /** Lays out a call's inputs and outputs in the arena: `parts` maps a name to a byte count (each
   * starting 8-byte aligned); returns each part's pointer. */
  layout(parts) {
    const offsets = {};
    let at = 0;
    for (const [name, bytes] of Object.entries(parts)) {
      offsets[name] = at;
      at += Math.ceil(bytes / 8) * 8;
    }
    const base = this.scratch(at);
    for (const name of Object.keys(offsets)) offsets[name] += base;
    return offsets;
  }

  /** Calls export `name` with `args`; a status other than OK throws the ABI's message. */
  call(name, ...args) {
    const status = this.raw(name, ...args);
    if (status !== Status.OK) throw this.error(status);
  }

  /** Calls export `name`, turning a trap (a panic: a bug) into a PosefieldError; after one,
   * every call throws (the module's state is unknown: load it again). */
  raw(name, ...args) {
    if (this.trapped) throw new PosefieldError(Status.PANIC, `${this.trapped} (the module stopped there: load it again)`);
    try {
      return this.x[name](...args);
    } catch (e) {
      if (!(e instanceof WebAssembly.RuntimeError)) throw e;
      this.trapped = `${name}: ${this.panicMessage() || `the module trapped: ${e.message}`}`;
      throw new PosefieldError(Status.PANIC, this.trapped);
    }
  }

  panicMessage() {
    try {
      const n = this.x.posefield_wasm_panic_message(0, 0) >>> 0;
      if (n === 0) return '';
      const at = this.scratch(n);
      this.x.posefield_wasm_panic_message(at, n);
      return this.decoder.decode(this.views().u8.subarray(at, at + n));
    } catch {
      return '';
    }
  }

  /** The PosefieldError of a failed call: its status and the thread's last error message. */
  error(status) {
    return new PosefieldError(status, this.text((buf, len, needed) => this.x.posefield_last_error_message(buf, len, needed)));
  }

  /** Text an ABI function writes as `posefield_last_error_message` does (`fn(buf, len, needed)`,
   * a size query first). */
  text(fn) {
    const slot = this.layout({ needed: 8 }).needed;
    let status = fn(0, 0, slot);
    if (status !== Status.OK) throw this.error(status);
    const n = this.views().dv.getUint32(slot, true);
    const at = this.layout({ needed: 8, buf: n });
    status = fn(at.buf, n, at.needed);
    if (status !== Status.OK) throw this.error(status);
    return this.decoder.decode(this.views().u8.subarray(at.buf, at.buf + n - 1));
  }

  /** Text from the ABI call `name(...args, buf, len, needed)`. */
  callText(name, ...args) {
    return this.text((buf, len, needed) => this.raw(name, ...args, buf, len, needed));
  }

  /** Writes `text` as UTF-8 with a NUL at `ptr` (which has `utf8Bytes(text)` bytes). */
  putText(ptr, text) {
    const { written } = this.encoder.encodeInto(text, this.views().u8.subarray(ptr, ptr + 4 * text.length + 1));
    this.u8[ptr + written] = 0;
  }

  /** Bytes a text takes as UTF-8 with its NUL (at most: 4 per UTF-16 unit, plus 1). */
  static textBytes(text) {
    return text == null ? 0 : 4 * text.length + 1;
  }

  putF64(ptr, values) {
    this.views().f64.set(values, ptr / 8);
  }

  putBytes(ptr, bytes) {
    this.views().u8.set(bytes, ptr);
  }

  /** `n` doubles at `ptr` into `out` (made when not given). */
  getF64(ptr, n, out) {
    const values = this.views().f64.subarray(ptr / 8, ptr / 8 + n);
    if (!out) return values.slice();
    out.set(values);
    return out;
  }

  u32(ptr) {
    return this.views().dv.getUint32(ptr, true);
  }

  i32(ptr) {
    return this.views().dv.getInt32(ptr, true);
  }

  f64At(ptr) {
    return this.views().dv.getFloat64(ptr, true);
  }

  /** A `PosefieldStepReport` at `ptr`. */
  report(ptr) {
    const dv = this.views().dv;
    return {
      iterations: Number(dv.getBigUint64(ptr, true)),
      residualCm: dv.getFloat64(ptr + 8, true),
      candidates: Number(dv.getBigUint64(ptr + 16, true)),
      orientationErrorDeg: dv.getFloat64(ptr + 24, true),
      lookAtErrorDeg: dv.getFloat64(ptr + 32, true),
      reached: dv.getUint32(ptr + 40, true) === 1,
    };
  }

  // ---- The ABI's functions, one method each: inputs as typed arrays and strings, outputs as
  // typed arrays and numbers. Handles are the numbers the ABI gives.

  /** How many handles are live in the module (every kind). */
  liveHandles() {
    const at = this.layout({ count: 8 }).count;
    this.call('posefield_live_handles', at);
    return this.u32(at);
  }

  abiVersion() {
    const at = this.layout({ v: 8 }).v;
    this.call('posefield_abi_version', at);
    return this.u32(at);
  }

  /** A new handle from `name(...args, out)`; `fill(parts)` writes the inputs first. */
  make(name, parts, fill, args) {
    const at = this.layout({ ...parts, out: 8 });
    fill(at);
    this.call(name, ...args(at), at.out);
    return this.u32(at.out);
  }

  free(kind, handle) {
    this.call(`posefield_${kind}_free`, handle);
  }

  databaseFromBytes(bytes) {
    return this.make('posefield_database_from_bytes', { bytes: bytes.length }, (at) => this.putBytes(at.bytes, bytes),
      (at) => [at.bytes, bytes.length]);
  }

  /** `name`'s count: `posefield_<name>(handle, &count)` (a size_t). */
  count(name, handle) {
    const at = this.layout({ n: 8 }).n;
    this.call(`posefield_${name}`, handle, at);
    return this.u32(at);
  }

  databaseEffectorName(db, index) {
    return this.callText('posefield_database_effector_name', db, index);
  }

  characterOfDatabase(db) {
    const at = this.layout({ out: 8 });
    this.call('posefield_character_of_database', db, at.out);
    return this.u32(at.out);
  }

  characterFromBytes(bytes, name, mapping) {
    const parts = { bytes: bytes.length, name: Abi.textBytes(name), mapping: Abi.textBytes(mapping) };
    return this.make('posefield_character_from_bytes', parts, (at) => {
      this.putBytes(at.bytes, bytes);
      this.putText(at.name, name);
      if (mapping != null) this.putText(at.mapping, mapping);
    }, (at) => [at.bytes, bytes.length, at.name, mapping == null ? 0 : at.mapping]);
  }

  /** `names` strings, `parents` Int32Array, `offsets` Float64Array (3 per joint). */
  characterFromJoints(names, parents, offsets, units, up, mapping) {
    const parts = { table: 4 * names.length, parents: 4 * parents.length, offsets: 8 * offsets.length };
    names.forEach((n, i) => { parts[`n${i}`] = Abi.textBytes(n); });
    Object.assign(parts, { units: Abi.textBytes(units), up: Abi.textBytes(up), mapping: Abi.textBytes(mapping) });
    const opt = (at, key, text) => (text == null ? 0 : at[key]);
    return this.make('posefield_character_from_joints', parts, (at) => {
      names.forEach((n, i) => { this.putText(at[`n${i}`], n); this.views().dv.setUint32(at.table + 4 * i, at[`n${i}`], true); });
      new Int32Array(this.views().buffer, at.parents, parents.length).set(parents);
      this.putF64(at.offsets, offsets);
      for (const [key, text] of [['units', units], ['up', up], ['mapping', mapping]]) if (text != null) this.putText(at[key], text);
    }, (at) => [at.table, at.parents, names.length, at.offsets, offsets.length, opt(at, 'units', units),
      opt(at, 'up', up), opt(at, 'mapping', mapping)]);
  }

  characterJointName(character, index) {
    return this.callText('posefield_character_joint_name', character, index);
  }

  characterJointParent(character, index) {
    const at = this.layout({ p: 8 }).p;
    this.call('posefield_character_joint_parent', character, index, at);
    return this.i32(at);
  }

  /** The joint of `role` (-1: none). */
  characterRoleJoint(character, role) {
    const at = this.layout({ j: 8, role: Abi.textBytes(role) });
    this.putText(at.role, role);
    this.call('posefield_character_role_joint', character, at.role, at.j);
    return this.i32(at.j);
  }

  characterCmPerUnit(character) {
    const at = this.layout({ v: 8 }).v;
    this.call('posefield_character_cm_per_unit', character, at);
    return this.f64At(at);
  }

  characterUpAxis(character) {
    const at = this.layout({ v: 8 }).v;
    this.call('posefield_character_up_axis', character, at);
    return this.u32(at);
  }

  /** A rig: `db` retargeted onto `character` (0: the database's own) under the rig's settings. */
  rigNew(db, character, settingsJson) {
    return this.make('posefield_rig_new', { settings: Abi.textBytes(settingsJson) }, (at) => {
      if (settingsJson != null) this.putText(at.settings, settingsJson);
    }, (at) => [db, character, settingsJson == null ? 0 : at.settings]);
  }

  /** The rig's joints and effectors. */
  rigSizes(rig) {
    const at = this.layout({ j: 8, e: 8 });
    this.call('posefield_rig_sizes', rig, at.j, at.e);
    return { joints: this.u32(at.j), effectors: this.u32(at.e) };
  }

  rigEffectorName(rig, index) {
    return this.callText('posefield_rig_effector_name', rig, index);
  }

  rigSettingsJson(rig) {
    return this.callText('posefield_rig_settings_json', rig);
  }

  /** `count` character states on `rig`. Threads 0, rayon's global pool, which runs on the
   * calling thread where none can be spawned: the module has no threads of its own. */
  statesNew(rig, method, settingsJson, count) {
    const parts = { method: Abi.textBytes(method), settings: Abi.textBytes(settingsJson) };
    return this.make('posefield_states_new', parts, (at) => {
      if (method != null) this.putText(at.method, method);
      if (settingsJson != null) this.putText(at.settings, settingsJson);
    }, (at) => [rig, method == null ? 0 : at.method, settingsJson == null ? 0 : at.settings, count, 0]);
  }

  /** The states' count, joints and effectors. */
  statesSizes(states) {
    const at = this.layout({ c: 8, j: 8, e: 8 });
    this.call('posefield_states_sizes', states, at.c, at.j, at.e);
    return { characters: this.u32(at.c), joints: this.u32(at.j), effectors: this.u32(at.e) };
  }

  /** One step of every state: `step` = {targets, orientations, orientationWeight, lookAt,
   * rootMode, roots} (arrays or null). */
  statesStep(states, step) {
    const { targets, orientations, lookAt, roots } = step;
    const at = this.layout({
      targets: 8 * targets.length, orientations: 8 * (orientations?.length ?? 0),
      lookAt: 8 * (lookAt?.length ?? 0), roots: 8 * (roots?.length ?? 0),
    });
    this.putF64(at.targets, targets);
    if (orientations) this.putF64(at.orientations, orientations);
    if (lookAt) this.putF64(at.lookAt, lookAt);
    if (roots) this.putF64(at.roots, roots);
    this.call('posefield_states_step', states, at.targets, targets.length, at.orientations,
      orientations?.length ?? 0, step.orientationWeight, at.lookAt, lookAt?.length ?? 0, step.rootMode, at.roots,
      roots?.length ?? 0);
  }

  /** `n` doubles from `posefield_<name>(handle, ...before, out, n)` into `out`. */
  results(name, handle, before, n, out) {
    if (out != null && !(out instanceof Float64Array && out.length === n)) {
      const given = out instanceof Float64Array ? `a Float64Array of ${out.length}` : `a ${out?.constructor?.name ?? typeof out}`;
      throw new PosefieldError(Status.WRONG_LENGTH, `posefield_${name}: out is ${given}, a Float64Array of ${n} expected`);
    }
    const at = this.layout({ out: 8 * n }).out;
    this.call(`posefield_${name}`, handle, ...before, at, n);
    return this.getF64(at, n, out);
  }

  /** State `index` (or every state: `ALL_STATES`) back to the neutral pose, at `root` (7
   * numbers) or the default root. */
  statesReset(states, index, root) {
    const at = this.layout({ root: 8 * (root?.length ?? 0) }).root;
    if (root) this.putF64(at, root);
    this.call('posefield_states_reset', states, index, at, root?.length ?? 0);
  }

  statesSetSettings(states, index, settingsJson) {
    const at = this.layout({ s: Abi.textBytes(settingsJson) }).s;
    this.putText(at, settingsJson);
    this.call('posefield_states_set_settings', states, index, at);
  }

  statesSettingsJson(states, index) {
    return this.callText('posefield_states_settings_json', states, index);
  }

  /** The step reports of state `index` (or of every state: `ALL_STATES`, `n` of them). */
  statesReports(states, index, n) {
    const at = this.layout({ out: REPORT_BYTES * n }).out;
    this.call('posefield_states_reports', states, index, at, n);
    return Array.from({ length: n }, (_, i) => this.report(at + REPORT_BYTES * i));
  }
}

export { REPORT_BYTES };
