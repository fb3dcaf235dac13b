//! Through the ABI a solver and a batch step exactly as the core's do (bit for bit), made the way
//! the Python `Solver` makes them; and several threads stepping at once change nothing.

// A test calls the ABI as a C program would: several calls under one stated contract.
#![allow(clippy::multiple_unsafe_ops_per_block)]

mod common;

use std::ptr::{null, null_mut};
use std::sync::{Arc, Barrier};

use common::*;
use glam::DVec3;
use posefield_core::character::Character;
use posefield_core::settings::Settings;
use posefield_core::solver::{Solver, SolverBatch, SolverSettings};
use posefield_core::{archive, io};
use posefield_ffi::*;

const FULL_BODY: &str =
    r#"{"effectors": ["right_hand", "left_hand", "head"], "full_body": true, "free_root": true}"#;

/// The core solver the Python package makes of the same database, character file and settings.
fn core_solver(bytes: &[u8], character: &str, settings: &str) -> Solver {
    let db = Arc::new(archive::from_bytes(bytes, "db").unwrap());
    let motion = io::read_motion(character, &Default::default()).unwrap();
    let character = Character::new(motion.skeleton().clone())
        .unwrap()
        .with_base_pose(&motion.pose(0))
        .unwrap();
    let given: serde_json::Value = serde_json::from_str(settings).unwrap();
    let settings = SolverSettings::merged(given.as_object().unwrap()).unwrap();
    Solver::with_character(db, Arc::new(character), settings).unwrap()
}

fn core_rotations(solver: &Solver) -> Vec<f64> {
    solver
        .pose()
        .rotations
        .iter()
        .flat_map(|q| q.to_array())
        .collect()
}

fn points(flat: &[f64]) -> Vec<DVec3> {
    flat.chunks_exact(3).map(DVec3::from_slice).collect()
}

