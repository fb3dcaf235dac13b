//! Where the character's root is: given each step, kept, or, in full-body mode, solved.
//!
//! The solver works in an *anchor* space. With a given root the anchor is the root itself. In
//! full-body mode the anchor is a heading frame on the floor (the root's ground point, turned to
//! its heading), and the root's transform in it (height and tilt, the stored poses' own terms) is
//! solved: pulled toward the candidates' and moved by the IK.

use glam::{DQuat, DVec3};

use crate::pose::Transform;

/// How a step is told about the root.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum RootInput {
    /// The root stays where it is (full-body mode: it is solved, heading included).
    #[default]
    Keep,
    /// The root's world transform (`world_from_root`).
    Given(Transform),
    /// Full body: the heading frame (`world_from_heading`: the root's point on the floor and
    /// its heading, up unchanged); height and tilt are solved.
    Ground(Transform),
}

/// A root transform in a heading frame from a height above the floor and a tilt.
pub fn root_in_ground(tilt: DQuat, height: f64, up: DVec3) -> Transform {
    Transform::new(tilt.normalize(), up * height)
}
