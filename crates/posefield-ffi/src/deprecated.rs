//! The ABI's first shape, kept working through ABI version 1 as thin shims over the rig and
//! states family: a solver is a states handle of one character on a rig of its own, a batch one
//! of many, and each function below is the family's call it names. Deprecated in the header
//! (compilers warn at a call); they go in version 2.

use std::ffi::c_char;
use std::ptr::{null, null_mut};

use posefield_core::solver::{Rig, SolverBatch};

use crate::args;
use crate::character::PosefieldCharacter;
use crate::database::PosefieldDatabase;
use crate::guard::call;
use crate::handles;
use crate::results::*;
use crate::rig::{character_of, effector_name};
use crate::settings::{json_object, of_both};
use crate::states::*;
use crate::status::PosefieldStatus;
use crate::step::{posefield_states_step, PosefieldRoot};
use crate::values::PosefieldStepReport;

/// A solver (deprecated): a states handle of one character, on a rig of its own.
pub type PosefieldSolver = PosefieldStates;

/// A batch (deprecated): a states handle of many characters, on a rig of their own.
pub type PosefieldBatch = PosefieldStates;

/// `count` states on a rig of their own, made from one settings object (the rig's and the
/// characters' together, as Python's keywords): what `posefield_solver_new` and
/// `posefield_batch_new` did, and still do.
///
/// # Safety
/// As for `posefield_batch_new`.
#[allow(clippy::too_many_arguments)]
unsafe fn on_a_rig_of_their_own(
    name: &str,
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    (method, settings_json): (*const c_char, *const c_char),
    (count, threads): (usize, usize),
    out: *mut *mut PosefieldStates,
) -> PosefieldStatus {
    call(name, || {
        // SAFETY: the caller's contract.
        let out = unsafe { args::handle_out(out, "out") }?;
        // SAFETY: the caller's contract.
        let method = unsafe { args::optional_text(method, "method") }?;
        // SAFETY: the caller's contract.
        let json = unsafe { args::optional_text(settings_json, "settings_json") }?;
        let db = handles::get(db, "db")?;
        let settings = of_both(method, &json_object(json)?)?;
        let character = character_of(&db, character)?;
        let rig = Rig::new(db.db.clone(), character, &settings.rig)?;
        let threads = (threads > 0).then_some(threads);
        let batch = SolverBatch::on_rig(rig.into(), settings.step, count, threads)?;
        out.write(made(batch));
        Ok(())
    })
}

/// Deprecated: `posefield_rig_new` and `posefield_states_new` of one state, from one settings
/// object (the rig's and the character's settings together). A solver on `db` animating
/// `character` (null: the database's own), retargeted here.
///
/// # Safety
/// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
/// a writable `PosefieldSolver*`.
#[no_mangle]
#[deprecated(note = "posefield_rig_new, then posefield_states_new with count 1")]
pub unsafe extern "C" fn posefield_solver_new(
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    method: *const c_char,
    settings_json: *const c_char,
    out: *mut *mut PosefieldSolver,
) -> PosefieldStatus {
    let (name, texts) = ("posefield_solver_new", (method, settings_json));
    // SAFETY: the contract above.
    unsafe { on_a_rig_of_their_own(name, db, character, texts, (1, 0), out) }
}

/// Deprecated: `posefield_rig_new` and `posefield_states_new` of `count` states, from one
/// settings object; `threads` as for `posefield_states_new`.
///
/// # Safety
/// As for `posefield_solver_new`, `out` a writable `PosefieldBatch*`.
#[no_mangle]
#[deprecated(note = "posefield_rig_new, then posefield_states_new")]
pub unsafe extern "C" fn posefield_batch_new(
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    method: *const c_char,
    settings_json: *const c_char,
    count: usize,
    threads: usize,
    out: *mut *mut PosefieldBatch,
) -> PosefieldStatus {
    let (name, texts) = ("posefield_batch_new", (method, settings_json));
    // SAFETY: the contract above.
    unsafe { on_a_rig_of_their_own(name, db, character, texts, (count, threads), out) }
}

/// Deprecated: `posefield_states_free`.
#[no_mangle]
#[deprecated(note = "posefield_states_free")]
pub extern "C" fn posefield_solver_free(solver: *mut PosefieldSolver) -> PosefieldStatus {
    posefield_states_free(solver)
}

