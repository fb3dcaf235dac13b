//! Solver steps: `dls` on the 9-DOF right arm (clavicle, upper arm, forearm: three ball joints)
//! and `apf`, tracking a figure-8 warm-started from the previous step; the same with an
//! orientation goal turning along the path (the hand's own joint joins: 12 DOF, a 6-D task) and
//! with a look-at point; and a cold DLS solve. The learned limits are on throughout.
//!
//! cargo bench -p posefield-core --bench solver

mod common;

use std::sync::Arc;

use common::training_database;
use criterion::{criterion_group, criterion_main, Criterion};
use glam::{DQuat, DVec3};
use posefield_core::solver::{Aims, Method, RootInput, Solver, SolverSettings};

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

/// A solver of `method` with the default settings (the learned limits on).
fn solver_of(db: &Arc<posefield_core::PoseDatabase>, method: Method) -> Solver {
    let settings = SolverSettings::of(method);
    Solver::new(db.clone(), settings).unwrap()
}

fn bench(c: &mut Criterion) {
    let db = Arc::new(training_database());
    for method in [Method::Dls, Method::Apf] {
        let mut solver = solver_of(&db, method);
        let path = figure8(&mut solver, 300);
        let mut n = 0;
        c.bench_function(&format!("step_{}_tracked_9dof_arm", method.name()), |b| {
            b.iter(|| {
                n = (n + 1) % path.len();
                solver.step(path[n], None).unwrap()
            })
        });
    }
    aimed(c, &db);
    let mut solver = solver_of(&db, Method::Dls);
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

/// The figure-8 with the hand's orientation turning ±17° about two axes along it (from its
/// neutral orientation), and with the head looking at a point moving in front of the body.
fn aimed(c: &mut Criterion, db: &Arc<posefield_core::PoseDatabase>) {
    for method in [Method::Dls, Method::Apf] {
        let mut solver = solver_of(db, method);
        let path = figure8(&mut solver, 300);
        let hand = solver.effector_rotations()[0];
        let goals: Vec<Aims> = (0..path.len())
            .map(|f| {
                let t = std::f64::consts::TAU * f as f64 / path.len() as f64;
                let turn = DQuat::from_scaled_axis(DVec3::new(0.3 * t.sin(), 0.3 * t.cos(), 0.0));
                Aims {
                    orientations: vec![Some((turn * hand, 1.0))],
                    look_at: None,
                }
            })
            .collect();
        let looks: Vec<Aims> = path
            .iter()
            .map(|p| Aims {
                orientations: Vec::new(),
                look_at: Some(*p + DVec3::new(0.0, 40.0, 60.0)),
            })
            .collect();
        for (name, aims) in [("oriented", &goals), ("look_at", &looks)] {
            let mut n = 0;
            c.bench_function(&format!("step_{}_{name}_9dof_arm", method.name()), |b| {
                b.iter(|| {
                    n = (n + 1) % path.len();
                    solver
                        .step_aimed(&path[n..n + 1], &aims[n], RootInput::Keep)
                        .unwrap()
                })
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
