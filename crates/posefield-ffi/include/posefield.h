/* posefield's C ABI: inverse kinematics guided by motion capture, for game engines.
 *
 * Generated from crates/posefield-ffi by cbindgen: do not edit (POSEFIELD_BLESS=1 cargo test -p
 * posefield-ffi --test header rewrites it). The rules every function follows (handles, status
 * codes, the per-thread last error, array layouts, threads) are in the crate's documentation and
 * the README; each function's own comment says what it takes and gives. */

#ifndef POSEFIELD_H
#define POSEFIELD_H

#include <stddef.h>
#include <stdint.h>

// The ABI's version: a library and a header of different versions do not fit together.
#define POSEFIELD_ABI_VERSION 1

// What a call did: `POSEFIELD_STATUS_OK`, or why it did nothing. Where it is not OK,
// `posefield_last_error_message` gives the reason in one line, on the thread that made the call.
enum PosefieldStatus
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : int32_t
#endif // defined(__cplusplus) || __STDC_VERSION__ >= 202311L
 {
  // The call did what it says.
  POSEFIELD_STATUS_OK = 0,
  // A pointer the call needs (a handle, an array, an out-parameter, a string) is null.
  POSEFIELD_STATUS_NULL_POINTER = 1,
  // A handle that is not live: freed already, never made by posefield, or of another kind.
  POSEFIELD_STATUS_INVALID_HANDLE = 2,
  // An array's length is not the one the call needs (the message says which it needs).
  POSEFIELD_STATUS_WRONG_LENGTH = 3,
  // A value that cannot be used: NaN or infinite, out of range, an unknown name or method,
  // text that is not UTF-8, settings that are not a JSON object of known settings.
  POSEFIELD_STATUS_INVALID_ARGUMENT = 4,
  // A file could not be read.
  POSEFIELD_STATUS_IO = 5,
  // A BVH file that does not follow the format.
  POSEFIELD_STATUS_BVH = 6,
  // A glTF file that does not follow the format, or holds what posefield cannot read.
  POSEFIELD_STATUS_GLTF = 7,
  // A rig posefield cannot work with (no hips, no spine, a hand the solver needs missing).
  POSEFIELD_STATUS_RIG = 8,
  // A pose database that is truncated, corrupted or of another version.
  POSEFIELD_STATUS_DATABASE = 9,
  // Two inputs that must agree do not.
  POSEFIELD_STATUS_MISMATCH = 10,
  // The handle is in use on another thread right now: a solver or a batch is used by one
  // thread at a time.
  POSEFIELD_STATUS_BUSY = 11,
  // posefield panicked (a bug, caught at the boundary: nothing unwinds into the caller). A
  // solver or batch that panicked answers this from then on: free it and make another.
  POSEFIELD_STATUS_PANIC = 12,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum PosefieldStatus PosefieldStatus;
#else
typedef int32_t PosefieldStatus;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

// What a step does with the character's root (the `root_mode` of a step).
enum PosefieldRoot
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : uint32_t
#endif // defined(__cplusplus) || __STDC_VERSION__ >= 202311L
 {
  // The root stays where it is (full body: it is solved; with `free_root`, its heading and
  // place on the floor too).
  POSEFIELD_ROOT_KEEP = 0,
  // `root` is the root's world transform (x, y, z, qx, qy, qz, qw).
  POSEFIELD_ROOT_GIVEN = 1,
  // Full body: `root` is the root's point on the floor and its heading (x, y, z, qx, qy, qz,
  // qw); its height and tilt are solved. Otherwise the body stands there.
  POSEFIELD_ROOT_GROUND = 2,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum PosefieldRoot PosefieldRoot;
#else
typedef uint32_t PosefieldRoot;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

// A space results are given in (the `space` of `posefield_solver_transforms`).
enum PosefieldSpace
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : uint32_t
#endif // defined(__cplusplus) || __STDC_VERSION__ >= 202311L
 {
  // The world (the file's, or the engine's) space.
  POSEFIELD_SPACE_WORLD = 0,
  // The character's space: origin at the root, x its left, y up, z forward.
  POSEFIELD_SPACE_MODEL = 1,
  // Each joint's parent's space.
  POSEFIELD_SPACE_LOCAL = 2,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum PosefieldSpace PosefieldSpace;
#else
typedef uint32_t PosefieldSpace;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

// A rig's up axis, as `posefield_character_up_axis` reports it.
enum PosefieldUpAxis
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : uint32_t
#endif // defined(__cplusplus) || __STDC_VERSION__ >= 202311L
 {
  // +Y up (BVH's usual convention; glTF, Unity, Godot).
  POSEFIELD_UP_AXIS_Y = 1,
  // +Z up (Unreal, Blender).
  POSEFIELD_UP_AXIS_Z = 2,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum PosefieldUpAxis PosefieldUpAxis;
#else
typedef uint32_t PosefieldUpAxis;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

// A batch of characters (opaque), each its own solver, stepped together. Not for two threads
// at once (`POSEFIELD_STATUS_BUSY`): it runs its step on threads of its own.
typedef struct PosefieldBatch PosefieldBatch;

// A character: a rig seen as a human body (opaque). Thread-safe: read only, it may be used from
// any number of threads at once, and freed once solvers are made from it (they keep it alive).
typedef struct PosefieldCharacter PosefieldCharacter;

// A pose database (opaque). Thread-safe: read only, it may be used from any number of threads
// at once, and freed once every solver made from it is (a solver keeps what it needs alive).
typedef struct PosefieldDatabase PosefieldDatabase;

// A solver (opaque): one character's pose, root and recent targets, moved by each step. Not
// for two threads at once: a call while another thread's call on the same solver runs returns
// `POSEFIELD_STATUS_BUSY`. Any number of solvers step on as many threads at once, sharing one
// database.
typedef struct PosefieldSolver PosefieldSolver;

// What one step did, as the Python `StepReport` holds it.
typedef struct PosefieldStepReport {
  // IK iterations run.
  uint64_t iterations;
  // Largest distance from an effector to its target after the step, cm.
  double residual_cm;
  // Candidates (stored poses) that attracted the pose this step.
  uint64_t candidates;
  // Largest angle between an effector and its orientation goal after the step, degrees (0
  // without goals).
  double orientation_error_deg;
  // Angle between the gaze and the look-at point after the step, degrees (0 without one).
  double look_at_error_deg;
  // 1 when every target was met (within 0.5 cm); 0 means valid but out of reach.
  uint32_t reached;
} PosefieldStepReport;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

// The library's ABI version into `*version`: compare it with the header's
// `POSEFIELD_ABI_VERSION` before anything else.
//
// # Safety
// `version` is null or points to a writable `uint32_t`.
PosefieldStatus posefield_abi_version(uint32_t *version);

// `count` characters animating `character` (null: the database's own) on `db`, each at the
// neutral pose and the default root; `method` and `settings_json` as for
// `posefield_solver_new`. `threads`: a pool of that many threads of the batch's own (0: one
// thread per core, shared with other batches). Each character steps exactly as a lone solver
// would, bit for bit. `*out` is the new batch.
//
// # Safety
// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
// a writable `PosefieldBatch*`.
PosefieldStatus posefield_batch_new(const struct PosefieldDatabase *db,
                                    const struct PosefieldCharacter *character,
                                    const char *method,
                                    const char *settings_json,
                                    size_t count,
                                    size_t threads,
                                    struct PosefieldBatch **out);

// Frees a batch (null: nothing to do). The handle is looked up, never dereferenced.
PosefieldStatus posefield_batch_free(struct PosefieldBatch *batch);

// The batch's sizes into `*characters`, `*joints` (of the rig, per character) and
// `*effectors` (per character); each pointer may be null.
//
// # Safety
// Each pointer is null or points to a writable `size_t`.
PosefieldStatus posefield_batch_sizes(const struct PosefieldBatch *batch,
                                      size_t *characters,
                                      size_t *joints,
                                      size_t *effectors);

// One time step of every character, the roots given or kept: `targets` holds each character's
// targets in turn (`targets_len` = 3 × effectors × characters, world, rig units); `roots` each
// character's root world transform (7 numbers each, `roots_len` = 7 × characters), or null and
// 0 to keep every root. Every input is checked before any character moves.
//
// # Safety
// `targets` and `roots` are null or point to as many doubles as their lengths say.
PosefieldStatus posefield_batch_step(struct PosefieldBatch *batch,
                                     const double *targets,
                                     size_t targets_len,
                                     const double *roots,
                                     size_t roots_len);

// `posefield_batch_step` with each character's aims: `orientations` 4 numbers (x, y, z, w) per
// effector per character (4 zeros: no goal for that effector; null and 0: none), met with
// `orientation_weight`; `look_at` one point every head faces (3 numbers), one per character
// (3 × characters), or null and 0.
//
// # Safety
// Each array is null or points to as many doubles as its length says.
PosefieldStatus posefield_batch_step_aimed(struct PosefieldBatch *batch,
                                           const double *targets,
                                           size_t targets_len,
                                           const double *orientations,
                                           size_t orientations_len,
                                           double orientation_weight,
                                           const double *look_at,
                                           size_t look_at_len,
                                           const double *roots,
                                           size_t roots_len);

// Back to the neutral pose and the default root: every character (`index` = `SIZE_MAX`) or
// character `index`.
PosefieldStatus posefield_batch_reset(struct PosefieldBatch *batch, size_t index);

// Character `index`'s settings with `settings_json` (a JSON object of setting names to values)
// merged in, its state kept; the settings every character shares (`effectors`, `full_body`,
// ...: the message lists them) cannot change.
//
// # Safety
// `settings_json` is null or a NUL-terminated string.
PosefieldStatus posefield_batch_set_settings(struct PosefieldBatch *batch,
                                             size_t index,
                                             const char *settings_json);

// Every character's local joint rotations (x, y, z, w), character after character, into `out`
// (`len` = 4 × joints × characters).
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_batch_rotations(const struct PosefieldBatch *batch,
                                          double *out,
                                          size_t len);

// Every character's joint transforms in `space` (a `PosefieldSpace`), 7 numbers each (x, y, z,
// qx, qy, qz, qw), character after character, into `out` (`len` = 7 × joints × characters).
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_batch_transforms(const struct PosefieldBatch *batch,
                                           uint32_t space,
                                           double *out,
                                           size_t len);

// Every character's effector distances to their targets after the last step, cm, into `out`
// (`len` = effectors × characters).
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_batch_residuals(const struct PosefieldBatch *batch,
                                          double *out,
                                          size_t len);

// What each character's last step did into `out` (`len` = characters reports; zeros before any
// step and after a reset).
//
// # Safety
// `out` is null or points to `len` writable `PosefieldStepReport`s.
PosefieldStatus posefield_batch_reports(const struct PosefieldBatch *batch,
                                        struct PosefieldStepReport *out,
                                        size_t len);

// Reads the character of a BVH or glTF file at `path` (UTF-8; `.glb`/`.gltf` are glTF, anything
// else BVH): its skeleton, units, up axis and roles, detected as `posefield info` shows them, or
// as `mapping_json` says (null, or JSON like the command line's `--mapping` file:
// `{"units": "cm", "up": "y", "roles": {"right_hand": "Wrist_R"}}`). The clip's first frame
// gives the pose of the joints no database moves (fingers, face). `*out` is the new character.
//
// # Safety
// `path` and `mapping_json` are null or NUL-terminated strings; `out` is null or points to a
// writable `PosefieldCharacter*`.
PosefieldStatus posefield_character_load(const char *path,
                                         const char *mapping_json,
                                         struct PosefieldCharacter **out);

// Reads a character from the `len` bytes at `bytes` (a file's contents held in memory, as a
// game ships an asset or a web page gets a dropped file), as `posefield_character_load` reads a
// file: glTF (a `.glb`, or a `.gltf` whose buffers are embedded) when `name` ends in `.glb` or
// `.gltf` or the bytes start with GLB's magic `glTF`, BVH text otherwise. `name` (UTF-8; null:
// `"character.bvh"`) names the file in error messages; `mapping_json` as for
// `posefield_character_load`. The bytes are not kept. `*out` is the new character.
//
// # Safety
// `bytes` is null or points to `len` readable bytes; `name` and `mapping_json` are null or
// NUL-terminated strings; `out` is null or points to a writable `PosefieldCharacter*`.
PosefieldStatus posefield_character_from_bytes(const uint8_t *bytes,
                                               size_t len,
                                               const char *name,
                                               const char *mapping_json,
                                               struct PosefieldCharacter **out);

// The database's own character (the median rig of its library), into `*out`.
//
// # Safety
// `out` is null or points to a writable `PosefieldCharacter*`.
PosefieldStatus posefield_character_of_database(const struct PosefieldDatabase *db,
                                                struct PosefieldCharacter **out);

// Frees a character (null: nothing to do). Solvers made from it keep working. The handle is
// looked up, never dereferenced.
PosefieldStatus posefield_character_free(struct PosefieldCharacter *character);

// The number of joints of the character's whole rig, into `*count`: the joints every pose
// result holds, in this order.
//
// # Safety
// `count` is null or points to a writable `size_t`.
PosefieldStatus posefield_character_joint_count(const struct PosefieldCharacter *character,
                                                size_t *count);

// Joint `index`'s name into `buf`, as `posefield_last_error_message` writes text.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_character_joint_name(const struct PosefieldCharacter *character,
                                               size_t index,
                                               char *buf,
                                               size_t len,
                                               size_t *needed);

// Joint `index`'s parent into `*parent` (-1 for a top joint).
//
// # Safety
// `parent` is null or points to a writable `int32_t`.
PosefieldStatus posefield_character_joint_parent(const struct PosefieldCharacter *character,
                                                 size_t index,
                                                 int32_t *parent);

// The joint named `name` (UTF-8, exact), into `*index`; an unknown name is
// `POSEFIELD_STATUS_INVALID_ARGUMENT`, its message listing the joints.
//
// # Safety
// `name` is null or a NUL-terminated string; `index` is null or points to a writable `size_t`.
PosefieldStatus posefield_character_find_joint(const struct PosefieldCharacter *character,
                                               const char *name,
                                               size_t *index);

// The joint that has role `role` (`"right_hand"`, `"head"`, `"root"`, ...) into `*joint`, -1
// where the rig has none; an unknown role is `POSEFIELD_STATUS_INVALID_ARGUMENT`.
//
// # Safety
// `role` is null or a NUL-terminated string; `joint` is null or points to a writable `int32_t`.
PosefieldStatus posefield_character_role_joint(const struct PosefieldCharacter *character,
                                               const char *role,
                                               int32_t *joint);

// Centimetres per rig unit (1 for a rig in cm, 100 for one in metres) into `*cm_per_unit`:
// targets and results are in rig units, reports in cm.
//
// # Safety
// `cm_per_unit` is null or points to a writable `double`.
PosefieldStatus posefield_character_cm_per_unit(const struct PosefieldCharacter *character,
                                                double *cm_per_unit);

// The rig's up axis, a `PosefieldUpAxis` (`POSEFIELD_UP_AXIS_Y` or `POSEFIELD_UP_AXIS_Z`), into `*axis`.
//
// # Safety
// `axis` is null or points to a writable `uint32_t`.
PosefieldStatus posefield_character_up_axis(const struct PosefieldCharacter *character,
                                            uint32_t *axis);

// Reads the pose database file at `path` (UTF-8), checking its version, checksum and shapes;
// `*out` is the new database (null when the call fails).
//
// # Safety
// `path` is null or a NUL-terminated string; `out` is null or points to a writable
// `PosefieldDatabase*`.
PosefieldStatus posefield_database_load(const char *path, struct PosefieldDatabase **out);

// Reads a pose database from the `len` bytes at `bytes` (a file's contents held in memory),
// with the checks `posefield_database_load` makes; the bytes are not kept. `*out` is the new
// database (null when the call fails).
//
// # Safety
// `bytes` is null or points to `len` readable bytes; `out` is null or points to a writable
// `PosefieldDatabase*`.
PosefieldStatus posefield_database_from_bytes(const uint8_t *bytes,
                                              size_t len,
                                              struct PosefieldDatabase **out);

// Frees a database (null: nothing to do). Solvers made from it keep working. The handle is
// looked up, never dereferenced: freeing one twice is `POSEFIELD_STATUS_INVALID_HANDLE`.
PosefieldStatus posefield_database_free(struct PosefieldDatabase *db);

// The number of stored poses, into `*count`.
//
// # Safety
// `count` is null or points to a writable `size_t`.
PosefieldStatus posefield_database_pose_count(const struct PosefieldDatabase *db, size_t *count);

// The number of effectors the database was built for, into `*count`.
//
// # Safety
// `count` is null or points to a writable `size_t`.
PosefieldStatus posefield_database_effector_count(const struct PosefieldDatabase *db,
                                                  size_t *count);

// Effector `index`'s role name (`"right_hand"`, `"head"`, ...; the first picks the cell) into
// `buf`, as `posefield_last_error_message` writes text: `*needed` gets its size with the NUL,
// `buf` null and `len` 0 ask for the size only.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_database_effector_name(const struct PosefieldDatabase *db,
                                                 size_t index,
                                                 char *buf,
                                                 size_t len,
                                                 size_t *needed);

// The calling thread's last error: the message of its last call that returned a status other
// than `POSEFIELD_STATUS_OK` ("" when its last call succeeded), as UTF-8 with a NUL.
//
// `*needed` (when `needed` is not null) is set to the bytes the message takes, its NUL
// included. With `buf` null and `len` 0 nothing else is written (a size query); otherwise
// `buf` must hold `len` bytes: the message is copied when it fits, else the call returns
// `POSEFIELD_STATUS_WRONG_LENGTH`. Reading the message does not change it.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_last_error_message(char *buf, size_t len, size_t *needed);

// How many handles (databases, characters, solvers, batches) are live now, into `*count`: a
// program that freed everything it made sees 0.
//
// # Safety
// `count` is null or points to a writable `size_t`.
PosefieldStatus posefield_live_handles(size_t *count);

// A character from a joint table, as an engine holds its skeleton: `joint_count` joints, parents
// before children; `names[j]` each joint's name (UTF-8, unique); `parents[j]` its parent's index
// (-1 for a top joint); `offsets` 3 numbers per joint (`offsets_len` = 3 × `joint_count`): its
// rest position relative to its parent's, in rig units, **in world axes**. That is BVH's rest
// pose: at rest every local rotation is the identity and every joint's axes are the world's. A
// skeleton whose bind pose has rotated joints (Unity's, Unreal's) gives each joint's bind
// position minus its parent's, in world axes; a pose result's local rotation `q` of a joint is
// then, in the engine's own joint axes, `B_parent⁻¹ · q_world_aligned · B_joint` with `B` the
// joint's bind world rotation (the glTF reader does the same, see ARCHITECTURE.md).
//
// `units` (`"cm"`, `"m"`, `"inches"`, ...) and `up` (`"y"`, `"z"`) say what the engine's
// skeleton is in (Unity and Godot: `"m"`, `"y"`; Unreal: `"cm"`, `"z"`); null takes them from
// `mapping_json`, and one given in neither is `POSEFIELD_STATUS_INVALID_ARGUMENT`. Roles
// (which joint is the right hand, ...) are detected from the names as for a file, or given in
// `mapping_json` (null, or JSON like the command line's `--mapping` file:
// `{"roles": {"right_hand": "hand_r"}}`). The rest pose is the character's own pose (what
// fingers and face keep). `*out` is the new character.
//
// # Safety
// `names` is null or points to `joint_count` pointers, each null or a NUL-terminated string;
// `parents` is null or points to `joint_count` `int32_t`s; `offsets` is null or points to
// `offsets_len` doubles; `units`, `up` and `mapping_json` are null or NUL-terminated strings;
// `out` is null or points to a writable `PosefieldCharacter*`.
PosefieldStatus posefield_character_from_joints(const char *const *names,
                                                const int32_t *parents,
                                                size_t joint_count,
                                                const double *offsets,
                                                size_t offsets_len,
                                                const char *units,
                                                const char *up,
                                                const char *mapping_json,
                                                struct PosefieldCharacter **out);

// The number of joints of the character's whole rig, into `*count`: every pose result holds
// this many, in the character's joint order.
//
// # Safety
// `count` is null or points to a writable `size_t`.
PosefieldStatus posefield_solver_joint_count(const struct PosefieldSolver *solver, size_t *count);

// The number of effectors, into `*count`: a step takes 3 numbers for each.
//
// # Safety
// `count` is null or points to a writable `size_t`.
PosefieldStatus posefield_solver_effector_count(const struct PosefieldSolver *solver,
                                                size_t *count);

// Effector `index`'s joint name (of the character's rig, in target order) into `buf`, as
// `posefield_last_error_message` writes text.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_solver_effector_name(const struct PosefieldSolver *solver,
                                               size_t index,
                                               char *buf,
                                               size_t len,
                                               size_t *needed);

// The current pose's local rotations of every joint of the rig, as quaternions (x, y, z, w)
// into `out` (`len` = 4 × joints): the bits the Python `Solver.pose.rotations` holds.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_solver_rotations(const struct PosefieldSolver *solver,
                                           double *out,
                                           size_t len);

