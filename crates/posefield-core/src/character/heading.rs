//! The character's frame: which way a body faces (its heading, about the up axis), from the line
//! between its thighs.

use glam::{DQuat, DVec3};

use crate::pose::Transform;
use crate::roles::Role;
use crate::skeleton::Skeleton;

/// Rotation about `up` that turns the rig's reference forward into the body's forward (the
/// left-to-right line of `pair`, the thighs, crossed with up; the root's own forward when the rig
/// has no such pair).
pub fn heading_rotation(
    world: &[Transform],
    pair: Option<(usize, usize)>,
    root: usize,
    up: DVec3,
) -> DQuat {
    let sides = pair.map(|(l, r)| (world[l].translation, world[r].translation));
    heading_of(world[root].rotation, sides, up)
}

/// The heading from the (left, right) joints' world positions, or from the root's rotation
/// where there is no such pair or it stands along the up axis.
pub(crate) fn heading_of(root_rotation: DQuat, sides: Option<(DVec3, DVec3)>, up: DVec3) -> DQuat {
    let Some((left, right)) = sides else {
        return yaw_only(root_rotation, up);
    };
    let forward = (left - right).cross(up);
    if (forward - up * forward.dot(up)).length() < 1e-9 {
        return yaw_only(root_rotation, up);
    }
    yaw_between(reference_forward(up), forward, up)
}

/// The left and right thighs (or upper arms on a legless rig): the line a heading is taken from.
pub fn heading_pair(skeleton: &Skeleton) -> Option<(usize, usize)> {
    use crate::roles::Side::{Left, Right};
    let roles = skeleton.roles();
    let pair = |a: Role, b: Role| roles.get(a).zip(roles.get(b));
    pair(Role::Thigh(Left), Role::Thigh(Right))
        .or_else(|| pair(Role::UpperArm(Left), Role::UpperArm(Right)))
}

/// The rotation about `up` taking `from` to `to` as seen from above (both projected onto the
/// floor). Unlike a shortest arc, it never tilts, even for opposite directions.
pub fn yaw_between(from: DVec3, to: DVec3, up: DVec3) -> DQuat {
    let flat = |v: DVec3| v - up * v.dot(up);
    let (a, b) = (flat(from), flat(to));
    let angle = a.cross(b).dot(up).atan2(a.dot(b));
    DQuat::from_axis_angle(up, angle)
}

/// +Z for Y-up rigs, -Y for Z-up rigs (the same direction after turning Y-up into Z-up).
pub fn reference_forward(up: DVec3) -> DVec3 {
    if up.z.abs() > 0.5 {
        DVec3::NEG_Y
    } else {
        DVec3::Z
    }
}

fn yaw_only(q: DQuat, up: DVec3) -> DQuat {
    let f = q * reference_forward(up);
    if (f - up * f.dot(up)).length() < 1e-9 {
        return DQuat::IDENTITY;
    }
    yaw_between(reference_forward(up), f, up)
}
