//! The reach stage: damped least squares makes the effectors meet their targets under the joint
//! speed limits, the spine helping a little and planted feet holding, given the learned limits
//! as a projector. One effector with the root given moves its spine-extended chain (the paper's
//! dynamic IK weight: the gain rises as the error shrinks); several, or a solved root, one
//! stacked solve.

use glam::DVec3;

use super::context::{Step, Work};
use super::frame::StepFrame;
use super::ik::chain::ChainGoal;
use super::ik::tasks::{self, Body, Problem, RootFreedom, Task, TaskJoints, TaskScratch};
use super::ik::{IkParams, IkReport};
use super::rig::Rig;
use super::speed::SpeedBudget;
use super::state::State;
use super::within_limits::Moved;
use crate::math::angle_between;

/// A full body with its root solved, catching up (the soft limits cost more than
/// `catch_up_cm`), runs at least this many more iterations, however many the soft solve took: a
/// soft solve that stalls against its limits would otherwise leave one, and a headset or a
/// controller moving fast is trailed for frames. (An arm alone keeps what is left: out of reach
/// it would only strain against the hard limit every step.)
const CATCH_UP_ITERATIONS: usize = 10;

/// A free root catching up turns about up by this share of the step its tilt takes.
const HEADING_SHARE: f64 = 0.5;

/// Full body: effector targets stay at least this far above the floor, cm.
pub(super) const FLOOR_MARGIN_CM: f64 = 1.0;

/// Which IK a step runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Reach {
    /// One effector, the root given: its chain, extended by the spine.
    Single,
    /// Several effectors, or the root solved: one stacked solve.
    Stacked(RootMode),
}

/// What of the root a stacked solve moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum RootMode {
    /// The root is given.
    Fixed,
    /// Full body: its height and tilt.
    Free,
    /// Full body, the height settled (by the legs or the floor): the tilt only.
    Tilt,
}

impl Reach {
    /// The IK of this step (the stacked one's tasks put into `work.stack`).
    pub(super) fn of(step: &Step, frame: &StepFrame, work: &mut Work) -> Reach {
        if step.rig.single.is_some() {
            return Reach::Single;
        }
        stack_tasks(step.rig, frame, work);
        Reach::Stacked(if frame.solve_root {
            RootMode::Free
        } else {
            RootMode::Fixed
        })
    }
}

/// The IK under the speed budget: the soft limits first; when they cost more than
/// `catch_up_cm` of accuracy (the target moves faster than smooth motion allows), the rest of
/// the iterations (a full body's at least [`CATCH_UP_ITERATIONS`]; after a jump, all again) run
/// under the hard limit only, a free root turning too: meeting the target matters more.
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn reach(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    work: &mut Work,
    how: Reach,
) -> IkReport {
    let max_iterations = step.settings.max_iterations;
    let report = solve_limited(step, state, frame, work, how, false, max_iterations);
    if report.residual <= step.settings.catch_up_cm / step.rig.cm() {
        return report;
    }
    // What is left of the work budget; after a jump (no hard limit this step) all of it again:
    // meeting the target at once is the point.
    let free = how == Reach::Stacked(RootMode::Free);
    let body = matches!(how, Reach::Stacked(RootMode::Free | RootMode::Tilt));
    let least = if body { CATCH_UP_ITERATIONS } else { 1 };
    let rest = match step.budget.jumped {
        false => max_iterations.saturating_sub(report.iterations).max(least),
        true => max_iterations,
    };
    // A free body catching up may turn about up too (a spin the heading trails); the turn is
    // kept (`free_root::keep_turn`).
    work.root_turned |= free && work.may_turn;
    report.then(solve_limited(step, state, frame, work, how, true, rest))
}

