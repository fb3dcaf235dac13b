//! One step, top to bottom. Read this file first: every stage it calls is a function over the
//! same four things.
//!
//! - the [`Rig`] (read only, shared by every character of a database and character);
//! - the character's [`State`] (its pose and root, what the step changes and keeps);
//! - the [`StepFrame`] (the step's targets, goals and look-at point in every space, built once
//!   at its start);
//! - [`Work`], the scratch a stage fills and reads within the step (candidates, weights,
//!   forward kinematics, the IK's matrices), lent by the caller (a thread in a crowd).
//!
//! `apf`: **settle** the root input and remember the targets, in a free root's step carry the
//! anchor with the head, **retrieve** the stored poses near the targets, **weigh** them (their
//! importance), in a free root's step fit the anchor to them, **attract** every joint toward
//! their blend, **reach** (the IK makes the effectors meet the targets under the joint speed
//! limits, given the learned limits as a projector), and in full-body mode **carry** the body
//! on its legs. `dls` only reaches; `nearest` takes the nearest stored pose. The look-at turns
//! the chest before the reach and the neck and head after it.

use glam::{DQuat, DVec3};

use super::context::{Scratch, Solution, Step, Work};
use super::frame::StepFrame;
use super::ik::chain::{Chain, ChainGoal};
use super::ik::tasks::RootFreedom;
use super::ik::{IkParams, IkReport};
use super::input::StepInput;
use super::rig::Rig;
use super::settings::{Method, StepSettings};
use super::speed::SpeedBudget;
use super::state::State;
use super::within_limits::Moved;
use super::{attract, carry, free_root, heading, look_at, matching, reach, retrieve, settle};
use crate::error::Result;
use crate::pose::Transform;

/// One time step of a character of `rig` (its `state`) under `settings`, as `input` asks (one
/// target per effector, world space, rig units; the aims; what the root does), on `scratch`
/// (any, lent: a step reads none of it before writing it). The input's lengths and values are
/// checked already ([`StepInput`]); what depends on the character (a look-at point at its head)
/// is checked here, before the state moves: an error leaves it as it was.
///
/// ```
/// # use std::sync::Arc;
/// # use glam::DVec3;
/// # use posefield_core::{io::bvh, offline::{Builder, BuildSettings, SourceClip}};
/// # use posefield_core::solver::{self, Aims, Rig, RootInput, Scratch, SolverSettings, State, StepInput};
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh");
/// # let motion = bvh::read(path, &Default::default()).unwrap();
/// # let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
/// # builder.add(0, &motion, SourceClip::of("a.bvh", "00".repeat(32), &motion)).unwrap();
/// let db = Arc::new(builder.finish().unwrap());
/// let settings = SolverSettings::default();
/// let character = Arc::new(db.character().clone());
/// let rig = Rig::new(db, character, &settings.rig).unwrap();
/// let (mut state, mut scratch) = (State::new(&rig), Scratch::default());
/// let hand = state.effector_positions(&rig)[0];
/// let input = StepInput::new(1, &[hand + DVec3::new(0.0, 10.0, 5.0)], &Aims::default(), RootInput::Keep).unwrap();
/// let solution = solver::step(&rig, &settings.step, &mut state, &mut scratch, &input).unwrap();
/// assert!(solution.residual_cm < 0.01);
/// ```
pub fn step(
    rig: &Rig,
    settings: &StepSettings,
    state: &mut State,
    scratch: &mut Scratch,
    input: &StepInput,
) -> Result<Solution> {
    check(rig, state, input)?;
    let (targets, aims) = (input.targets(), input.aims());
    let Scratch { frame, work } = scratch;
    work.frames
        .resize(rig.skeleton().len(), Transform::IDENTITY);
    let placed = settle::place_root(rig, settings, state, input.root());
    settle::remember(rig, settings, state, targets, &mut frame.history);
    if let (Some(h), true) = (&rig.heading, placed.free_anchor) {
        heading::observe(rig, h, state, targets, &aims.orientations);
    }
    let matched = match (&rig.matcher, placed.free_anchor) {
        (Some(m), true) => matching::place(rig, m, state, targets, &aims.orientations),
        _ => false,
    };
    let root_matched = matched && matching::ROOT_FROM_MATCH;
    if placed.free_anchor && !root_matched {
        free_root::carry_anchor(rig, state);
    }
    frame.fill(
        rig,
        settings,
        state,
        (targets, aims),
        (placed.solve_root, placed.free_anchor),
    );
    let step = Step {
        rig,
        settings,
        budget: SpeedBudget::new(
            settings,
            rig.settings.frame_time_s,
            state.fresh,
            settle::target_motion(rig, state, root_matched),
        ),
    };
    if let (Some(point), Method::Dls) = (frame.look, settings.method) {
        look_at::with_chest(&step, state, frame, point);
    }
    let (mut solution, reached_at) = match settings.method {
        Method::Nearest => (nearest(&step, state, frame, work), None),
        Method::Dls => dls(&step, state, frame, work),
        Method::Apf => (
            apf(&step, state, frame, work, (matched, root_matched)),
            None,
        ),
    };
    if let (true, Some(m), false) = (matched, &rig.matcher, settings.method == Method::Apf) {
        matching::set_legs(rig, m, state, &mut work.frames);
    }
    if let Some(point) = frame.look {
        look_at::with_neck(&step, state, frame, point);
    }
    state.fresh = false;
    // Where the reach left the single effector, unless a later stage moved the body since.
    let reached_at = reached_at.filter(|_| frame.look.is_none() && !matched);
    measure(rig, state, frame, (targets, reached_at), &mut solution);
    if let Some(point) = aims.look_at {
        solution.look_at_error_deg = look_at::error_deg(rig, state, point)?;
    }
    Ok(solution)
}