/// Deprecated: `posefield_states_free`.
#[no_mangle]
#[deprecated(note = "posefield_states_free")]
pub extern "C" fn posefield_batch_free(batch: *mut PosefieldBatch) -> PosefieldStatus {
    posefield_states_free(batch)
}

/// The report of state 0 into `*report` (when not null) after `step` (a step of `solver` that
/// returns its status); the report's pointer is checked first, so that a bad one changes
/// nothing.
///
/// # Safety
/// `report` is null or points to a writable `PosefieldStepReport`.
unsafe fn reported(
    name: &str,
    solver: *const PosefieldSolver,
    report: *mut PosefieldStepReport,
    step: impl FnOnce() -> PosefieldStatus,
) -> PosefieldStatus {
    if report.is_null() {
        return step();
    }
    // SAFETY: the caller's contract.
    let usable = call(name, || unsafe { args::out(report, "report") }.map(drop));
    if usable != PosefieldStatus::Ok {
        return usable;
    }
    match step() {
        // SAFETY: the caller's contract.
        PosefieldStatus::Ok => unsafe { posefield_states_reports(solver, 0, report, 1) },
        failed => failed,
    }
}

/// Deprecated: `posefield_states_step` of one state toward `targets`, the root kept, then
/// `posefield_states_reports` of state 0 into `*report` (when not null).
///
/// # Safety
/// `targets` is null or points to `targets_len` doubles; `report` is null or points to a
/// writable `PosefieldStepReport`.
#[no_mangle]
#[deprecated(note = "posefield_states_step, then posefield_states_reports")]
pub unsafe extern "C" fn posefield_solver_step(
    solver: *mut PosefieldSolver,
    targets: *const f64,
    targets_len: usize,
    report: *mut PosefieldStepReport,
) -> PosefieldStatus {
    let (keep, none) = (PosefieldRoot::Keep as u32, null());
    // SAFETY: the contract above is posefield_states_step's without aims.
    let step = || unsafe {
        posefield_states_step(
            solver,
            targets,
            targets_len,
            none,
            0,
            1.0,
            none,
            0,
            keep,
            none,
            0,
        )
    };
    // SAFETY: the contract above.
    unsafe { reported("posefield_solver_step", solver, report, step) }
}

/// Deprecated: `posefield_states_step` of one state (its arguments in its order, `root` the
/// one state's), then `posefield_states_reports` of state 0 into `*report` (when not null).
///
/// # Safety
/// Each array is null or points to as many doubles as its length says; `report` is null or
/// points to a writable `PosefieldStepReport`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
#[deprecated(note = "posefield_states_step, then posefield_states_reports")]
pub unsafe extern "C" fn posefield_solver_step_aimed(
    solver: *mut PosefieldSolver,
    targets: *const f64,
    targets_len: usize,
    orientations: *const f64,
    orientations_len: usize,
    orientation_weight: f64,
    look_at: *const f64,
    look_at_len: usize,
    root_mode: u32,
    root: *const f64,
    root_len: usize,
    report: *mut PosefieldStepReport,
) -> PosefieldStatus {
    let (t, o, l, r) = (
        (targets, targets_len),
        (orientations, orientations_len),
        (look_at, look_at_len),
        (root, root_len),
    );
    // SAFETY: the contract above is posefield_states_step's.
    let step = || unsafe {
        posefield_states_step(
            solver,
            t.0,
            t.1,
            o.0,
            o.1,
            orientation_weight,
            l.0,
            l.1,
            root_mode,
            r.0,
            r.1,
        )
    };
    // SAFETY: the contract above.
    unsafe { reported("posefield_solver_step_aimed", solver, report, step) }
}

