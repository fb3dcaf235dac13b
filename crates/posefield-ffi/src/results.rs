//! What the states hold after a step, into the caller's buffers: of one state (its index) or of
//! every state in turn (`POSEFIELD_ALL_STATES`), the pose of the character's whole rig (local
//! rotations, translations, transforms in a space), residuals, effectors, roots and step
//! reports. Each is written a state at a time through the handle's buffers: no allocation.

use posefield_core::pose::Space;
use posefield_core::solver::SolverBatch;

use crate::args;
use crate::guard::call;
use crate::states::{chosen, with_states, Buffers, PosefieldStates};
use crate::status::{Failure, Outcome, PosefieldStatus};
use crate::values::{put_points, put_quats, put_transforms, PosefieldStepReport};

/// A space results are given in (the `space` of `posefield_states_transforms`).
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

/// How many values one state's result holds: so many per joint, per effector, or in all.
#[derive(Clone, Copy)]
enum Per {
    Joint(usize),
    Effector(usize),
    State(usize),
}

/// One state's share of a result: the handle's states, the state's index, the handle's buffers
/// and the share of the caller's buffer to fill.
type Put<'a, T> = dyn FnMut(&SolverBatch, usize, &mut Buffers, &mut [T]) -> Outcome + 'a;

/// Writes the result `put` makes of each state `index` chooses into the caller's `len` values
/// at `out`, `per` (`layout` says what, for a message) for each state in turn.
///
/// # Safety
/// `out` is null or points to `len` writable values of `T`.
unsafe fn each<T: Copy>(
    (states, index): (*const PosefieldStates, usize),
    (out, len): (*mut T, usize),
    (per, layout): (Per, &str),
    put: &mut Put<'_, T>,
) -> Outcome {
    // SAFETY: the caller's contract.
    let out = unsafe { args::output(out, len, "out") }?;
    with_states(states, |s| {
        let chosen = chosen(&s.batch, index)?;
        let one = match per {
            Per::Joint(n) => n * s.batch.joints(),
            Per::Effector(n) => n * s.batch.effectors(),
            Per::State(n) => n,
        };
        if out.len() != one * chosen.len() {
            let states = chosen.len();
            let expected = format!("{} ({layout}, of {states} state(s))", one * states);
            return Err(Failure::length("out", out.len(), &expected));
        }
        for (k, share) in chosen.zip(out.chunks_exact_mut(one.max(1))) {
            put(&s.batch, k, &mut s.buffers, share)?;
        }
        Ok(())
    })
}

/// State `k`'s pose of the whole rig into the buffers.
fn pose(batch: &SolverBatch, k: usize, buffers: &mut Buffers) -> Outcome {
    let (rotations, translations) = (&mut buffers.rotations, &mut buffers.translations);
    Ok(batch
        .state(k)?
        .pose_into(batch.rig(), rotations, translations)?)
}

/// The local rotations of every joint of the character's rig as quaternions (x, y, z, w), of
/// state `index` or of every state in turn (`POSEFIELD_ALL_STATES`), into `out` (`len` = 4 ×
/// joints × the states read): the bits the Python `Solver.pose.rotations` holds.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_rotations(
    states: *const PosefieldStates,
    index: usize,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_states_rotations", || {
        let mut put = |b: &SolverBatch, k: usize, buffers: &mut Buffers, out: &mut [f64]| {
            pose(b, k, buffers)?;
            put_quats(buffers.rotations.iter().copied(), out);
            Ok(())
        };
        let per = (Per::Joint(4), "x, y, z, w per joint");
        // SAFETY: the contract above.
        unsafe { each((states, index), (out, len), per, &mut put) }
    })
}

/// The local translations of every joint (x, y, z, rig units), of state `index` or of every
/// state (`POSEFIELD_ALL_STATES`), into `out` (`len` = 3 × joints × the states read): the root's
/// is its place in the world, the others their offsets.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_translations(
    states: *const PosefieldStates,
    index: usize,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_states_translations", || {
        let mut put = |b: &SolverBatch, k: usize, buffers: &mut Buffers, out: &mut [f64]| {
            pose(b, k, buffers)?;
            put_points(buffers.translations.iter().copied(), out);
            Ok(())
        };
        let per = (Per::Joint(3), "x, y, z per joint");
        // SAFETY: the contract above.
        unsafe { each((states, index), (out, len), per, &mut put) }
    })
}