// The current pose's local translations of every joint (x, y, z, rig units) into `out` (`len`
// = 3 × joints): the root's is its place in the world, the others their offsets.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_solver_translations(const struct PosefieldSolver *solver,
                                              double *out,
                                              size_t len);

// Every joint's transform in `space` (a `PosefieldSpace`) as 7 numbers (x, y, z, qx, qy, qz,
// qw) into `out` (`len` = 7 × joints): in world space, where an engine puts its bones.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_solver_transforms(const struct PosefieldSolver *solver,
                                            uint32_t space,
                                            double *out,
                                            size_t len);

// Every effector's distance to its target after the last step, cm, into `out` (`len` =
// effectors; 0 before any step).
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_solver_residuals(const struct PosefieldSolver *solver,
                                           double *out,
                                           size_t len);

// Every effector's world position now (x, y, z, rig units) into `out` (`len` = 3 ×
// effectors): where targets that hold the pose would be.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_solver_effector_positions(const struct PosefieldSolver *solver,
                                                    double *out,
                                                    size_t len);

// The root's world transform now (x, y, z, qx, qy, qz, qw) into `out` (`len` = 7).
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_solver_root(const struct PosefieldSolver *solver,
                                      double *out,
                                      size_t len);

// A solver on `db` animating `character` (null: the database's own): the database is
// retargeted onto it here, once. `method` is `"apf"`, `"dls"` or `"nearest"` (null: the
// settings' method, `"apf"` by default); `settings_json` the settings by name as a JSON object
// (null: the defaults), as Python's keyword settings: e.g. `{"effectors": ["right_hand",
// "left_hand", "head"], "full_body": true, "free_root": true}` (`posefield settings` lists
// them). `*out` is the new solver, at the neutral pose and the default root.
//
// # Safety
// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
// a writable `PosefieldSolver*`.
PosefieldStatus posefield_solver_new(const struct PosefieldDatabase *db,
                                     const struct PosefieldCharacter *character,
                                     const char *method,
                                     const char *settings_json,
                                     struct PosefieldSolver **out);

