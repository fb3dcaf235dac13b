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
/* Marks a deprecated function: compilers warn where a program calls it. */
#if defined(__GNUC__) || defined(__clang__)
#define POSEFIELD_DEPRECATED(note) __attribute__((deprecated(note)))
#elif defined(_MSC_VER)
#define POSEFIELD_DEPRECATED(note) __declspec(deprecated(note))
#else
#define POSEFIELD_DEPRECATED(note)
#endif

/* Every state of a handle, in place of one state's index: results of each in turn, a reset or
 * new settings of all (the crate's POSEFIELD_ALL_STATES). */
#define POSEFIELD_ALL_STATES SIZE_MAX

// The ABI's version: a library and a header of different versions do not fit together.
// Version 1 gained the rig and states family; its solver and batch functions, deprecated, go
// in version 2.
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
  // The handle is in use on another thread right now: a states handle is used by one
  // thread at a time.
  POSEFIELD_STATUS_BUSY = 11,
  // posefield panicked (a bug, caught at the boundary: nothing unwinds into the caller). A
  // states handle that panicked answers this from then on: free it and make another.
  POSEFIELD_STATUS_PANIC = 12,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum PosefieldStatus PosefieldStatus;
#else
typedef int32_t PosefieldStatus;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

// What a step does with the characters' roots (the `root_mode` of a step).
enum PosefieldRoot
#if defined(__cplusplus) || __STDC_VERSION__ >= 202311L
  : uint32_t
#endif // defined(__cplusplus) || __STDC_VERSION__ >= 202311L
 {
  // Each root stays where it is (full body: it is solved; with `free_root`, its heading and
  // place on the floor too).
  POSEFIELD_ROOT_KEEP = 0,
  // `roots` holds each root's world transform (x, y, z, qx, qy, qz, qw).
  POSEFIELD_ROOT_GIVEN = 1,
  // Full body: `roots` holds each root's point on the floor and its heading (x, y, z, qx, qy,
  // qz, qw); its height and tilt are solved. Otherwise the body stands there.
  POSEFIELD_ROOT_GROUND = 2,
};
#ifndef __cplusplus
#if __STDC_VERSION__ >= 202311L
typedef enum PosefieldRoot PosefieldRoot;
#else
typedef uint32_t PosefieldRoot;
#endif // __STDC_VERSION__ >= 202311L
#endif // __cplusplus

// A space results are given in (the `space` of `posefield_states_transforms`).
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

// A character: a rig seen as a human body (opaque). Thread-safe: read only, it may be used from
// any number of threads at once, and freed once rigs are made from it (they keep it alive).
typedef struct PosefieldCharacter PosefieldCharacter;

// A pose database (opaque). Thread-safe: read only, it may be used from any number of threads
// at once, and freed once the rigs made from it are (a rig keeps what it needs alive).
typedef struct PosefieldDatabase PosefieldDatabase;

// A rig (opaque): a database retargeted onto a character, with the settings every character
// of it shares (the effectors, full body, the chains' weights, the floor, the gaze). Read only:
// use it from any number of threads at once; it may be freed while states made from it live
// (they keep what they need).
typedef struct PosefieldRig PosefieldRig;

// Character states on one rig (opaque), each a character's pose, root, recent targets and
// settings, stepped together. Not for two threads at once: a call while another thread's call
// on the same handle runs returns `POSEFIELD_STATUS_BUSY`. Any number of states handles step
// on as many threads at once, sharing one rig.
typedef struct PosefieldStates PosefieldStates;

// A solver (deprecated): a states handle of one character, on a rig of its own.
typedef struct PosefieldStates PosefieldSolver;

// A batch (deprecated): a states handle of many characters, on a rig of their own.
typedef struct PosefieldStates PosefieldBatch;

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

// Deprecated: `posefield_rig_new` and `posefield_states_new` of one state, from one settings
// object (the rig's and the character's settings together). A solver on `db` animating
// `character` (null: the database's own), retargeted here.
//
// # Safety
// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
// a writable `PosefieldSolver*`.
POSEFIELD_DEPRECATED("posefield_rig_new, then posefield_states_new with count 1")
PosefieldStatus posefield_solver_new(const struct PosefieldDatabase *db,
                                     const struct PosefieldCharacter *character,
                                     const char *method,
                                     const char *settings_json,
                                     PosefieldSolver **out);

