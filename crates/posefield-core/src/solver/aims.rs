//! What a step may ask beyond the effectors' positions: an orientation per effector and a point
//! to look at. Checked here, carried into the anchor's space for the stages that read them.

use glam::{DQuat, DVec3};

use super::ik::tasks::TaskJoints;
use super::ik::OrientationGoal;
use super::{check_vector, Method, Solver};
use crate::error::{Error, Result};

/// How far from 1 a given orientation quaternion's length may be.
const UNIT_TOLERANCE: f64 = 1e-3;

/// A step's aims beyond the effectors' positions (world space).
///
/// ```
/// # use glam::{DQuat, DVec3};
/// # use posefield_core::solver::Aims;
/// let aims = Aims {
///     orientations: vec![Some((DQuat::IDENTITY, 1.0))],
///     look_at: Some(DVec3::new(0.0, 160.0, 100.0)),
/// };
/// assert!(aims.has_orientations());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Aims {
    /// Per effector (in target order; empty for none), the rotation its joint should have in
    /// the world and the weight of meeting it (1: as much as its position).
    pub orientations: Vec<Option<(DQuat, f64)>>,
    /// A point the look-at joint's forward axis should face.
    pub look_at: Option<DVec3>,
}

impl Aims {
    /// Some effector has an orientation to meet.
    pub fn has_orientations(&self) -> bool {
        self.orientations.iter().any(Option::is_some)
    }

    /// Checks the aims for `effectors` effectors: unit, finite quaternions, finite
    /// non-negative weights, a finite look-at point.
    pub fn check(&self, effectors: usize) -> Result<()> {
        if !self.orientations.is_empty() && self.orientations.len() != effectors {
            return Err(Error::invalid(format!(
                "{} orientations given for {effectors} effectors (give one per effector, None \
                 where it has none)",
                self.orientations.len()
            )));
        }
        for (k, (q, weight)) in self.orientations.iter().flatten().enumerate() {
            if !q.is_finite() || (q.length() - 1.0).abs() > UNIT_TOLERANCE {
                return Err(Error::invalid(format!(
                    "orientation {k} must be a finite unit quaternion (x, y, z, w), got {q} of \
                     length {:.6}",
                    q.length()
                )));
            }
            if !(weight.is_finite() && *weight >= 0.0) {
                return Err(Error::invalid(format!(
                    "orientation {k}'s weight must be finite and non-negative, got {weight}"
                )));
            }
        }
        if let Some(p) = self.look_at {
            check_vector(p, "look-at point")?;
        }
        Ok(())
    }
}

impl Solver {
    /// The step's orientation goals in the anchor's space (per effector; empty for none) into
    /// `scratch.goals`.
    pub(super) fn settle_goals(&mut self, aims: &Aims) {
        let anchor_from_world = self.anchor.rotation.conjugate();
        self.scratch.goals.clear();
        self.scratch.goals.extend(aims.orientations.iter().map(|o| {
            o.map(|(q, weight)| OrientationGoal {
                rotation: (anchor_from_world * q.normalize()).normalize(),
                weight,
            })
        }));
        let goals = &self.scratch.goals;
        let turning = self.effectors.joints.iter().enumerate();
        let turning = turning.filter(|&(k, _)| goals.get(k).is_some_and(Option::is_some));
        self.scratch.turning.clear();
        self.scratch.turning.extend(turning.map(|(_, &e)| e));
        if !self.scratch.turning.is_empty() && self.single.is_none() {
            // The stacked solve's joints (the method's own) with the turning effectors added.
            let base = match self.settings.method {
                Method::Dls => &self.dls_joints,
                _ => &self.apf_joints.task,
            };
            let mut joints = std::mem::take(&mut self.scratch.turning_joints);
            self.with_turning_effectors(base, &mut joints);
            self.scratch.turning_joints = joints;
        }
    }

    /// The goals in the root's space, as the importance reads them (empty for none).
    pub(super) fn root_space_goals(&self) -> Vec<Option<(DQuat, f64)>> {
        let root_from_anchor = self.root_in_anchor.rotation.conjugate();
        self.scratch
            .goals
            .iter()
            .map(|g| g.map(|g| (root_from_anchor * g.rotation, g.weight)))
            .collect()
    }

    /// The goal of effector `k` this step.
    pub(super) fn goal(&self, k: usize) -> Option<OrientationGoal> {
        self.scratch.goals.get(k).copied().flatten()
    }

    /// `joints` with every effector that has an orientation goal this step and is not among
    /// them appended (weight 1) into `out`: an effector turns on its own. The appended ones are
    /// [`Solver::turning_outside`]'s, in its order.
    pub(super) fn with_turning_effectors(&self, joints: &TaskJoints, out: &mut TaskJoints) {
        out.clone_from(joints);
        for e in self.turning_outside(&joints.joints) {
            out.joints.push(e);
            out.weights.push(1.0);
        }
    }

    /// The effectors with an orientation goal this step that are not among `joints`.
    pub(super) fn turning_outside<'a>(
        &'a self,
        joints: &'a [usize],
    ) -> impl Iterator<Item = usize> + 'a {
        self.scratch
            .turning
            .iter()
            .copied()
            .filter(|e| !joints.contains(e))
    }

    /// The largest angle between an effector's rotation and its goal now, degrees (0 without
    /// goals).
    pub(super) fn orientation_error_deg(&mut self) -> f64 {
        let mut largest: f64 = 0.0;
        for k in 0..self.effectors.joints.len() {
            if let Some(goal) = self.goal(k) {
                let e = self.effectors.joints[k];
                let at = self.anchor_space_transform(e).rotation;
                largest = largest.max(goal.error(at).length());
            }
        }
        largest.to_degrees()
    }
}
