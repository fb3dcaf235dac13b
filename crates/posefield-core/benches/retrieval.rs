//! Candidate retrieval from a pose database built from the shared library (minus validation).
//!
//! cargo bench -p posefield-core --bench retrieval

mod common;

use common::training_database;
use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;

fn bench(c: &mut Criterion) {
    let db = training_database();
    // Queries near real hand positions (stored poses, moved by up to 5 cm), cycled through.
    let targets: Vec<DVec3> = (0..1024)
        .map(|i| {
            let p = db.effector_positions((i * 7919) % db.len())[0];
            let s = (i as f64 * 0.37).sin();
            p + DVec3::new(5.0 * s, -3.0 * s, 4.0 * (1.0 - s.abs()))
        })
        .collect();
    let mut out = Vec::with_capacity(512);
    let mut n = 0usize;
    let mut found = 0usize;
    for (radius_cm, name) in [
        (10.0, "candidates_radius_10cm"),
        (15.0, "candidates_radius_15cm"),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| {
                n = (n + 1) % targets.len();
                db.candidates(targets[n], radius_cm, &mut out);
                found += out.len();
            })
        });
    }
    c.bench_function("nearest_brute_force", |b| {
        b.iter(|| {
            n = (n + 1) % targets.len();
            db.nearest(targets[n])
        })
    });
    let mut counts = Vec::new();
    for t in &targets {
        db.candidates(*t, 15.0, &mut out);
        counts.push(out.len());
    }
    counts.sort();
    println!(
        "{} poses, {} cells; candidates within 15 cm: median {}, max {}",
        db.len(),
        db.num_cells(),
        counts[counts.len() / 2],
        counts[counts.len() - 1]
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
