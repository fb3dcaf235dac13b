//! One step, top to bottom. Read this file first: every stage it calls is a function over the
//! same four things.
//!
//! - the [`Rig`] (read only, shared by every character of a database and character);
//! - the character's [`State`] (its pose and root, what the step changes and keeps);
//! - the [`StepFrame`] (the step's targets, goals and look-at point in every space, built once
//!   at its start);
//! - [`Work`], the scratch a stage fills and reads within the step (candidates, weights,
//!   forward kinematics, the IK's matrices), lent by the thread in a crowd.
//!
//! `apf`: **retrieve** the stored poses near the targets, **weigh** them (their importance),
//! in a free root's step fit the anchor to them, **attract** every joint toward their blend,
//! **reach** (the IK makes the effectors meet the targets under the joint speed limits, given
//! the learned limits as a projector), and in full-body mode **carry** the body on its legs.
//! `dls` only reaches; `nearest` takes the nearest stored pose. The look-at turns the chest
//! before the reach and the neck and head after it.

use glam::DVec3;

use super::aims::Aims;
use super::frame::StepFrame;
use super::ik::chain::ChainGoal;
use super::ik::tasks::{RootFreedom, Task, TaskScratch};
use super::ik::IkParams;
use super::rig::Rig;
use super::root::RootInput;
use super::speed::SpeedBudget;
use super::state::State;
use super::within_limits::{Moved, Projector};
use super::{attract, carry, free_root, look_at, reach, retrieve};
use super::{check_vector, Method, Solution, SolverSettings};
use crate::database::Candidate;
use crate::error::{Error, Result};
use crate::field::importance::Weighted;
use crate::pose::Transform;

/// What every stage of a step reads and none changes: the rig, the character's settings and
/// the step's speed budget.
#[derive(Clone, Copy)]
pub(super) struct Step<'a> {
    pub(super) rig: &'a Rig,
    pub(super) settings: &'a SolverSettings,
    pub(super) budget: SpeedBudget,
}

impl<'a> Step<'a> {
    /// The learned limits as this step holds them.
    pub(super) fn limits(&self) -> Projector<'a> {
        Projector::of(self.rig, self.settings)
    }

    /// The IK's parameters.
    pub(super) fn ik_params(&self) -> IkParams {
        self.rig.ik_params(self.settings)
    }
}

/// What a stage fills and reads within one step (never read before it is written, so a thread
/// can lend its own to every character it steps).
#[derive(Default)]
pub(super) struct Work {
    /// Forward kinematics: one transform per body joint.
    pub(super) frames: Vec<Transform>,
    pub(super) candidates: Vec<Candidate>,
    /// The candidates' importance.
    pub(super) weights: Vec<Weighted>,
    /// The body's shape-joint positions now (what the importance compares).
    pub(super) shape: Vec<DVec3>,
    /// How far each IK joint may still turn this step.
    pub(super) travel: Vec<f64>,
    /// The step's stacked tasks and their targets (anchor space).
    pub(super) stack: (Vec<Task>, Vec<DVec3>),
    pub(super) tasks: TaskScratch,
    /// The candidates' blend per joint.
    pub(super) blend: Vec<glam::DQuat>,
    /// The body joints' root-space rotations (the limits' scratch).
    pub(super) model: Vec<glam::DQuat>,
}

/// A step's scratch: its frame and its work.
#[derive(Default)]
pub(super) struct Scratch {
    pub(super) frame: StepFrame,
    pub(super) work: Work,
}

/// One time step of a character of `rig` under `settings` toward one target per effector
/// (world space, rig units), meeting `aims` too. Every input is checked before the state moves:
/// an error leaves it as it was.
pub(super) fn step(
    rig: &Rig,
    settings: &SolverSettings,
    state: &mut State,
    scratch: &mut Scratch,
    targets: &[DVec3],
    aims: &Aims,
    root: RootInput,
) -> Result<Solution> {
    check(rig, state, targets, aims)?;
    let Scratch { frame, work } = scratch;
    work.frames
        .resize(rig.skeleton().len(), Transform::IDENTITY);
    frame.begin(rig, settings, state, targets, aims, root)?;
    let step = Step {
        rig,
        settings,
        budget: SpeedBudget::new(settings, state.fresh),
    };
    if let (Some(point), Method::Dls) = (frame.look, settings.method) {
        look_at::with_chest(&step, state, frame, point);
    }
    let mut solution = match settings.method {
        Method::Nearest => nearest(&step, state, frame),
        Method::Dls => dls(&step, state, frame, work),
        Method::Apf => apf(&step, state, frame, work),
    };
    if let Some(point) = frame.look {
        look_at::with_neck(&step, state, frame, point);
    }
    state.fresh = false;
    measure(rig, state, frame, targets, &mut solution);
    if let Some(point) = aims.look_at {
        solution.look_at_error_deg = look_at::error_deg(rig, state, point)?;
    }
    Ok(solution)
}

