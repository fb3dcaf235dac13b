//! A solver: one character's pose kept across steps. Made as the Python `Solver` makes it, so
//! that the same database, character, settings and targets give the same bits.

use std::ffi::c_char;
use std::sync::{Arc, Mutex};

use posefield_core::character::Character;
use posefield_core::settings::Settings;
use posefield_core::solver::{Method, Solver, SolverSettings};

use crate::args;
use crate::character::PosefieldCharacter;
use crate::database::PosefieldDatabase;
use crate::guard::call;
use crate::handles::{self, Handle};
use crate::status::{Failure, Outcome, PosefieldStatus};

/// A solver (opaque): one character's pose, root and recent targets, moved by each step. Not
/// for two threads at once: a call while another thread's call on the same solver runs returns
/// `POSEFIELD_STATUS_BUSY`. Any number of solvers step on as many threads at once, sharing one
/// database.
pub struct PosefieldSolver {
    pub(crate) state: Mutex<SolverState>,
}

/// What a solver's calls change, behind its lock.
pub(crate) struct SolverState {
    pub solver: Solver,
}

impl Handle for PosefieldSolver {
    const NAME: &'static str = "PosefieldSolver";
}

/// Settings as the Python keyword settings give them: `settings_json` (a JSON object of setting
/// names to values) merged into the defaults, unknown names refused; then `method`, when given,
/// as Python's `method` argument sets it.
pub(crate) fn settings(
    method: Option<&str>,
    settings_json: Option<&str>,
) -> Outcome<SolverSettings> {
    let given = settings_json
        .map(json_object)
        .transpose()?
        .unwrap_or_default();
    let mut settings = SolverSettings::merged(&given)?;
    if let Some(method) = method {
        settings.step.method = Method::parse(method)?;
    }
    Ok(settings)
}

/// Settings by name: a JSON object of setting names to values.
pub(crate) fn json_object(text: &str) -> Outcome<serde_json::Map<String, serde_json::Value>> {
    match serde_json::from_str::<serde_json::Value>(text) {
        Ok(serde_json::Value::Object(map)) => Ok(map),
        _ => Err(Failure::invalid(format!(
            "settings_json must be a JSON object of setting names to values, like \
             {{\"max_iterations\": 20, \"full_body\": true}}; got {text:?}"
        ))),
    }
}

/// The character a solver animates: the given one, or (null) the database's own, as Python's
/// `character=None`.
pub(crate) fn character_of(
    db: &PosefieldDatabase,
    character: *const PosefieldCharacter,
) -> Outcome<Arc<Character>> {
    if character.is_null() {
        return Ok(Arc::new(db.db.character().clone()));
    }
    Ok(handles::get(character, "character")?.character.clone())
}

/// A solver on `db` animating `character` (null: the database's own): the database is
/// retargeted onto it here, once. `method` is `"apf"`, `"dls"` or `"nearest"` (null: the
/// settings' method, `"apf"` by default); `settings_json` the settings by name as a JSON object
/// (null: the defaults), as Python's keyword settings: e.g. `{"effectors": ["right_hand",
/// "left_hand", "head"], "full_body": true, "free_root": true}` (`posefield settings` lists
/// them). `*out` is the new solver, at the neutral pose and the default root.
///
/// # Safety
/// `method` and `settings_json` are null or NUL-terminated strings; `out` is null or points to
/// a writable `PosefieldSolver*`.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_new(
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    method: *const c_char,
    settings_json: *const c_char,
    out: *mut *mut PosefieldSolver,
) -> PosefieldStatus {
    call("posefield_solver_new", || {
        // SAFETY: the contract above.
        let out = unsafe { args::handle_out(out, "out") }?;
        // SAFETY: the contract above.
        let method = unsafe { args::optional_text(method, "method") }?;
        // SAFETY: the contract above.
        let json = unsafe { args::optional_text(settings_json, "settings_json") }?;
        let db = handles::get(db, "db")?;
        let settings = settings(method, json)?;
        let character = character_of(&db, character)?;
        let solver = Solver::with_character(db.db.clone(), character, settings)?;
        let state = SolverState { solver };
        out.write(handles::register(PosefieldSolver {
            state: Mutex::new(state),
        }));
        Ok(())
    })
}

/// Frees a solver (null: nothing to do). A call on another thread still running on it finishes
/// first. The handle is looked up, never dereferenced.
#[no_mangle]
pub extern "C" fn posefield_solver_free(solver: *mut PosefieldSolver) -> PosefieldStatus {
    call("posefield_solver_free", || {
        handles::release(solver, "solver")
    })
}

/// Runs `f` on the solver's state, under its lock.
pub(crate) fn with_solver<T>(
    solver: *const PosefieldSolver,
    f: impl FnOnce(&mut SolverState) -> Outcome<T>,
) -> Outcome<T> {
    handles::with_locked(solver, "solver", |s| &s.state, f)
}

/// The solver's settings as a JSON object (every setting by name) into `buf`, as
/// `posefield_last_error_message` writes text.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_settings_json(
    solver: *const PosefieldSolver,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_solver_settings_json", || {
        let text = with_solver(solver, |s| {
            serde_json::to_string(&s.solver.settings())
                .map_err(|e| Failure::invalid(format!("settings: {e}")))
        })?;
        // SAFETY: the contract above.
        unsafe { args::write_text(&text, buf, len, needed, "the settings") }
    })
}

/// Back to the neutral pose at `root` (7 numbers, `root_len` 7: the root's world transform as
/// x, y, z, qx, qy, qz, qw), or at the default root (`root` null, `root_len` 0): a step that keeps
/// the root keeps this one. In full-body mode the root's point on the floor and heading become
/// its ground. A bad root changes nothing.
///
/// # Safety
/// `root` is null or points to `root_len` doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_reset(
    solver: *mut PosefieldSolver,
    root: *const f64,
    root_len: usize,
) -> PosefieldStatus {
    call("posefield_solver_reset", || {
        // SAFETY: the contract above.
        let root = unsafe { args::input(root, root_len, "root") }?;
        let root = match root.len() {
            0 => None,
            7 => Some(crate::values::transform7(root)),
            n => {
                return Err(Failure::length(
                    "root",
                    n,
                    "7 numbers (x, y, z, qx, qy, qz, qw) or 0",
                ))
            }
        };
        with_solver(solver, |s| Ok(s.solver.reset_at(None, root)?))
    })
}
