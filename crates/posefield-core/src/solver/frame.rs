//! The step frame: what a step is asked, in every space its stages read, built once at the
//! step's start (after the root input is applied, see `settle.rs`): the targets, orientation
//! goals and look-at point in the anchor's space, the targets in the root's too, the pose at the
//! step's start.

use glam::{DQuat, DVec3};

use super::aims::Aims;
use super::ik::tasks::TaskJoints;
use super::ik::OrientationGoal;
use super::rig::Rig;
use super::settings::{Method, StepSettings};
use super::state::State;
use crate::pose::Transform;

/// One step's inputs in the spaces the stages read (buffers reused from step to step).
#[derive(Clone, Debug, Default)]
pub struct StepFrame {
    /// Each effector's target, anchor space.
    pub(super) targets: Vec<DVec3>,
    /// Each effector's target, root space (what retrieval looks up).
    pub(super) root_targets: Vec<DVec3>,
    /// Each effector's recent path (`effectors × lags`), seen from the root: what the
    /// importance compares with the candidates' paths (apf only; empty otherwise).
    pub(super) history: Vec<DVec3>,
    /// The orientation goals per effector, anchor space (empty for none).
    pub(super) goals: Vec<Option<OrientationGoal>>,
    /// The effectors with an orientation goal, and (several effectors) the stacked solve's
    /// joints (apf's or dls's) with them added: what it moves then.
    pub(super) turning: Vec<usize>,
    pub(super) turning_joints: TaskJoints,
    /// The look-at point, anchor space.
    pub(super) look: Option<DVec3>,
    /// The rotations and the root in the anchor at the step's start.
    pub(super) previous: Vec<DQuat>,
    pub(super) previous_root: Transform,
    /// Full body: this step solves the root (height and tilt)...
    pub(super) solve_root: bool,
    /// ... and the anchor (heading and ground point) too.
    pub(super) free_anchor: bool,
}

impl StepFrame {
    /// Fills the frame for a step toward `targets` (world) with `aims`, `state` placed by the
    /// step's root input already (`solve_root`, `free_anchor`: what of the root this step
    /// solves). The inputs are checked already.
    pub(super) fn fill(
        &mut self,
        rig: &Rig,
        settings: &StepSettings,
        state: &State,
        (targets, aims): (&[DVec3], &Aims),
        (solve_root, free_anchor): (bool, bool),
    ) {
        self.solve_root = solve_root;
        self.free_anchor = free_anchor;
        let anchor_from_world = state.anchor.inverse();
        self.targets.clear();
        self.targets
            .extend(targets.iter().map(|&t| anchor_from_world.point(t)));
        self.settle_goals(rig, settings, state, aims);
        self.look = aims.look_at.map(|p| anchor_from_world.point(p));
        self.previous.clone_from(&state.rotations);
        self.previous_root = state.root_in_anchor;
        let root_from_anchor = state.root_in_anchor.inverse();
        self.root_targets.clear();
        self.root_targets
            .extend(self.targets.iter().map(|&t| root_from_anchor.point(t)));
    }

    /// The orientation goals in the anchor's space, the effectors that turn for them and the
    /// stacked solve's joints with them.
    fn settle_goals(&mut self, rig: &Rig, settings: &StepSettings, state: &State, aims: &Aims) {
        let anchor_from_world = state.anchor.rotation.conjugate();
        self.goals.clear();
        self.goals.extend(aims.orientations.iter().map(|o| {
            o.map(|(q, weight)| OrientationGoal {
                rotation: (anchor_from_world * q.normalize()).normalize(),
                weight,
            })
        }));
        let goals = &self.goals;
        let turning = rig.effectors.joints.iter().enumerate();
        let turning = turning.filter(|&(k, _)| goals.get(k).is_some_and(Option::is_some));
        self.turning.clear();
        self.turning.extend(turning.map(|(_, &e)| e));
        if !self.turning.is_empty() && rig.single.is_none() {
            // The stacked solve's joints (the method's own) with the turning effectors added.
            let base = match settings.method {
                Method::Dls => &rig.dls_joints,
                _ => &rig.apf_joints.task,
            };
            let mut joints = std::mem::take(&mut self.turning_joints);
            joints.clone_from(base);
            for e in self.turning_outside(&base.joints) {
                joints.joints.push(e);
                joints.weights.push(1.0);
            }
            self.turning_joints = joints;
        }
    }

    /// The goal of effector `k` this step.
    pub(super) fn goal(&self, k: usize) -> Option<OrientationGoal> {
        self.goals.get(k).copied().flatten()
    }

    /// The effectors with an orientation goal this step that are not among `joints`.
    pub(super) fn turning_outside<'a>(
        &'a self,
        joints: &'a [usize],
    ) -> impl Iterator<Item = usize> + 'a {
        self.turning.iter().copied().filter(|e| !joints.contains(e))
    }

    /// The goals in the root's space, as the importance reads them (empty for none), into
    /// `out`.
    pub(super) fn root_space_goals(&self, state: &State, out: &mut Vec<Option<(DQuat, f64)>>) {
        let root_from_anchor = state.root_in_anchor.rotation.conjugate();
        out.clear();
        let goals = self.goals.iter();
        out.extend(goals.map(|g| g.map(|g| (root_from_anchor * g.rotation, g.weight))));
    }
}
