//! Damped least-squares IK: one chain ([`chain`]: an arm, a leg) or several effectors stacked in one
//! solve ([`tasks`], with the root as extra degrees of freedom in full-body mode). Both take the
//! same [`IkParams`] and per-joint travel limits, and report an [`IkReport`].

pub mod chain;
pub mod tasks;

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

/// What a solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IkReport {
    /// Iterations run.
    pub iterations: usize,
    /// Largest effector-to-target distance at the end (rig units).
    pub residual: f64,
}

impl IkReport {
    /// This solve followed by `more`: their iterations, the later residual.
    pub fn then(self, more: IkReport) -> IkReport {
        IkReport {
            iterations: self.iterations + more.iterations,
            residual: more.residual,
        }
    }
}
