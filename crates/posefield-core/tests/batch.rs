//! The batch solver: every character steps exactly as a lone `Solver` would (bit for bit, on any
//! number of threads), bad input changes nothing, per-character settings and resets.

#[path = "../benches/common/mod.rs"]
mod common;

use std::sync::Arc;

use glam::{DQuat, DVec3};
use posefield_core::io::bvh;
use posefield_core::offline::{BuildSettings, Builder, SourceClip};
use posefield_core::pose::{Space, Transform};
use posefield_core::solver::{Method, RootInput, Solver, SolverBatch, SolverSettings};
use posefield_core::PoseDatabase;

/// Every `every`-th clip of the shared library with `effectors` (None without ../shared).
fn library_db(every: usize, effectors: &[&str]) -> Option<Arc<PoseDatabase>> {
    let clips = common::library_clips()?;
    let clips: Vec<_> = clips.into_iter().step_by(every).collect();
    let settings = BuildSettings {
        effectors: effectors.iter().map(|e| e.to_string()).collect(),
        ..Default::default()
    };
    Some(Arc::new(common::build(&clips, settings)))
}

/// Character `k`'s targets at frame `f`: its own Lissajous path around where its effectors
/// start, each effector on its own phase.
fn target(start: &[DVec3], k: usize, f: usize) -> Vec<DVec3> {
    let t = f as f64 / 30.0;
    let (a, b) = (1.0 + 0.37 * k as f64, 0.6 + 0.23 * k as f64);
    start
        .iter()
        .enumerate()
        .map(|(e, &s)| {
            let phase = e as f64 * 1.3;
            s + DVec3::new(
                25.0 * (a * t + phase).sin(),
                15.0 * (b * t).sin(),
                10.0 + 20.0 * (0.5 * a * t).cos(),
            )
        })
        .collect()
}

/// Character `k`'s root at frame `f`: walking forward and turning, each at its own pace.
fn root(start: Transform, k: usize, f: usize) -> Transform {
    let t = f as f64 / 30.0;
    let turn = DQuat::from_rotation_y(0.3 * (t * (0.5 + 0.1 * k as f64)).sin());
    let walk = DVec3::new(3.0 * k as f64, 0.0, 40.0 * t);
    Transform::new(turn * start.rotation, start.translation + walk)
}

/// Steps a batch and lone solvers through the same paths; every rotation must agree exactly.
fn assert_same_as_lone_solvers(
    db: &Arc<PoseDatabase>,
    settings: SolverSettings,
    count: usize,
    threads: Option<usize>,
    with_roots: bool,
) {
    let character = Arc::new(db.character().clone());
    let mut batch = SolverBatch::new(
        db.clone(),
        character.clone(),
        settings.clone(),
        count,
        threads,
    )
    .unwrap();
    let mut lone: Vec<Solver> = (0..count)
        .map(|_| Solver::with_character(db.clone(), character.clone(), settings.clone()).unwrap())
        .collect();
    let start = lone[0].effector_positions();
    let start_root = lone[0].root();
    for f in 0..45 {
        let targets: Vec<DVec3> = (0..count).flat_map(|k| target(&start, k, f)).collect();
        let roots: Vec<Transform> = (0..count).map(|k| root(start_root, k, f)).collect();
        batch
            .step(&targets, with_roots.then_some(roots.as_slice()))
            .unwrap();
        for (k, solver) in lone.iter_mut().enumerate() {
            let input = if with_roots {
                RootInput::Given(roots[k])
            } else {
                RootInput::Keep
            };
            let solution = solver.step_many(&target(&start, k, f), input).unwrap();
            assert_eq!(batch.solutions()[k], solution, "character {k}, frame {f}");
        }
    }
    for (k, solver) in lone.iter().enumerate() {
        let (ours, theirs) = (batch.pose(k).unwrap(), solver.pose());
        assert_eq!(ours.rotations, theirs.rotations, "character {k}");
        assert_eq!(ours.translations, theirs.translations, "character {k}");
        let e = batch.effectors();
        assert_eq!(
            batch.residuals_cm()[k * e..(k + 1) * e],
            *solver.residuals_cm()
        );
    }
    // The characters went their own ways: no two ended in the same pose.
    let first = batch.pose(0).unwrap().rotations;
    assert!((1..count).all(|k| batch.pose(k).unwrap().rotations != first));
}

