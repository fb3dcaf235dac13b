//! Full-body steps with both hands and the head as effectors, the targets carried around the
//! character (a slow circle): the root's ground point and heading given each step, against a
//! free root (solved from the targets and the candidates), and a free root with the match stage
//! (`motion_matching`: the legs, heading and stride from the library's clips). The bar:
//! a free-root step costs at most twice the given-root one.
//!
//! cargo bench -p posefield-core --bench free_root

mod common;

use std::sync::Arc;

use common::database;
use criterion::{criterion_group, criterion_main, Criterion};
use glam::{DQuat, DVec3};
use posefield_core::offline::BuildSettings;
use posefield_core::pose::Transform;
use posefield_core::solver::{RootInput, Solver, SolverSettings};

const EFFECTORS: [&str; 3] = ["right_hand", "left_hand", "head"];

/// Per frame: the effectors' standing positions turned about the root's vertical axis (a full
/// circle over `frames`), with a small sway, and the ground frame turned with them.
fn circle(solver: &mut Solver, frames: usize) -> Vec<(Vec<DVec3>, Transform)> {
    let up = solver.skeleton().up().vector();
    let start = solver.effector_positions();
    let root = solver.root();
    let ground = solver.ground_under(root);
    (0..frames)
        .map(|f| {
            let t = std::f64::consts::TAU * f as f64 / frames as f64;
            let turn = DQuat::from_axis_angle(up, t);
            let sway = DVec3::new(0.0, 4.0 * (3.0 * t).sin(), 0.0);
            let targets = start
                .iter()
                .map(|p| root.translation + turn * (*p - root.translation) + sway)
                .collect();
            let turned = Transform::new(turn * ground.rotation, ground.translation);
            (targets, turned)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let build = BuildSettings {
        effectors: EFFECTORS.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    };
    let db = Arc::new(database(false, build));
    let variants = [
        ("given_ground", false, false),
        ("free", true, false),
        ("matched_free", true, true),
    ];
    for (name, free_root, matching) in variants {
        let mut settings = SolverSettings::default();
        settings.rig.effectors = EFFECTORS.iter().map(|s| s.to_string()).collect();
        settings.rig.full_body = true;
        settings.rig.motion_matching = matching;
        settings.step.free_root = free_root;
        let mut solver = Solver::new(db.clone(), settings).unwrap();
        let path = circle(&mut solver, 600);
        let mut n = 0;
        c.bench_function(&format!("step_full_body_{name}_root"), |b| {
            b.iter(|| {
                n = (n + 1) % path.len();
                let (targets, ground) = &path[n];
                let input = match free_root {
                    true => RootInput::Keep,
                    false => RootInput::Ground(*ground),
                };
                solver.step_many(targets, input).unwrap()
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
