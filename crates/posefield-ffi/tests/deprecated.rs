//! The deprecated solver and batch functions (ABI version 1's first shape) still work, as shims
//! over the rig and states family: the same bits as the family's calls, the same statuses for
//! bad input.

// A test calls the ABI as a C program would: several calls under one stated contract.
#![allow(clippy::multiple_unsafe_ops_per_block, deprecated)]

mod common;

use std::ptr::{null, null_mut};

use common::*;
use posefield_ffi::*;

fn solver(db: *const PosefieldDatabase, settings: Option<&str>) -> *mut PosefieldSolver {
    let settings = settings.map(c);
    let mut out = null_mut();
    // SAFETY: NUL-terminated strings (or null), `out` a local.
    ok(unsafe { posefield_solver_new(db, null(), c"apf".as_ptr(), optional(&settings), &mut out) });
    out
}

/// `f`'s numbers (`len` of them) from the solver, through a deprecated result function.
fn old(
    f: unsafe extern "C" fn(*const PosefieldSolver, *mut f64, usize) -> PosefieldStatus,
    solver: *const PosefieldSolver,
    len: usize,
) -> Vec<f64> {
    let mut out = vec![0.0; len];
    // SAFETY: `out` holds `len` doubles.
    ok(unsafe { f(solver, out.as_mut_ptr(), len) });
    out
}