#[test]
fn a_batch_steps_every_character_as_a_lone_solver_does() {
    let Some(db) = library_db(24, &["right_hand"]) else {
        return;
    };
    for method in Method::ALL {
        let settings = SolverSettings::of(method);
        assert_same_as_lone_solvers(&db, settings, 7, Some(2), true);
    }
    assert_same_as_lone_solvers(&db, SolverSettings::default(), 40, Some(3), false);
    assert_same_as_lone_solvers(&db, SolverSettings::default(), 5, None, true);
}

#[test]
fn several_effectors_and_full_body_batch_alike() {
    let Some(db) = library_db(24, &["right_hand", "left_hand"]) else {
        return;
    };
    let mut both = SolverSettings::default();
    both.rig.effectors = vec!["right_hand".into(), "left_hand".into()];
    assert_same_as_lone_solvers(&db, both.clone(), 6, Some(2), true);
    let mut full_body = both;
    full_body.rig.full_body = true;
    assert_same_as_lone_solvers(&db, full_body, 6, Some(2), false);
}

fn small_batch(count: usize) -> Option<(Arc<PoseDatabase>, SolverBatch)> {
    let db = library_db(48, &["right_hand"])?;
    let character = Arc::new(db.character().clone());
    let batch = SolverBatch::new(db.clone(), character, Default::default(), count, Some(2));
    Some((db, batch.unwrap()))
}