/// The potential field's step: retrieve, weigh, (fit the free anchor), attract, (turn the
/// chest), reach, carry.
fn apf(step: &Step, state: &mut State, frame: &mut StepFrame, work: &mut Work) -> Solution {
    let radius = step
        .rig
        .kernel_radius(step.settings, frame.root_targets.len());
    let radius = retrieve::retrieve(step, frame, work, radius);
    retrieve::weigh(step, state, frame, work, radius);
    if frame.free_anchor {
        free_root::follow_anchor(step.rig, step.settings, state, frame, &work.weights);
    }
    attract::attract(step, state, frame, work);
    if let Some(point) = frame.look {
        look_at::with_chest(step, state, frame, point);
    }
    let how = reach::Reach::of(step, frame, work);
    let mut report = reach::reach(step, state, frame, work, how);
    // The reach ended within the joint limits (see `Projector::solve`).
    if frame.solve_root && !step.rig.legs.is_empty() {
        report = carry::carry(step, state, frame, work, report);
    }
    Solution {
        iterations: report.iterations,
        candidates: work.weights.len(),
        ..Default::default()
    }
}

/// Classical damped least squares on the effector chains; the rest of the body stays at the
/// neutral pose.
fn dls(step: &Step, state: &mut State, frame: &StepFrame, work: &mut Work) -> Solution {
    let rig = step.rig;
    let params = step.ik_params();
    // The chains' joints, with the effectors that turn for their orientations (set once a step,
    // see `StepFrame::settle_goals`).
    let task_joints = match frame.turning.is_empty() {
        true => &rig.dls_joints,
        false => &frame.turning_joints,
    };
    let joints = match &rig.single {
        Some(single) => &single.arm.joints,
        None => &task_joints.joints,
    };
    // Nothing else moves in a dls step (after a reset, anything may have).
    let moved = Moved {
        joints,
        turning: &frame.turning,
        others: state.fresh,
    };
    let limits = step.limits();
    let iterations = params.max_iterations;
    let report = match &rig.single {
        Some(single) => {
            let arm = &single.arm;
            let base = state.in_anchor(rig, arm.base);
            let params = IkParams {
                max_error_step: arm.error_step(),
                ..params
            };
            let goal = ChainGoal {
                position: frame.targets[0],
                orientation: frame.goal(0),
            };
            limits.solve(state, iterations, moved, |s, n| {
                let params = params.with_iterations(n);
                arm.solve(&base, &mut s.rotations, goal, &params, &[], |_| 1.0)
            })
        }
        None => {
            let tasks = reach::effector_tasks(rig, frame);
            let joints = task_joints;
            let unlimited = vec![f64::INFINITY; joints.joints.len()];
            let freedom = RootFreedom::default();
            let tasks_scratch = &mut work.tasks;
            let targets = &frame.targets;
            limits.solve(state, iterations, moved, |s, n| {
                let params = params.with_iterations(n);
                let problem =
                    reach::problem(rig, &tasks, targets, joints, &unlimited, freedom, &params);
                reach::solve_tasks(rig, s, problem, tasks_scratch)
            })
        }
    };
    Solution {
        iterations: report.iterations,
        ..Default::default()
    }
}

/// The stored pose whose effectors are nearest the targets; no IK.
fn nearest(step: &Step, state: &mut State, frame: &StepFrame) -> Solution {
    let field = &step.rig.field;
    let Some(best) = field.index.nearest(&frame.root_targets) else {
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

/// The inputs' checks, before anything moves: one finite target per effector, well-formed
/// aims, a look-at point away from the head.
fn check(rig: &Rig, state: &State, targets: &[DVec3], aims: &Aims) -> Result<()> {
    let effectors = rig.effectors.joints.len();
    if targets.len() != effectors {
        return Err(Error::invalid(format!(
            "{} targets given for {effectors} effectors",
            targets.len(),
        )));
    }
    for t in targets {
        check_vector(*t, "target")?;
    }
    aims.check(effectors)?;
    if let Some(point) = aims.look_at {
        look_at::error_deg(rig, state, point)?;
    }
    Ok(())
}

/// Residuals of every effector, and the summary: the largest, whether all were met, the
/// largest orientation error.
fn measure(
    rig: &Rig,
    state: &mut State,
    frame: &StepFrame,
    targets: &[DVec3],
    solution: &mut Solution,
) {
    let world_from_root = state.world_from_root();
    let cm = rig.cm();
    for (k, t) in targets.iter().enumerate() {
        let e = rig.effectors.joints[k];
        let at = state.transform_of(rig, world_from_root, e).translation;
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
