//! One time step of every state of a handle: targets, optional orientations and look-at points,
//! and what the roots do, as flat arrays with their lengths. Every length and value is checked
//! by the core before any state moves: a call that fails leaves every state as it was.

use posefield_core::solver::{FlatBatch, FlatRoot};

use crate::args;
use crate::guard::call;
use crate::states::{with_states, PosefieldStates};
use crate::status::{Failure, Outcome, PosefieldStatus};

/// What a step does with the characters' roots (the `root_mode` of a step).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PosefieldRoot {
    /// Each root stays where it is (full body: it is solved; with `free_root`, its heading and
    /// place on the floor too).
    Keep = 0,
    /// `roots` holds each root's world transform (x, y, z, qx, qy, qz, qw).
    Given = 1,
    /// Full body: `roots` holds each root's point on the floor and its heading (x, y, z, qx, qy,
    /// qz, qw); its height and tilt are solved. Otherwise the body stands there.
    Ground = 2,
}

/// What the roots do: `mode` a `PosefieldRoot`, `roots` their numbers (none for `Keep`; the
/// core checks the count of the others).
pub(crate) fn root_input(mode: u32, roots: &[f64]) -> Outcome<FlatRoot<'_>> {
    match mode {
        m if m == PosefieldRoot::Keep as u32 => match roots.len() {
            0 => Ok(FlatRoot::Keep),
            n => Err(Failure::length("roots", n, "0: root_mode is POSEFIELD_ROOT_KEEP")),
        },
        m if m == PosefieldRoot::Given as u32 => Ok(FlatRoot::Given(roots)),
        m if m == PosefieldRoot::Ground as u32 => Ok(FlatRoot::Ground(roots)),
        m => Err(Failure::invalid(format!(
            "root_mode {m} unknown; modes are: 0 (POSEFIELD_ROOT_KEEP), 1 (POSEFIELD_ROOT_GIVEN), 2 (POSEFIELD_ROOT_GROUND)"
        ))),
    }
}

/// One time step of every state of the handle, each state's inputs in turn (world space, rig
/// units), as the Python `Solver.step` and `SolverBatch.step` take them:
/// - `targets`: 3 numbers per effector per state (`targets_len` = 3 × effectors × states);
/// - `orientations`: 4 numbers per effector per state (`orientations_len` = 4 × effectors ×
///   states), each the effector's world rotation as a quaternion (x, y, z, w), met with
///   `orientation_weight` (1: as much as the position; it must be finite and non-negative, goals
///   or not); an effector's 4 zeros mean no goal for it; null and 0: no goals;
/// - `look_at`: a world point the heads face: 3 numbers (every state's), 3 per state, or null
///   and 0;
/// - `root_mode`, a `PosefieldRoot`: keep every root (`roots` null, `roots_len` 0), or give
///   them, or their ground (`roots`: 7 numbers x, y, z, qx, qy, qz, qw per state).
///
/// The states step on the handle's threads; a wrong length, a NaN or an unusable value is a
/// status and no state moves. `posefield_states_reports` gives what each step did. No
/// allocation once the handle has stepped (its buffers grown) where the step runs on the
/// calling thread (see `posefield_states_new`).
///
/// # Safety
/// Each array is null or points to as many doubles as its length says.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn posefield_states_step(
    states: *mut PosefieldStates,
    targets: *const f64,
    targets_len: usize,
    orientations: *const f64,
    orientations_len: usize,
    orientation_weight: f64,
    look_at: *const f64,
    look_at_len: usize,
    root_mode: u32,
    roots: *const f64,
    roots_len: usize,
) -> PosefieldStatus {
    call("posefield_states_step", || {
        // SAFETY: the contract above.
        let roots = root_input(root_mode, unsafe {
            args::input(roots, roots_len, "roots")
        }?)?;
        let flat = FlatBatch {
            // SAFETY: the contract above.
            targets: unsafe { args::input(targets, targets_len, "targets") }?,
            // SAFETY: the contract above.
            orientations: unsafe { args::input(orientations, orientations_len, "orientations") }?,
            orientation_weight,
            // SAFETY: the contract above.
            look_at: unsafe { args::input(look_at, look_at_len, "look_at") }?,
            root: roots,
        };
        with_states(states, |s| Ok(s.batch.step_flat(&flat)?))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_modes_take_their_lengths() {
        assert!(matches!(root_input(0, &[]), Ok(FlatRoot::Keep)));
        assert!(matches!(root_input(1, &[0.0; 7]), Ok(FlatRoot::Given(_))));
        assert!(matches!(root_input(2, &[0.0; 7]), Ok(FlatRoot::Ground(_))));
        assert_eq!(
            root_input(0, &[0.0; 7]).unwrap_err().status,
            PosefieldStatus::WrongLength
        );
        assert_eq!(
            root_input(9, &[]).unwrap_err().status,
            PosefieldStatus::InvalidArgument
        );
    }
}