#[test]
fn a_solver_steps_as_one_state_on_a_rig() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let (solver, one) = (solver(db, Some("{\"max_iterations\": 7}")), one(db));
    let json = c"{\"max_iterations\": 7}";
    // SAFETY: NUL-terminated text.
    ok(unsafe { posefield_states_set_settings(one, 0, json.as_ptr()) });
    let (mut joints, mut effectors) = (0, 0);
    // SAFETY: locals.
    unsafe {
        ok(posefield_solver_joint_count(solver, &mut joints));
        ok(posefield_solver_effector_count(solver, &mut effectors));
    }
    assert_eq!((1, joints, effectors), sizes(one));
    let hand = old(posefield_solver_effector_positions, solver, 3);
    assert_eq!(hand, effector_positions(one, 0));
    for targets in figure_eight(&hand, 12, 1.0) {
        let mut report = PosefieldStepReport::default();
        // SAFETY: `targets` holds 3 doubles; `report` a local.
        ok(unsafe { posefield_solver_step(solver, targets.as_ptr(), 3, &mut report) });
        assert_eq!(report, step(one, &targets));
        let results: [(Reader, _, usize); 3] = [
            (
                posefield_states_rotations,
                posefield_solver_rotations as _,
                4 * joints,
            ),
            (
                posefield_states_translations,
                posefield_solver_translations as _,
                3 * joints,
            ),
            (
                posefield_states_residuals,
                posefield_solver_residuals as _,
                effectors,
            ),
        ];
        for (new, deprecated, len) in results {
            assert_eq!(read(new, one, 0, len), old(deprecated, solver, len));
        }
        assert_eq!(root(one, 0), old(posefield_solver_root, solver, 7));
    }
    let mut text = [0u8; 4096];
    // SAFETY: `text` holds 4096 bytes.
    ok(unsafe {
        posefield_solver_settings_json(solver, text.as_mut_ptr().cast(), 4096, null_mut())
    });
    assert!(String::from_utf8_lossy(&text).contains("\"max_iterations\":7"));
    // SAFETY: no root.
    ok(unsafe { posefield_solver_reset(solver, null(), 0) });
    let neutral = rotations(solver, 0);
    let nan = [f64::NAN, 0.0, 0.0];
    // SAFETY: `nan` holds 3 doubles.
    let status = unsafe { posefield_solver_step(solver, nan.as_ptr(), 3, null_mut()) };
    fails(
        status,
        PosefieldStatus::InvalidArgument,
        "target must be finite",
    );
    // Address 1: misaligned on purpose (what `dangling_mut` gives would be aligned).
    #[allow(clippy::manual_dangling_ptr)]
    let misaligned = 1usize as *mut PosefieldStepReport;
    // SAFETY: `hand` holds 3 doubles; the report is refused before any use.
    let status = unsafe { posefield_solver_step(solver, hand.as_ptr(), 3, misaligned) };
    fails(
        status,
        PosefieldStatus::InvalidArgument,
        "report is misaligned",
    );
    assert_eq!(
        rotations(solver, 0),
        neutral,
        "a refused step changes nothing"
    );
    assert_eq!(posefield_solver_free(solver), OK);
    assert_eq!(posefield_states_free(one), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_batch_steps_as_states_on_a_rig() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let mut batch = null_mut();
    // SAFETY: `batch` a local.
    ok(unsafe { posefield_batch_new(db, null(), null(), null(), 3, 1, &mut batch) });
    let rig = rig(db, null(), None);
    let many = states(rig, None, 3, 1);
    let (mut n, mut joints) = (0, 0);
    // SAFETY: locals.
    ok(unsafe { posefield_batch_sizes(batch, &mut n, &mut joints, null_mut()) });
    assert_eq!((n, joints), (sizes(many).0, sizes(many).1));
    let hand = effector_positions(many, 0);
    let up = [0.0, 0.0, 0.0, 1.0].repeat(3);
    for (f, one) in figure_eight(&hand, 8, 1.0).iter().enumerate() {
        let targets = one.repeat(3);
        step_both(batch, many, &targets, (f % 2 == 1).then_some(&up[..]));
        let results: [(Reader, _, usize); 2] = [
            (
                posefield_states_rotations,
                posefield_batch_rotations as _,
                12 * joints,
            ),
            (
                posefield_states_residuals,
                posefield_batch_residuals as _,
                3,
            ),
        ];
        for (new, deprecated, len) in results {
            assert_eq!(
                read(new, many, ALL, len),
                old(deprecated, batch, len),
                "frame {f}"
            );
        }
    }
    let mut reports = [PosefieldStepReport::default(); 3];
    // SAFETY: `reports` holds 3.
    ok(unsafe { posefield_batch_reports(batch, reports.as_mut_ptr(), 3) });
    assert_eq!(reports[2], report(many, 2));
    let mut transforms = vec![0.0; 21 * joints];
    // SAFETY: `transforms` holds as many doubles as its length says.
    ok(unsafe { posefield_batch_transforms(batch, 1, transforms.as_mut_ptr(), 21 * joints) });
    assert_eq!(transforms, read_transforms(many, 21 * joints));
    // SAFETY: NUL-terminated text.
    unsafe {
        let json = c"{\"full_body\": true}";
        let status = posefield_batch_set_settings(batch, 1, json.as_ptr());
        fails(
            status,
            PosefieldStatus::InvalidArgument,
            "cannot change per character",
        );
    }
    ok(posefield_batch_reset(batch, 1));
    assert_eq!(report(batch, 1), PosefieldStepReport::default());
    assert_eq!(posefield_batch_free(batch), OK);
    assert_eq!(posefield_states_free(many), OK);
    assert_eq!(posefield_rig_free(rig), OK);
    assert_eq!(posefield_database_free(db), OK);
}

/// One frame on the deprecated batch and on the states, aimed at `orientations` when given.
fn step_both(
    batch: *mut PosefieldBatch,
    many: *mut PosefieldStates,
    targets: &[f64],
    orientations: Option<&[f64]>,
) {
    let up = orientations.unwrap_or(&[]);
    // SAFETY: each array holds as many doubles as its length says.
    ok(unsafe {
        match orientations {
            None => posefield_batch_step(batch, targets.as_ptr(), targets.len(), null(), 0),
            Some(_) => posefield_batch_step_aimed(
                batch,
                targets.as_ptr(),
                targets.len(),
                up.as_ptr(),
                up.len(),
                0.5,
                null(),
                0,
                null(),
                0,
            ),
        }
    });
    ok(step_aimed(many, targets, (up, 0.5), &[], KEEP, &[]));
}

/// Every state's transforms in model space.
fn read_transforms(states: *const PosefieldStates, len: usize) -> Vec<f64> {
    let mut out = vec![0.0; len];
    // SAFETY: `out` holds `len` doubles.
    ok(unsafe { posefield_states_transforms(states, ALL, 1, out.as_mut_ptr(), len) });
    out
}
