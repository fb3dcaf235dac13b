//! A step allocates nothing once its buffers have grown: every method, one effector and three
//! in full body with the free root, orientations and a look-at point, and the results written
//! into the caller's buffers. Counted by allocation-counter's global allocator.

#[path = "../benches/common/mod.rs"]
mod common;

use std::sync::Arc;

use glam::{DQuat, DVec3};
use posefield_core::offline::BuildSettings;
use posefield_core::pose::{Space, Transform};
use posefield_core::solver::{
    self, FlatRoot, FlatStep, Method, Rig, Scratch, SolverSettings, State, StepInput,
};
use posefield_core::PoseDatabase;

/// Allocations `f` makes (allocation-counter's global allocator counts them).
fn allocations(f: impl FnOnce()) -> u64 {
    allocation_counter::measure(f).count_total
}

#[test]
fn the_counter_counts() {
    assert_eq!(allocations(|| drop(vec![1u8; 10])), 1);
}

fn database(effectors: &[&str]) -> Option<Arc<PoseDatabase>> {
    let clips = common::library_clips()?;
    let clips: Vec<_> = clips.into_iter().step_by(12).collect();
    let settings = BuildSettings {
        effectors: effectors.iter().map(|e| e.to_string()).collect(),
        ..Default::default()
    };
    Some(Arc::new(common::build(&clips, settings)))
}

/// A character stepping along a circle around where its effectors start: `frames` steps, each
/// of `flat`'s shape (targets moved, orientations and look-at as given).
struct Walk {
    rig: Rig,
    settings: solver::StepSettings,
    state: State,
    scratch: Scratch,
    input: StepInput,
    start: Vec<DVec3>,
}

impl Walk {
    fn new(db: &Arc<PoseDatabase>, settings: SolverSettings) -> Walk {
        let character = Arc::new(db.character().clone());
        let rig = Rig::new(db.clone(), character, &settings.rig).unwrap();
        let state = State::new(&rig);
        let start = state.effector_positions(&rig);
        Walk {
            rig,
            settings: settings.step,
            state,
            scratch: Scratch::default(),
            input: StepInput::default(),
            start,
        }
    }

    /// Step `f` with orientations (4 per effector) and a look-at point if given.
    fn step(&mut self, f: usize, orientations: &[f64], look_at: &[f64]) {
        let t = f as f64 / 30.0;
        let offset = DVec3::new(12.0 * t.cos(), 8.0 * (2.0 * t).sin(), 6.0 * t.sin());
        let mut targets = [0.0; 9];
        for (k, p) in self.start.iter().enumerate() {
            targets[3 * k..3 * k + 3].copy_from_slice(&(*p + offset).to_array());
        }
        let flat = FlatStep {
            targets: &targets[..3 * self.start.len()],
            orientations,
            look_at,
            root: FlatRoot::Keep,
            ..FlatStep::default()
        };
        self.input.read(self.start.len(), &flat).unwrap();
        let (rig, settings) = (&self.rig, &self.settings);
        solver::step(
            rig,
            settings,
            &mut self.state,
            &mut self.scratch,
            &self.input,
        )
        .unwrap();
    }
}

/// Steps `walk` along its path once to grow its buffers, then counts the allocations of the
/// same path stepped again and of the results' into buffers of the caller's.
fn steady_allocations(walk: &mut Walk, orientations: &[f64], look_at: &[f64]) -> u64 {
    for f in 0..180 {
        walk.step(f, orientations, look_at);
    }
    let joints = walk.rig.character().skeleton().len();
    let mut rotations = vec![DQuat::IDENTITY; joints];
    let mut translations = vec![DVec3::ZERO; joints];
    let mut transforms = vec![Transform::IDENTITY; joints];
    allocations(|| {
        for f in 0..180 {
            walk.step(f, orientations, look_at);
            let pose = (&mut rotations[..], &mut translations[..]);
            let (rig, state) = (&walk.rig, &walk.state);
            state
                .transforms_into(rig, Space::World, pose, &mut transforms)
                .unwrap();
        }
    })
}

#[test]
fn one_effector_steps_allocate_nothing() {
    let Some(db) = database(&["right_hand"]) else {
        return;
    };
    let hand = [0.0, 0.0, 0.0, 1.0];
    for method in Method::ALL {
        let mut walk = Walk::new(&db, SolverSettings::of(method));
        assert_eq!(steady_allocations(&mut walk, &[], &[]), 0, "{method:?}");
        let mut walk = Walk::new(&db, SolverSettings::of(method));
        let look = (walk.start[0] + DVec3::new(0.0, 60.0, 100.0)).to_array();
        let n = steady_allocations(&mut walk, &hand, &look);
        assert_eq!(n, 0, "{method:?}, oriented and looking");
    }
}

#[test]
fn a_free_root_three_point_step_allocates_nothing() {
    let Some(db) = database(&["head", "right_hand", "left_hand"]) else {
        return;
    };
    for (method, matching) in [Method::Apf, Method::Dls]
        .into_iter()
        .flat_map(|m| [(m, false), (m, true)])
    {
        let mut settings = SolverSettings::of(method);
        settings.rig.effectors = vec!["head".into(), "right_hand".into(), "left_hand".into()];
        settings.rig.full_body = true;
        settings.rig.motion_matching = matching;
        settings.step.free_root = true;
        let mut walk = Walk::new(&db, settings);
        let rotations = [0.0, 0.0, 0.0, 1.0].repeat(3);
        let n = steady_allocations(&mut walk, &rotations, &[]);
        assert_eq!(n, 0, "{method:?}, motion matching {matching}");
    }
}
