//! The attract stage: the potential field's pull of every joint (and, in full-body mode, the
//! root's height and tilt) a fraction of the way toward the candidates' blend, the IK's joints
//! more slowly.

use glam::DQuat;

use super::context::{Step, Work};
use super::frame::StepFrame;
use super::state::State;
use crate::field::attraction::{blend_into, blended_root, pull, smooth, toward};
use crate::pose::Transform;

/// The field's pull of this step (the weighed candidates in `work.weights`).
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn attract(step: &Step, state: &mut State, frame: &StepFrame, work: &mut Work) {
    let (rig, budget) = (step.rig, &step.budget);
    if !work.weights.is_empty() {
        field_targets(step, state, work);
        let mask = &rig.ik_mask;
        // An effector given an orientation keeps its own joint's rotation: the goal, not the
        // candidates, says how it turns.
        let aimed = &frame.turning;
        let (targets, field) = (&state.smoothed, &rig.field);
        let rotations = &mut state.rotations;
        pull(rotations, targets, field, budget.rate, budget.field, |j| {
            !mask[j] && !aimed.contains(&j)
        });
        pull(
            rotations,
            targets,
            field,
            budget.rate,
            budget.chain_field,
            |j| mask[j],
        );
    }
    if frame.solve_root {
        pull_root(step, state, work);
    }
}

/// The rotations the field pulls toward this step, into `state.smoothed`: the candidates' blend
/// low-passed (the first of the attraction's two stages; the blend itself on a fresh
/// character's first step).
fn field_targets(step: &Step, state: &mut State, work: &mut Work) {
    let field = &step.rig.field;
    let blend = &mut work.blend;
    blend.resize(state.rotations.len(), DQuat::IDENTITY);
    blend_into(field, &work.weights, &mut work.sums, blend);
    if state.fresh || state.smoothed.len() != blend.len() {
        state.smoothed.clone_from(blend);
        return;
    }
    smooth(&mut state.smoothed, blend, field, step.budget.smoothing);
}

/// Pulls the root's height and tilt toward the candidates' (full-body mode).
fn pull_root(step: &Step, state: &mut State, work: &Work) {
    let Some((tilt, height)) = blended_root(&step.rig.field, &work.weights) else {
        return;
    };
    let (rate, max_angle) = (step.budget.root_rate, step.budget.field);
    let up = step.rig.up();
    let root = state.root_in_anchor;
    let current_height = root.translation.dot(up);
    let new_tilt = toward(root.rotation, tilt, rate, max_angle);
    let new_height = current_height + (height - current_height) * rate;
    state.root_in_anchor = Transform::new(
        new_tilt,
        up * new_height + (root.translation - up * current_height),
    );
}