/// Deprecated: `posefield_states_step` of every state, the roots given (7 numbers each) or
/// kept (`roots` null, `roots_len` 0).
///
/// # Safety
/// `targets` and `roots` are null or point to as many doubles as their lengths say.
#[no_mangle]
#[deprecated(note = "posefield_states_step")]
pub unsafe extern "C" fn posefield_batch_step(
    batch: *mut PosefieldBatch,
    targets: *const f64,
    targets_len: usize,
    roots: *const f64,
    roots_len: usize,
) -> PosefieldStatus {
    let mode = given_or_kept(roots_len);
    // SAFETY: the contract above is posefield_states_step's without aims.
    unsafe {
        posefield_states_step(
            batch,
            targets,
            targets_len,
            null(),
            0,
            1.0,
            null(),
            0,
            mode,
            roots,
            roots_len,
        )
    }
}

/// The root mode of the batch's steps: roots given, or (none) kept.
fn given_or_kept(roots_len: usize) -> u32 {
    match roots_len {
        0 => PosefieldRoot::Keep as u32,
        _ => PosefieldRoot::Given as u32,
    }
}

/// Deprecated: `posefield_states_step` of every state with each one's aims, the roots given (7
/// numbers each) or kept (`roots` null, `roots_len` 0).
///
/// # Safety
/// Each array is null or points to as many doubles as its length says.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
#[deprecated(note = "posefield_states_step")]
pub unsafe extern "C" fn posefield_batch_step_aimed(
    batch: *mut PosefieldBatch,
    targets: *const f64,
    targets_len: usize,
    orientations: *const f64,
    orientations_len: usize,
    orientation_weight: f64,
    look_at: *const f64,
    look_at_len: usize,
    roots: *const f64,
    roots_len: usize,
) -> PosefieldStatus {
    let (t, o, l, mode) = (
        (targets, targets_len),
        (orientations, orientations_len),
        (look_at, look_at_len),
        given_or_kept(roots_len),
    );
    // SAFETY: the contract above is posefield_states_step's.
    unsafe {
        posefield_states_step(
            batch,
            t.0,
            t.1,
            o.0,
            o.1,
            orientation_weight,
            l.0,
            l.1,
            mode,
            roots,
            roots_len,
        )
    }
}

/// Deprecated: `posefield_states_reset` of state 0.
///
/// # Safety
/// `root` is null or points to `root_len` doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_reset")]
pub unsafe extern "C" fn posefield_solver_reset(
    solver: *mut PosefieldSolver,
    root: *const f64,
    root_len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_reset's.
    unsafe { posefield_states_reset(solver, 0, root, root_len) }
}

/// Deprecated: `posefield_states_reset` at the default root.
#[no_mangle]
#[deprecated(note = "posefield_states_reset")]
// The handle is a key of the registry, never dereferenced (as every `*_free` takes it).
#[allow(clippy::not_unsafe_ptr_arg_deref)]
pub extern "C" fn posefield_batch_reset(
    batch: *mut PosefieldBatch,
    index: usize,
) -> PosefieldStatus {
    // SAFETY: no root is read.
    unsafe { posefield_states_reset(batch, index, null(), 0) }
}

/// Deprecated: `posefield_states_set_settings`.
///
/// # Safety
/// `settings_json` is null or a NUL-terminated string.
#[no_mangle]
#[deprecated(note = "posefield_states_set_settings")]
pub unsafe extern "C" fn posefield_batch_set_settings(
    batch: *mut PosefieldBatch,
    index: usize,
    settings_json: *const c_char,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_set_settings's.
    unsafe { posefield_states_set_settings(batch, index, settings_json) }
}

/// Deprecated: `posefield_states_settings_json` of state 0.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
#[deprecated(note = "posefield_states_settings_json")]
pub unsafe extern "C" fn posefield_solver_settings_json(
    solver: *const PosefieldSolver,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_settings_json's.
    unsafe { posefield_states_settings_json(solver, 0, buf, len, needed) }
}

/// Deprecated: `posefield_states_sizes`.
///
/// # Safety
/// Each pointer is null or points to a writable `size_t`.
#[no_mangle]
#[deprecated(note = "posefield_states_sizes")]
pub unsafe extern "C" fn posefield_batch_sizes(
    batch: *const PosefieldBatch,
    characters: *mut usize,
    joints: *mut usize,
    effectors: *mut usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_sizes's.
    unsafe { posefield_states_sizes(batch, characters, joints, effectors) }
}