fn same_steps(bytes: &[u8], effectors: usize, settings: &str) {
    let Some(take) = shared_motion("cmu-cc/005_01.bvh") else {
        return;
    };
    let take = take.to_str().unwrap();
    let mut core = core_solver(bytes, take, settings);
    let db = database(bytes);
    let character = character(take);
    let abi = solver(db, character, Some(settings));
    assert_eq!(count(posefield_solver_effector_count, abi), effectors);
    let start = effector_positions(abi);
    for (f, targets) in figure_eight(&start, 40, 1.0).iter().enumerate() {
        let report = step(abi, targets);
        let solution = core
            .step_many(&points(targets), posefield_core::solver::RootInput::Keep)
            .unwrap();
        assert_eq!(report, solution.into(), "frame {f}");
        let bits = |v: Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(rotations(abi)),
            bits(core_rotations(&core)),
            "frame {f}"
        );
        assert_eq!(
            read(posefield_solver_residuals, abi, effectors),
            core.residuals_cm()
        );
    }
    assert_eq!(posefield_solver_free(abi), OK);
    assert_eq!(posefield_character_free(character), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn one_effector_steps_as_the_core_does() {
    if let Some(bytes) = shared_database(&["right_hand"], 20) {
        same_steps(&bytes, 1, "{}");
    }
}

#[test]
fn three_effectors_in_full_body_with_the_free_root_step_as_the_core_does() {
    if let Some(bytes) = shared_database(&["right_hand", "left_hand", "head"], 20) {
        same_steps(&bytes, 3, FULL_BODY);
    }
}

/// Each of `threads` solvers (one database) steps along a figure-eight of its own phase; returns
/// every solver's rotations at every frame.
fn run(
    db: *mut PosefieldDatabase,
    solvers: usize,
    frames: usize,
    at_once: bool,
) -> Vec<Vec<Vec<f64>>> {
    let db = db as usize; // a handle is a value any thread may pass back
    let barrier = Arc::new(Barrier::new(solvers));
    let one = |k: usize, barrier: Arc<Barrier>| {
        let solver = solver(db as *mut PosefieldDatabase, null(), None);
        let start: Vec<f64> = effector_positions(solver)
            .iter()
            .map(|v| v + k as f64)
            .collect();
        if at_once {
            barrier.wait();
        }
        let path = figure_eight(&start, frames, 1.0);
        let out: Vec<_> = path
            .iter()
            .map(|t| {
                step(solver, t);
                rotations(solver)
            })
            .collect();
        assert_eq!(posefield_solver_free(solver), OK);
        out
    };
    if !at_once {
        return (0..solvers).map(|k| one(k, barrier.clone())).collect();
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..solvers)
            .map(|k| {
                let barrier = barrier.clone();
                scope.spawn(move || one(k, barrier))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

#[test]
fn solvers_on_one_database_step_on_many_threads_at_once_as_alone() {
    let Some(bytes) = shared_database(&["right_hand"], 20) else {
        return;
    };
    let db = database(&bytes);
    let alone = run(db, 4, 60, false);
    let together = run(db, 4, 60, true);
    assert_eq!(alone, together);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_solver_used_from_two_threads_at_once_is_busy_not_a_race() {
    let Some(bytes) = shared_database(&["right_hand"], 20) else {
        return;
    };
    let db = database(&bytes);
    let solver = solver(db, null(), None) as usize;
    let start = effector_positions(solver as *const _);
    let done = std::sync::atomic::AtomicBool::new(false);
    let busy = std::thread::scope(|scope| {
        let stepper = scope.spawn(|| {
            let path = figure_eight(&start, 60, 1.0);
            for t in path.iter().cycle() {
                if done.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
                // SAFETY: `t` holds 3 doubles.
                let _ =
                    unsafe { posefield_solver_step(solver as *mut _, t.as_ptr(), 3, null_mut()) };
            }
        });
        let mut n = 0;
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let busy = loop {
            // SAFETY: `n` a local.
            let status = unsafe { posefield_solver_joint_count(solver as *const _, &mut n) };
            if status == PosefieldStatus::Busy || std::time::Instant::now() > deadline {
                break (status, last_error());
            }
        };
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        stepper.join().unwrap();
        busy
    });
    assert_eq!(busy.0, PosefieldStatus::Busy, "{}", busy.1);
    assert!(busy.1.contains("in use on another thread"), "{}", busy.1);
    assert_eq!(posefield_solver_free(solver as *mut _), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_batch_steps_as_the_core_batch_does() {
    let Some(bytes) = shared_database(&["right_hand"], 20) else {
        return;
    };
    let (n, frames) = (16, 20);
    let core_db = Arc::new(archive::from_bytes(&bytes, "db").unwrap());
    let character = Arc::new(core_db.character().clone());
    let mut core =
        SolverBatch::new(core_db, character, SolverSettings::default(), n, Some(2)).unwrap();
    let db = database(&bytes);
    let mut batch = null_mut();
    // SAFETY: `batch` a local.
    let status = unsafe { posefield_batch_new(db, null(), null(), null(), n, 2, &mut batch) };
    assert_eq!(status, OK, "{}", last_error());
    let (mut characters, mut joints) = (0, 0);
    // SAFETY: locals.
    let status = unsafe { posefield_batch_sizes(batch, &mut characters, &mut joints, null_mut()) };
    assert_eq!(status, OK);
    assert_eq!(characters, n);
    let probe = solver(db, null(), None);
    let hand = effector_positions(probe);
    for f in 0..frames {
        let targets: Vec<f64> = (0..n)
            .flat_map(|k| figure_eight(&hand, frames, 1.0 + k as f64 * 0.1)[f].clone())
            .collect();
        core.step(&points(&targets), None).unwrap();
        // SAFETY: `targets` holds as many doubles as its length says.
        let status =
            unsafe { posefield_batch_step(batch, targets.as_ptr(), targets.len(), null(), 0) };
        assert_eq!(status, OK, "{}", last_error());
    }
    let mut abi = vec![0.0; 4 * joints * n];
    // SAFETY: `abi` holds as many doubles as its length says.
    let status = unsafe { posefield_batch_rotations(batch, abi.as_mut_ptr(), abi.len()) };
    assert_eq!(status, OK);
    let expected: Vec<f64> = (0..n)
        .flat_map(|k| core.pose(k).unwrap().rotations)
        .flat_map(|q| q.to_array())
        .collect();
    assert_eq!(abi, expected);
    let mut reports = vec![PosefieldStepReport::default(); n];
    // SAFETY: `reports` holds `n`.
    let status = unsafe { posefield_batch_reports(batch, reports.as_mut_ptr(), n) };
    assert_eq!(status, OK);
    assert_eq!(reports[3], core.solutions()[3].into());
    assert_eq!(posefield_batch_free(batch), OK);
    assert_eq!(posefield_solver_free(probe), OK);
    assert_eq!(posefield_database_free(db), OK);
}