/// Every joint's transform in `space` (a `PosefieldSpace`) as 7 numbers (x, y, z, qx, qy, qz,
/// qw), of state `index` or of every state (`POSEFIELD_ALL_STATES`), into `out` (`len` = 7 ×
/// joints × the states read): in world space, where an engine puts its bones.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_transforms(
    states: *const PosefieldStates,
    index: usize,
    space: u32,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_states_transforms", || {
        let space = self::space(space)?;
        let mut put = |b: &SolverBatch, k: usize, buffers: &mut Buffers, out: &mut [f64]| {
            let pose = (&mut buffers.rotations[..], &mut buffers.translations[..]);
            let transforms = &mut buffers.transforms;
            b.state(k)?
                .transforms_into(b.rig(), space, pose, transforms)?;
            put_transforms(transforms.iter().copied(), out);
            Ok(())
        };
        let per = (Per::Joint(7), "x, y, z, qx, qy, qz, qw per joint");
        // SAFETY: the contract above.
        unsafe { each((states, index), (out, len), per, &mut put) }
    })
}

/// Every effector's distance to its target after the last step, cm, of state `index` or of
/// every state (`POSEFIELD_ALL_STATES`), into `out` (`len` = effectors × the states read; 0
/// before any step).
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_residuals(
    states: *const PosefieldStates,
    index: usize,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_states_residuals", || {
        let mut put = |b: &SolverBatch, k: usize, _: &mut Buffers, out: &mut [f64]| {
            out.copy_from_slice(b.state(k)?.residuals_cm());
            Ok(())
        };
        let per = (Per::Effector(1), "one per effector");
        // SAFETY: the contract above.
        unsafe { each((states, index), (out, len), per, &mut put) }
    })
}

/// Every effector's world position now (x, y, z, rig units), of state `index` or of every state
/// (`POSEFIELD_ALL_STATES`), into `out` (`len` = 3 × effectors × the states read): where targets
/// that hold the pose would be.
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_effector_positions(
    states: *const PosefieldStates,
    index: usize,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_states_effector_positions", || {
        let mut put = |b: &SolverBatch, k: usize, buffers: &mut Buffers, out: &mut [f64]| {
            let effectors = &mut buffers.effectors;
            b.state(k)?.effector_transforms_into(b.rig(), effectors)?;
            put_points(effectors.iter().map(|t| t.translation), out);
            Ok(())
        };
        let per = (Per::Effector(3), "x, y, z per effector");
        // SAFETY: the contract above.
        unsafe { each((states, index), (out, len), per, &mut put) }
    })
}

/// The root's world transform now (x, y, z, qx, qy, qz, qw), of state `index` or of every state
/// (`POSEFIELD_ALL_STATES`), into `out` (`len` = 7 × the states read).
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_roots(
    states: *const PosefieldStates,
    index: usize,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_states_roots", || {
        let mut put = |b: &SolverBatch, k: usize, _: &mut Buffers, out: &mut [f64]| {
            put_transforms(std::iter::once(b.state(k)?.world_from_root()), out);
            Ok(())
        };
        let per = (Per::State(7), "x, y, z, qx, qy, qz, qw per state");
        // SAFETY: the contract above.
        unsafe { each((states, index), (out, len), per, &mut put) }
    })
}

/// What the last step did, of state `index` or of every state (`POSEFIELD_ALL_STATES`), into
/// `out` (`len` = the states read; zeros before any step and after a reset).
///
/// # Safety
/// `out` is null or points to `len` writable `PosefieldStepReport`s.
#[no_mangle]
pub unsafe extern "C" fn posefield_states_reports(
    states: *const PosefieldStates,
    index: usize,
    out: *mut PosefieldStepReport,
    len: usize,
) -> PosefieldStatus {
    call("posefield_states_reports", || {
        let mut put =
            |b: &SolverBatch, k: usize, _: &mut Buffers, out: &mut [PosefieldStepReport]| {
                out[0] = b.solutions()[k].into();
                Ok(())
            };
        let per = (Per::State(1), "one per state");
        // SAFETY: the contract above.
        unsafe { each((states, index), (out, len), per, &mut put) }
    })
}