/// One IK solve within the joint limits, each round's travel from where the body is then
/// (under the soft speed limits, or the `hard` one).
fn solve_limited(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    work: &mut Work,
    how: Reach,
    hard: bool,
    iterations: usize,
) -> IkReport {
    let Work {
        travel,
        stack,
        tasks,
        kept,
        may_turn,
        ..
    } = work;
    let may_turn = *may_turn;
    let limits = step.limits();
    let joints = match (how, &step.rig.single) {
        (Reach::Single, Some(single)) => &single.reach.joints,
        _ => &step.rig.apf_joints.task.joints,
    };
    // The field's pull moved every joint before the reach.
    let moved = Moved {
        joints,
        turning: &frame.turning,
        others: true,
    };
    limits.solve(state, (iterations, moved), kept, |state, n| {
        fill_travel(step, state, frame, (how, hard), travel);
        match how {
            Reach::Single => solve_single(step, state, frame, travel, n),
            Reach::Stacked(root) => {
                let turn = hard && root == RootMode::Free && may_turn;
                solve_stacked(step, state, frame, (stack, travel, tasks), (root, turn), n)
            }
        }
    })
}

/// The travel left to each IK joint this step into `travel`: under the soft limits (the spine
/// slower when it only helps), or the `hard` one.
fn fill_travel(
    step: &Step,
    state: &State,
    frame: &StepFrame,
    (how, hard): (Reach, bool),
    travel: &mut Vec<f64>,
) {
    let (rig, budget) = (step.rig, &step.budget);
    // The single chain's spine joints come first; the stacked solve marks its own. The spine
    // only helps the arms, unless it carries the head.
    let (joints, single_spine) = match (how, &rig.single) {
        (Reach::Single, Some(single)) => {
            let spine = single.reach.joints.len() - single.arm.joints.len();
            (single.reach.joints.as_slice(), Some(spine))
        }
        _ => (rig.apf_joints.task.joints.as_slice(), None),
    };
    let helps = !rig.head_is_effector;
    let marked = &rig.apf_joints.spine;
    let helping = |k: usize| match single_spine {
        Some(spine) => k < spine,
        None => marked[k] && helps,
    };
    let limit = |k: usize| {
        if hard {
            budget.hard
        } else {
            budget.soft_limit(helping(k))
        }
    };
    SpeedBudget::travel_left(joints, limit, &frame.previous, &state.rotations, travel);
    // An effector given an orientation turns its own joint too, under the hard limit.
    let previous = &frame.previous;
    let left = |e: usize| (budget.hard - angle_between(previous[e], state.rotations[e])).max(0.0);
    travel.extend(frame.turning_outside(joints).map(left));
}

/// One effector: the spine-extended chain, whose IK gain rises as the error shrinks (the
/// paper's dynamic IK weight). Out of reach the body stretches toward the target rather than
/// folding itself to chase it.
fn solve_single(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    travel: &[f64],
    iterations: usize,
) -> IkReport {
    let (rig, settings) = (step.rig, step.settings);
    let Some(single) = &rig.single else {
        return IkReport::default();
    };
    let base = state.in_anchor(rig, single.reach.base);
    let params = IkParams {
        max_iterations: iterations,
        clamp_to_reach: true,
        max_error_step: single.reach.error_step(),
        ..step.ik_params()
    };
    let cm = rig.cm();
    let (far, blend) = (settings.ik_gain_far, settings.ik_blend_cm / cm);
    let gain = |error: f64| 1.0 - (1.0 - far) * (error / blend).min(1.0);
    let goal = ChainGoal {
        position: frame.targets[0],
        orientation: frame.goal(0),
    };
    single
        .reach
        .solve(&base, &mut state.rotations, goal, &params, travel, gain)
}

/// The stacked solve's buffers: its tasks and targets, the joints' travel, its matrices.
type StackedScratch<'a> = (&'a (Vec<Task>, Vec<DVec3>), &'a [f64], &'a mut TaskScratch);

