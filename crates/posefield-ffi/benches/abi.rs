//! The C ABI's overhead, side by side in one run: one state's step through the ABI against the
//! same step in Rust, a batch of 1,000 characters through the ABI's state family against the
//! Rust batch (the same database, targets and roots; each pair does the same work, bit for bit),
//! and what making 1,000 characters costs: 1,000 one-state handles on one rig handle (one
//! retargeting) against 1,000 deprecated `posefield_solver_new` (a retargeting each).
//!
//! Criterion measures each side on its own; then an interleaved pass alternates the two sides
//! round by round (which goes first alternating too) and prints the medians and their ratio:
//! on a shared machine whose load drifts, that ratio is the one to trust.
//!
//! cargo bench -p posefield-ffi --bench abi

// A bench calls the ABI as a C program would: several calls under one stated contract; the
// deprecated `posefield_solver_new` is what the making comparison measures against.
#![allow(clippy::multiple_unsafe_ops_per_block, missing_docs, deprecated)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::ptr::{null, null_mut};
use std::sync::Arc;

use common::{database, effector_positions, figure_eight, one, rig, shared_database, KEEP, OK};
use std::time::{Duration, Instant};

use criterion::Criterion;
use glam::{DQuat, DVec3};
use posefield_core::archive;
use posefield_core::pose::Transform;
use posefield_core::solver::{RootInput, Solver, SolverBatch, SolverSettings};
use posefield_ffi::*;

const FRAMES: usize = 120;
const CHARACTERS: usize = 1000;
const THREADS: usize = 2;
const GIVEN: u32 = PosefieldRoot::Given as u32;

fn step(c: &mut Criterion, bytes: &[u8]) {
    let db = database(bytes);
    let abi = one(db);
    let core_db = Arc::new(archive::from_bytes(bytes, "db").unwrap());
    let mut rust = Solver::new(core_db, SolverSettings::default()).unwrap();
    let path = figure_eight(&effector_positions(abi, 0), FRAMES, 1.0);
    let points: Vec<DVec3> = path.iter().map(|t| DVec3::from_slice(t)).collect();
    let (mut fr, mut fa) = (0, 0);
    side_by_side(
        c,
        "step_apf_one_effector",
        (100, 400, 24),
        &mut || {
            fr = (fr + 1) % FRAMES;
            rust.step_many(&points[fr..fr + 1], RootInput::Keep)
                .unwrap();
        },
        &mut || {
            fa = (fa + 1) % FRAMES;
            let t = &path[fa];
            // SAFETY: the target holds 3 doubles; no other array.
            let status = unsafe {
                posefield_states_step(
                    abi,
                    t.as_ptr(),
                    3,
                    null(),
                    0,
                    1.0,
                    null(),
                    0,
                    KEEP,
                    null(),
                    0,
                )
            };
            assert_eq!(status, OK);
        },
    );
    // The control: two Rust solvers alike, interleaved the same way. Their ratio is what the
    // method gives when there is no difference (two solvers' data sit in different memory).
    let mut twin = Solver::new(
        Arc::new(archive::from_bytes(bytes, "db").unwrap()),
        SolverSettings::default(),
    )
    .unwrap();
    let (mut fr, mut ft) = (0, 0);
    interleaved(
        "step_apf_one_effector (control)",
        ("rust", "rust twin"),
        400,
        24,
        &mut || {
            fr = (fr + 1) % FRAMES;
            rust.step_many(&points[fr..fr + 1], RootInput::Keep)
                .unwrap();
        },
        &mut || {
            ft = (ft + 1) % FRAMES;
            twin.step_many(&points[ft..ft + 1], RootInput::Keep)
                .unwrap();
        },
    );
    // What crossing the boundary costs by itself: a call that looks its handle up, takes the
    // handle's lock and writes one number.
    let mut n = 0;
    c.bench_function("abi_call/posefield_states_sizes", |b| {
        // SAFETY: `n` a local; the other sizes not asked.
        b.iter(|| unsafe { posefield_states_sizes(abi, &mut n, null_mut(), null_mut()) })
    });
    assert_eq!(posefield_states_free(abi), OK);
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
    let probe = Solver::new(core_db.clone(), SolverSettings::default()).unwrap();
    let hand = probe.root().inverse().point(probe.effector_position());
    let (targets, roots) = crowd_paths(hand, probe.root());
    let points: Vec<DVec3> = targets.chunks_exact(3).map(DVec3::from_slice).collect();
    let transforms: Vec<Transform> = roots
        .chunks_exact(7)
        .map(|r| Transform::new(DQuat::from_slice(&r[3..]), DVec3::from_slice(&r[..3])))
        .collect();
    let settings = SolverSettings::default();
    let mut rust =
        SolverBatch::new(core_db, character, settings, CHARACTERS, Some(THREADS)).unwrap();
    let db = database(bytes);
    let on = rig(db, null(), None);
    let abi = common::states(on, None, CHARACTERS, THREADS);
    let frame = |f: usize| f * CHARACTERS..(f + 1) * CHARACTERS;
    let (mut fr, mut fa) = (0, 0);
    side_by_side(
        c,
        "batch_step_1000_apf_2_threads",
        (30, 60, 1),
        &mut || {
            fr = (fr + 1) % FRAMES;
            rust.step(&points[frame(fr)], Some(&transforms[frame(fr)]))
                .unwrap();
        },
        &mut || {
            fa = (fa + 1) % FRAMES;
            let (t, r) = (
                &targets[3 * fa * CHARACTERS..],
                &roots[7 * fa * CHARACTERS..],
            );
            let (tn, rn) = (3 * CHARACTERS, 7 * CHARACTERS);
            // SAFETY: each array holds at least as many doubles as its length says.
            let status = unsafe {
                let (t, r) = (t.as_ptr(), r.as_ptr());
                posefield_states_step(abi, t, tn, null(), 0, 1.0, null(), 0, GIVEN, r, rn)
            };
            assert_eq!(status, OK);
        },
    );
    assert_eq!(posefield_states_free(abi), OK);
    assert_eq!(posefield_rig_free(on), OK);
    assert_eq!(posefield_database_free(db), OK);
}

