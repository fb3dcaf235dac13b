//! Feet that are not effectors in full-body mode: planted where they stand (position and
//! orientation, sole on the floor), so the body moves over them. A foot steps when the body has
//! moved or turned away from it, or its leg can no longer reach it: to where the body's stance
//! puts it (ahead of a moving body), along a low arc, in a bounded time at a bounded speed, one
//! foot at a time, and plants again on the floor.
//!
//! Everything here is in world space, so that a planted foot stays put whatever the root does.

use glam::{DQuat, DVec3};

use super::ik::chain::Chain;

/// Highest point of a step's arc, as a fraction of the step's length (and at most a tenth of
/// the leg).
const STEP_LIFT: f64 = 0.25;
/// A step takes at least this long, seconds (people's swing phase is 0.3 to 0.4 s).
const MIN_STEP_S: f64 = 0.35;
/// A planted foot steps when the body has turned this far from it, radians.
const TURN_TO_STEP: f64 = 0.6;
/// A planted foot steps when its leg would have to stretch beyond this share of its length.
const REACH_TO_STEP: f64 = 0.97;
/// A moving body puts its next foothold this share of a step's time ahead of where it is now.
const LEAD: f64 = 0.5;
/// A stepping foot moves at least this many times as fast as the body along the floor, so that
/// a run's feet keep up with it (at the step speed setting alone a running body leaves its
/// planted foot behind, the hip stretched out of its limits). Chosen on Bandai-Namco's dataset-1
/// walks and runs held out of the database: 1 to 2.5 tried, 1.25 the closest to the clips.
const SWING_PER_BODY_SPEED: f64 = 1.25;

/// Where a foot is held: the ankle's position and the foot's and toe's orientations (world).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footing {
    /// The ankle (the foot joint).
    pub position: DVec3,
    /// The foot joint's world rotation.
    pub foot: DQuat,
    /// The toe joint's world rotation (the foot's, where the leg has no toe).
    pub toe: DQuat,
}