// Deprecated: `posefield_rig_new` and `posefield_states_new` of `count` states, from one
// settings object; `threads` as for `posefield_states_new`.
//
// # Safety
// As for `posefield_solver_new`, `out` a writable `PosefieldBatch*`.
POSEFIELD_DEPRECATED("posefield_rig_new, then posefield_states_new")
PosefieldStatus posefield_batch_new(const struct PosefieldDatabase *db,
                                    const struct PosefieldCharacter *character,
                                    const char *method,
                                    const char *settings_json,
                                    size_t count,
                                    size_t threads,
                                    PosefieldBatch **out);

// Deprecated: `posefield_states_free`.
POSEFIELD_DEPRECATED("posefield_states_free")
PosefieldStatus posefield_solver_free(PosefieldSolver *solver);

// Deprecated: `posefield_states_free`.
POSEFIELD_DEPRECATED("posefield_states_free")
PosefieldStatus posefield_batch_free(PosefieldBatch *batch);

// Deprecated: `posefield_states_step` of one state toward `targets`, the root kept, then
// `posefield_states_reports` of state 0 into `*report` (when not null).
//
// # Safety
// `targets` is null or points to `targets_len` doubles; `report` is null or points to a
// writable `PosefieldStepReport`.
POSEFIELD_DEPRECATED("posefield_states_step, then posefield_states_reports")
PosefieldStatus posefield_solver_step(PosefieldSolver *solver,
                                      const double *targets,
                                      size_t targets_len,
                                      struct PosefieldStepReport *report);

