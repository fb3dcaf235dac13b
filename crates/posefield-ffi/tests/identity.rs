//! Through the ABI, character states step exactly as the core's solver and batch do (bit for
//! bit), made the way the Python `Solver` makes them; and several threads stepping states of
//! one rig at once change nothing.

// A test calls the ABI as a C program would: several calls under one stated contract.
#![allow(clippy::multiple_unsafe_ops_per_block)]

mod common;

use std::ptr::{null, null_mut};
use std::sync::{Arc, Barrier};

use common::*;
use glam::DVec3;
use posefield_core::character::Character;
use posefield_core::settings::Settings;
use posefield_core::solver::{RootInput, Solver, SolverBatch, SolverSettings};
use posefield_core::{archive, io};
use posefield_ffi::*;

/// Three effectors in full body with the free root: the rig's settings and the character's.
const FULL_BODY: (&str, &str) = (
    r#"{"effectors": ["right_hand", "left_hand", "head"], "full_body": true}"#,
    r#"{"free_root": true}"#,
);

/// The core solver the Python package makes of the same database, character file and settings
/// (the rig's and the character's, given to Python as one set of keywords).
fn core_solver(bytes: &[u8], character: &str, (rig, own): (&str, &str)) -> Solver {
    let db = Arc::new(archive::from_bytes(bytes, "db").unwrap());
    let motion = io::read_motion(character, &Default::default()).unwrap();
    let character = Character::new(motion.skeleton().clone())
        .unwrap()
        .with_base_pose(&motion.pose(0))
        .unwrap();
    let mut given: serde_json::Value = serde_json::from_str(rig).unwrap();
    let own: serde_json::Value = serde_json::from_str(own).unwrap();
    given
        .as_object_mut()
        .unwrap()
        .extend(own.as_object().unwrap().clone());
    let settings = SolverSettings::merged(given.as_object().unwrap()).unwrap();
    Solver::with_character(db, Arc::new(character), settings).unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn core_rotations(solver: &Solver) -> Vec<f64> {
    let rotations = solver.pose().rotations;
    rotations.iter().flat_map(|q| q.to_array()).collect()
}

fn points(flat: &[f64]) -> Vec<DVec3> {
    flat.chunks_exact(3).map(DVec3::from_slice).collect()
}

fn same_steps(bytes: &[u8], effectors: usize, settings: (&str, &str)) {
    let Some(take) = shared_motion("cmu-cc/005_01.bvh") else {
        return;
    };
    let take = take.to_str().unwrap();
    let mut core = core_solver(bytes, take, settings);
    let db = database(bytes);
    let character = character(take);
    let rig = rig(db, character, Some(settings.0));
    let one = states(rig, Some(settings.1), 1, 0);
    assert_eq!(sizes(one).2, effectors);
    let start = effector_positions(one, 0);
    for (f, targets) in figure_eight(&start, 40, 1.0).iter().enumerate() {
        let report = step(one, targets);
        let solution = core.step_many(&points(targets), RootInput::Keep).unwrap();
        assert_eq!(report, solution.into(), "frame {f}");
        assert_eq!(
            bits(&rotations(one, 0)),
            bits(&core_rotations(&core)),
            "frame {f}"
        );
        let residuals = read(posefield_states_residuals, one, 0, effectors);
        assert_eq!(residuals, core.residuals_cm());
    }
    assert_eq!(posefield_states_free(one), OK);
    assert_eq!(posefield_rig_free(rig), OK);
    assert_eq!(posefield_character_free(character), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn one_effector_steps_as_the_core_does() {
    if let Some(bytes) = shared_database(&["right_hand"], 20) {
        same_steps(&bytes, 1, ("{}", "{}"));
    }
}

#[test]
fn three_effectors_in_full_body_with_the_free_root_step_as_the_core_does() {
    if let Some(bytes) = shared_database(&["right_hand", "left_hand", "head"], 20) {
        same_steps(&bytes, 3, FULL_BODY);
    }
}

/// Each of `count` states handles (one rig, shared) steps along a figure-eight of its own
/// phase; returns every handle's rotations at every frame.
fn run(rig: *mut PosefieldRig, count: usize, frames: usize, at_once: bool) -> Vec<Vec<Vec<f64>>> {
    let rig = rig as usize; // a handle is a value any thread may pass back
    let barrier = Arc::new(Barrier::new(count));
    let one = |k: usize, barrier: Arc<Barrier>| {
        let one = states(rig as *const PosefieldRig, None, 1, 0);
        let start: Vec<f64> = effector_positions(one, 0)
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
                step(one, t);
                rotations(one, 0)
            })
            .collect();
        assert_eq!(posefield_states_free(one), OK);
        out
    };
    if !at_once {
        return (0..count).map(|k| one(k, barrier.clone())).collect();
    }
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..count)
            .map(|k| {
                let barrier = barrier.clone();
                scope.spawn(move || one(k, barrier))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

#[test]
fn states_on_one_rig_step_on_many_threads_at_once_as_alone() {
    let Some(bytes) = shared_database(&["right_hand"], 20) else {
        return;
    };
    let db = database(&bytes);
    let rig = rig(db, null(), None);
    let alone = run(rig, 4, 60, false);
    let together = run(rig, 4, 60, true);
    assert_eq!(alone, together);
    assert_eq!(posefield_rig_free(rig), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn states_used_from_two_threads_at_once_are_busy_not_a_race() {
    let Some(bytes) = shared_database(&["right_hand"], 20) else {
        return;
    };
    let db = database(&bytes);
    let one = one(db) as usize;
    let start = effector_positions(one as *const _, 0);
    let done = std::sync::atomic::AtomicBool::new(false);
    let busy = std::thread::scope(|scope| {
        let stepper = scope.spawn(|| {
            let path = figure_eight(&start, 60, 1.0);
            for t in path.iter().cycle() {
                if done.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
                let _ = step_aimed(one as *mut _, t, (&[], 1.0), &[], KEEP, &[]);
            }
        });
        let mut n = 0;
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let busy = loop {
            // SAFETY: `n` a local.
            let status =
                unsafe { posefield_states_sizes(one as *const _, &mut n, null_mut(), null_mut()) };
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
    assert_eq!(posefield_states_free(one as *mut _), OK);
    assert_eq!(posefield_database_free(db), OK);
}

/// `n` states on 2 threads of their own, stepped `frames` times each toward a figure-eight of
/// its own size, against the core's batch; then every result of all states against each
/// state's alone.
fn same_as_the_core_batch(bytes: &[u8], n: usize, frames: usize) {
    let core_db = Arc::new(archive::from_bytes(bytes, "db").unwrap());
    let character = Arc::new(core_db.character().clone());
    let mut core =
        SolverBatch::new(core_db, character, SolverSettings::default(), n, Some(2)).unwrap();
    let db = database(bytes);
    let rig = rig(db, null(), None);
    let many = states(rig, None, n, 2);
    let (count, joints, _) = sizes(many);
    assert_eq!(count, n);
    let hand = effector_positions(many, 0);
    for f in 0..frames {
        let targets: Vec<f64> = (0..n)
            .flat_map(|k| figure_eight(&hand, frames, 1.0 + k as f64 * 0.1)[f].clone())
            .collect();
        core.step(&points(&targets), None).unwrap();
        step_all(many, &targets);
    }
    let all = rotations(many, ALL);
    assert_eq!(all.len(), 4 * joints * n);
    let expected: Vec<f64> = (0..n)
        .flat_map(|k| core.pose(k).unwrap().rotations)
        .flat_map(|q| q.to_array())
        .collect();
    assert_eq!(bits(&all), bits(&expected));
    let each: Vec<f64> = (0..n).flat_map(|k| rotations(many, k)).collect();
    assert_eq!(bits(&all), bits(&each));
    let mut reports = vec![PosefieldStepReport::default(); n];
    // SAFETY: `reports` holds `n`.
    let status = unsafe { posefield_states_reports(many, ALL, reports.as_mut_ptr(), n) };
    assert_eq!(status, OK);
    assert_eq!(reports[3], core.solutions()[3].into());
    assert_eq!(report(many, 3), reports[3]);
    assert_eq!(posefield_states_free(many), OK);
    assert_eq!(posefield_rig_free(rig), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn states_step_as_the_core_batch_does_on_the_calling_thread_and_on_a_pool() {
    let Some(bytes) = shared_database(&["right_hand"], 20) else {
        return;
    };
    same_as_the_core_batch(&bytes, 16, 20);
    same_as_the_core_batch(&bytes, 40, 12);
}
