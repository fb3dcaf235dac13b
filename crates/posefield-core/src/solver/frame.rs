//! The step frame: what a step is asked, in every space its stages read, built once at the
//! step's start. The root input is applied to the character's state here (the only stage
//! before retrieval that moves it: a given root, a ground frame, or the free root carried by the
//! head), then the targets, orientation goals and look-at point go into the anchor's space, the
//! targets into the root's too, and the targets' recent paths are read from the character's
//! history.

use glam::{DQuat, DVec3};

use super::aims::Aims;
use super::ik::tasks::TaskJoints;
use super::ik::OrientationGoal;
use super::rig::Rig;
use super::root::RootInput;
use super::state::State;
use super::{checked_transform, free_root, Method, SolverSettings};
use crate::error::Result;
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
    /// Applies `root` to `state` and fills the frame for a step toward `targets` (world) with
    /// `aims`. The inputs are checked already.
    pub(super) fn begin(
        &mut self,
        rig: &Rig,
        settings: &SolverSettings,
        state: &mut State,
        targets: &[DVec3],
        aims: &Aims,
        root: RootInput,
    ) -> Result<()> {
        self.settle_root(rig, settings, state, root)?;
        remember(rig, settings, state, targets, &mut self.history);
        if self.free_anchor {
            free_root::carry_anchor(rig, settings, state);
        }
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
        Ok(())
    }

    /// Applies the step's root input to `state`; sets whether the root (and the anchor) is
    /// solved this step.
    fn settle_root(
        &mut self,
        rig: &Rig,
        settings: &SolverSettings,
        state: &mut State,
        root: RootInput,
    ) -> Result<()> {
        self.free_anchor =
            matches!(root, RootInput::Keep) && settings.free_root && settings.full_body;
        self.solve_root = match root {
            RootInput::Keep => settings.full_body,
            RootInput::Given(world_from_root) => {
                state.anchor = checked_transform(world_from_root, "root")?;
                state.root_in_anchor = Transform::IDENTITY;
                false
            }
            RootInput::Ground(world_from_ground) => {
                let ground = checked_transform(world_from_ground, "ground")?;
                if settings.full_body {
                    state.track_ground(ground.translation, settings.frame_time_s);
                    state.anchor = ground;
                    true
                } else {
                    state.anchor = ground.mul(&rig.standing);
                    state.root_in_anchor = Transform::IDENTITY;
                    false
                }
            }
        };
        Ok(())
    }

    /// The orientation goals in the anchor's space, the effectors that turn for them and the
    /// stacked solve's joints with them.
    fn settle_goals(&mut self, rig: &Rig, settings: &SolverSettings, state: &State, aims: &Aims) {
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

    /// The goals in the root's space, as the importance reads them (empty for none).
    pub(super) fn root_space_goals(&self, state: &State) -> Vec<Option<(DQuat, f64)>> {
        let root_from_anchor = state.root_in_anchor.rotation.conjugate();
        self.goals
            .iter()
            .map(|g| g.map(|g| (root_from_anchor * g.rotation, g.weight)))
            .collect()
    }
}

/// Keeps the world targets in the character's history and, for apf, their recent paths seen
/// from the current root into `history`.
fn remember(
    rig: &Rig,
    settings: &SolverSettings,
    state: &mut State,
    targets: &[DVec3],
    history: &mut Vec<DVec3>,
) {
    let keep = rig.lags.iter().copied().max().unwrap_or(0) + 1;
    let n = targets.len().max(1);
    let world_from_root = state.world_from_root();
    let past = &mut state.past_targets;
    if past.is_empty() {
        past.reserve_exact(keep * n);
    }
    while past.len() >= keep * n {
        past.drain(..n);
    }
    past.extend(targets);
    history.clear();
    if !matches!(settings.method, Method::Apf) {
        // Only apf's importance reads the paths (the targets themselves are kept for all).
        return;
    }
    let root_from_world = world_from_root.inverse();
    let newest = (past.len() / n).saturating_sub(1);
    for e in 0..targets.len() {
        for &lag in &rig.lags {
            let p = past[newest.saturating_sub(lag) * n + e];
            history.push(root_from_world.point(p));
        }
    }
}
