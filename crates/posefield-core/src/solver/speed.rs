//! Joint speed limits for one step, shared by the single-chain and the stacked IK (as mink
//! composes small limit objects): how far the field may turn a joint, and how far the IK may
//! still turn it once the field has had its share.

use glam::DQuat;

use super::settings::{Method, StepSettings};
use crate::math::{angle_between, turn_at_most};

/// Full body: the root's height changes no faster than this, cm/s (a quick crouch or rise)...
const ROOT_SPEED_CM_S: f64 = 150.0;
/// ... or than the fastest-rising or -sinking target, times this: a head that jumps, drops or
/// ducks faster carries the root with it (a body can; a headset left behind is the worst thing
/// it can do).
const ROOT_FOLLOWS: f64 = 1.25;
/// A target that moved faster than this since the last step, cm/s, has jumped (a tracker lost
/// and found again, a teleport): no body moves so fast, so for that step the hard speed limit is
/// lifted and the body meets it at once rather than trailing it for several frames.
pub(super) const JUMP_CM_S: f64 = 2000.0;

/// How the targets moved since the last step (cm): the farthest any moved, and the farthest
/// along up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TargetMotion {
    /// The largest move of a target.
    pub fastest_cm: f64,
    /// The largest move of a target along up (either way).
    pub rise_cm: f64,
}

/// How far joints may turn during one step, radians (the settings' speeds times the frame
/// time). The first step after a reset has no previous frame to stay smooth with: nothing is
/// limited and the field goes all the way. The field's rates are apf's (1 for the methods
/// without a field).
#[derive(Clone, Copy, Debug)]
pub struct SpeedBudget {
    /// Fraction of the way to the blended candidates the field covers this step.
    pub rate: f64,
    /// Fraction of the way the smoothed blend follows the candidates' blend this step (1: no
    /// smoothing).
    pub smoothing: f64,
    /// The same for the root's height and tilt (full body).
    pub root_rate: f64,
    /// The field's turn of a joint the IK does not move.
    pub field: f64,
    /// The field's turn of a joint the IK moves too.
    pub chain_field: f64,
    /// The IK's turn of a spine joint that only helps the arms.
    pub spine: f64,
    /// Any joint the IK moves, the field's share included: the soft limit.
    pub soft: f64,
    /// The hard limit, which holds even while catching up.
    pub hard: f64,
    /// Full body: how far the root may move this step, cm (its height: see `ROOT_SPEED_CM_S`).
    pub root_cm: f64,
    /// A target jumped this step (see [`JUMP_CM_S`]): the hard limit is lifted.
    pub jumped: bool,
}

impl SpeedBudget {
    /// The budget of a step `dt` seconds long (`fresh`: the first after a reset) whose targets
    /// moved by `moved` since the last.
    pub fn new(settings: &StepSettings, dt: f64, fresh: bool, moved: TargetMotion) -> SpeedBudget {
        if fresh {
            return SpeedBudget {
                rate: 1.0,
                smoothing: 1.0,
                root_rate: 1.0,
                field: f64::INFINITY,
                chain_field: f64::INFINITY,
                spine: f64::INFINITY,
                soft: f64::INFINITY,
                hard: f64::INFINITY,
                root_cm: f64::INFINITY,
                jumped: false,
            };
        }
        let jumped = moved.fastest_cm > JUMP_CM_S * dt;
        let per_step = |deg_s: f64| (deg_s * dt).to_radians();
        // Only apf's field reads its rates (three exponentials a step): the others take 1.
        let field = settings.method == Method::Apf;
        let rate = |time_constant_s: f64| match time_constant_s {
            s if s > 0.0 && field => 1.0 - (-dt / s).exp(),
            _ => 1.0,
        };
        SpeedBudget {
            rate: rate(settings.field_time_constant_s),
            smoothing: rate(settings.field_smoothing_s),
            root_rate: rate(settings.root_time_constant_s),
            field: per_step(settings.max_field_speed_deg_s),
            chain_field: per_step(settings.max_chain_field_speed_deg_s),
            spine: per_step(settings.max_spine_ik_speed_deg_s),
            soft: per_step(settings.max_ik_speed_deg_s),
            // A hair under: a joint held at the limit must not read as faster than it in rounding.
            hard: match jumped {
                true => f64::INFINITY,
                false => per_step(settings.max_joint_speed_deg_s) * (1.0 - 1e-6),
            },
            root_cm: match jumped {
                true => f64::INFINITY,
                false => (ROOT_SPEED_CM_S * dt).max(ROOT_FOLLOWS * moved.rise_cm),
            },
            jumped,
        }
    }

    /// The soft limit of a joint, tighter for a spine joint that only helps.
    pub fn soft_limit(&self, helping_spine: bool) -> f64 {
        if helping_spine {
            self.spine.min(self.soft)
        } else {
            self.soft
        }
    }

    /// What each of `joints` may still turn under `limit(k)`, given where it started the step
    /// (`previous`) and where it is now (`rotations`): the limit holds for the whole step, the
    /// field's share included.
    pub fn travel_left(
        joints: &[usize],
        limit: impl Fn(usize) -> f64,
        previous: &[DQuat],
        rotations: &[DQuat],
        out: &mut Vec<f64>,
    ) {
        out.clear();
        out.extend(
            joints
                .iter()
                .enumerate()
                .map(|(k, &j)| (limit(k) - angle_between(previous[j], rotations[j])).max(0.0)),
        );
    }
}

/// Holds each of `joints` within `limit` (radians) of where it started the step (`previous`):
/// for a stage after the IK that turns joints on its own (the legs' placement, the look-at).
pub fn hold_travel(
    rotations: &mut [DQuat],
    previous: &[DQuat],
    joints: impl IntoIterator<Item = usize>,
    limit: f64,
) {
    for j in joints {
        rotations[j] = turn_at_most(previous[j], rotations[j], limit);
    }
}