impl Footing {
    fn lerp(&self, to: &Footing, s: f64) -> Footing {
        Footing {
            position: self.position.lerp(to.position, s),
            foot: self.foot.slerp(to.foot, s).normalize(),
            toe: self.toe.slerp(to.toe, s).normalize(),
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Stride {
    from: Footing,
    to: Footing,
    /// Seconds taken so far, and in all.
    done: f64,
    duration: f64,
}

/// A free foot's leg: read only, shared by every character of a rig.
#[derive(Clone, Debug)]
pub struct Leg {
    /// The leg, thigh to foot.
    pub chain: Chain,
    /// The toe joint, where the leg has one.
    pub toe: Option<usize>,
}

impl Leg {
    /// Whether `j` is one of the leg's joints (its chain, foot or toe).
    pub fn holds(&self, j: usize) -> bool {
        self.chain.joints.contains(&j) || self.chain.effector == j || self.toe == Some(j)
    }
}

/// One free foot's state: where it is planted, or its step under way.
#[derive(Clone, Debug, Default)]
pub struct Foot {
    /// Where the foot is planted, if it is.
    planted: Option<Footing>,
    step: Option<Stride>,
}

/// What the feet need to know each step (world space).
pub struct FootContext {
    /// Where the body's stance would put this foot now.
    pub stance: Footing,
    /// How fast the body moves along the floor (world units per second).
    pub velocity: DVec3,
    /// The hip (the leg's first joint).
    pub hip: DVec3,
    /// The up axis.
    pub up: DVec3,
    /// Along-floor distance from the stance beyond which a planted foot steps.
    pub step_distance: f64,
    /// Step speed at most (world units per second).
    pub speed: f64,
    /// Seconds per solver step.
    pub dt: f64,
}

fn along_floor(v: DVec3, up: DVec3) -> DVec3 {
    v - up * v.dot(up)
}

impl Foot {
    /// Forgets where it was.
    pub fn reset(&mut self) {
        self.planted = None;
        self.step = None;
    }

    /// Where the foot is planted (its ankle, world), while it is not stepping.
    pub fn planted_at(&self) -> Option<DVec3> {
        self.planted
            .filter(|_| self.step.is_none())
            .map(|p| p.position)
    }

    /// True while the foot is on its way to a new foothold.
    pub fn stepping(&self) -> bool {
        self.step.is_some()
    }

    /// True when the planted foot should step (the body moved or turned away, or the leg cannot
    /// reach it).
    pub fn wants_to_step(&self, leg: &Leg, c: &FootContext) -> bool {
        let Some(planted) = self.planted else {
            return false;
        };
        if self.step.is_some() {
            return false;
        }
        let moved =
            along_floor(c.stance.position - planted.position, c.up).length() > c.step_distance;
        let turned = planted.foot.angle_between(c.stance.foot) > TURN_TO_STEP;
        let stretched = (planted.position - c.hip).length() > REACH_TO_STEP * leg.chain.reach;
        moved || turned || stretched
    }

    /// True when the leg cannot reach its planted foot at all: it must step now, whatever the
    /// other foot does.
    pub fn cannot_reach(&self, leg: &Leg, c: &FootContext) -> bool {
        self.planted
            .is_some_and(|p| (p.position - c.hip).length() > leg.chain.reach)
    }

    /// Starts a step toward where the stance will be by the time it lands (on the floor the foot
    /// left).
    pub fn start_step(&mut self, c: &FootContext) {
        let Some(from) = self.planted else {
            return;
        };
        let flat_velocity = along_floor(c.velocity, c.up);
        let speed = c.speed.max(SWING_PER_BODY_SPEED * flat_velocity.length());
        let guess =
            (along_floor(c.stance.position - from.position, c.up).length() / speed).max(MIN_STEP_S);
        let mut to = c.stance;
        to.position += flat_velocity * guess * (1.0 + LEAD);
        to.position += c.up * (from.position.dot(c.up) - to.position.dot(c.up));
        let length = (to.position - from.position).length();
        let duration = (length / speed).max(MIN_STEP_S);
        self.step = Some(Stride {
            from,
            to,
            done: 0.0,
            duration,
        });
    }

    /// Where the foot is held this step: planted (on the first call, where the body's stance
    /// puts it), or along its step's arc.
    pub fn footing(&mut self, leg: &Leg, c: &FootContext) -> Footing {
        let planted = *self.planted.get_or_insert(c.stance);
        let Some(mut step) = self.step else {
            return planted;
        };
        step.done = (step.done + c.dt).min(step.duration);
        let t = step.done / step.duration;
        let s = t * t * (3.0 - 2.0 * t);
        let length = (step.to.position - step.from.position).length();
        let lift = (STEP_LIFT * length).min(0.1 * leg.chain.reach);
        let mut at = step.from.lerp(&step.to, s);
        at.position += c.up * (lift * 4.0 * s * (1.0 - s));
        if t >= 1.0 {
            self.planted = Some(step.to);
            self.step = None;
        } else {
            self.step = Some(step);
        }
        at
    }
}

/// Which free feet start a step this frame: a foot that cannot reach always; otherwise the one
/// that most wants to, while no other is stepping (feet alternate).
pub fn choose_steps(legs: &[Leg], feet: &[Foot], contexts: &[FootContext], start: &mut Vec<bool>) {
    start.clear();
    start.extend(
        feet.iter()
            .zip(legs)
            .zip(contexts)
            .map(|((f, leg), c)| f.cannot_reach(leg, c) && !f.stepping()),
    );
    if feet.iter().any(Foot::stepping) || start.iter().any(|&s| s) {
        return;
    }
    let distance = |f: &Foot, c: &FootContext| {
        f.planted.map_or(0.0, |p| {
            along_floor(c.stance.position - p.position, c.up).length()
        })
    };
    let wanting = feet
        .iter()
        .zip(contexts)
        .enumerate()
        .filter(|(k, (f, c))| f.wants_to_step(&legs[*k], c))
        .max_by(|a, b| distance(a.1 .0, a.1 .1).total_cmp(&distance(b.1 .0, b.1 .1)));
    if let Some((k, _)) = wanting {
        start[k] = true;
    }
}
