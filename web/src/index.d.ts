// Types of the posefield package (src/index.js): the core in WebAssembly, typed arrays in and out.

/** Numbers as the ABI takes them: a Float64Array, or any array of numbers. */
export type Numbers = Float64Array | ArrayLike<number>;

/** Status codes, as posefield.h numbers them. */
export declare const Status: Readonly<{
  OK: 0; NULL_POINTER: 1; INVALID_HANDLE: 2; WRONG_LENGTH: 3; INVALID_ARGUMENT: 4; IO: 5; BVH: 6;
  GLTF: 7; RIG: 8; DATABASE: 9; MISMATCH: 10; BUSY: 11; PANIC: 12;
}>;

/** Every failure: the ABI's status and its one-line message. */
export declare class PosefieldError extends Error {
  readonly status: number;
  /** `"POSEFIELD_STATUS_WRONG_LENGTH"`, ... */
  readonly statusName: string;
}

export type SpaceName = 'world' | 'model' | 'local';
export declare const Space: Readonly<{ world: 0; model: 1; local: 2 }>;
export type RootModeName = 'keep' | 'given' | 'ground';
export declare const RootMode: Readonly<{ keep: 0; given: 1; ground: 2 }>;

/** Settings by name, as Python's keyword settings (`posefield settings` lists them). */
export type Settings = Record<string, unknown>;
/** A role mapping as the command line's `--mapping` file: `{ roles: { right_hand: 'hand_r' } }`. */
export type Mapping = { units?: string; up?: 'y' | 'z'; roles?: Record<string, string> };

/** What one step did. */
export interface StepReport {
  iterations: number;
  /** Largest distance from an effector to its target after the step, cm. */
  residualCm: number;
  candidates: number;
  orientationErrorDeg: number;
  lookAtErrorDeg: number;
  /** Every target met (within 0.5 cm); false: valid but out of reach. */
  reached: boolean;
}

export interface StepOptions {
  /** 4 numbers an effector (x, y, z, w, world); 4 zeros: no goal for it. */
  orientations?: Numbers | null;
  orientationWeight?: number;
  /** A world point the head faces. */
  lookAt?: Numbers | null;
  /** The root's world transform (x, y, z, qx, qy, qz, qw). */
  root?: Numbers | null;
  /** Default 'given' with a root, else 'keep'. */
  rootMode?: RootModeName;
}

export interface SolverOptions {
  /** Default: the database's own character. */
  character?: Character | null;
  /** 'apf' (default), 'dls' or 'nearest'. */
  method?: string | null;
  settings?: Settings | null;
}

declare class Owned {
  /** Frees it now; later calls throw (POSEFIELD_STATUS_INVALID_HANDLE); free() again does nothing.
   * One dropped without free() is freed when garbage-collected. */
  free(): void;
  readonly freed: boolean;
}

export declare class Database extends Owned {
  readonly poseCount: number;
  /** Role names: 'right_hand', 'left_hand', 'head', ... */
  readonly effectors: string[];
  /** Its own character (the median rig of its library). */
  character(): Character;
}

export declare class Character extends Owned {
  readonly jointCount: number;
  readonly jointNames: string[];
  /** Each joint's parent (-1: a top joint). */
  readonly parents: Int32Array;
  /** Centimetres per rig unit: targets and results are in rig units. */
  readonly cmPerUnit: number;
  readonly upAxis: 'y' | 'z';
  /** The joint of a role, or -1. */
  roleJoint(role: string): number;
}

/** Options of a solver or a batch made on a rig: the character's own settings. */
export interface StateOptions {
  /** 'apf' (default), 'dls' or 'nearest'. */
  method?: string | null;
  /** Each character's own settings by name (`max_iterations`, `free_root`, ...). */
  settings?: Settings | null;
}

/** A database retargeted onto a character once, read only: solvers and batches made on it share
 * it (it may be freed before them). */
export declare class Rig extends Owned {
  readonly sizes: { joints: number; effectors: number };
  readonly jointCount: number;
  readonly effectorNames: string[];
  /** The settings every character of the rig shares. */
  readonly settings: Settings;
  createSolver(options?: StateOptions): Solver;
  createBatch(count: number, options?: StateOptions): Batch;
}

export declare class Solver extends Owned {
  /** The rig it steps on. */
  readonly rig: Rig;
  readonly jointCount: number;
  readonly effectorCount: number;
  readonly effectorNames: string[];
  readonly settings: Settings;
  /** One time step toward `targets` (3 numbers an effector, world, rig units). */
  step(targets: Numbers, options?: StepOptions): StepReport;
  /** 4 numbers a joint. */
  rotations(out?: Float64Array): Float64Array;
  /** 3 numbers a joint. */
  translations(out?: Float64Array): Float64Array;
  /** 7 numbers a joint: x, y, z, qx, qy, qz, qw. */
  transforms(space?: SpaceName, out?: Float64Array): Float64Array;
  /** One a effector, cm. */
  residuals(out?: Float64Array): Float64Array;
  /** 3 numbers an effector. */
  effectorPositions(out?: Float64Array): Float64Array;
  /** 7 numbers. */
  root(out?: Float64Array): Float64Array;
  reset(root?: Numbers | null): void;
}

export declare class Batch extends Owned {
  /** The rig its characters step on. */
  readonly rig: Rig;
  readonly effectorNames: string[];
  readonly sizes: { characters: number; joints: number; effectors: number };
  step(targets: Numbers, options?: { roots?: Numbers | null; orientations?: Numbers | null; orientationWeight?: number; lookAt?: Numbers | null }): void;
  rotations(out?: Float64Array): Float64Array;
  transforms(space?: SpaceName, out?: Float64Array): Float64Array;
  residuals(out?: Float64Array): Float64Array;
  reports(): StepReport[];
  reset(index?: number): void;
  setSettings(index: number, settings: Settings): void;
}

/** One loaded module and what lives in it. */
export declare class Posefield {
  /** The ABI's version. */
  readonly version: number;
  liveHandles(): number;
  memoryBytes(): number;
  loadDatabase(bytes: Uint8Array | ArrayBuffer | ArrayBufferView): Database;
  characterFromBVH(text: string, options?: { name?: string; mapping?: Mapping }): Character;
  characterFromGLB(bytes: Uint8Array | ArrayBuffer | ArrayBufferView, options?: { name?: string; mapping?: Mapping }): Character;
  characterFromBytes(bytes: Uint8Array | ArrayBuffer | ArrayBufferView, options?: { name?: string; mapping?: Mapping }): Character;
  /** Metres and +Y up by default, as three.js has them; offsets in world axes. */
  characterFromJoints(table: { names: string[]; parents: ArrayLike<number>; offsets: Numbers; units?: string; up?: 'y' | 'z'; mapping?: Mapping }): Character;
  /** `db` retargeted onto `character` once, under the settings every character of it shares. */
  createRig(db: Database, options?: { character?: Character | null; settings?: Settings | null }): Rig;
  /** A solver on a rig of its own (freed with it); `settings` the rig's and the character's. */
  createSolver(db: Database, options?: SolverOptions): Solver;
  createBatch(db: Database, count: number, options?: SolverOptions): Batch;
}

/** Loads the module: the .wasm's URL (default: dist/posefield.wasm beside the package), its
 * bytes, a Response or a compiled module. */
export declare function loadPosefield(source?: string | URL | ArrayBuffer | ArrayBufferView | Response | WebAssembly.Module): Promise<Posefield>;
