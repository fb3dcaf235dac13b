//! Character states: one or many characters made on one rig, each its own pose, root, recent
//! targets and settings, stepped together in one call (`step.rs`) on a thread pool of the
//! handle's own (the core's `SolverBatch`); results of one state or of all of them go into the
//! caller's buffers (`results.rs`). One state is what a solver was, many what a batch was.

use std::ffi::c_char;
use std::ops::Range;
use std::sync::Mutex;

use glam::{DQuat, DVec3};
use posefield_core::pose::Transform;
use posefield_core::solver::{SolverBatch, SolverSettings, StepSettings};

use crate::args;
use crate::guard::call;
use crate::handles::{self, Handle};
use crate::rig::PosefieldRig;
use crate::settings::{json_object, of_state, to_json};
use crate::status::{Failure, Outcome, PosefieldStatus};
use crate::values::transform7;

/// Every state of a handle, in place of one state's index: results of each in turn, a reset or
/// new settings of all. (The header defines it as `SIZE_MAX`: cbindgen does not write
/// `usize::MAX`; see `cbindgen.toml`.)
pub const POSEFIELD_ALL_STATES: usize = usize::MAX;

/// Character states on one rig (opaque), each a character's pose, root, recent targets and
/// settings, stepped together. Not for two threads at once: a call while another thread's call
/// on the same handle runs returns `POSEFIELD_STATUS_BUSY`. Any number of states handles step
/// on as many threads at once, sharing one rig.
pub struct PosefieldStates {
    state: Mutex<States>,
}

impl Handle for PosefieldStates {
    const NAME: &'static str = "PosefieldStates";
}

/// What a states handle's calls change, behind its lock.
pub(crate) struct States {
    pub batch: SolverBatch,
    pub buffers: Buffers,
}

/// One state's pose, for results written a state at a time: grown once, so that a result call
/// allocates nothing.
pub(crate) struct Buffers {
    pub rotations: Vec<DQuat>,
    pub translations: Vec<DVec3>,
    pub transforms: Vec<Transform>,
    pub effectors: Vec<Transform>,
}

/// Registers `batch` as a states handle.
pub(crate) fn made(batch: SolverBatch) -> *mut PosefieldStates {
    let (joints, effectors) = (batch.joints(), batch.effectors());
    let buffers = Buffers {
        rotations: vec![DQuat::IDENTITY; joints],
        translations: vec![DVec3::ZERO; joints],
        transforms: vec![Transform::IDENTITY; joints],
        effectors: vec![Transform::IDENTITY; effectors],
    };
    let state = Mutex::new(States { batch, buffers });
    handles::register(PosefieldStates { state })
}

/// Runs `f` on the handle's states, under its lock.
pub(crate) fn with_states<T>(
    states: *const PosefieldStates,
    f: impl FnOnce(&mut States) -> Outcome<T>,
) -> Outcome<T> {
    handles::with_locked(states, "states", |s| &s.state, f)
}

/// The states `index` names: one, or every one (`POSEFIELD_ALL_STATES`).
pub(crate) fn chosen(batch: &SolverBatch, index: usize) -> Outcome<Range<usize>> {
    let n = batch.len();
    match index {
        POSEFIELD_ALL_STATES => Ok(0..n),
        k if k < n => Ok(k..k + 1),
        k => Err(Failure::invalid(format!(
            "state {k} out of range: the handle holds {n} (0 to {}), or POSEFIELD_ALL_STATES \
             for every one",
            n - 1
        ))),
    }
}

/// `count` character states on `rig`, each at the neutral pose and the default root (no
/// retargeting here: the rig did it). `method` is `"apf"`, `"dls"` or `"nearest"` (null: the
/// settings', `"apf"` by default); `settings_json` each character's own settings by name as a
/// JSON object (null: the defaults), e.g. `{"free_root": true, "max_iterations": 10}`; a
/// setting of the rig (`effectors`, `full_body`, ...) is `POSEFIELD_STATUS_INVALID_ARGUMENT`
/// ("cannot change per character"). `threads`: a pool of that many threads of the handle's own
/// (0: one thread per core, shared with other handles); with 1, or fewer than 32 states, a step
/// runs on the calling thread. Each state steps exactly as a lone one would, bit for bit, on any
/// number of threads. `*out` is the new handle.
///
/// # Safety
/// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
/// a writable `PosefieldStates*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_new(
    rig: *const PosefieldRig,
    method: *const c_char,
    settings_json: *const c_char,
    count: usize,
    threads: usize,
    out: *mut *mut PosefieldStates,
) -> PosefieldStatus {
    call("posefield_states_new", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        // SAFETY: the contract above.
        let method = unsafe { args::optional_text(method, "method") }?;
        // SAFETY: the contract above.
        let json = unsafe { args::optional_text(settings_json, "settings_json") }?;
        let rig = handles::get(rig, "rig")?.rig.clone();
        let settings = of_state(rig.settings(), method, &json_object(json)?)?;
        let threads = (threads > 0).then_some(threads);
        out.write(made(SolverBatch::on_rig(rig, settings, count, threads)?));
        Ok(())
    })
}

