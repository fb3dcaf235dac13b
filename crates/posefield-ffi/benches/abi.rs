//! The C ABI's overhead, side by side in one run: a solver's step through the ABI against the
//! same step in Rust, and a batch of 1,000 characters through the ABI against the Rust batch
//! (the same database, targets and roots; each pair does the same work, bit for bit).
//!
//! Criterion measures each side on its own; then an interleaved pass alternates the two sides
//! round by round (which goes first alternating too) and prints the medians and their ratio:
//! on a shared machine whose load drifts, that ratio is the one to trust.
//!
//! cargo bench -p posefield-ffi --bench abi

// A bench calls the ABI as a C program would: several calls under one stated contract.
#![allow(clippy::multiple_unsafe_ops_per_block, missing_docs)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::ptr::{null, null_mut};
use std::sync::Arc;

use common::{database, effector_positions, figure_eight, shared_database, solver, OK};
use std::time::{Duration, Instant};

use criterion::Criterion;
use glam::DVec3;
use posefield_core::archive;
use posefield_core::pose::Transform;
use posefield_core::solver::{RootInput, Solver, SolverBatch, SolverSettings};
use posefield_ffi::*;

const FRAMES: usize = 120;
const CHARACTERS: usize = 1000;
const THREADS: usize = 2;

fn step(c: &mut Criterion, bytes: &[u8]) {
    let db = database(bytes);
    let abi = solver(db, null(), None);
    let mut rust = Solver::new(
        Arc::new(archive::from_bytes(bytes, "db").unwrap()),
        SolverSettings::default(),
    )
    .unwrap();
    let path = figure_eight(&effector_positions(abi), FRAMES, 1.0);
    let points: Vec<DVec3> = path.iter().map(|t| DVec3::from_slice(t)).collect();
    let mut group = c.benchmark_group("step_apf_one_effector");
    let mut f = 0;
    group.bench_function("rust", |b| {
        b.iter(|| {
            f = (f + 1) % FRAMES;
            rust.step_many(&points[f..f + 1], RootInput::Keep).unwrap()
        })
    });
    let mut f = 0;
    let mut report = PosefieldStepReport::default();
    group.bench_function("c_abi", |b| {
        b.iter(|| {
            f = (f + 1) % FRAMES;
            // SAFETY: the target holds 3 doubles; `report` a local.
            let status = unsafe { posefield_solver_step(abi, path[f].as_ptr(), 3, &mut report) };
            assert_eq!(status, OK);
            report
        })
    });
    group.finish();
    let (mut fa, mut fb) = (0, 0);
    interleaved(
        "step_apf_one_effector",
        400,
        24,
        || {
            fa = (fa + 1) % FRAMES;
            rust.step_many(&points[fa..fa + 1], RootInput::Keep)
                .unwrap();
        },
        || {
            fb = (fb + 1) % FRAMES;
            // SAFETY: the target holds 3 doubles.
            let status = unsafe { posefield_solver_step(abi, path[fb].as_ptr(), 3, null_mut()) };
            assert_eq!(status, OK);
        },
    );
    assert_eq!(posefield_solver_free(abi), OK);
    assert_eq!(posefield_database_free(db), OK);
}

/// Every character's target and root at every frame (frame-major), as the core's batch bench
/// makes them: character `k` on a figure-eight of its own phase, standing at its own place.
fn crowd_paths(hand: DVec3, start: Transform) -> (Vec<f64>, Vec<f64>) {
    let (mut targets, mut roots) = (Vec::new(), Vec::new());
    for f in 0..FRAMES {
        for k in 0..CHARACTERS {
            let t = std::f64::consts::TAU * f as f64 / FRAMES as f64 + k as f64 * 0.618;
            let place = DVec3::new((k % 32) as f64 * 100.0, 0.0, (k / 32) as f64 * 100.0);
            let root = Transform::new(start.rotation, start.translation + place);
            let local = hand + DVec3::new(12.5 * t.sin(), 12.5 * (2.0 * t).sin(), 15.0);
            targets.extend(root.point(local).to_array());
            roots.extend(root.translation.to_array());
            roots.extend(root.rotation.to_array());
        }
    }
    (targets, roots)
}

