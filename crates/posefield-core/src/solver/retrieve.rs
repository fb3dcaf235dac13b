//! The retrieve and weigh stages: the stored poses near the targets (the grid's cells for one
//! effector, a k-d tree over all of them for several), and their importance from where the body
//! is now.

use super::context::{Step, Work};
use super::frame::StepFrame;
use super::state::State;
use crate::database::Candidate;
use crate::field::importance::{arm_singularity, importance, ImportanceParams};
use crate::pose::Transform;

/// Candidates around the targets (root space) into `work.candidates`; beyond the reach volume,
/// the stored poses nearest them. Returns the importance kernel's radius: `radius`, or for one
/// effector where more than [`CANDIDATES_PER_TOP_K`] × `top_k` lie within it, the distance of
/// the nearest one left out (the retrieval ball shrunk to hold that many: the radius meets
/// `radius` as the count meets the cap, and a step's cost does not grow with a denser library).
pub(super) fn retrieve(step: &Step, frame: &StepFrame, work: &mut Work, radius: f64) -> f64 {
    let field = &step.rig.field;
    let (targets, out) = (&frame.root_targets, &mut work.candidates);
    let top_k = step.settings.top_k;
    if targets.len() == 1 {
        field.grid.within(targets[0], radius, out);
        if out.is_empty() {
            field.grid.nearest_k(targets[0], top_k, out);
        }
        return nearest_ones(out, CANDIDATES_PER_TOP_K * top_k.max(1), radius);
    }
    // Everything within `radius` of the nearest stored pose: the importance kernel's support.
    field
        .index
        .neighbourhood(targets, radius, 4 * top_k.max(16), out);
    radius
}

/// At most this many candidates per `top_k` are weighed.
const CANDIDATES_PER_TOP_K: usize = 8;

/// Keeps the `keep` candidates nearest their target (all when there are no more) and returns
/// the kernel radius: the distance of the nearest one left out (`radius` at most).
fn nearest_ones(out: &mut Vec<Candidate>, keep: usize, radius: f64) -> f64 {
    if out.len() <= keep {
        return radius;
    }
    out.select_nth_unstable_by(keep, |a, b| a.distance.total_cmp(&b.distance));
    let cut = out[keep].distance;
    out.truncate(keep);
    cut.min(radius)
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
    frame.root_space_goals(state, &mut work.goals);
    importance(
        &work.candidates,
        &rig.field,
        &work.shape,
        Some(frame.history.as_slice()),
        &work.goals,
        &params,
        &mut work.weights,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(distances: &[f64]) -> Vec<Candidate> {
        let candidate = |(k, &distance): (usize, &f64)| Candidate {
            pose: k as u32,
            distance,
        };
        distances.iter().enumerate().map(candidate).collect()
    }

    #[test]
    fn the_cap_keeps_the_nearest_and_the_radius_meets_the_first_left_out() {
        let mut few = at(&[3.0, 1.0, 2.0]);
        assert_eq!(nearest_ones(&mut few, 3, 8.0), 8.0);
        assert_eq!(few.len(), 3);
        let mut many = at(&[5.0, 1.0, 4.0, 2.0, 3.0]);
        assert_eq!(nearest_ones(&mut many, 3, 8.0), 4.0);
        let mut kept: Vec<u32> = many.iter().map(|c| c.pose).collect();
        kept.sort_unstable();
        assert_eq!(kept, [1, 3, 4]);
        // As the first one left out nears the retrieval radius, so does the kernel's.
        let mut edge = at(&[1.0, 2.0, 8.0]);
        assert_eq!(nearest_ones(&mut edge, 2, 8.0), 8.0);
    }
}
