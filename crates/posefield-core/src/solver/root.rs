//! Where the character's root is: given each step, kept, or, in full-body mode, solved.
//!
//! The solver works in an *anchor* space. With a given root the anchor is the root itself. In
//! full-body mode the anchor is a heading frame on the floor (the root's ground point, turned to
//! its heading), and the root's transform in it (height and tilt, the stored poses' own terms) is
//! solved: pulled toward the candidates' and moved by the IK.

use glam::{DQuat, DVec3};

use crate::pose::Transform;

/// How a step is told about the root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RootInput {
    /// The root stays where it is (full-body mode: it is solved, heading included).
    Keep,
    /// The root's world transform (`world_from_root`).
    Given(Transform),
    /// Full body: the heading frame (`world_from_heading`: the root's point on the floor and
    /// its heading, up unchanged); height and tilt are solved.
    Ground(Transform),
}

/// The heading frame of `world_from_root`: its position dropped onto the floor (height `floor`
/// along `up`), turned about up by its yaw (measured on `forward`, the rig's reference forward).
pub fn ground_of(world_from_root: Transform, up: DVec3, forward: DVec3, floor: f64) -> Transform {
    let p = world_from_root.translation;
    let on_floor = p - up * (p.dot(up) - floor);
    let f = world_from_root.rotation * forward;
    let f = f - up * f.dot(up);
    let yaw = if f.length() > 1e-9 {
        DQuat::from_rotation_arc(forward, f.normalize())
    } else {
        DQuat::IDENTITY
    };
    Transform::new(yaw, on_floor)
}

/// A root transform in a heading frame from a height above the floor and a tilt.
pub fn root_in_ground(tilt: DQuat, height: f64, up: DVec3) -> Transform {
    Transform::new(tilt.normalize(), up * height)
}