/// 1,000 characters made one by one (each freed at once, on both sides: 1,000 rigs alive at
/// once would hold 1,000 copies of the retargeted database): 1,000 one-state handles on one rig
/// handle (made once, timed with them) against 1,000 `posefield_solver_new` (each retargets the
/// database again).
fn making(bytes: &[u8]) {
    let db = database(bytes);
    let timed = |make: &mut dyn FnMut() -> *mut PosefieldStates| {
        let start = Instant::now();
        for _ in 0..CHARACTERS {
            assert_eq!(posefield_states_free(make()), OK);
        }
        start.elapsed()
    };
    let start = Instant::now();
    let on = rig(db, null(), None);
    let on_one_rig = start.elapsed() + timed(&mut || common::states(on, None, 1, 0));
    assert_eq!(posefield_rig_free(on), OK);
    let each_its_own = timed(&mut || {
        let mut out = null_mut();
        // SAFETY: `out` a local; null character, method and settings: the defaults.
        let status = unsafe { posefield_solver_new(db, null(), null(), null(), &mut out) };
        assert_eq!(status, OK);
        out
    });
    println!(
        "make_{CHARACTERS}_characters: posefield_rig_new + {CHARACTERS} posefield_states_new \
         {on_one_rig:.2?}, {CHARACTERS} posefield_solver_new {each_its_own:.2?} ({:.1}x)",
        each_its_own.as_secs_f64() / on_one_rig.as_secs_f64()
    );
    assert_eq!(posefield_database_free(db), OK);
}

/// Criterion's measure of `rust` and of `abi` (each one call of the pair), then both
/// interleaved; `(samples, rounds, per_round)`: criterion's samples, the interleaved rounds and
/// calls per round.
fn side_by_side(
    c: &mut Criterion,
    name: &str,
    (samples, rounds, per_round): (usize, usize, usize),
    rust: &mut dyn FnMut(),
    abi: &mut dyn FnMut(),
) {
    let mut group = c.benchmark_group(name);
    group.sample_size(samples);
    group.bench_function("rust", |b| b.iter(&mut *rust));
    group.bench_function("c_abi", |b| b.iter(&mut *abi));
    group.finish();
    interleaved(name, ("rust", "c_abi"), rounds, per_round, rust, abi);
}

/// Runs `a` and `b` alternately for `rounds` rounds (odd rounds `b` first), `per_round` calls
/// each; prints the median time per call of each (`labels`) and the median of the rounds'
/// ratios b / a.
fn interleaved(
    name: &str,
    (label_a, label_b): (&str, &str),
    rounds: usize,
    per_round: usize,
    a: &mut dyn FnMut(),
    b: &mut dyn FnMut(),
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
            ta.push(time(a));
            tb.push(time(b));
        } else {
            tb.push(time(b));
            ta.push(time(a));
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
        "{name} interleaved ({rounds} rounds of {per_round}): {label_a} median {ma:.2?}, \
         {label_b} median {mb:.2?}, ratio of medians {:.3}, median ratio {:.3}",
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
    making(&bytes);
    c.final_summary();
}