/// The potential field's step: retrieve, weigh, (fit the free anchor), attract, (turn the
/// chest), reach, carry.
fn apf(
    step: &Step,
    state: &mut State,
    frame: &mut StepFrame,
    work: &mut Work,
    (matched, root_matched): (bool, bool),
) -> Solution {
    work.root_turned = false;
    work.may_turn = frame.free_anchor && !root_matched;
    let radius = step
        .rig
        .kernel_radius(step.settings, frame.root_targets.len());
    let radius = retrieve::retrieve(step, frame, work, radius);
    retrieve::weigh(step, state, frame, work, radius);
    if frame.free_anchor && !root_matched {
        free_root::follow_anchor(step.rig, state, frame, &work.weights);
        free_root::turn_anchor(step.rig, state, frame);
    }
    attract::attract(step, state, frame, work);
    if let (true, Some(m)) = (matched, &step.rig.matcher) {
        matching::set_legs(step.rig, m, state, &mut work.frames);
    }
    if let Some(point) = frame.look {
        look_at::with_chest(step, state, frame, point);
    }
    let how = reach::Reach::of(step, frame, work);
    let mut report = reach::reach(step, state, frame, work, how);
    // The reach ended within the joint limits (see `Projector::solve`).
    if frame.solve_root && !step.rig.legs.is_empty() {
        report = carry::carry(step, state, frame, work, report);
    }
    if work.root_turned {
        free_root::keep_turn(step.rig, state, frame);
    }
    Solution {
        iterations: report.iterations,
        candidates: work.weights.len(),
        ..Default::default()
    }
}

/// Classical damped least squares on the effector chains; the rest of the body stays at the
/// neutral pose. With one effector, also where its chain left it (anchor space).
fn dls(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    work: &mut Work,
) -> (Solution, Option<DVec3>) {
    let (report, reached_at) = match &step.rig.single {
        Some(single) => {
            let (report, at) = dls_chain(step, state, frame, &single.arm, &mut work.kept);
            (report, Some(at))
        }
        None => (dls_stacked(step, state, frame, work), None),
    };
    let solution = Solution {
        iterations: report.iterations,
        ..Default::default()
    };
    (solution, reached_at)
}

/// One effector: DLS on its chain (the arm: clavicle to hand) within the limits; the report,
/// and the effector's position after it (anchor space: the chain's forward kinematics from its
/// base, which the solve does not move).
fn dls_chain(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    arm: &Chain,
    kept: &mut Vec<DQuat>,
) -> (IkReport, DVec3) {
    let base = state.in_anchor(step.rig, arm.base);
    let params = IkParams {
        max_error_step: arm.error_step(),
        ..step.ik_params()
    };
    let goal = ChainGoal {
        position: frame.targets[0],
        orientation: frame.goal(0),
    };
    // Nothing else moves in a dls step (after a reset, anything may have).
    let moved = Moved {
        joints: &arm.joints,
        turning: &frame.turning,
        others: state.fresh,
    };
    let iterations = params.max_iterations;
    let report = step
        .limits()
        .solve(state, (iterations, moved), kept, |s, n| {
            let params = params.with_iterations(n);
            arm.solve(&base, &mut s.rotations, goal, &params, &[], |_| 1.0)
        });
    (report, arm.effector_position(&base, &state.rotations))
}

