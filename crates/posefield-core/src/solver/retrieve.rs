//! The retrieve and weigh stages: the stored poses near the targets (the grid's cells for one
//! effector, a k-d tree over all of them for several), and their importance from where the body
//! is now.

use super::context::{Step, Work};
use super::frame::StepFrame;
use super::state::State;
use crate::field::importance::{arm_singularity, importance, ImportanceParams, Query};
use crate::field::lanes;
use crate::pose::Transform;

/// Candidates around the targets (root space) into `work.candidates`; beyond the reach volume,
/// the stored poses nearest them. Returns the importance kernel's radius: `radius`, or for one
/// effector where more than [`CANDIDATES_PER_TOP_K`] × `top_k` lie within it, the distance of
/// the nearest one left out (the retrieval ball shrunk to hold that many: the radius meets
/// `radius` as the count meets the cap, and a step's cost does not grow with a denser library).
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
pub(super) fn retrieve(step: &Step, frame: &StepFrame, work: &mut Work, radius: f64) -> f64 {
    let field = &step.rig.field;
    let (targets, out) = (&frame.root_targets, &mut work.candidates);
    let top_k = step.settings.top_k;
    if targets.len() == 1 {
        let cap = CANDIDATES_PER_TOP_K * top_k.max(1);
        let radius = field.grid.nearest_within(targets[0], radius, cap, out);
        if out.is_empty() {
            field.grid.nearest_k(targets[0], top_k, out);
        }
        return radius;
    }
    // Everything within `radius` of the nearest stored pose: the importance kernel's support.
    field
        .index
        .neighbourhood(targets, radius, 4 * top_k.max(16), out);
    radius
}

/// At most this many candidates per `top_k` are weighed.
const CANDIDATES_PER_TOP_K: usize = 8;

/// The candidates' importance into `work.weights`, from where the body is now (root space): its
/// shape for closeness, the arms' extension for the singularity measure, the targets' recent
/// path and orientation goals.
// A stage: kept out of line so that a profile tells the stages apart (one call a step).
#[inline(never)]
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
    // The step's features as the field's rows lay them out: the shape, then the paths.
    work.query.clear();
    lanes(&work.shape, &mut work.query);
    lanes(&frame.history, &mut work.query);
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
    frame.root_space_goals(state, &mut work.goals);
    let query = Query {
        features: &work.query,
        history: !frame.history.is_empty(),
        orientations: &work.goals,
    };
    let (candidates, out) = (&work.candidates, &mut work.weights);
    importance(
        candidates,
        &rig.field,
        &query,
        &params,
        &mut work.importance,
        out,
    );
}
