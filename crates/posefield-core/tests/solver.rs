//! The solver: Jacobians against finite differences, tracking, out-of-reach behaviour, bad
//! input, degenerate rigs and a million random steps.

use std::sync::Arc;

use glam::{DQuat, DVec3};
use posefield_core::io::bvh;
use posefield_core::math;
use posefield_core::offline::{BuildSettings, Builder, SourceClip};
use posefield_core::pose::{world_from_joints, Transform};
use posefield_core::solver::{Aims, Method, RootInput, Solver, SolverSettings};
use posefield_core::{Error, PoseDatabase};

fn data(name: &str) -> String {
    format!("{}/../../tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

/// A solver of `method` on `db`, default settings otherwise.
fn solver_of(db: &Arc<PoseDatabase>, method: Method) -> Solver {
    let settings = SolverSettings::of(method);
    Solver::new(db.clone(), settings).unwrap()
}

/// A database from BVH text: its frames plus copies with the right arm swung about, so that a
/// few cells around the hand hold poses.
fn db_from(text: &str) -> Arc<PoseDatabase> {
    let motion = bvh::parse(text.as_bytes(), "synthetic.bvh", &Default::default()).unwrap();
    let s = motion.skeleton().clone();
    let arm = s.joint("RightArm").unwrap();
    let fore = s.joint("RightForeArm").unwrap();
    let mut poses = Vec::new();
    for i in 0..60 {
        let mut pose = motion.pose(0);
        let a = i as f64 * 0.37;
        pose.rotations[arm] = DQuat::from_euler(
            glam::EulerRot::ZXY,
            a.sin() * 1.2,
            (a * 0.7).cos(),
            0.3 * a.sin(),
        );
        pose.rotations[fore] = DQuat::from_rotation_y(0.8 * (a * 1.3).sin().abs());
        poses.push(pose);
    }
    let swung = posefield_core::Motion::from_poses(s.clone(), 1.0 / 30.0, &poses).unwrap();
    let mut builder = Builder::new(BuildSettings::default(), &s).unwrap();
    let source = SourceClip::of("synthetic.bvh", "ab".repeat(32), &swung);
    builder.add(0, &swung, source).unwrap();
    Arc::new(builder.finish().unwrap())
}

fn arm_db() -> Arc<PoseDatabase> {
    db_from(&std::fs::read_to_string(data("arm_yup_cm.bvh")).unwrap())
}

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn jitter(rng: &mut u64) -> DVec3 {
    DVec3::new(lcg(rng) - 0.5, lcg(rng) - 0.5, lcg(rng) - 0.5)
}

#[test]
fn jacobian_matches_finite_differences() {
    let db = arm_db();
    let solver = Solver::new(db.clone(), SolverSettings::default()).unwrap();
    let chain = solver.chain().clone();
    let s = db.skeleton();
    let mut rng = 7u64;
    let mut translations = s.offsets().to_vec();
    translations[s.roles().root] = DVec3::ZERO;
    for _ in 0..20 {
        let mut rotations: Vec<DQuat> = (0..s.len())
            .map(|_| {
                math::exp(
                    DVec3::new(
                        lcg(&mut rng) - 0.5,
                        lcg(&mut rng) - 0.5,
                        lcg(&mut rng) - 0.5,
                    ) * 2.0,
                )
            })
            .collect();
        rotations[s.roles().root] = DQuat::IDENTITY;
        let mut world = vec![Transform::IDENTITY; s.len()];
        world_from_joints(s.parents(), &rotations, &translations, &mut world);
        let base = world[chain.base];
        let blocks = chain.jacobian(&base, &rotations);
        let effector = |rot: &[DQuat]| {
            let mut w = vec![Transform::IDENTITY; s.len()];
            world_from_joints(s.parents(), rot, &translations, &mut w);
            w[chain.effector].translation
        };
        let p0 = effector(&rotations);
        let h = 1e-6;
        for (k, &j) in chain.joints.iter().enumerate() {
            for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
                // A root-space rotation h about `axis` at joint j, expressed locally.
                let parent = world[s.parent(j).unwrap()].rotation;
                let mut moved = rotations.clone();
                moved[j] = math::exp(parent.conjugate() * axis * h) * rotations[j];
                let numeric = (effector(&moved) - p0) / h;
                let analytic = blocks[k] * axis;
                assert!(
                    (numeric - analytic).length() < 1e-4 * (1.0 + analytic.length()),
                    "{numeric} vs {analytic}"
                );
            }
        }
    }
}

#[test]
fn tracks_reachable_targets_to_tolerance() {
    let db = arm_db();
    for method in [Method::Apf, Method::Dls] {
        // The arm clip shows little of an arm's range: the limits it teaches would (rightly)
        // keep the hand from some of these targets. This test is about the IK's accuracy.
        let mut solver = Solver::new(db.clone(), {
            let mut settings = SolverSettings::of(method);
            settings.step.limits = false;
            settings
        })
        .unwrap();
        let start = solver.effector_position();
        for f in 0..120 {
            let t = f as f64 / 30.0;
            let target =
                start + DVec3::new(10.0 * t.sin(), 8.0 * (2.0 * t).sin(), 6.0 * t.cos() - 6.0);
            let solution = solver.step(target, None).unwrap();
            assert!(
                solution.reached && solution.residual_cm < 0.01,
                "{method:?} frame {f}: {solution:?}"
            );
        }
    }
}

/// A tracker that jumps (lost and found again: faster than any body moves) is met in the step it
/// lands, not trailed for frames under the joint speed limit; a fast target that did not jump
/// keeps the limit (regression: a controller found again 69 cm away, CMU 003_02, was missed by
/// up to 71 cm for 8 frames).
#[test]
fn a_tracker_that_jumps_is_met_in_the_step_it_lands() {
    let db = arm_db();
    let mut settings = SolverSettings::of(Method::Apf);
    settings.rig.frame_time_s = 1.0 / 120.0;
    let limit = (settings.step.max_joint_speed_deg_s * settings.rig.frame_time_s).to_radians();
    let mut solver = Solver::new(db, settings).unwrap();
    let (start, root) = (solver.effector_position(), solver.root());
    let stored = solver.stored_effector_positions().to_vec();
    let far = stored
        .iter()
        .map(|p| root.point(*p))
        .max_by(|a, b| (*a - start).length().total_cmp(&(*b - start).length()))
        .unwrap();
    // Beyond 2000 cm/s (16.7 cm a step at 120 Hz): a jump.
    assert!((far - start).length() > 25.0, "{}", (far - start).length());
    let turned = |solver: &mut Solver, target: DVec3| {
        solver.reset(None).unwrap();
        for _ in 0..5 {
            solver.step(start, None).unwrap();
        }
        let before = solver.root_space_rotations().to_vec();
        let solution = solver.step(target, None).unwrap();
        let after = solver.root_space_rotations();
        let most = before
            .iter()
            .zip(after)
            .map(|(a, b)| math::angle_between(*a, *b))
            .fold(0.0, f64::max);
        (solution, most)
    };
    let (jumped, _) = turned(&mut solver, far);
    assert!(jumped.residual_cm < 0.5, "{jumped:?}");
    // 10 cm a step (1200 cm/s) is fast, not a jump: no joint turns faster than the limit.
    let near = start + (far - start).normalize() * 10.0;
    let (_, most) = turned(&mut solver, near);
    assert!(most <= limit * (1.0 + 1e-9), "{most} > {limit}");
}

#[test]
fn out_of_reach_gets_close_and_settles_without_flailing() {
    let db = arm_db();
    let mut solver = Solver::new(db.clone(), SolverSettings::default()).unwrap();
    let root = solver.root();
    let far = root.translation + DVec3::new(-500.0, 30.0, 40.0);
    let mut last = solver.root_space_rotations().to_vec();
    let mut change = Vec::new();
    for _ in 0..90 {
        let solution = solver.step(far, None).unwrap();
        assert!(!solution.reached && solution.residual_cm.is_finite());
        let now = solver.root_space_rotations().to_vec();
        change.push(
            now.iter()
                .zip(&last)
                .map(|(a, b)| math::angle_between(*a, *b))
                .fold(0.0, f64::max),
        );
        last = now;
    }
    // It reaches toward the target (the hand is farther out than at rest) and comes to rest.
    let hand = solver.effector_position();
    assert!((far - hand).length() < (far - root.translation).length() - 40.0);
    assert!(
        change[80..].iter().all(|&c| c < 1e-3),
        "still moving: {:?}",
        &change[80..]
    );
}

#[test]
fn bad_input_is_an_error_and_changes_nothing() {
    let db = arm_db();
    let mut solver = Solver::new(db.clone(), SolverSettings::default()).unwrap();
    let before = solver.root_space_rotations().to_vec();
    for target in [
        DVec3::new(f64::NAN, 0.0, 0.0),
        DVec3::new(0.0, f64::INFINITY, 0.0),
        DVec3::splat(1e12),
    ] {
        assert!(matches!(
            solver.step(target, None),
            Err(Error::InvalidInput(_))
        ));
    }
    let bad_root = Transform::new(DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0), DVec3::ZERO);
    assert!(matches!(
        solver.step(DVec3::ZERO, Some(bad_root)),
        Err(Error::InvalidInput(_))
    ));
    let nan_root = Transform::new(DQuat::IDENTITY, DVec3::new(f64::NAN, 0.0, 0.0));
    assert!(matches!(
        solver.step(DVec3::ZERO, Some(nan_root)),
        Err(Error::InvalidInput(_))
    ));
    assert_eq!(solver.root_space_rotations(), &before[..]);
    let mut unknown = SolverSettings::default();
    unknown.rig.effector = Some("left_hand".into());
    let err = Solver::new(db.clone(), unknown).err().unwrap().to_string();
    assert!(
        err.contains("not in this database") && err.contains("effectors are: right_hand"),
        "{err}"
    );
    let mut typo = SolverSettings::default();
    typo.rig.effector = Some("Hnad".into());
    assert!(Solver::new(db, typo)
        .err()
        .unwrap()
        .to_string()
        .contains("'Hnad'"));
}