// Deprecated: `posefield_states_step` of one state (its arguments in its order, `root` the
// one state's), then `posefield_states_reports` of state 0 into `*report` (when not null).
//
// # Safety
// Each array is null or points to as many doubles as its length says; `report` is null or
// points to a writable `PosefieldStepReport`.
POSEFIELD_DEPRECATED("posefield_states_step, then posefield_states_reports")
PosefieldStatus posefield_solver_step_aimed(PosefieldSolver *solver,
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

// Deprecated: `posefield_states_step` of every state, the roots given (7 numbers each) or
// kept (`roots` null, `roots_len` 0).
//
// # Safety
// `targets` and `roots` are null or point to as many doubles as their lengths say.
POSEFIELD_DEPRECATED("posefield_states_step")
PosefieldStatus posefield_batch_step(PosefieldBatch *batch,
                                     const double *targets,
                                     size_t targets_len,
                                     const double *roots,
                                     size_t roots_len);

// Deprecated: `posefield_states_step` of every state with each one's aims, the roots given (7
// numbers each) or kept (`roots` null, `roots_len` 0).
//
// # Safety
// Each array is null or points to as many doubles as its length says.
POSEFIELD_DEPRECATED("posefield_states_step")
PosefieldStatus posefield_batch_step_aimed(PosefieldBatch *batch,
                                           const double *targets,
                                           size_t targets_len,
                                           const double *orientations,
                                           size_t orientations_len,
                                           double orientation_weight,
                                           const double *look_at,
                                           size_t look_at_len,
                                           const double *roots,
                                           size_t roots_len);

// Deprecated: `posefield_states_reset` of state 0.
//
// # Safety
// `root` is null or points to `root_len` doubles.
POSEFIELD_DEPRECATED("posefield_states_reset")
PosefieldStatus posefield_solver_reset(PosefieldSolver *solver,
                                       const double *root,
                                       size_t root_len);

// Deprecated: `posefield_states_reset` at the default root.
POSEFIELD_DEPRECATED("posefield_states_reset")
PosefieldStatus posefield_batch_reset(PosefieldBatch *batch,
                                      size_t index);

// Deprecated: `posefield_states_set_settings`.
//
// # Safety
// `settings_json` is null or a NUL-terminated string.
POSEFIELD_DEPRECATED("posefield_states_set_settings")
PosefieldStatus posefield_batch_set_settings(PosefieldBatch *batch,
                                             size_t index,
                                             const char *settings_json);

// Deprecated: `posefield_states_settings_json` of state 0.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
POSEFIELD_DEPRECATED("posefield_states_settings_json")
PosefieldStatus posefield_solver_settings_json(const PosefieldSolver *solver,
                                               char *buf,
                                               size_t len,
                                               size_t *needed);

// Deprecated: `posefield_states_sizes`.
//
// # Safety
// Each pointer is null or points to a writable `size_t`.
POSEFIELD_DEPRECATED("posefield_states_sizes")
PosefieldStatus posefield_batch_sizes(const PosefieldBatch *batch,
                                      size_t *characters,
                                      size_t *joints,
                                      size_t *effectors);

// Deprecated: the joints of `posefield_states_sizes` (or `posefield_rig_sizes`).
//
// # Safety
// `count` is null or points to a writable `size_t`.
POSEFIELD_DEPRECATED("posefield_states_sizes")
PosefieldStatus posefield_solver_joint_count(const PosefieldSolver *solver,
                                             size_t *count);

// Deprecated: the effectors of `posefield_states_sizes` (or `posefield_rig_sizes`).
//
// # Safety
// `count` is null or points to a writable `size_t`.
POSEFIELD_DEPRECATED("posefield_states_sizes")
PosefieldStatus posefield_solver_effector_count(const PosefieldSolver *solver,
                                                size_t *count);

// Deprecated: `posefield_rig_effector_name` of the solver's rig.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
POSEFIELD_DEPRECATED("posefield_rig_effector_name")
PosefieldStatus posefield_solver_effector_name(const PosefieldSolver *solver,
                                               size_t index,
                                               char *buf,
                                               size_t len,
                                               size_t *needed);

// Deprecated: `posefield_states_rotations` of state 0.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_rotations")
PosefieldStatus posefield_solver_rotations(const PosefieldSolver *solver,
                                           double *out,
                                           size_t len);

// Deprecated: `posefield_states_translations` of state 0.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_translations")
PosefieldStatus posefield_solver_translations(const PosefieldSolver *solver,
                                              double *out,
                                              size_t len);

// Deprecated: `posefield_states_transforms` of state 0.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_transforms")
PosefieldStatus posefield_solver_transforms(const PosefieldSolver *solver,
                                            uint32_t space,
                                            double *out,
                                            size_t len);

// Deprecated: `posefield_states_residuals` of state 0.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_residuals")
PosefieldStatus posefield_solver_residuals(const PosefieldSolver *solver,
                                           double *out,
                                           size_t len);

// Deprecated: `posefield_states_effector_positions` of state 0.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_effector_positions")
PosefieldStatus posefield_solver_effector_positions(const PosefieldSolver *solver,
                                                    double *out,
                                                    size_t len);

// Deprecated: `posefield_states_roots` of state 0.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_roots")
PosefieldStatus posefield_solver_root(const PosefieldSolver *solver,
                                      double *out,
                                      size_t len);

// Deprecated: `posefield_states_rotations` of every state.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_rotations")
PosefieldStatus posefield_batch_rotations(const PosefieldBatch *batch,
                                          double *out,
                                          size_t len);

// Deprecated: `posefield_states_transforms` of every state.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_transforms")
PosefieldStatus posefield_batch_transforms(const PosefieldBatch *batch,
                                           uint32_t space,
                                           double *out,
                                           size_t len);

// Deprecated: `posefield_states_residuals` of every state.
//
// # Safety
// `out` is null or points to `len` writable doubles.
POSEFIELD_DEPRECATED("posefield_states_residuals")
PosefieldStatus posefield_batch_residuals(const PosefieldBatch *batch,
                                          double *out,
                                          size_t len);

// Deprecated: `posefield_states_reports` of every state.
//
// # Safety
// `out` is null or points to `len` writable `PosefieldStepReport`s.
POSEFIELD_DEPRECATED("posefield_states_reports")
PosefieldStatus posefield_batch_reports(const PosefieldBatch *batch,
                                        struct PosefieldStepReport *out,
                                        size_t len);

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

// How many handles (databases, characters, rigs, states) are live now, into `*count`: a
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

// The local rotations of every joint of the character's rig as quaternions (x, y, z, w), of
// state `index` or of every state in turn (`POSEFIELD_ALL_STATES`), into `out` (`len` = 4 ×
// joints × the states read): the bits the Python `Solver.pose.rotations` holds.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_states_rotations(const struct PosefieldStates *states,
                                           size_t index,
                                           double *out,
                                           size_t len);

// The local translations of every joint (x, y, z, rig units), of state `index` or of every
// state (`POSEFIELD_ALL_STATES`), into `out` (`len` = 3 × joints × the states read): the root's
// is its place in the world, the others their offsets.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_states_translations(const struct PosefieldStates *states,
                                              size_t index,
                                              double *out,
                                              size_t len);

// Every joint's transform in `space` (a `PosefieldSpace`) as 7 numbers (x, y, z, qx, qy, qz,
// qw), of state `index` or of every state (`POSEFIELD_ALL_STATES`), into `out` (`len` = 7 ×
// joints × the states read): in world space, where an engine puts its bones.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_states_transforms(const struct PosefieldStates *states,
                                            size_t index,
                                            uint32_t space,
                                            double *out,
                                            size_t len);

