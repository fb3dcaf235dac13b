//! The step's context, the types every stage takes: [`Step`] (what a stage reads and none
//! changes: the rig, the character's settings, the step's speed budget), [`Work`] (the scratch
//! a stage fills and reads within the step), [`Scratch`] (a step's frame and work, lent by the
//! caller) and [`Solution`] (what a step did). Stages import these from here, never from
//! `step.rs`, which imports the stages.

use glam::{DQuat, DVec3};
use wide::f32x4;

use super::feet::{FootContext, Footing};
use super::frame::StepFrame;
use super::ik::tasks::{Task, TaskScratch};
use super::ik::IkParams;
use super::rig::Rig;
use super::settings::StepSettings;
use super::speed::SpeedBudget;
use super::within_limits::Projector;
use crate::database::Candidate;
use crate::field::importance::{ImportanceScratch, Weighted};
use crate::pose::Transform;

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Solution {
    /// IK iterations run.
    pub iterations: usize,
    /// Largest distance from an effector to its target after the step, cm.
    pub residual_cm: f64,
    /// Every target was met (within 0.5 cm): false means valid but out of reach.
    pub reached: bool,
    /// Candidates that attracted the pose this step.
    pub candidates: usize,
    /// Largest angle between an effector's rotation and its orientation goal after the step,
    /// degrees (0 without goals).
    pub orientation_error_deg: f64,
    /// Angle between the look-at joint's forward axis and the direction to the look-at point
    /// after the step, degrees (0 without one).
    pub look_at_error_deg: f64,
}

/// What every stage of a step reads and none changes: the rig, the character's settings and
/// the step's speed budget.
#[derive(Clone, Copy)]
pub(super) struct Step<'a> {
    pub(super) rig: &'a Rig,
    pub(super) settings: &'a StepSettings,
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
    /// Them and the targets' recent paths as the field's feature rows lay them out.
    pub(super) query: Vec<f32x4>,
    /// The importance's per-candidate buffers.
    pub(super) importance: ImportanceScratch,
    /// How far each IK joint may still turn this step.
    pub(super) travel: Vec<f64>,
    /// The step's stacked tasks and their targets (anchor space).
    pub(super) stack: (Vec<Task>, Vec<DVec3>),
    pub(super) tasks: TaskScratch,
    /// The candidates' blend per joint, and its sums in the chart.
    pub(super) blend: Vec<DQuat>,
    pub(super) sums: Vec<f32x4>,
    /// The body joints' root-space rotations (the limits' scratch).
    pub(super) model: Vec<DQuat>,
    /// The orientation goals in the root's space (what the importance reads).
    pub(super) goals: Vec<Option<(DQuat, f64)>>,
    /// The free feet's footings this step, and what their controllers read.
    pub(super) footings: Vec<Footing>,
    pub(super) feet: Vec<FootContext>,
    pub(super) steps: Vec<bool>,
    /// A body kept to go back to (the limits' yield; the carry's second reach).
    pub(super) kept: Vec<DQuat>,
    pub(super) held: Vec<DQuat>,
    /// A free root whose heading is the step's own (not a match's) may turn about up while the
    /// reach catches up; it did this step (see `free_root::keep_turn`).
    pub(super) may_turn: bool,
    pub(super) root_turned: bool,
}

/// A step's scratch: its frame (the inputs in every space its stages read) and its work. Only
/// a step reads it, and never before writing it, so any may be lent to any character's step
/// (a crowd lends one per thread); it keeps what it grew to, so steps stop allocating.
#[derive(Default)]
pub struct Scratch {
    pub(super) frame: StepFrame,
    pub(super) work: Work,
}

impl Scratch {
    /// The candidates that attracted the pose in the last step this scratch served, with their
    /// importance.
    pub fn weights(&self) -> &[Weighted] {
        &self.work.weights
    }
}
