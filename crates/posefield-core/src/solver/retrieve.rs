//! The retrieve and weigh stages: the stored poses near the targets (the grid's cells for one
//! effector, a k-d tree over all of them for several), and their importance from where the body
//! is now.

use super::frame::StepFrame;
use super::state::State;
use super::step::{Step, Work};
use crate::field::importance::{arm_singularity, importance, ImportanceParams};
use crate::pose::Transform;

/// Candidates around the targets (root space) into `work.candidates`; beyond the reach volume,
/// the stored poses nearest them.
pub(super) fn retrieve(step: &Step, frame: &StepFrame, work: &mut Work, radius: f64) {
    let field = &step.rig.field;
    let (targets, out) = (&frame.root_targets, &mut work.candidates);
    let top_k = step.settings.top_k;
    if targets.len() == 1 {
        field.grid.within(targets[0], radius, out);
        if out.is_empty() {
            field.grid.nearest_k(targets[0], top_k, out);
        }
        return;
    }
    // Everything within `radius` of the nearest stored pose: the importance kernel's support.
    field
        .index
        .neighbourhood(targets, radius, 4 * top_k.max(16), out);
}

/// The candidates' importance into `work.weights`, from where the body is now (root space): its
/// shape for closeness, the arms' extension for the singularity measure, the targets' recent
/// path and orientation goals.
pub(super) fn weigh(step: &Step, state: &State, frame: &StepFrame, work: &mut Work, radius: f64) {
    let (rig, settings) = (step.rig, step.settings);
    state.forward(rig, Transform::IDENTITY, &mut work.frames);
    let frames = &work.frames;
    work.shape.clear();
    work.shape.extend(
        rig.field
            .shape_joints
            .iter()
            .map(|&j| frames[j].translation),
    );
    let singularity = rig
        .arm_reach
        .iter()
        .zip(&rig.effectors.joints)
        .filter_map(|(arm, &e)| arm.map(|arm| arm.extension(frames, e)))
        .map(arm_singularity)
        .fold(0.0, f64::max);
    let cm = rig.cm();
    let params = ImportanceParams {
        radius,
        pose_sigma: settings.pose_sigma_cm / cm,
        history_sigma: settings.history_sigma_cm / cm,
        history_widen: settings.history_widen,
        singularity,
        orientation_sigma: settings.orientation_sigma_deg.to_radians(),
        top_k: settings.top_k,
    };
    let goals = frame.root_space_goals(state);
    importance(
        &work.candidates,
        &rig.field,
        &work.shape,
        Some(frame.history.as_slice()),
        &goals,
        &params,
        &mut work.weights,
    );
}