#[test]
fn a_zero_length_arm_is_handled() {
    let text = std::fs::read_to_string(data("arm_yup_cm.bvh")).unwrap();
    let text = text
        .replace("OFFSET -30 0 0", "OFFSET 0 0 0")
        .replace("OFFSET -25 0 0", "OFFSET 0 0 0");
    let db = db_from(&text);
    let mut solver = Solver::new(db, SolverSettings::default()).unwrap();
    let start = solver.effector_position();
    for f in 0..60 {
        let target = start + DVec3::new(f as f64, -(f as f64), 3.0);
        let solution = solver.step(target, None).unwrap();
        assert!(solution.residual_cm.is_finite());
        assert!(solver
            .root_space_rotations()
            .iter()
            .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-9));
    }
}

#[test]
fn a_million_random_steps_stay_valid() {
    let db = arm_db();
    let steps: usize = std::env::var("POSEFIELD_STRESS_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let mut rng = 12345u64;
    let per_method = steps / 3;
    for method in [Method::Apf, Method::Dls, Method::Nearest] {
        let mut solver = solver_of(&db, method);
        let home = solver.root().translation;
        let mut target = home;
        let mut checked_limits = 0;
        let mut aims = Aims::default();
        for i in 0..per_method {
            // Every other thousand steps the hand is also asked for a random orientation,
            // changing now and then.
            let oriented = (i / 1000) % 2 == 1;
            if !oriented {
                aims.orientations.clear();
            } else if aims.orientations.is_empty() || lcg(&mut rng) < 0.02 {
                let axis = jitter(&mut rng).try_normalize().unwrap_or(DVec3::X);
                let goal = DQuat::from_axis_angle(axis, lcg(&mut rng) * 6.0);
                aims.orientations = vec![Some((goal, 1.0))];
            }
            // Wander, jump now and then, go far out of reach or through the body.
            let r = lcg(&mut rng);
            target = match r {
                r if r < 0.01 => home + jitter(&mut rng) * 2000.0,
                r if r < 0.05 => home + jitter(&mut rng) * 40.0,
                _ => target + jitter(&mut rng) * 6.0,
            };
            let root = (i % 500 == 0).then(|| {
                let axis = DVec3::new(lcg(&mut rng), 1.0, lcg(&mut rng)).normalize();
                Transform::new(
                    DQuat::from_axis_angle(axis, lcg(&mut rng) * 6.0),
                    home + jitter(&mut rng) * 100.0,
                )
            });
            let input = root.map_or(RootInput::Keep, RootInput::Given);
            let solution = solver.step_aimed(&[target], &aims, input).unwrap();
            assert!(solution.residual_cm.is_finite(), "{method:?} step {i}");
            assert!(
                solution.orientation_error_deg.is_finite(),
                "{method:?} step {i}"
            );
            if i % 997 == 0 {
                let ok = solver
                    .root_space_rotations()
                    .iter()
                    .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-9);
                assert!(
                    ok,
                    "{method:?} step {i}: a rotation is not a unit quaternion"
                );
                // Within the learned joint limits, however far or wild the target, but where
                // they yielded to meet it (a body reaches there).
                let excess = solver.limit_excess_deg();
                assert!(
                    excess <= posefield_core::limits::VIOLATION_DEG || solution.reached,
                    "{method:?} step {i}: a joint {excess}° outside its limits, the target missed ({solution:?}, {:.1} from home, oriented {oriented})", (target - home).length()
                );
                checked_limits += 1;
            }
        }
        assert!(solver
            .root_space_rotations()
            .iter()
            .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-9));
        assert!(checked_limits > 0 || per_method == 0);
    }
}

