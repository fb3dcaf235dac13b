//! A retargeted solver step beside the same-rig one: `apf` (and `dls`) on the database of the
//! Bandai-Namco training split, animating the database's own character (the Bandai-Namco rig)
//! and, retargeted, the CMU library's Character Creator rig (100 joints, a pelvis on the hip,
//! another spine, rest pose and joint axes). Both track the same figure-8 in their character
//! frame, scaled to their body, warm-started from the previous step. Issue 11 asks that the
//! retargeted step cost at most 1.2 times the same-rig one.
//!
//! cargo bench -p posefield-core --bench retarget

mod common;

use std::sync::Arc;

use common::{shared_motion, training_database};
use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use posefield_core::character::Character;
use posefield_core::io::bvh;
use posefield_core::solver::{Method, Solver, SolverSettings};

/// A figure-8 of 25 cm (at the database's body size, scaled by `scale`) in the character's
/// frontal plane, 5 up and 15 forward of where its hand starts (world).
fn figure8(solver: &mut Solver, scale: f64, frames: usize) -> Vec<DVec3> {
    let world_from_character = solver.world_from_character();
    let hand = world_from_character
        .inverse()
        .point(solver.effector_position());
    let centre = hand + scale * DVec3::new(0.0, 5.0, 15.0);
    (0..frames)
        .map(|f| {
            let t = std::f64::consts::TAU * f as f64 / frames as f64;
            let offset = DVec3::new(12.5 * t.sin(), 6.25 * (2.0 * t).sin(), 0.0);
            world_from_character.point(centre + scale * offset)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let db = Arc::new(training_database());
    let clip = shared_motion("cmu-cc/005_02.bvh").expect("../shared/motion/cmu-cc is needed");
    let motion = bvh::read(clip, &Default::default()).unwrap();
    let cmu = Character::new(motion.skeleton().clone())
        .and_then(|c| c.with_base_pose(&motion.pose(0)))
        .unwrap();
    let own = db.character().clone();
    for method in [Method::Apf, Method::Dls] {
        let mut group = c.benchmark_group(format!("step_{}_tracked", method.name()));
        for (rig, character) in [("own_rig", &own), ("retargeted_cmu", &cmu)] {
            let settings = SolverSettings::of(method);
            let scale = character.size() / own.size();
            let character = Arc::new(character.clone());
            let mut solver = Solver::with_character(db.clone(), character, settings).unwrap();
            let path = figure8(&mut solver, scale, 300);
            let mut n = 0;
            group.bench_function(rig, |b| {
                b.iter(|| {
                    n = (n + 1) % path.len();
                    solver.step(path[n], None).unwrap()
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