/// Frees a states handle (null: nothing to do). A call on another thread still running on it
/// finishes first. The handle is looked up, never dereferenced.
#[no_mangle]
pub extern "C" fn posefield_states_free(states: *mut PosefieldStates) -> PosefieldStatus {
    call("posefield_states_free", || {
        handles::release(states, "states")
    })
}

/// The handle's sizes into `*count` (its states), `*joints` (of the character's whole rig, per
/// state) and `*effectors` (per state); each pointer may be null.
///
/// # Safety
/// Each pointer is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_sizes(
    states: *const PosefieldStates,
    count: *mut usize,
    joints: *mut usize,
    effectors: *mut usize,
) -> PosefieldStatus {
    call("posefield_states_sizes", || {
        let b = with_states(states, |s| {
            Ok([s.batch.len(), s.batch.joints(), s.batch.effectors()])
        })?;
        // SAFETY: the contract above.
        unsafe { args::write_sizes(&[count, joints, effectors], &b) }
    })
}

/// State `index` (or every state: `POSEFIELD_ALL_STATES`) back to the neutral pose, at `root`
/// (7 numbers, `root_len` 7: the root's world transform x, y, z, qx, qy, qz, qw, the same for
/// each state reset) or at the default root (`root` null, `root_len` 0): a step that keeps the
/// root keeps this one. In full-body mode the root's point on the floor and heading become its
/// ground. A bad root or index changes nothing.
///
/// # Safety
/// `root` is null or points to `root_len` doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_reset(
    states: *mut PosefieldStates,
    index: usize,
    root: *const f64,
    root_len: usize,
) -> PosefieldStatus {
    call("posefield_states_reset", || {
        // SAFETY: the contract above.
        let root = unsafe { args::input(root, root_len, "root") }?;
        let root = match root.len() {
            0 => None,
            7 => Some(transform7(root)),
            n => {
                let expected = "7 numbers (x, y, z, qx, qy, qz, qw) or 0";
                return Err(Failure::length("root", n, expected));
            }
        };
        with_states(states, |s| {
            // The same root for each: if it is refused, it is refused by the first.
            for k in chosen(&s.batch, index)? {
                s.batch.reset_at(k, None, root)?;
            }
            Ok(())
        })
    })
}

/// The settings of state `index` (or of every state: `POSEFIELD_ALL_STATES`) with
/// `settings_json` (a JSON object of setting names to values) merged in, each state's pose
/// kept; a setting of the rig (`effectors`, `full_body`, ...: the message lists them) cannot
/// change. Every state's new settings are checked before any changes.
///
/// # Safety
/// `settings_json` is null or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_set_settings(
    states: *mut PosefieldStates,
    index: usize,
    settings_json: *const c_char,
) -> PosefieldStatus {
    call("posefield_states_set_settings", || {
        // SAFETY: the contract above.
        let json = unsafe { args::text(settings_json, "settings_json") }?;
        let given = json_object(Some(json))?;
        with_states(states, |s| {
            let chosen = chosen(&s.batch, index)?;
            let merged: Vec<StepSettings> = chosen
                .clone()
                .map(|k| s.batch.with_settings(k, &given))
                .collect::<Result<_, _>>()?;
            for (k, settings) in chosen.zip(merged) {
                s.batch.set_settings(k, settings)?;
            }
            Ok(())
        })
    })
}

/// State `index`'s settings as a JSON object (every setting by name: the rig's and its own)
/// into `buf`, as `posefield_last_error_message` writes text.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_settings_json(
    states: *const PosefieldStates,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_states_settings_json", || {
        let text = with_states(states, |s| {
            if index == POSEFIELD_ALL_STATES {
                return Err(Failure::invalid("one state's settings: give its index"));
            }
            let settings = SolverSettings {
                rig: s.batch.rig().settings().clone(),
                step: s.batch.settings(chosen(&s.batch, index)?.start)?.clone(),
            };
            to_json(&settings)
        })?;
        // SAFETY: the contract above.
        unsafe { args::write_text(&text, buf, len, needed, "the settings") }
    })
}