#[test]
fn bad_orientations_are_errors_and_leave_the_pose_valid() {
    let db = arm_db();
    let mut solver = solver_of(&db, Method::Apf);
    let target = solver.effector_position();
    let bad = [
        (DQuat::from_xyzw(0.0, 0.0, 0.0, 2.0), "unit quaternion"),
        (DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0), "unit quaternion"),
    ];
    for (q, says) in bad {
        let aims = Aims {
            orientations: vec![Some((q, 1.0))],
            look_at: None,
        };
        let e = solver
            .step_aimed(&[target], &aims, RootInput::Keep)
            .unwrap_err();
        assert!(e.to_string().contains(says), "{e}");
    }
    let two = Aims {
        orientations: vec![None, None],
        look_at: None,
    };
    let e = solver
        .step_aimed(&[target], &two, RootInput::Keep)
        .unwrap_err();
    assert!(e.to_string().contains("2 orientations given for 1"), "{e}");
    // A look-at point at the head has no direction: an error, not a NaN.
    let head = solver.gaze().unwrap().joint;
    let full = solver.character().body().full_joints()[head];
    let rig = solver.character().skeleton().clone();
    let eye = solver
        .pose()
        .positions(&rig, posefield_core::pose::Space::World)[full];
    let look = Aims {
        orientations: Vec::new(),
        look_at: Some(eye),
    };
    let e = solver
        .step_aimed(&[target], &look, RootInput::Keep)
        .unwrap_err();
    assert!(e.to_string().contains("no direction"), "{e}");
    // The look_at_joint setting picks another joint (a role name).
    let mut no_head = SolverSettings::default();
    no_head.rig.look_at_joint = Some("left_toe".into());
    let toe = Solver::new(db.clone(), no_head).unwrap();
    assert_ne!(toe.gaze().unwrap().joint, head);
    assert!(solver
        .root_space_rotations()
        .iter()
        .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-9));
}