// Every effector's distance to its target after the last step, cm, of state `index` or of
// every state (`POSEFIELD_ALL_STATES`), into `out` (`len` = effectors × the states read; 0
// before any step).
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_states_residuals(const struct PosefieldStates *states,
                                           size_t index,
                                           double *out,
                                           size_t len);

// Every effector's world position now (x, y, z, rig units), of state `index` or of every state
// (`POSEFIELD_ALL_STATES`), into `out` (`len` = 3 × effectors × the states read): where targets
// that hold the pose would be.
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_states_effector_positions(const struct PosefieldStates *states,
                                                    size_t index,
                                                    double *out,
                                                    size_t len);

// The root's world transform now (x, y, z, qx, qy, qz, qw), of state `index` or of every state
// (`POSEFIELD_ALL_STATES`), into `out` (`len` = 7 × the states read).
//
// # Safety
// `out` is null or points to `len` writable doubles.
PosefieldStatus posefield_states_roots(const struct PosefieldStates *states,
                                       size_t index,
                                       double *out,
                                       size_t len);

// What the last step did, of state `index` or of every state (`POSEFIELD_ALL_STATES`), into
// `out` (`len` = the states read; zeros before any step and after a reset).
//
// # Safety
// `out` is null or points to `len` writable `PosefieldStepReport`s.
PosefieldStatus posefield_states_reports(const struct PosefieldStates *states,
                                         size_t index,
                                         struct PosefieldStepReport *out,
                                         size_t len);

// The rig of `db` on `character` (null: the database's own): the database is retargeted onto
// the character here, once, however many character states are then made from it.
// `settings_json` holds the rig's settings by name as a JSON object (null: the defaults), e.g.
// `{"effectors": ["right_hand", "left_hand", "head"], "full_body": true}`; a character's own
// setting (`max_iterations`, `free_root`, ...: those go to `posefield_states_new`) is
// `POSEFIELD_STATUS_INVALID_ARGUMENT`, its message listing the rig's (`posefield settings`
// lists them all). `*out` is the new rig.
//
// # Safety
// `settings_json` is null or a NUL-terminated string; `out` is null or points to a writable
// `PosefieldRig*`.
PosefieldStatus posefield_rig_new(const struct PosefieldDatabase *db,
                                  const struct PosefieldCharacter *character,
                                  const char *settings_json,
                                  struct PosefieldRig **out);

// Frees a rig (null: nothing to do); states made from it keep working. The handle is looked
// up, never dereferenced.
PosefieldStatus posefield_rig_free(struct PosefieldRig *rig);

// The rig's sizes into `*joints` (of the character's whole rig: every pose result holds this
// many per state, in the character's joint order) and `*effectors` (a step takes 3 numbers
// for each, per state); either pointer may be null.
//
// # Safety
// Each pointer is null or points to a writable `size_t`.
PosefieldStatus posefield_rig_sizes(const struct PosefieldRig *rig,
                                    size_t *joints,
                                    size_t *effectors);

// Effector `index`'s joint name (of the character's rig, in target order) into `buf`, as
// `posefield_last_error_message` writes text.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_rig_effector_name(const struct PosefieldRig *rig,
                                            size_t index,
                                            char *buf,
                                            size_t len,
                                            size_t *needed);

// The character the rig animates, as a handle of its own into `*out` (its joints' names,
// parents and roles, its units and up axis: the `posefield_character_*` queries); free it
// with `posefield_character_free`.
//
// # Safety
// `out` is null or points to a writable `PosefieldCharacter*`.
PosefieldStatus posefield_rig_character(const struct PosefieldRig *rig,
                                        struct PosefieldCharacter **out);

// The rig's settings as a JSON object (each of the rig's settings by name) into `buf`, as
// `posefield_last_error_message` writes text.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_rig_settings_json(const struct PosefieldRig *rig,
                                            char *buf,
                                            size_t len,
                                            size_t *needed);

// `count` character states on `rig`, each at the neutral pose and the default root (no
// retargeting here: the rig did it). `method` is `"apf"`, `"dls"` or `"nearest"` (null: the
// settings', `"apf"` by default); `settings_json` each character's own settings by name as a
// JSON object (null: the defaults), e.g. `{"free_root": true, "max_iterations": 10}`; a
// setting of the rig (`effectors`, `full_body`, ...) is `POSEFIELD_STATUS_INVALID_ARGUMENT`
// ("cannot change per character"). `threads`: a pool of that many threads of the handle's own
// (0: one thread per core, shared with other handles); with 1, or fewer than 32 states, a step
// runs on the calling thread. Each state steps exactly as a lone one would, bit for bit, on any
// number of threads. `*out` is the new handle.
//
// # Safety
// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
// a writable `PosefieldStates*`.
PosefieldStatus posefield_states_new(const struct PosefieldRig *rig,
                                     const char *method,
                                     const char *settings_json,
                                     size_t count,
                                     size_t threads,
                                     struct PosefieldStates **out);