fn batch(c: &mut Criterion, bytes: &[u8]) {
    let core_db = Arc::new(archive::from_bytes(bytes, "db").unwrap());
    let character = Arc::new(core_db.character().clone());
    let mut probe = Solver::new(core_db.clone(), SolverSettings::default()).unwrap();
    let hand = probe.root().inverse().point(probe.effector_position());
    let (targets, roots) = crowd_paths(hand, probe.root());
    let as_points: Vec<DVec3> = targets.chunks_exact(3).map(DVec3::from_slice).collect();
    let as_roots: Vec<Transform> = roots
        .chunks_exact(7)
        .map(|r| Transform::new(glam::DQuat::from_slice(&r[3..]), DVec3::from_slice(&r[..3])))
        .collect();
    let mut rust = SolverBatch::new(
        core_db,
        character,
        SolverSettings::default(),
        CHARACTERS,
        Some(THREADS),
    )
    .unwrap();
    let db = database(bytes);
    let mut abi = null_mut();
    // SAFETY: `abi` a local.
    let status =
        unsafe { posefield_batch_new(db, null(), null(), null(), CHARACTERS, THREADS, &mut abi) };
    assert_eq!(status, OK);
    let mut group = c.benchmark_group("batch_step_1000_apf_2_threads");
    group.sample_size(30);
    let frame = |f: usize| f * CHARACTERS..(f + 1) * CHARACTERS;
    let mut f = 0;
    group.bench_function("rust", |b| {
        b.iter(|| {
            f = (f + 1) % FRAMES;
            rust.step(&as_points[frame(f)], Some(&as_roots[frame(f)]))
                .unwrap()
        })
    });
    let mut f = 0;
    group.bench_function("c_abi", |b| {
        b.iter(|| {
            f = (f + 1) % FRAMES;
            let (t, r) = (&targets[3 * f * CHARACTERS..], &roots[7 * f * CHARACTERS..]);
            // SAFETY: each array holds at least as many doubles as its length says.
            let status = unsafe {
                posefield_batch_step(abi, t.as_ptr(), 3 * CHARACTERS, r.as_ptr(), 7 * CHARACTERS)
            };
            assert_eq!(status, OK);
        })
    });
    group.finish();
    let (mut fa, mut fb) = (0, 0);
    interleaved(
        "batch_step_1000_apf_2_threads",
        60,
        1,
        || {
            fa = (fa + 1) % FRAMES;
            rust.step(&as_points[frame(fa)], Some(&as_roots[frame(fa)]))
                .unwrap();
        },
        || {
            fb = (fb + 1) % FRAMES;
            let (t, r) = (
                &targets[3 * fb * CHARACTERS..],
                &roots[7 * fb * CHARACTERS..],
            );
            // SAFETY: each array holds at least as many doubles as its length says.
            let status = unsafe {
                posefield_batch_step(abi, t.as_ptr(), 3 * CHARACTERS, r.as_ptr(), 7 * CHARACTERS)
            };
            assert_eq!(status, OK);
        },
    );
    assert_eq!(posefield_batch_free(abi), OK);
    assert_eq!(posefield_database_free(db), OK);
}

/// Runs `a` and `b` alternately for `rounds` rounds (odd rounds `b` first), `per_round` calls
/// each; prints the median time per call of each and the median of the rounds' ratios b / a.
fn interleaved(
    name: &str,
    rounds: usize,
    per_round: usize,
    mut a: impl FnMut(),
    mut b: impl FnMut(),
) {
    let time = |f: &mut dyn FnMut()| {
        let start = Instant::now();
        for _ in 0..per_round {
            f();
        }
        start.elapsed() / per_round as u32
    };
    let (mut ta, mut tb) = (Vec::new(), Vec::new());
    for round in 0..rounds {
        if round % 2 == 0 {
            ta.push(time(&mut a));
            tb.push(time(&mut b));
        } else {
            tb.push(time(&mut b));
            ta.push(time(&mut a));
        }
    }
    let mut ratios: Vec<f64> = ta
        .iter()
        .zip(&tb)
        .map(|(a, b)| b.as_secs_f64() / a.as_secs_f64())
        .collect();
    let median = |v: &mut Vec<Duration>| {
        v.sort();
        v[v.len() / 2]
    };
    ratios.sort_by(f64::total_cmp);
    let (ma, mb) = (median(&mut ta), median(&mut tb));
    println!(
        "{name} interleaved ({rounds} rounds of {per_round}): rust median {ma:.2?}, c_abi median {mb:.2?}, \
         ratio of medians {:.3}, median ratio {:.3}",
        mb.as_secs_f64() / ma.as_secs_f64(),
        ratios[ratios.len() / 2]
    );
}

fn main() {
    let bytes = shared_database(&["right_hand"], 1)
        .expect("../shared/motion/bandai-namco is needed for this benchmark");
    let mut c = Criterion::default().configure_from_args();
    step(&mut c, &bytes);
    batch(&mut c, &bytes);
    c.final_summary();
}
