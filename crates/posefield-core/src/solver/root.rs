//! Where the character's root is: given each step, kept, or, in full-body mode, solved.
//!
//! The solver works in an *anchor* space. With a given root the anchor is the root itself. In
//! full-body mode the anchor is a heading frame on the floor (the root's ground point, turned to
//! its heading), and the root's transform in it (height and tilt, the stored poses' own terms) is
//! solved: pulled toward the candidates' and moved by the IK.

use glam::{DQuat, DVec3};

use super::rig::Rig;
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

impl Rig {
    /// The heading frame under `world_from_root` (what [`RootInput::Ground`] takes): its point
    /// dropped onto this rig's floor, turned to the character's heading.
    pub fn ground_under(&self, world_from_root: Transform) -> Transform {
        let up = self.up();
        let floor = self.settings.floor_cm / self.cm();
        let p = world_from_root.translation;
        let heading = self.character.heading(world_from_root.rotation);
        Transform::new(heading, p - up * (p.dot(up) - floor))
    }
}

/// A root transform in a heading frame from a height above the floor and a tilt.
pub fn root_in_ground(tilt: DQuat, height: f64, up: DVec3) -> Transform {
    Transform::new(tilt.normalize(), up * height)
}
