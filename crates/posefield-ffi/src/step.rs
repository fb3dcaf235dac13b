//! A solver's step: targets, optional orientations and look-at point, and what the root does, as
//! flat arrays with their lengths. Every length is checked here and every value by the core's
//! step before anything moves: a call that fails leaves the solver as it was.

use std::mem::MaybeUninit;

use posefield_core::solver::{FlatRoot, FlatStep};

use crate::args;
use crate::guard::call;
use crate::solver::{with_solver, PosefieldSolver, SolverState};
use crate::status::{Failure, Outcome, PosefieldStatus};
use crate::values::PosefieldStepReport;

/// What a step does with the character's root (the `root_mode` of a step).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PosefieldRoot {
    /// The root stays where it is (full body: it is solved; with `free_root`, its heading and
    /// place on the floor too).
    Keep = 0,
    /// `root` is the root's world transform (x, y, z, qx, qy, qz, qw).
    Given = 1,
    /// Full body: `root` is the root's point on the floor and its heading (x, y, z, qx, qy, qz,
    /// qw); its height and tilt are solved. Otherwise the body stands there.
    Ground = 2,
}

/// What the root does: `mode` a `PosefieldRoot`, `root` its 7 numbers (none for `Keep`; the
/// core's step checks the count of the others).
pub(crate) fn root_input(mode: u32, root: &[f64]) -> Outcome<FlatRoot<'_>> {
    match mode {
        m if m == PosefieldRoot::Keep as u32 => match root.len() {
            0 => Ok(FlatRoot::Keep),
            n => Err(Failure::length("root", n, "0: root_mode is POSEFIELD_ROOT_KEEP")),
        },
        m if m == PosefieldRoot::Given as u32 => Ok(FlatRoot::Given(root)),
        m if m == PosefieldRoot::Ground as u32 => Ok(FlatRoot::Ground(root)),
        m => Err(Failure::invalid(format!(
            "root_mode {m} unknown; modes are: 0 (POSEFIELD_ROOT_KEEP), 1 (POSEFIELD_ROOT_GIVEN), 2 (POSEFIELD_ROOT_GROUND)"
        ))),
    }
}

/// One step of `state`'s solver as `step` asks.
fn step(state: &mut SolverState, step: &FlatStep) -> Outcome<PosefieldStepReport> {
    Ok(state.solver.step_flat(step)?.into())
}

/// The report's out-parameter, checked before the step moves anything.
///
/// # Safety
/// `report` is null or points to a writable `PosefieldStepReport`.
unsafe fn report_out<'a>(
    report: *mut PosefieldStepReport,
) -> Outcome<Option<&'a mut MaybeUninit<PosefieldStepReport>>> {
    if report.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller's contract.
    unsafe { args::out(report, "report") }.map(Some)
}

/// One time step toward `targets` (3 numbers per effector, world, rig units: `targets_len` =
/// 3 × effectors), the root kept: the common case of `posefield_solver_step_aimed`. `*report`
/// (when not null) gets what the step did.
///
/// # Safety
/// `targets` is null or points to `targets_len` doubles; `report` is null or points to a
/// writable `PosefieldStepReport`.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_step(
    solver: *mut PosefieldSolver,
    targets: *const f64,
    targets_len: usize,
    report: *mut PosefieldStepReport,
) -> PosefieldStatus {
    call("posefield_solver_step", || {
        // SAFETY: the contract above.
        let report = unsafe { report_out(report) }?;
        // SAFETY: the contract above.
        let targets = unsafe { args::input(targets, targets_len, "targets") }?;
        let flat = FlatStep {
            targets,
            ..FlatStep::default()
        };
        let done = with_solver(solver, |s| step(s, &flat))?;
        if let Some(report) = report {
            report.write(done);
        }
        Ok(())
    })
}

/// One time step toward `targets` (3 numbers per effector, world, rig units), meeting the aims
/// too, as the Python `Solver.step` takes them:
/// - `orientations`: 4 numbers per effector (`orientations_len` = 4 × effectors), each the
///   effector's world rotation as a quaternion (x, y, z, w), met with `orientation_weight` (1: as
///   much as the position); an effector's 4 zeros mean no goal for it; null and 0: no goals;
/// - `look_at`: a world point the head faces (3 numbers), or null and 0;
/// - `root_mode`, a `PosefieldRoot`: keep the root (`root` null, `root_len` 0), or give it, or
///   its ground (`root`: 7 numbers x, y, z, qx, qy, qz, qw).
///
/// A wrong length, a NaN or an unusable value is a status and changes nothing. `*report` (when
/// not null) gets what the step did.
///
/// # Safety
/// Each array is null or points to as many doubles as its length says; `report` is null or
/// points to a writable `PosefieldStepReport`.
#[no_mangle]
#[allow(clippy::too_many_arguments)]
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
    call("posefield_solver_step_aimed", || {
        // SAFETY: the contract above.
        let report = unsafe { report_out(report) }?;
        // SAFETY: the contract above.
        let root = root_input(root_mode, unsafe { args::input(root, root_len, "root") }?)?;
        let flat = FlatStep {
            // SAFETY: the contract above.
            targets: unsafe { args::input(targets, targets_len, "targets") }?,
            // SAFETY: the contract above.
            orientations: unsafe { args::input(orientations, orientations_len, "orientations") }?,
            orientation_weight,
            // SAFETY: the contract above.
            look_at: unsafe { args::input(look_at, look_at_len, "look_at") }?,
            root,
        };
        let done = with_solver(solver, |s| step(s, &flat))?;
        if let Some(report) = report {
            report.write(done);
        }
        Ok(())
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
