//! What a solver holds after a step, into the caller's buffers: the pose of the character's
//! whole rig (local rotations, translations, transforms in a space), residuals, effectors, root.

use std::ffi::c_char;

use posefield_core::pose::Space;

use crate::args;
use crate::guard::call;
use crate::solver::{with_solver, PosefieldSolver, SolverState};
use crate::status::{Failure, Outcome, PosefieldStatus};
use crate::values::{put_points, put_quats, put_transforms, sized};

/// A space results are given in (the `space` of `posefield_solver_transforms`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PosefieldSpace {
    /// The world (the file's, or the engine's) space.
    World = 0,
    /// The character's space: origin at the root, x its left, y up, z forward.
    Model = 1,
    /// Each joint's parent's space.
    Local = 2,
}

pub(crate) fn space(value: u32) -> Outcome<Space> {
    [
        (PosefieldSpace::World, Space::World),
        (PosefieldSpace::Model, Space::Model),
        (PosefieldSpace::Local, Space::Local),
    ]
    .into_iter()
    .find(|(s, _)| *s as u32 == value)
    .map(|(_, space)| space)
    .ok_or_else(|| {
        Failure::invalid(format!(
            "space {value} unknown; spaces are: 0 (POSEFIELD_SPACE_WORLD), 1 (POSEFIELD_SPACE_MODEL), 2 (POSEFIELD_SPACE_LOCAL)"
        ))
    })
}

/// Runs `f` on the solver with the caller's buffer of `len` doubles at `out`.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
unsafe fn fill(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
    f: impl FnOnce(&mut SolverState, &mut [f64]) -> Outcome,
) -> Outcome {
    // SAFETY: the caller's contract.
    let out = unsafe { args::output(out, len, "out") }?;
    with_solver(solver, |s| f(s, out))
}

/// Writes a count the solver answers into `*count`.
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
unsafe fn count_of(
    solver: *const PosefieldSolver,
    count: *mut usize,
    f: impl FnOnce(&SolverState) -> usize,
) -> Outcome {
    // SAFETY: the caller's contract.
    let out = unsafe { args::out(count, "count") }?;
    out.write(with_solver(solver, |s| Ok(f(s)))?);
    Ok(())
}

/// The number of joints of the character's whole rig, into `*count`: every pose result holds
/// this many, in the character's joint order.
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_joint_count(
    solver: *const PosefieldSolver,
    count: *mut usize,
) -> PosefieldStatus {
    call("posefield_solver_joint_count", || {
        // SAFETY: the contract above.
        unsafe { count_of(solver, count, |s| s.solver.character().skeleton().len()) }
    })
}

/// The number of effectors, into `*count`: a step takes 3 numbers for each.
///
/// # Safety
/// `count` is null or points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_effector_count(
    solver: *const PosefieldSolver,
    count: *mut usize,
) -> PosefieldStatus {
    call("posefield_solver_effector_count", || {
        // SAFETY: the contract above.
        unsafe { count_of(solver, count, |s| s.solver.effectors().len()) }
    })
}

/// Effector `index`'s joint name (of the character's rig, in target order) into `buf`, as
/// `posefield_last_error_message` writes text.
///
/// # Safety
/// `buf` is null or points to `len` writable bytes; `needed` is null or points to a writable
/// `size_t`.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_effector_name(
    solver: *const PosefieldSolver,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> PosefieldStatus {
    call("posefield_solver_effector_name", || {
        let name = with_solver(solver, |s| {
            let joints = s.solver.effector_joints();
            let joint = joints.get(index).ok_or_else(|| {
                Failure::invalid(format!(
                    "effector {index} out of range: the solver has {}",
                    joints.len()
                ))
            })?;
            Ok(s.solver.character().skeleton().name(*joint).to_string())
        })?;
        // SAFETY: the contract above.
        unsafe { args::write_text(&name, buf, len, needed, "the effector's name") }
    })
}

/// The current pose's local rotations of every joint of the rig, as quaternions (x, y, z, w)
/// into `out` (`len` = 4 × joints): the bits the Python `Solver.pose.rotations` holds.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_rotations(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_solver_rotations", || {
        let put = |s: &mut SolverState, out: &mut [f64]| {
            let pose = s.solver.pose();
            let out = sized(out, 4 * pose.len(), "out", "x, y, z, w per joint")?;
            put_quats(pose.rotations.into_iter(), out);
            Ok(())
        };
        // SAFETY: the contract above.
        unsafe { fill(solver, out, len, put) }
    })
}

/// The current pose's local translations of every joint (x, y, z, rig units) into `out` (`len`
/// = 3 × joints): the root's is its place in the world, the others their offsets.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_translations(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_solver_translations", || {
        let put = |s: &mut SolverState, out: &mut [f64]| {
            let pose = s.solver.pose();
            let out = sized(out, 3 * pose.len(), "out", "x, y, z per joint")?;
            put_points(pose.translations.into_iter(), out);
            Ok(())
        };
        // SAFETY: the contract above.
        unsafe { fill(solver, out, len, put) }
    })
}

/// Every joint's transform in `space` (a `PosefieldSpace`) as 7 numbers (x, y, z, qx, qy, qz,
/// qw) into `out` (`len` = 7 × joints): in world space, where an engine puts its bones.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_transforms(
    solver: *const PosefieldSolver,
    space: u32,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_solver_transforms", || {
        let space = self::space(space)?;
        let put = |s: &mut SolverState, out: &mut [f64]| {
            let skeleton = s.solver.character().skeleton();
            let out = sized(
                out,
                7 * skeleton.len(),
                "out",
                "x, y, z, qx, qy, qz, qw per joint",
            )?;
            let transforms = s.solver.pose().transforms(skeleton, space);
            put_transforms(transforms.into_iter(), out);
            Ok(())
        };
        // SAFETY: the contract above.
        unsafe { fill(solver, out, len, put) }
    })
}

/// Every effector's distance to its target after the last step, cm, into `out` (`len` =
/// effectors; 0 before any step).
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_residuals(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_solver_residuals", || {
        let put = |s: &mut SolverState, out: &mut [f64]| {
            let residuals = s.solver.residuals_cm();
            sized(out, residuals.len(), "out", "one per effector")?.copy_from_slice(residuals);
            Ok(())
        };
        // SAFETY: the contract above.
        unsafe { fill(solver, out, len, put) }
    })
}

/// Every effector's world position now (x, y, z, rig units) into `out` (`len` = 3 ×
/// effectors): where targets that hold the pose would be.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_effector_positions(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_solver_effector_positions", || {
        let put = |s: &mut SolverState, out: &mut [f64]| {
            let e = s.solver.effectors().len();
            let out = sized(out, 3 * e, "out", "x, y, z per effector")?;
            put_points(s.solver.effector_positions().into_iter(), out);
            Ok(())
        };
        // SAFETY: the contract above.
        unsafe { fill(solver, out, len, put) }
    })
}

/// The root's world transform now (x, y, z, qx, qy, qz, qw) into `out` (`len` = 7).
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_solver_root(
    solver: *const PosefieldSolver,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_solver_root", || {
        let put = |s: &mut SolverState, out: &mut [f64]| {
            let out = sized(out, 7, "out", "x, y, z, qx, qy, qz, qw")?;
            put_transforms(std::iter::once(s.solver.root()), out);
            Ok(())
        };
        // SAFETY: the contract above.
        unsafe { fill(solver, out, len, put) }
    })
}