// Frees a solver (null: nothing to do). A call on another thread still running on it finishes
// first. The handle is looked up, never dereferenced.
PosefieldStatus posefield_solver_free(struct PosefieldSolver *solver);

// The solver's settings as a JSON object (every setting by name) into `buf`, as
// `posefield_last_error_message` writes text.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_solver_settings_json(const struct PosefieldSolver *solver,
                                               char *buf,
                                               size_t len,
                                               size_t *needed);

// Back to the neutral pose at `root` (7 numbers, `root_len` 7: the root's world transform as
// x, y, z, qx, qy, qz, qw), or at the default root (`root` null, `root_len` 0): a step that keeps
// the root keeps this one. In full-body mode the root's point on the floor and heading become
// its ground. A bad root changes nothing.
//
// # Safety
// `root` is null or points to `root_len` doubles.
PosefieldStatus posefield_solver_reset(struct PosefieldSolver *solver,
                                       const double *root,
                                       size_t root_len);

// The name of `status` as the header spells it (`"POSEFIELD_STATUS_WRONG_LENGTH"`), a static
// NUL-terminated string; `"POSEFIELD_STATUS_UNKNOWN"` for a code that is none of them. Never
// fails and leaves the thread's last error as it was.
const char *posefield_status_name(int32_t status);

