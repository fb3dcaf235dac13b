//! What a batch holds after a step, character after character, into the caller's buffers.

use glam::{DQuat, DVec3};
use posefield_core::pose::Transform;

use crate::args;
use crate::batch::{with_batch, PosefieldBatch};
use crate::guard::call;
use crate::results::space;
use crate::status::{Failure, PosefieldStatus};
use crate::values::{put_quats, put_transforms, sized, PosefieldStepReport};

/// Every character's local joint rotations (x, y, z, w), character after character, into `out`
/// (`len` = 4 × joints × characters).
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_rotations(
    batch: *const PosefieldBatch,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_batch_rotations", || {
        // SAFETY: the contract above.
        let out = unsafe { args::output(out, len, "out") }?;
        with_batch(batch, |s| {
            let all = s.batch.len() * s.batch.joints();
            let out = sized(out, 4 * all, "out", "x, y, z, w per joint per character")?;
            let mut rotations = vec![DQuat::IDENTITY; all];
            let mut translations = vec![DVec3::ZERO; all];
            s.batch.poses_into(&mut rotations, &mut translations)?;
            put_quats(rotations.into_iter(), out);
            Ok(())
        })
    })
}

/// Every character's joint transforms in `space` (a `PosefieldSpace`), 7 numbers each (x, y, z,
/// qx, qy, qz, qw), character after character, into `out` (`len` = 7 × joints × characters).
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_transforms(
    batch: *const PosefieldBatch,
    space: u32,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_batch_transforms", || {
        let space = self::space(space)?;
        // SAFETY: the contract above.
        let out = unsafe { args::output(out, len, "out") }?;
        with_batch(batch, |s| {
            let all = s.batch.len() * s.batch.joints();
            let out = sized(
                out,
                7 * all,
                "out",
                "x, y, z, qx, qy, qz, qw per joint per character",
            )?;
            let mut transforms = vec![Transform::IDENTITY; all];
            s.batch.transforms_into(space, &mut transforms)?;
            put_transforms(transforms.into_iter(), out);
            Ok(())
        })
    })
}

/// Every character's effector distances to their targets after the last step, cm, into `out`
/// (`len` = effectors × characters).
///
/// # Safety
/// `out` is null or points to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_residuals(
    batch: *const PosefieldBatch,
    out: *mut f64,
    len: usize,
) -> PosefieldStatus {
    call("posefield_batch_residuals", || {
        // SAFETY: the contract above.
        let out = unsafe { args::output(out, len, "out") }?;
        with_batch(batch, |s| {
            let residuals = s.batch.residuals_cm();
            sized(
                out,
                residuals.len(),
                "out",
                "one per effector per character",
            )?
            .copy_from_slice(&residuals);
            Ok(())
        })
    })
}

/// What each character's last step did into `out` (`len` = characters reports; zeros before any
/// step and after a reset).
///
/// # Safety
/// `out` is null or points to `len` writable `PosefieldStepReport`s.
#[no_mangle]
pub unsafe extern "C" fn posefield_batch_reports(
    batch: *const PosefieldBatch,
    out: *mut PosefieldStepReport,
    len: usize,
) -> PosefieldStatus {
    call("posefield_batch_reports", || {
        // SAFETY: the contract above.
        let out = unsafe { args::output(out, len, "out") }?;
        with_batch(batch, |s| {
            let solutions = s.batch.solutions();
            if out.len() != solutions.len() {
                return Err(Failure::length(
                    "out",
                    out.len(),
                    &format!("{} (one per character)", solutions.len()),
                ));
            }
            for (o, solution) in out.iter_mut().zip(solutions) {
                *o = (*solution).into();
            }
            Ok(())
        })
    })
}
