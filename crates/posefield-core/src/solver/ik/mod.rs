//! Damped least-squares IK: one chain ([`chain`]: an arm, a leg) or several effectors stacked in one
//! solve ([`tasks`], with the root as extra degrees of freedom in full-body mode). Both take the
//! same [`IkParams`] and per-joint travel limits, and report an [`IkReport`].

pub mod chain;
pub mod tasks;

use glam::{DQuat, DVec3};

use crate::math;

/// An effector's orientation to meet (in the solve's space), and how much it matters relative
/// to the effector's position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationGoal {
    /// The effector joint's rotation to reach.
    pub rotation: DQuat,
    /// Weight of the orientation rows against the position's (1: a turn of `max_step` counts as
    /// much as a move of `max_error_step`).
    pub weight: f64,
}

/// An orientation goal is met when the effector is within this of it, radians (0.05°).
pub const ORIENTATION_TOLERANCE: f64 = 0.05 * std::f64::consts::PI / 180.0;

impl OrientationGoal {
    /// The rotation vector taking `current` (the effector's rotation) onto the goal.
    pub fn error(&self, current: DQuat) -> DVec3 {
        math::log(self.rotation * current.conjugate())
    }
}

/// How a DLS solve runs (lengths in rig units, angles in radians).
#[derive(Clone, Copy, Debug)]
pub struct IkParams {
    /// Damping λ: larger is steadier near singularities, slower to converge.
    pub damping: f64,
    /// Every effector within this of its target ends the solve.
    pub tolerance: f64,
    /// Iterations at most.
    pub max_iterations: usize,
    /// Largest joint rotation per iteration: keeps a far target from flinging the arm.
    pub max_step: f64,
    /// Largest effector correction per iteration: the linearisation only holds nearby, and near
    /// a stretched-arm singularity an unclamped error sends the joints spinning.
    pub max_error_step: f64,
    /// Aim at the nearest point within the chain's reach when the target lies beyond it: the
    /// chain stretches toward the target instead of fighting for the unreachable (chains only).
    pub clamp_to_reach: bool,
}

impl IkParams {
    /// The length a radian of an orientation row is worth: a turn of `max_step` weighs as much
    /// as a move of `max_error_step`, whatever the rig's units.
    pub fn orientation_lever(&self) -> f64 {
        self.max_error_step / self.max_step.max(1e-9)
    }

    /// A rotation vector (an error, a joint's turn) shortened to the largest turn of one
    /// iteration.
    #[inline]
    pub fn clamp_turn(&self, turn: DVec3) -> DVec3 {
        math::clamp_length(turn, self.max_step)
    }
}

/// What a solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IkReport {
    /// Iterations run.
    pub iterations: usize,
    /// Largest effector-to-target distance at the end (rig units).
    pub residual: f64,
    /// Largest effector-to-goal orientation error at the end, radians (0 without goals).
    pub angle: f64,
    /// The target lay beyond the chain's reach: the solve aimed at the nearest point within it
    /// (its residual is to that point).
    pub beyond_reach: bool,
}

impl IkReport {
    /// This solve followed by `more`: their iterations, the later residual.
    pub fn then(self, more: IkReport) -> IkReport {
        IkReport {
            iterations: self.iterations + more.iterations,
            residual: more.residual,
            angle: more.angle,
            beyond_reach: self.beyond_reach || more.beyond_reach,
        }
    }
}
