//! A character's match (see `matching.rs`): its trackers' past, the clip it plays and where, the
//! alignment of that clip to the user, what of a switch's difference is left, and the feet:
//! where the playing clip puts them, on the floor (the clip's body is lifted or lowered to meet
//! the user's head; its feet are not), a planted foot locked where it landed until the clip lifts
//! it, a released lock's difference dying away as a switch's does.

use glam::{DQuat, DVec3};

use super::feet::Footing;
use crate::pose::Transform;
use crate::tracking::{yaw_rotation, Calibration, Entry, TrackerHistory, LEFT_FOOT, RIGHT_FOOT};

/// A 2-D rigid motion in the tracker space: a turn about up, then a shift along the floor.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Align {
    pub(super) yaw: f64,
    pub(super) shift: DVec3,
}

impl Align {
    pub(super) fn point(&self, p: DVec3) -> DVec3 {
        yaw_rotation(self.yaw) * p + self.shift
    }

    /// The alignment turning by `yaw` that takes the clip's head point `clip` over the user's
    /// `user` (on the floor).
    pub(super) fn through(clip: DVec3, user: DVec3, yaw: f64) -> Align {
        let ground = |p: DVec3| DVec3::new(p.x, 0.0, p.z);
        Align {
            yaw,
            shift: ground(user) - yaw_rotation(yaw) * ground(clip),
        }
    }
}

/// The body a match gives, tracker space: the root's place and character frame, the leg slots'
/// canonical orientations.
#[derive(Clone, Copy, Debug)]
pub(super) struct Body {
    pub(super) root: DVec3,
    pub(super) frame: DQuat,
    pub(super) legs: [DQuat; 8],
}

/// What of a switch's difference is left to die away.
#[derive(Clone, Copy, Debug)]
pub(super) struct Offsets {
    pub(super) root: DVec3,
    pub(super) frame: DQuat,
    pub(super) legs: [DQuat; 8],
}

impl Default for Offsets {
    fn default() -> Self {
        Offsets {
            root: DVec3::ZERO,
            frame: DQuat::IDENTITY,
            legs: [DQuat::IDENTITY; 8],
        }
    }
}

/// A character's match: its trackers' past, where it plays.
#[derive(Clone, Debug, Default)]
pub struct MatchState {
    pub(super) history: TrackerHistory,
    pub(super) calibration: Option<Calibration>,
    /// Seconds since the first matched step.
    pub(super) now_s: f64,
    pub(super) yaw: f64,
    pub(super) playing: Option<(Entry, f64)>,
    pub(super) align: Align,
    pub(super) since_search_s: f64,
    pub(super) offsets: Offsets,
    pub(super) last: Option<Body>,
    pub(super) query: Vec<f32>,
    pub(super) raw: Vec<f32>,
    pub(super) offered: Vec<(f64, u32)>,
    /// The body's rotations in the root's space, for setting the legs.
    pub(super) model: Vec<DQuat>,
    /// Which joints lie in a leg (a slot's or below one).
    pub(super) in_leg: Vec<bool>,
    /// The leg slots' orientations this step sets after the attraction.
    pub(super) legs: Option<[DQuat; 8]>,
    /// How far the clip's body is lifted to put its head at the user's (tracker space, cm).
    pub(super) hang: f64,
    /// The playing frame's planted feet ([`LEFT_FOOT`], [`RIGHT_FOOT`]).
    pub(super) contact: u8,
    /// Where the feet go (see `match_feet`).
    pub(super) feet: MatchFeet,
}

impl MatchState {
    /// Forgets the past (a reset).
    pub(super) fn clear(&mut self) {
        self.history.clear();
        self.calibration = None;
        self.now_s = 0.0;
        self.playing = None;
        self.last = None;
        self.legs = None;
        self.offsets = Offsets::default();
        self.feet = Default::default();
    }

    /// The entry playing and its fractional index frame.
    pub fn playing(&self) -> Option<(Entry, f64)> {
        self.playing
    }
}