/// Several effectors (and planted feet, and the root in full-body mode): one stacked solve of
/// the step's tasks ([`stack_tasks`]), the root turning about up too where `turn`.
fn solve_stacked(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    (stack, travel, scratch): StackedScratch,
    (root, turn): (RootMode, bool),
    iterations: usize,
) -> IkReport {
    let rig = step.rig;
    // A slide moves an effector one unit per unit, a joint about a lever's length per radian:
    // the height weight is scaled by a reach squared so that the two compare whatever the rig's
    // units.
    let lever = 10.0 * rig.error_step;
    let freedom = match root {
        RootMode::Fixed => RootFreedom::default(),
        RootMode::Free | RootMode::Tilt => RootFreedom {
            height: if root == RootMode::Free {
                step.settings.root_height_weight * lever * lever
            } else {
                0.0
            },
            tilt: step.settings.root_tilt_weight,
            heading: if turn { HEADING_SHARE } else { 0.0 },
        },
    };
    // With orientation goals, the joints with the effectors that turn (set once a step).
    let joints = match frame.turning.is_empty() {
        true => &rig.apf_joints.task,
        false => &frame.turning_joints,
    };
    let params = IkParams {
        max_iterations: iterations,
        ..step.ik_params()
    };
    let problem = problem(rig, &stack.0, &stack.1, joints, travel, freedom, &params);
    let report = solve_tasks(rig, state, problem, scratch);
    if root != RootMode::Fixed {
        limit_root_speed(step, state, frame);
    }
    report
}

/// The stacked solve's problem.
pub(super) fn problem<'a>(
    rig: &Rig,
    tasks: &'a [Task],
    targets: &'a [DVec3],
    joints: &'a TaskJoints,
    travel: &'a [f64],
    freedom: RootFreedom,
    params: &'a IkParams,
) -> Problem<'a> {
    Problem {
        tasks,
        targets,
        joints,
        travel,
        freedom,
        up: rig.up(),
        params,
    }
}

/// The multi-effector IK on the character's state.
pub(super) fn solve_tasks(
    rig: &Rig,
    state: &mut State,
    problem: Problem,
    scratch: &mut TaskScratch,
) -> IkReport {
    let mut body = Body {
        skeleton: rig.skeleton(),
        below_root: &rig.below_root,
        rotations: &mut state.rotations,
        translations: &rig.translations,
        root: &mut state.root_in_anchor,
    };
    tasks::solve(&mut body, problem, scratch)
}

/// Full body: the root moves no faster than a body does, or than the targets rise and sink
/// (its height: [`SpeedBudget::root_cm`]; its tilt and turn within the hard joint speed limit),
/// whatever the IK asked of it this step.
fn limit_root_speed(step: &Step, state: &mut State, frame: &StepFrame) {
    if state.fresh {
        return;
    }
    let (from, to) = (frame.previous_root, state.root_in_anchor);
    let moved = to.translation - from.translation;
    let most = step.budget.root_cm / step.rig.cm();
    if moved.length() > most {
        state.root_in_anchor.translation = from.translation + moved * (most / moved.length());
    }
    let turn = step.budget.hard;
    state.root_in_anchor.rotation = crate::math::turn_at_most(from.rotation, to.rotation, turn);
}

/// The effectors' tasks, with this step's orientation goals, into `tasks`.
pub(super) fn effector_tasks(rig: &Rig, frame: &StepFrame, tasks: &mut Vec<Task>) {
    tasks.clear();
    let effectors = rig.effectors.joints.iter().zip(&rig.effectors.weights);
    tasks.extend(effectors.enumerate().map(|(k, (&effector, &weight))| Task {
        orientation: frame.goal(k),
        ..Task::at(effector, weight)
    }));
}

/// The step's stacked tasks and targets into `work.stack`: the effectors' (in full-body mode,
/// no effector below the floor).
pub(super) fn stack_tasks(rig: &Rig, frame: &StepFrame, work: &mut Work) {
    let (tasks, targets) = &mut work.stack;
    effector_tasks(rig, frame, tasks);
    targets.clear();
    targets.extend_from_slice(&frame.targets);
    if rig.settings.full_body {
        let up = rig.up();
        let lowest = FLOOR_MARGIN_CM / rig.cm();
        for t in targets.iter_mut() {
            *t += up * (lowest - t.dot(up)).max(0.0);
        }
    }
}