/// Targets, roots, and what the error must say.
type BadStep = (Vec<DVec3>, Option<Vec<Transform>>, &'static str);

#[test]
fn bad_input_is_an_error_and_moves_nobody() {
    let Some((_, mut batch)) = small_batch(4) else {
        return;
    };
    let hand = batch.roots()[0].point(DVec3::new(-20.0, 10.0, 25.0));
    let good = vec![hand; 4];
    batch.step(&good, None).unwrap();
    let before: Vec<Vec<DQuat>> = (0..batch.len())
        .map(|k| batch.pose(k).unwrap().rotations)
        .collect();
    let mut nan = good.clone();
    nan[2].y = f64::NAN;
    let mut far = good.clone();
    far[3].x = 1e9;
    let roots = vec![batch.roots()[0]; 4];
    let mut zero = roots.clone();
    zero[1].rotation = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let cases: Vec<BadStep> = vec![
        (good[..3].to_vec(), None, "3 targets given for 4 characters"),
        (nan, None, "character 2: target must be finite"),
        (far, None, "character 3: target is too far"),
        (
            good.clone(),
            Some(roots[..2].to_vec()),
            "2 roots given for 4",
        ),
        (good.clone(), Some(zero), "character 1: root rotation"),
    ];
    for (targets, roots, message) in cases {
        let err = batch
            .step(&targets, roots.as_deref())
            .unwrap_err()
            .to_string();
        assert!(err.contains(message), "{err}");
    }
    let after: Vec<Vec<DQuat>> = (0..batch.len())
        .map(|k| batch.pose(k).unwrap().rotations)
        .collect();
    assert_eq!(before, after);
    let character = batch.character().clone();
    let db = batch.rig().database().clone();
    for (count, threads, message) in [
        (0, None, "1 to 1000000 characters, 0 asked for"),
        (2, Some(0), "threads must be 1 to 1024, got 0"),
    ] {
        let err = SolverBatch::new(
            db.clone(),
            character.clone(),
            Default::default(),
            count,
            threads,
        );
        assert!(err.err().unwrap().to_string().contains(message));
    }
}

#[test]
fn reset_one_or_all_and_settings_per_character() {
    let Some((_, mut batch)) = small_batch(3) else {
        return;
    };
    let neutral = batch.pose(0).unwrap().rotations;
    let root = batch.roots()[0];
    let targets = vec![root.point(DVec3::new(-20.0, 10.0, 25.0)); 3];
    for _ in 0..10 {
        batch.step(&targets, None).unwrap();
    }
    batch.reset(Some(1)).unwrap();
    assert_eq!(batch.pose(1).unwrap().rotations, neutral);
    assert_ne!(batch.pose(0).unwrap().rotations, neutral);
    assert!(batch
        .reset(Some(3))
        .unwrap_err()
        .to_string()
        .contains("out of range"));
    batch.reset(None).unwrap();
    assert!((0..3).all(|k| batch.pose(k).unwrap().rotations == neutral));

    let given = serde_json::json!({"radius_cm": 12.0, "method": "dls"});
    let settings = batch.with_settings(2, given.as_object().unwrap()).unwrap();
    batch.set_settings(2, settings).unwrap();
    assert_eq!(batch.settings(2).unwrap().radius_cm, 12.0);
    assert_eq!(batch.settings(2).unwrap().method, Method::Dls);
    assert_eq!(batch.settings(1).unwrap().radius_cm, 8.0);
    let shared = serde_json::json!({"full_body": true, "frame_time_s": 0.01});
    let err = batch.with_settings(0, shared.as_object().unwrap());
    let err = err.unwrap_err().to_string();
    assert!(
        err.contains("full_body, frame_time_s cannot change per character"),
        "{err}"
    );
    let unknown = serde_json::json!({"radius": 1.0});
    let err = batch.with_settings(0, unknown.as_object().unwrap());
    assert!(err
        .unwrap_err()
        .to_string()
        .contains("unknown solver setting 'radius'"));
}

#[test]
fn outputs_are_each_characters_pose() {
    let Some((db, mut batch)) = small_batch(3) else {
        return;
    };
    let root = batch.roots()[0];
    let targets: Vec<DVec3> = (0..3)
        .map(|k| root.point(DVec3::new(-20.0 + 5.0 * k as f64, 10.0, 25.0)))
        .collect();
    batch.step(&targets, None).unwrap();
    let joints = batch.joints();
    assert_eq!(joints, db.skeleton().len());
    let mut rotations = vec![DQuat::IDENTITY; 3 * joints];
    let mut translations = vec![DVec3::ZERO; 3 * joints];
    batch.poses_into(&mut rotations, &mut translations).unwrap();
    let mut model = vec![Transform::IDENTITY; 3 * joints];
    batch.transforms_into(Space::Model, &mut model).unwrap();
    for k in 0..batch.len() {
        let pose = batch.pose(k).unwrap();
        assert_eq!(rotations[k * joints..(k + 1) * joints], pose.rotations[..]);
        let expected = pose.transforms(db.skeleton(), Space::Model);
        assert_eq!(model[k * joints..(k + 1) * joints], expected[..]);
    }
    let err = batch
        .transforms_into(Space::World, &mut model[1..])
        .unwrap_err();
    assert!(err.to_string().contains("needed"));
}

#[test]
fn a_thread_scratch_left_by_another_rig_steps_the_same() {
    let Some(db) = library_db(48, &["right_hand"]) else {
        return;
    };
    // The global pool's threads first step characters of another rig (fewer joints, other units),
    // so the scratch they lend the library's characters holds that rig's leftovers.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/mixamo_inches.bvh"
    );
    let motion = bvh::read(path, &Default::default()).unwrap();
    let settings = BuildSettings::default();
    let mut builder = Builder::new(settings, motion.skeleton()).unwrap();
    let source = SourceClip::of("m.bvh", "cd".repeat(32), &motion);
    builder.add(0, &motion, source).unwrap();
    let other = Arc::new(builder.finish().unwrap());
    let mut crowd = SolverBatch::new(
        other.clone(),
        Arc::new(other.character().clone()),
        SolverSettings::default(),
        64,
        None,
    )
    .unwrap();
    let start = crowd.roots()[0].point(DVec3::new(-10.0, 20.0, 15.0));
    for f in 0..5 {
        let targets = vec![start + DVec3::new(f as f64, 0.0, 0.0); 64];
        crowd.step(&targets, None).unwrap();
    }
    assert_same_as_lone_solvers(&db, SolverSettings::default(), 64, None, true);
}