/// Several effectors: one stacked DLS solve of their chains' joints within the limits.
fn dls_stacked(step: &Step, state: &mut State, frame: &StepFrame, work: &mut Work) -> IkReport {
    let rig = step.rig;
    let params = step.ik_params();
    // The chains' joints, with the effectors that turn for their orientations (set once a step,
    // see `StepFrame::settle_goals`).
    let joints = match frame.turning.is_empty() {
        true => &rig.dls_joints,
        false => &frame.turning_joints,
    };
    // Nothing else moves in a dls step (after a reset, anything may have).
    let moved = Moved {
        joints: &joints.joints,
        turning: &frame.turning,
        others: state.fresh,
    };
    let Work {
        stack: (tasks, _),
        travel: unlimited,
        tasks: tasks_scratch,
        kept,
        ..
    } = work;
    reach::effector_tasks(rig, frame, tasks);
    unlimited.clear();
    unlimited.resize(joints.joints.len(), f64::INFINITY);
    let freedom = RootFreedom::default();
    let targets = &frame.targets;
    let iterations = params.max_iterations;
    step.limits()
        .solve(state, (iterations, moved), kept, |s, n| {
            let params = params.with_iterations(n);
            let problem = reach::problem(rig, tasks, targets, joints, unlimited, freedom, &params);
            reach::solve_tasks(rig, s, problem, tasks_scratch)
        })
}

/// The stored pose whose effectors are nearest the targets; no IK.
fn nearest(step: &Step, state: &mut State, frame: &StepFrame, work: &mut Work) -> Solution {
    let field = &step.rig.field;
    let out = &mut work.candidates;
    field.index.neighbourhood(&frame.root_targets, 0.0, 1, out);
    let Some(&best) = out.first() else {
        return Solution::default();
    };
    let stored = field.stored.row(best.pose as usize);
    for &j in &field.moved {
        state.rotations[j] = stored[j].normalize();
    }
    // Stored poses are inside the limits they taught, to rounding.
    step.limits().project(&mut state.rotations);
    Solution {
        candidates: 1,
        ..Default::default()
    }
}

/// The checks that depend on the character, before anything moves: the input is for this
/// rig's effectors, its look-at point away from the head.
pub(super) fn check(rig: &Rig, state: &State, input: &StepInput) -> Result<()> {
    let effectors = rig.effectors.joints.len();
    if input.targets().len() != effectors {
        return Err(crate::error::Error::invalid(format!(
            "{} targets given for {effectors} effectors",
            input.targets().len(),
        )));
    }
    input.aims().check(effectors)?;
    if let Some(point) = input.aims().look_at {
        look_at::error_deg(rig, state, point)?;
    }
    Ok(())
}

/// Residuals of every effector, and the summary: the largest, whether all were met, the
/// largest orientation error. `reached_at`: the first effector's position when known already
/// (anchor space), else the body's forward kinematics find it.
fn measure(
    rig: &Rig,
    state: &mut State,
    frame: &StepFrame,
    (targets, reached_at): (&[DVec3], Option<DVec3>),
    solution: &mut Solution,
) {
    let world_from_root = state.world_from_root();
    let cm = rig.cm();
    for (k, t) in targets.iter().enumerate() {
        let e = rig.effectors.joints[k];
        let at = match reached_at.filter(|_| k == 0) {
            Some(at) => state.anchor.point(at),
            None => state.transform_of(rig, world_from_root, e).translation,
        };
        state.residuals_cm[k] = (at - *t).length() * cm;
    }
    solution.residual_cm = state.residuals_cm.iter().copied().fold(0.0, f64::max);
    solution.reached = solution.residual_cm <= 0.5;
    solution.orientation_error_deg = orientation_error_deg(rig, state, frame);
}

/// The largest angle between an effector's rotation and its goal now, degrees (0 without
/// goals).
fn orientation_error_deg(rig: &Rig, state: &State, frame: &StepFrame) -> f64 {
    let mut largest: f64 = 0.0;
    for (k, &e) in rig.effectors.joints.iter().enumerate() {
        if let Some(goal) = frame.goal(k) {
            let at = state.in_anchor(rig, e).rotation;
            largest = largest.max(goal.error(at).length());
        }
    }
    largest.to_degrees()
}
