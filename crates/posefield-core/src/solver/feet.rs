//! Feet that are not effectors in full-body mode: planted where they stand, so the body moves
//! over them (a crouch bends the knees instead of sinking the feet). A foot steps only when the
//! hip has moved too far from it (along the floor, or beyond the leg's reach): it then walks to
//! where the candidates place it under the hip, along a low arc at a bounded speed, and plants
//! again on the floor it left.

use glam::DVec3;

use super::ik::chain::Chain;

/// Highest point of a step's arc, as a fraction of the step's length.
const STEP_LIFT: f64 = 0.2;

/// One free foot's state.
#[derive(Clone, Debug)]
pub struct Foot {
    /// The leg, thigh to foot.
    pub chain: Chain,
    /// Where the foot is planted (world), if it is.
    pub anchor: Option<DVec3>,
    /// A step under way: from, to, and how far along (0 to 1).
    step: Option<(DVec3, DVec3, f64)>,
}

/// What a foot needs to know each step (world space).
pub struct FootContext {
    /// Where the candidates would put the foot.
    pub desired: DVec3,
    /// The hip (the leg's first joint).
    pub hip: DVec3,
    /// The up axis.
    pub up: DVec3,
    /// Along-floor distance from hip to foot beyond which a step is taken.
    pub step_distance: f64,
    /// Step speed (rig units per second) and frame time.
    pub speed: f64,
    /// Seconds per step.
    pub dt: f64,
}

fn along_floor(v: DVec3, up: DVec3) -> DVec3 {
    v - up * v.dot(up)
}

impl Foot {
    /// A foot that plants where it stands on the first step.
    pub fn new(chain: Chain) -> Foot {
        Foot {
            chain,
            anchor: None,
            step: None,
        }
    }

    /// Forgets where it was.
    pub fn reset(&mut self) {
        self.anchor = None;
        self.step = None;
    }

    /// Where the IK should hold the foot this step.
    pub fn target(&mut self, c: &FootContext) -> DVec3 {
        let anchor = *self.anchor.get_or_insert(c.desired);
        if self.step.is_none() {
            let far = along_floor(anchor - c.hip, c.up).length() > c.step_distance;
            let out_of_reach = (anchor - c.hip).length() > 0.98 * self.chain.reach;
            if !(far || out_of_reach) {
                return anchor;
            }
            // Step to where the candidates put the foot relative to the hip, on the same floor.
            let goal = c.hip + along_floor(c.desired - c.hip, c.up);
            let goal = goal + c.up * (anchor.dot(c.up) - goal.dot(c.up));
            self.step = Some((anchor, goal, 0.0));
        }
        let Some((from, to, done)) = self.step else {
            return anchor;
        };
        let length = (to - from).length().max(1e-9);
        let done = (done + c.speed * c.dt / length).min(1.0);
        let lift = c.up * (STEP_LIFT * length * (std::f64::consts::PI * done).sin());
        let at = from.lerp(to, done) + lift;
        if done >= 1.0 {
            self.anchor = Some(to);
            self.step = None;
        } else {
            self.step = Some((from, to, done));
        }
        at
    }
}
