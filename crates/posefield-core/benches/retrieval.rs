//! Candidate retrieval from a pose database built from the shared library (minus validation).
//!
//! cargo bench -p posefield-core --bench retrieval

mod common;

use common::{database, training_database};
use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use posefield_core::offline::BuildSettings;
use posefield_core::solver::{Rig, SolverSettings};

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

/// Root-space positions of the database's effectors in every 4th frame of the validation clips
/// (held-out motion: the queries the evaluation makes).
fn held_out_effectors(db: &posefield_core::PoseDatabase) -> Vec<Vec<DVec3>> {
    use posefield_core::io::library::{find_clips, read_clip};
    use posefield_core::Space;
    let library = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/motion/bandai-namco"
    ));
    let clips = find_clips(&[library]).unwrap();
    let mut queries = Vec::new();
    for clip in clips
        .iter()
        .filter(|c| c.label.ends_with("_009.bvh") && c.label.contains("dataset-2_"))
    {
        let (motion, _) = read_clip(clip, &Default::default()).unwrap();
        let model = motion.positions(Space::Model);
        let joints = motion.skeleton().len();
        for f in (0..motion.num_frames()).step_by(4) {
            queries.push(
                db.effectors()
                    .iter()
                    .filter_map(|&e| db.character().slot(e))
                    // Model space is the character frame; the solver's index is in the root's.
                    .map(|e| db.character().frame().conjugate() * model[f * joints + e])
                    .collect(),
            );
        }
    }
    queries
}

/// Five effectors at once (both hands, both feet, head) on a database of the whole library: the
/// solver's retrieval (the nearest stored pose, then every pose within its radius of it).
fn five_effectors(c: &mut Criterion) {
    let names = ["right_hand", "left_hand", "right_foot", "left_foot", "head"]
        .map(String::from)
        .to_vec();
    let build = BuildSettings {
        effectors: names.clone(),
        ..Default::default()
    };
    let db = database(true, build);
    let mut settings = SolverSettings::default();
    settings.rig.effectors = names;
    let field = Rig::field_data(&db, db.character(), &settings.rig).unwrap();
    let queries = held_out_effectors(&db);
    // The radius the solver uses for five effectors (see RADIUS_GROWTH in solver/rig.rs).
    let radius = settings.step.radius_cm * 5f64.powf(0.25);
    let mut out = Vec::with_capacity(256);
    let mut n = 0;
    let mut found = 0;
    c.bench_function("candidates_five_effectors_whole_library", |b| {
        b.iter(|| {
            n = (n + 1) % queries.len();
            field
                .index
                .neighbourhood(&queries[n], radius, 4 * settings.step.top_k, &mut out);
            found += out.len();
        })
    });
    c.bench_function("nearest_five_effectors_whole_library", |b| {
        b.iter(|| {
            n = (n + 1) % queries.len();
            field.index.nearest(&queries[n]).unwrap()
        })
    });
    println!(
        "{} poses in {} cells, five effectors; {found} found",
        db.len(),
        db.num_cells()
    );
}

criterion_group!(benches, bench, five_effectors);
criterion_main!(benches);