// One time step toward `targets` (3 numbers per effector, world, rig units: `targets_len` =
// 3 × effectors), the root kept: the common case of `posefield_solver_step_aimed`. `*report`
// (when not null) gets what the step did.
//
// # Safety
// `targets` is null or points to `targets_len` doubles; `report` is null or points to a
// writable `PosefieldStepReport`.
PosefieldStatus posefield_solver_step(struct PosefieldSolver *solver,
                                      const double *targets,
                                      size_t targets_len,
                                      struct PosefieldStepReport *report);

// One time step toward `targets` (3 numbers per effector, world, rig units), meeting the aims
// too, as the Python `Solver.step` takes them:
// - `orientations`: 4 numbers per effector (`orientations_len` = 4 × effectors), each the
//   effector's world rotation as a quaternion (x, y, z, w), met with `orientation_weight` (1: as
//   much as the position); an effector's 4 zeros mean no goal for it; null and 0: no goals;
// - `look_at`: a world point the head faces (3 numbers), or null and 0;
// - `root_mode`, a `PosefieldRoot`: keep the root (`root` null, `root_len` 0), or give it, or
//   its ground (`root`: 7 numbers x, y, z, qx, qy, qz, qw).
//
// A wrong length, a NaN or an unusable value is a status and changes nothing. `*report` (when
// not null) gets what the step did.
//
// # Safety
// Each array is null or points to as many doubles as its length says; `report` is null or
// points to a writable `PosefieldStepReport`.
PosefieldStatus posefield_solver_step_aimed(struct PosefieldSolver *solver,
                                            const double *targets,
                                            size_t targets_len,
                                            const double *orientations,
                                            size_t orientations_len,
                                            double orientation_weight,
                                            const double *look_at,
                                            size_t look_at_len,
                                            uint32_t root_mode,
                                            const double *root,
                                            size_t root_len,
                                            struct PosefieldStepReport *report);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* POSEFIELD_H */
