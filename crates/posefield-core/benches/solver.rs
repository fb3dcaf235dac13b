//! Solver steps: `dls` on the 9-DOF right arm (clavicle, upper arm, forearm: three ball joints)
//! and `apf`, tracking a figure-8 warm-started from the previous step; and a cold DLS solve.
//!
//! cargo bench -p posefield-core --bench solver

mod common;

use std::sync::Arc;

use common::training_database;
use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use posefield_core::solver::{Method, Solver, SolverSettings};

/// A figure-8 of 25 cm in the frontal plane around the middle of the reach volume (world).
fn figure8(solver: &mut Solver, frames: usize) -> Vec<DVec3> {
    let centre = solver.effector_position() + DVec3::new(0.0, 5.0, 15.0);
    (0..frames)
        .map(|f| {
            let t = std::f64::consts::TAU * f as f64 / frames as f64;
            centre + DVec3::new(12.5 * t.sin(), 6.25 * (2.0 * t).sin(), 0.0)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let db = Arc::new(training_database());
    for method in [Method::Dls, Method::Apf] {
        let settings = SolverSettings {
            method,
            ..Default::default()
        };
        let mut solver = Solver::new(db.clone(), settings).unwrap();
        let path = figure8(&mut solver, 300);
        let mut n = 0;
        c.bench_function(&format!("step_{}_tracked_9dof_arm", method.name()), |b| {
            b.iter(|| {
                n = (n + 1) % path.len();
                solver.step(path[n], None).unwrap()
            })
        });
    }
    let settings = SolverSettings {
        method: Method::Dls,
        ..Default::default()
    };
    let mut solver = Solver::new(db.clone(), settings).unwrap();
    let path = figure8(&mut solver, 37);
    let mut n = 0;
    c.bench_function("step_dls_cold_9dof_arm", |b| {
        b.iter(|| {
            n = (n + 1) % path.len();
            solver.reset(None).unwrap();
            solver.step(path[n], None).unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
