//! A batch: many characters on one database, stepped together on a thread pool (the core's
//! `SolverBatch`): arrays over the characters in (`batch_results.rs`: arrays over them out).

use std::ffi::c_char;
use std::sync::Mutex;

use posefield_core::solver::{FlatBatch, SolverBatch};

use crate::args;
use crate::character::PosefieldCharacter;
use crate::database::PosefieldDatabase;
use crate::guard::call;
use crate::handles::{self, Handle};
use crate::solver::{character_of, json_object, settings};
use crate::status::{Outcome, PosefieldStatus};

/// A batch of characters (opaque), each its own solver, stepped together. Not for two threads
/// at once (`POSEFIELD_STATUS_BUSY`): it runs its step on threads of its own.
pub struct PosefieldBatch {
    state: Mutex<BatchState>,
}

pub(crate) struct BatchState {
    pub batch: SolverBatch,
}

impl Handle for PosefieldBatch {
    const NAME: &'static str = "PosefieldBatch";
}

pub(crate) fn with_batch<T>(
    batch: *const PosefieldBatch,
    f: impl FnOnce(&mut BatchState) -> Outcome<T>,
) -> Outcome<T> {
    handles::with_locked(batch, "batch", |b| &b.state, f)
}

/// `count` characters animating `character` (null: the database's own) on `db`, each at the
/// neutral pose and the default root; `method` and `settings_json` as for
/// `posefield_solver_new`. `threads`: a pool of that many threads of the batch's own (0: one
/// thread per core, shared with other batches). Each character steps exactly as a lone solver
/// would, bit for bit. `*out` is the new batch.
///
/// # Safety
/// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
/// a writable `PosefieldBatch*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_new(
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    method: *const c_char,
    settings_json: *const c_char,
    count: usize,
    threads: usize,
    out: *mut *mut PosefieldBatch,
) -> PosefieldStatus {
    call("posefield_batch_new", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        // SAFETY: the contract above.
        let method = unsafe { args::optional_text(method, "method") }?;
        // SAFETY: the contract above.
        let json = unsafe { args::optional_text(settings_json, "settings_json") }?;
        let db = handles::get(db, "db")?;
        let settings = settings(method, json)?;
        let character = character_of(&db, character)?;
        let threads = (threads > 0).then_some(threads);
        let batch = SolverBatch::new(db.db.clone(), character, settings, count, threads)?;
        let state = BatchState { batch };
        out.write(handles::register(PosefieldBatch {
            state: Mutex::new(state),
        }));
        Ok(())
    })
}

/// Frees a batch (null: nothing to do). The handle is looked up, never dereferenced.
#[no_mangle]
pub extern "C" fn posefield_batch_free(batch: *mut PosefieldBatch) -> PosefieldStatus {
    call("posefield_batch_free", || handles::release(batch, "batch"))
}

/// The batch's sizes into `*characters`, `*joints` (of the rig, per character) and
/// `*effectors` (per character); each pointer may be null.
///
/// # Safety
/// Each pointer is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_sizes(
    batch: *const PosefieldBatch,
    characters: *mut usize,
    joints: *mut usize,
    effectors: *mut usize,
) -> PosefieldStatus {
    call("posefield_batch_sizes", || {
        let sizes = with_batch(batch, |s| {
            Ok([s.batch.len(), s.batch.joints(), s.batch.effectors()])
        })?;
        for (ptr, value) in [characters, joints, effectors].into_iter().zip(sizes) {
            if !ptr.is_null() {
                // SAFETY: the contract above.
                unsafe { args::out(ptr, "size") }?.write(value);
            }
        }
        Ok(())
    })
}

/// One time step of every character, the roots given or kept: `targets` holds each character's
/// targets in turn (`targets_len` = 3 × effectors × characters, world, rig units); `roots` each
/// character's root world transform (7 numbers each, `roots_len` = 7 × characters), or null and
/// 0 to keep every root. Every input is checked before any character moves.
///
/// # Safety
/// `targets` and `roots` are null or point to as many doubles as their lengths say.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_step(
    batch: *mut PosefieldBatch,
    targets: *const f64,
    targets_len: usize,
    roots: *const f64,
    roots_len: usize,
) -> PosefieldStatus {
    call("posefield_batch_step", || {
        // SAFETY: the contract above.
        let targets = unsafe { args::input(targets, targets_len, "targets") }?;
        // SAFETY: the contract above.
        let roots = unsafe { args::input(roots, roots_len, "roots") }?;
        with_batch(batch, |s| step(s, targets, roots, &[], 1.0, &[]))
    })
}

/// `posefield_batch_step` with each character's aims: `orientations` 4 numbers (x, y, z, w) per
/// effector per character (4 zeros: no goal for that effector; null and 0: none), met with
/// `orientation_weight`; `look_at` one point every head faces (3 numbers), one per character
/// (3 × characters), or null and 0.
///
/// # Safety
/// Each array is null or points to as many doubles as its length says.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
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
    call("posefield_batch_step_aimed", || {
        // SAFETY: the contract above.
        let targets = unsafe { args::input(targets, targets_len, "targets") }?;
        // SAFETY: the contract above.
        let orientations = unsafe { args::input(orientations, orientations_len, "orientations") }?;
        // SAFETY: the contract above.
        let look_at = unsafe { args::input(look_at, look_at_len, "look_at") }?;
        // SAFETY: the contract above.
        let roots = unsafe { args::input(roots, roots_len, "roots") }?;
        with_batch(batch, |s| {
            step(s, targets, roots, orientations, orientation_weight, look_at)
        })
    })
}

fn step(
    s: &mut BatchState,
    targets: &[f64],
    roots: &[f64],
    orientations: &[f64],
    orientation_weight: f64,
    look_at: &[f64],
) -> Outcome {
    let step = FlatBatch {
        targets,
        orientations,
        orientation_weight,
        look_at,
        roots,
    };
    Ok(s.batch.step_flat(&step)?)
}

/// Back to the neutral pose and the default root: every character (`index` = `SIZE_MAX`) or
/// character `index`.
#[no_mangle]
pub extern "C" fn posefield_batch_reset(
    batch: *mut PosefieldBatch,
    index: usize,
) -> PosefieldStatus {
    call("posefield_batch_reset", || {
        let index = (index != usize::MAX).then_some(index);
        with_batch(batch, |s| Ok(s.batch.reset(index)?))
    })
}

/// Character `index`'s settings with `settings_json` (a JSON object of setting names to values)
/// merged in, its state kept; the settings every character shares (`effectors`, `full_body`,
/// ...: the message lists them) cannot change.
///
/// # Safety
/// `settings_json` is null or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_set_settings(
    batch: *mut PosefieldBatch,
    index: usize,
    settings_json: *const c_char,
) -> PosefieldStatus {
    call("posefield_batch_set_settings", || {
        // SAFETY: the contract above.
        let json = unsafe { args::text(settings_json, "settings_json") }?;
        let given = json_object(json)?;
        with_batch(batch, |s| {
            let settings = s.batch.with_settings(index, &given)?;
            Ok(s.batch.set_settings(index, settings)?)
        })
    })
}
