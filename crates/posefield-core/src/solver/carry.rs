//! The carry stage (full body, after the reach): the free feet step or stay, the root comes down
//! where a planted foot could not be reached and up where a knee would go below the floor (the
//! upper body then reaches again with the root's height settled), the legs are placed on their
//! footings, and nothing of the body stays below the floor.

use super::context::{Step, Work};
use super::feet::Footing;
use super::frame::StepFrame;
use super::ik::tasks::Task;
use super::ik::IkReport;
use super::legs::{
    footings as legs_footings, keep_feet_in_reach, keep_knees_above_floor, place_legs,
};
use super::reach::{reach, stack_tasks, Reach, RootMode, FLOOR_MARGIN_CM};
use super::state::State;

/// Carries the body on its legs after the reach that gave `report`; returns the last reach's.
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn carry(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    work: &mut Work,
    report: IkReport,
) -> IkReport {
    let tilt_only = Reach::Stacked(RootMode::Tilt);
    let mut footings = std::mem::take(&mut work.footings);
    if !super::matching::footings(step.rig, state, &mut footings) {
        legs_footings(step, state, work, &mut footings);
    }
    let mut report = report;
    let lowered = keep_feet_in_reach(step, state, work, &mut footings);
    let lifted = keep_root_above_crouch(step, state);
    place_legs(step, state, frame, work, &footings);
    let raised = keep_knees_above_floor(step, state, frame, work, &footings) + lifted;
    if lowered > 0.0 || raised > 0.0 {
        report = reach_again(step, state, frame, work, &footings);
    }
    if push_above_floor(step, state, work) {
        report = reach(step, state, frame, work, tilt_only);
        stack_tasks(step.rig, frame, work);
        place_legs(step, state, frame, work, &footings);
    }
    // Every solve ended within the limits (the legs placed since are exempt); where that last
    // projection took a joint below the floor (a hand far out at it), the body stands that much
    // higher.
    let lift = below_floor(step, state, work)
        .iter()
        .map(|b| b.1)
        .fold(0.0, f64::max);
    if lift > 0.0 {
        state.root_in_anchor.translation += step.rig.up() * lift;
        place_legs(step, state, frame, work, &footings);
    }
    work.footings = footings;
    report
}

/// A second reach that leaves the body this many times farther from its targets than before it
/// is undone.
const WORSE_AT_MOST: f64 = 2.0;

/// The upper body reaches again with the root's height settled (`tilt_only`), and the legs are
/// placed again; where that reach ends much farther from the targets than the body was before it
/// (the arms' travel this step spent, the root's tilt alone swinging the body: on the library's
/// own people, a wave missed by 24 cm for a frame), the body as it was is kept.
fn reach_again(
    step: &Step,
    state: &mut State,
    frame: &StepFrame,
    work: &mut Work,
    footings: &[Footing],
) -> IkReport {
    let before = largest_miss(step, state, frame, work);
    work.held.clone_from(&state.rotations);
    let root = state.root_in_anchor;
    let again = reach(step, state, frame, work, Reach::Stacked(RootMode::Tilt));
    place_legs(step, state, frame, work, footings);
    if largest_miss(step, state, frame, work) <= WORSE_AT_MOST * before {
        return again;
    }
    state.rotations.clone_from(&work.held);
    state.root_in_anchor = root;
    IkReport {
        residual: before,
        ..again
    }
}

/// The largest distance of an effector from its target now (anchor space, rig units); the
/// anchor-space transforms left in `work.frames`.
fn largest_miss(step: &Step, state: &State, frame: &StepFrame, work: &mut Work) -> f64 {
    let rig = step.rig;
    state.forward(rig, state.root_in_anchor, &mut work.frames);
    let frames = &work.frames;
    rig.effectors
        .joints
        .iter()
        .zip(&frame.targets)
        .map(|(&e, t)| (frames[e].translation - *t).length())
        .fold(0.0, f64::max)
}

/// The root no lower than the library's deepest crouch goes (a body does not sit on its heels
/// to reach); returns how far it went up.
fn keep_root_above_crouch(step: &Step, state: &mut State) -> f64 {
    let up = step.rig.up();
    let height = state.root_in_anchor.translation.dot(up);
    let lift = (step.rig.lowest_root - height).max(0.0);
    state.root_in_anchor.translation += up * lift;
    lift
}

/// The IK joints and effectors below the floor now, with how far below (rig units); the
/// anchor-space transforms left in `work.frames`.
fn below_floor(step: &Step, state: &State, work: &mut Work) -> Vec<(usize, f64)> {
    let rig = step.rig;
    state.forward(rig, state.root_in_anchor, &mut work.frames);
    let up = rig.up();
    let floor = FLOOR_MARGIN_CM / rig.cm();
    let frames = &work.frames;
    rig.apf_joints
        .task
        .joints
        .iter()
        .chain(&rig.effectors.joints)
        .map(|&j| (j, floor - frames[j].translation.dot(up)))
        .filter(|&(_, depth)| depth > 0.0)
        .collect()
}

/// Where an IK joint (an elbow reaching low, far) went below the floor: a task per such joint
/// holding it on the floor joins the step's tasks (an active set), for one more solve. True when
/// there are any.
fn push_above_floor(step: &Step, state: &State, work: &mut Work) -> bool {
    let below = below_floor(step, state, work);
    if below.is_empty() {
        return false;
    }
    let up = step.rig.up();
    let (tasks, targets) = &mut work.stack;
    // Each joint's target is where it is, raised by as much as it is below the floor (an
    // effector's own target raised likewise): the solve lifts it clear.
    for (j, depth) in below {
        if let Some(at) = tasks.iter().position(|t| t.effector == j) {
            targets[at] += up * depth;
        } else {
            let p = work.frames[j].translation;
            tasks.push(Task::at(j, 1.0));
            targets.push(p + up * (2.0 * depth));
        }
    }
    true
}