/// What a character's match stage played at its last step ([`State::matched`](super::State::matched)): which library
/// clip, where in it, the feet it plants and the heading it gives the body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchView {
    /// The clip's place in the motion index ([`MotionIndex::clips`](crate::tracking::MotionIndex)).
    pub clip: u32,
    /// The clip's index in the database's sources (`header.sources`: its file).
    pub source: u32,
    /// The index frame playing, fractional (the play advances between index frames).
    pub frame: f64,
    /// The same as seconds into the clip.
    pub time_s: f64,
    /// Whether the clip plants each foot there, left then right (a planted foot is locked
    /// where it landed until the clip lifts it).
    pub planted: [bool; 2],
    /// The body's heading the match gives (blending in what is left of a switch): the world
    /// rotation about up from the rig's reference forward, as [`Character::heading`] reads a
    /// root.
    ///
    /// [`Character::heading`]: crate::character::Character::heading
    pub heading: DQuat,
    /// That heading's forward direction along the floor (world, unit).
    pub forward: DVec3,
}

impl MatchState {
    /// The alignment is taken anew at the next play (a new match).
    pub(super) fn align_fresh(&mut self) {
        self.align.yaw = f64::NAN;
    }
}

/// A lock lets go where the clip's foot has moved this far from it (cm at the library's body
/// size): the clip no longer stands there.
const MAX_SLIP_CM: f64 = 25.0;
/// Half-life of a released lock's difference, seconds.
const RELEASE_HALF_LIFE_S: f64 = 0.1;

/// One foot's wish and lock (world space).
#[derive(Clone, Copy, Debug, Default)]
struct FootPlan {
    wanted: Option<Footing>,
    lock: Option<Footing>,
    release: DVec3,
}

/// Both feet, left then right.
#[derive(Clone, Copy, Debug, Default)]
pub struct MatchFeet {
    feet: [FootPlan; 2],
}

impl MatchFeet {
    /// Takes where the clip puts each foot (`joints`: each side's foot and toe joints;
    /// `slip_cm_units` rig units per library cm; `frames`: the body with the match's legs, anchor
    /// space), `lift` the world vector the body was lifted by to meet the head, `contact` the
    /// clip's planted feet, `dt` the step's seconds.
    pub(super) fn take(
        &mut self,
        joints: [(Option<usize>, Option<usize>); 2],
        slip_cm_units: f64,
        anchor: &Transform,
        frames: &[Transform],
        (lift, contact, dt): (DVec3, u8, f64),
    ) {
        let decay = (-dt * std::f64::consts::LN_2 / RELEASE_HALF_LIFE_S).exp();
        let slip = MAX_SLIP_CM * slip_cm_units;
        for (side, plan) in self.feet.iter_mut().enumerate() {
            let (foot, toe) = joints[side];
            let Some(foot) = foot else {
                plan.wanted = None;
                continue;
            };
            let at = |j: usize| anchor.mul(&frames[j]);
            let foot_world = at(foot);
            let toe_world = toe.map_or(foot_world, at);
            let wanted = Footing {
                position: foot_world.translation - lift,
                foot: foot_world.rotation,
                toe: toe_world.rotation,
            };
            let planted = contact & [LEFT_FOOT, RIGHT_FOOT][side] != 0;
            plan.release *= decay;
            // A lock takes the foot where it is now (its release's difference included), so
            // that neither a lock nor its release moves it.
            let held = plan
                .lock
                .filter(|l| planted && (l.position - wanted.position).length() < slip);
            if let (Some(l), None) = (plan.lock, held) {
                plan.release = l.position - wanted.position;
            }
            plan.lock = match (planted, held) {
                (true, Some(l)) => Some(l),
                (true, None) => Some(Footing {
                    position: wanted.position + plan.release,
                    ..wanted
                }),
                (false, _) => None,
            };
            plan.wanted = Some(wanted);
        }
    }

    /// Foot `side`'s footing now (world), None where the leg has no foot.
    pub(super) fn footing(&self, side: usize) -> Option<Footing> {
        let plan = &self.feet[side];
        let wanted = plan.wanted?;
        Some(plan.lock.unwrap_or(Footing {
            position: wanted.position + plan.release,
            ..wanted
        }))
    }
}

/// A character's learned heading: its trackers' past and the heading it gives.
#[derive(Clone, Debug, Default)]
pub struct HeadingState {
    pub(super) history: TrackerHistory,
    pub(super) calibration: Option<Calibration>,
    pub(super) now_s: f64,
    pub(super) yaw: f64,
    pub(super) raw: Vec<f32>,
    /// The body's heading (radians about up in the tracker space), smoothed; None before the
    /// first step.
    pub(super) body_yaw: Option<f64>,
}

impl HeadingState {
    /// As if no step had been taken.
    pub(super) fn clear(&mut self) {
        self.history.clear();
        self.calibration = None;
        self.body_yaw = None;
        self.now_s = 0.0;
    }
}