/// Deprecated: the joints of `posefield_states_sizes` (or `posefield_rig_sizes`).
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
#[deprecated(note = "posefield_states_sizes")]
pub unsafe extern "C" fn posefield_solver_joint_count(
    solver: *const PosefieldSolver,
    count: *mut usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_sizes's.
    unsafe { posefield_states_sizes(solver, null_mut(), count, null_mut()) }
}

/// Deprecated: the effectors of `posefield_states_sizes` (or `posefield_rig_sizes`).
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
#[deprecated(note = "posefield_states_sizes")]
pub unsafe extern "C" fn posefield_solver_effector_count(
    solver: *const PosefieldSolver,
    count: *mut usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_sizes's.
    unsafe { posefield_states_sizes(solver, null_mut(), null_mut(), count) }
}

/// Deprecated: `posefield_rig_effector_name` of the solver's rig.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
#[deprecated(note = "posefield_rig_effector_name")]
pub unsafe extern "C" fn posefield_solver_effector_name(
    solver: *const PosefieldSolver,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_solver_effector_name", || {
        let name = with_states(solver, |s| effector_name(s.batch.rig(), index))?;
        // SAFETY: the contract above.
        unsafe { args::write_text(&name, buf, len, needed, "the effector's name") }
    })
}

/// Deprecated: `posefield_states_rotations` of state 0.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_rotations")]
pub unsafe extern "C" fn posefield_solver_rotations(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_rotations's.
    unsafe { posefield_states_rotations(solver, 0, out, len) }
}

/// Deprecated: `posefield_states_translations` of state 0.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_translations")]
pub unsafe extern "C" fn posefield_solver_translations(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_translations's.
    unsafe { posefield_states_translations(solver, 0, out, len) }
}

/// Deprecated: `posefield_states_transforms` of state 0.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_transforms")]
pub unsafe extern "C" fn posefield_solver_transforms(
    solver: *const PosefieldSolver,
    space: u32,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_transforms's.
    unsafe { posefield_states_transforms(solver, 0, space, out, len) }
}

/// Deprecated: `posefield_states_residuals` of state 0.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_residuals")]
pub unsafe extern "C" fn posefield_solver_residuals(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_residuals's.
    unsafe { posefield_states_residuals(solver, 0, out, len) }
}

/// Deprecated: `posefield_states_effector_positions` of state 0.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_effector_positions")]
pub unsafe extern "C" fn posefield_solver_effector_positions(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_effector_positions's.
    unsafe { posefield_states_effector_positions(solver, 0, out, len) }
}

/// Deprecated: `posefield_states_roots` of state 0.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_roots")]
pub unsafe extern "C" fn posefield_solver_root(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_roots's.
    unsafe { posefield_states_roots(solver, 0, out, len) }
}

/// Deprecated: `posefield_states_rotations` of every state.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_rotations")]
pub unsafe extern "C" fn posefield_batch_rotations(
    batch: *const PosefieldBatch,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_rotations's.
    unsafe { posefield_states_rotations(batch, POSEFIELD_ALL_STATES, out, len) }
}

/// Deprecated: `posefield_states_transforms` of every state.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_transforms")]
pub unsafe extern "C" fn posefield_batch_transforms(
    batch: *const PosefieldBatch,
    space: u32,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_transforms's.
    unsafe { posefield_states_transforms(batch, POSEFIELD_ALL_STATES, space, out, len) }
}

/// Deprecated: `posefield_states_residuals` of every state.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
#[deprecated(note = "posefield_states_residuals")]
pub unsafe extern "C" fn posefield_batch_residuals(
    batch: *const PosefieldBatch,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_residuals's.
    unsafe { posefield_states_residuals(batch, POSEFIELD_ALL_STATES, out, len) }
}

/// Deprecated: `posefield_states_reports` of every state.
///
/// # Safety
/// `out` is null or points to `len` writable `PosefieldStepReport`s.
#[no_mangle]
#[deprecated(note = "posefield_states_reports")]
pub unsafe extern "C" fn posefield_batch_reports(
    batch: *const PosefieldBatch,
    out: *mut PosefieldStepReport,
    len: usize,
) -> PosefieldStatus {
    // SAFETY: the contract above is posefield_states_reports's.
    unsafe { posefield_states_reports(batch, POSEFIELD_ALL_STATES, out, len) }
}
