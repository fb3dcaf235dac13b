//! What a headset and two controllers see, in a form that means the same for every rig and
//! body: the [`Trackers`] (head and hands, position and rotation) in the *tracker space* (the
//! canonical world: y up, the floor at 0, lengths in cm at the library's body size), their recent
//! past ([`TrackerHistory`]), and the features of that past a motion index is searched by
//! ([`FeatureLayout`]).
//!
//! The build reads library clips through it and the runtime a character's steps, with the same
//! code: a feature means the same thing on both sides (MMVR's and Unreal's motion matching rest
//! on that too). Both calibrate a headset's axes the same way: on the first frame the body
//! faces its heading and the head looks ahead ([`Calibration`]).

mod entries;
mod features;
mod heading;
mod history;
mod index;
mod search;

use glam::{DQuat, DVec3};

use crate::character::{canonical_from_world, Character};
use crate::pose::Transform;
use crate::rig::UpAxis;

pub use entries::{body_outputs, body_yaw, entries, OUTPUTS};
pub use features::{wrapped, FeatureKind, FeatureLayout, Features};
pub use heading::{
    default_heading_layout, heading_layout, HeadingModel, HEADING_EXTRA_KINDS, HEADING_KINDS,
    HEADING_RIDGE, HEADING_WINDOW_S,
};
pub use history::TrackerHistory;
pub use index::{
    ClipTrack, IndexHeader, MatchWeights, MotionIndex, Predictor, LEFT_FOOT, LEG_SLOTS, RIGHT_FOOT,
};
pub use search::{body_at, head_at, Entry, MatchIndex};

/// The head and both hands (right, left), each a position and a rotation in the tracker space.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Trackers {
    /// The head: where it is and how it is turned (calibrated: see [`Calibration`]).
    pub head: (DVec3, DQuat),
    /// The right and the left hand.
    pub hands: [(DVec3, DQuat); 2],
}

/// From a rig's world to the tracker space: turn to y up, lift the floor to 0, scale to the
/// library's body size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerSpace {
    canonical_from_world: DQuat,
    up: DVec3,
    /// The floor's height along up, rig units.
    floor: f64,
    /// Centimetres at the library's body size per rig unit.
    scale: f64,
}

impl TrackerSpace {
    /// The space of `character`'s world (its up axis, units and body size) for a library of
    /// bodies `body_size_cm`, the floor at `floor` (rig units along up).
    pub fn of(character: &Character, body_size_cm: f64, floor: f64) -> TrackerSpace {
        let skeleton = character.skeleton();
        let scale = skeleton.cm_per_unit() * body_size_cm / character.size_cm();
        TrackerSpace::scaled(skeleton.up(), floor, scale)
    }

    /// The space of a rig with up axis `up`, the floor at `floor` (rig units along up), `scale`
    /// centimetres at the library's body size per rig unit.
    pub fn scaled(up: UpAxis, floor: f64, scale: f64) -> TrackerSpace {
        TrackerSpace {
            canonical_from_world: canonical_from_world(up),
            up: up.vector(),
            floor,
            scale,
        }
    }

    /// A world point in the tracker space.
    pub fn point(&self, p: DVec3) -> DVec3 {
        self.canonical_from_world * (p - self.up * self.floor) * self.scale
    }

    /// A world rotation in the tracker space.
    pub fn rotation(&self, q: DQuat) -> DQuat {
        (self.canonical_from_world * q).normalize()
    }

    /// A tracker-space point back in the world.
    pub fn world_point(&self, p: DVec3) -> DVec3 {
        self.canonical_from_world.conjugate() * (p / self.scale) + self.up * self.floor
    }

    /// A tracker-space rotation back in the world.
    pub fn world_rotation(&self, q: DQuat) -> DQuat {
        (self.canonical_from_world.conjugate() * q).normalize()
    }

    /// Rig units per tracker-space centimetre.
    pub fn units_per_cm(&self) -> f64 {
        1.0 / self.scale
    }

    /// Trackers from the head's and the hands' world transforms (hands right then left).
    pub fn trackers(
        &self,
        head: Transform,
        hands: [Transform; 2],
        calibration: &Calibration,
    ) -> Trackers {
        let one = |t: Transform| (self.point(t.translation), self.rotation(t.rotation));
        let (p, q) = one(head);
        Trackers {
            head: (p, (q * calibration.head).normalize()),
            hands: hands.map(one),
        }
    }
}

/// How a headset's axes sit on the head: taken on the first frame, where the body faces its
/// heading and the head looks ahead, so that a calibrated head rotation's `z` is the way the head
/// faces and its `y` the head's up, whatever the device's (or the rig's head joint's) axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// Multiplied on the right of the head's tracker-space rotation.
    pub head: DQuat,
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration {
            head: DQuat::IDENTITY,
        }
    }
}

impl Calibration {
    /// The calibration that makes `head` (a tracker-space rotation) the yaw `heading` (a
    /// rotation about y taking +z to the body's forward).
    pub fn of(head: DQuat, heading: DQuat) -> Calibration {
        Calibration {
            head: (head.conjugate() * heading).normalize(),
        }
    }

    /// The body heading of `world_from_root` (the rig's root, `character`'s) as a tracker-space
    /// yaw.
    pub fn heading(character: &Character, world_from_root: DQuat) -> DQuat {
        let up = character.skeleton().up();
        let heading = character.heading(world_from_root);
        let c = canonical_from_world(up);
        (c * heading * c.conjugate()).normalize()
    }
}

/// The yaw (radians about y, 0 facing +z, positive toward +x) of a tracker-space rotation's
/// forward axis; None where it looks straight up or down.
pub fn yaw_of(q: DQuat) -> Option<f64> {
    let f = q * DVec3::Z;
    (f.x.hypot(f.z) > 1e-6).then(|| f.x.atan2(f.z))
}

/// The yaw rotation by `angle` (radians about y).
pub fn yaw_rotation(angle: f64) -> DQuat {
    DQuat::from_rotation_y(angle)
}

/// Up in the tracker space.
pub const UP: DVec3 = DVec3::Y;

/// A rig's up axis as the tracker space reads it (used by tests).
pub fn canonical_up(up: UpAxis) -> DVec3 {
    canonical_from_world(up) * up.vector()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_reads_the_forward_axis() {
        assert_eq!(yaw_of(DQuat::IDENTITY), Some(0.0));
        let q = yaw_rotation(0.7);
        assert!((yaw_of(q).unwrap() - 0.7).abs() < 1e-12);
        assert!(yaw_of(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)).is_none());
        for up in [UpAxis::Y, UpAxis::Z] {
            assert!((canonical_up(up) - UP).length() < 1e-12);
        }
    }

    #[test]
    fn calibration_makes_the_first_head_the_heading() {
        let head = DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 0.4);
        let heading = yaw_rotation(0.5);
        let c = Calibration::of(head, heading);
        assert!(((head * c.head) * DVec3::Z - heading * DVec3::Z).length() < 1e-12);
    }
}
