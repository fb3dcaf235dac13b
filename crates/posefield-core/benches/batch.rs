//! The batch step: 1,000 characters (`apf`, one effector, roots given) each tracking its own
//! figure-8, on 1 and 2 threads, beside the same characters stepped one by one as lone solvers
//! (sharing one rig, as a batch's characters do).
//!
//! cargo bench -p posefield-core --bench batch

mod common;

use std::sync::Arc;

use common::training_database;
use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use posefield_core::pose::Transform;
use posefield_core::solver::{Rig, RootInput, Solver, SolverBatch, SolverSettings};

const CHARACTERS: usize = 1000;
const FRAMES: usize = 120;

/// Every character's target and root at every frame (frame-major): character `k` tracks a
/// figure-8 (25 cm tall) a phase of its own along it, at a size and pace of its own, standing
/// at its own place in a grid.
fn paths(solver: &mut Solver) -> (Vec<DVec3>, Vec<Transform>) {
    let hand = solver.root().inverse().point(solver.effector_position());
    let centre = hand + DVec3::new(0.0, 5.0, 15.0);
    let start = solver.root();
    let mut targets = Vec::with_capacity(FRAMES * CHARACTERS);
    let mut roots = Vec::with_capacity(FRAMES * CHARACTERS);
    for f in 0..FRAMES {
        for k in 0..CHARACTERS {
            let phase = k as f64 * 0.618;
            let pace = 1.0 + 0.5 * (k as f64 * 0.37).sin();
            let t = std::f64::consts::TAU * f as f64 / FRAMES as f64 * pace + phase;
            let size = 0.6 + 0.4 * (k as f64 * 0.11).cos();
            let place = DVec3::new((k % 32) as f64 * 100.0, 0.0, (k / 32) as f64 * 100.0);
            let root = Transform::new(start.rotation, start.translation + place);
            let local = centre + size * DVec3::new(12.5 * t.sin(), 12.5 * (2.0 * t).sin(), 0.0);
            targets.push(root.point(local));
            roots.push(root);
        }
    }
    (targets, roots)
}

fn bench(c: &mut Criterion) {
    let db = Arc::new(training_database());
    let character = Arc::new(db.character().clone());
    let settings = SolverSettings::default();
    let mut probe = Solver::new(db.clone(), settings.clone()).unwrap();
    let (targets, roots) = paths(&mut probe);
    let frame = |f: usize| f * CHARACTERS..(f + 1) * CHARACTERS;
    for threads in [1, 2] {
        let mut batch = SolverBatch::new(
            db.clone(),
            character.clone(),
            settings.clone(),
            CHARACTERS,
            Some(threads),
        )
        .unwrap();
        let mut f = 0;
        let name = format!("batch_step_1000_apf_{threads}_thread");
        c.bench_function(&name, |b| {
            b.iter(|| {
                f = (f + 1) % FRAMES;
                batch
                    .step(&targets[frame(f)], Some(&roots[frame(f)]))
                    .unwrap()
            })
        });
    }
    // The same characters as lone solvers, sharing one rig as a batch's do.
    let rig = Arc::new(Rig::new(db.clone(), character.clone(), &settings.rig).unwrap());
    let mut lone: Vec<Solver> = (0..CHARACTERS)
        .map(|_| Solver::on_rig(rig.clone(), settings.step.clone()).unwrap())
        .collect();
    let mut f = 0;
    c.bench_function("lone_steps_1000_apf", |b| {
        b.iter(|| {
            f = (f + 1) % FRAMES;
            let range = frame(f);
            for (k, solver) in lone.iter_mut().enumerate() {
                let input = RootInput::Given(roots[range.start + k]);
                solver
                    .step_many(&targets[range.start + k..][..1], input)
                    .unwrap();
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