// Frees a states handle (null: nothing to do). A call on another thread still running on it
// finishes first. The handle is looked up, never dereferenced.
PosefieldStatus posefield_states_free(struct PosefieldStates *states);

// The handle's sizes into `*count` (its states), `*joints` (of the character's whole rig, per
// state) and `*effectors` (per state); each pointer may be null.
//
// # Safety
// Each pointer is null or points to a writable `size_t`.
PosefieldStatus posefield_states_sizes(const struct PosefieldStates *states,
                                       size_t *count,
                                       size_t *joints,
                                       size_t *effectors);

// State `index` (or every state: `POSEFIELD_ALL_STATES`) back to the neutral pose, at `root`
// (7 numbers, `root_len` 7: the root's world transform x, y, z, qx, qy, qz, qw, the same for
// each state reset) or at the default root (`root` null, `root_len` 0): a step that keeps the
// root keeps this one. In full-body mode the root's point on the floor and heading become its
// ground. A bad root or index changes nothing.
//
// # Safety
// `root` is null or points to `root_len` doubles.
PosefieldStatus posefield_states_reset(struct PosefieldStates *states,
                                       size_t index,
                                       const double *root,
                                       size_t root_len);

// The settings of state `index` (or of every state: `POSEFIELD_ALL_STATES`) with
// `settings_json` (a JSON object of setting names to values) merged in, each state's pose
// kept; a setting of the rig (`effectors`, `full_body`, ...: the message lists them) cannot
// change. Every state's new settings are checked before any changes.
//
// # Safety
// `settings_json` is null or a NUL-terminated string.
PosefieldStatus posefield_states_set_settings(struct PosefieldStates *states,
                                              size_t index,
                                              const char *settings_json);

// State `index`'s settings as a JSON object (every setting by name: the rig's and its own)
// into `buf`, as `posefield_last_error_message` writes text.
//
// # Safety
// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
// `size_t`.
PosefieldStatus posefield_states_settings_json(const struct PosefieldStates *states,
                                               size_t index,
                                               char *buf,
                                               size_t len,
                                               size_t *needed);

// The name of `status` as the header spells it (`"POSEFIELD_STATUS_WRONG_LENGTH"`), a static
// NUL-terminated string; `"POSEFIELD_STATUS_UNKNOWN"` for a code that is none of them. Never
// fails and leaves the thread's last error as it was.
const char *posefield_status_name(int32_t status);

// One time step of every state of the handle, each state's inputs in turn (world space, rig
// units), as the Python `Solver.step` and `SolverBatch.step` take them:
// - `targets`: 3 numbers per effector per state (`targets_len` = 3 × effectors × states);
// - `orientations`: 4 numbers per effector per state (`orientations_len` = 4 × effectors ×
//   states), each the effector's world rotation as a quaternion (x, y, z, w), met with
//   `orientation_weight` (1: as much as the position; it must be finite and non-negative, goals
//   or not); an effector's 4 zeros mean no goal for it; null and 0: no goals;
// - `look_at`: a world point the heads face: 3 numbers (every state's), 3 per state, or null
//   and 0;
// - `root_mode`, a `PosefieldRoot`: keep every root (`roots` null, `roots_len` 0), or give
//   them, or their ground (`roots`: 7 numbers x, y, z, qx, qy, qz, qw per state).
//
// The states step on the handle's threads; a wrong length, a NaN or an unusable value is a
// status and no state moves. `posefield_states_reports` gives what each step did. No
// allocation once the handle has stepped (its buffers grown) where the step runs on the
// calling thread (see `posefield_states_new`).
//
// # Safety
// Each array is null or points to as many doubles as its length says.
PosefieldStatus posefield_states_step(struct PosefieldStates *states,
                                      const double *targets,
                                      size_t targets_len,
                                      const double *orientations,
                                      size_t orientations_len,
                                      double orientation_weight,
                                      const double *look_at,
                                      size_t look_at_len,
                                      uint32_t root_mode,
                                      const double *roots,
                                      size_t roots_len);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* POSEFIELD_H */
