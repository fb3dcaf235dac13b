//! What a rig's rest pose says about its body: the character frame, each slot's rest
//! orientation in it, and the body's size.
//!
//! Rest poses differ from rig to rig: T-poses, A-poses, and "pencil" poses where every bone
//! points along its parent's axis (both shared libraries: Bandai-Namco's bones lie along ±X,
//! Character Creator's along +Y). Only what every rest pose keeps is used: the line from the root
//! up the spine, the line between the thighs, and each bone's own direction.

use glam::{DMat3, DQuat, DVec3};

use super::slot::{Slot, SLOTS};
use crate::roles::{LimbPart, Side};
use crate::skeleton::Skeleton;

/// Each slot's rest orientation in the character frame (`F`): the character frame itself for
/// the torso; for a limb joint, `y` along its bone (toward the next limb joint, its end site,
/// its children, or on along its parent's bone) and `z` the character's forward made square to
/// it (up, for a bone lying along forward, such as a T-posed foot).
pub(super) fn rest_orientations(
    skeleton: &Skeleton,
    frame: DQuat,
    slots: &[Option<usize>; SLOTS],
) -> [DQuat; SLOTS] {
    let p = crate::rig::rest_positions(skeleton.hierarchy(), skeleton.roles().root);
    let mut out = [DQuat::IDENTITY; SLOTS];
    for slot in Slot::ALL {
        let Some(j) = slots[slot.index()] else {
            continue;
        };
        if slot.is_torso() {
            continue;
        }
        let direction = frame * bone_direction(skeleton, &p, slot, j, slots);
        out[slot.index()] = bone_frame(direction);
    }
    out
}

/// The rest direction (root space) of the bone that starts at `j`.
fn bone_direction(
    skeleton: &Skeleton,
    p: &[DVec3],
    slot: Slot,
    j: usize,
    slots: &[Option<usize>; SLOTS],
) -> DVec3 {
    let next = slot
        .child()
        .and_then(|c| slots[c.index()])
        .filter(|&c| skeleton.is_ancestor(j, c) && c != j)
        .map(|c| p[c] - p[j]);
    let end = skeleton.hierarchy().end_sites[j].filter(|e| e.length() > 1e-9);
    let children: Vec<usize> = (0..skeleton.len())
        .filter(|&c| skeleton.parent(c) == Some(j))
        .collect();
    let spread = (!children.is_empty())
        .then(|| children.iter().map(|&c| p[c] - p[j]).sum::<DVec3>() / children.len() as f64);
    let along_parent = skeleton.parent(j).map(|parent| p[j] - p[parent]);
    [next, end, spread, along_parent]
        .into_iter()
        .flatten()
        .find(|d| d.length() > 1e-9)
        .map_or(DVec3::Y, DVec3::normalize)
}

/// The frame whose `y` is `direction` and whose `z` is forward made square to it (up where the
/// bone lies along forward).
fn bone_frame(direction: DVec3) -> DQuat {
    let reference = if direction.z.abs() > 0.9 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let z = (reference - direction * reference.dot(direction)).normalize();
    let x = direction.cross(z);
    DQuat::from_mat3(&DMat3::from_cols(x, direction, z)).normalize()
}

/// Spine (root to neck), one arm (upper arm to hand) and one leg (thigh to ankle), rig units:
/// the length reach positions are normalised by.
pub(super) fn body_size(skeleton: &Skeleton) -> f64 {
    let roles = skeleton.roles();
    let length = |j: Option<usize>| j.map_or(0.0, |j| skeleton.offsets()[j].length());
    let mut spine = 0.0;
    if let Some(mut j) = roles.neck.or(roles.head).or(roles.spine.last().copied()) {
        while j != roles.root {
            spine += skeleton.offsets()[j].length();
            match skeleton.parent(j) {
                Some(p) => j = p,
                None => break,
            }
        }
    }
    let mean = |part: [LimbPart; 2]| {
        let sides: Vec<f64> = [Side::Left, Side::Right]
            .into_iter()
            .map(|s| part.iter().map(|&p| length(roles.limb(s).get(p))).sum())
            .filter(|&l: &f64| l > 0.0)
            .collect();
        sides.iter().sum::<f64>() / sides.len().max(1) as f64
    };
    spine + mean([LimbPart::Forearm, LimbPart::Hand]) + mean([LimbPart::Shin, LimbPart::Foot])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bone_frames_put_y_along_the_bone_and_z_forward() {
        for d in [
            DVec3::X,
            DVec3::NEG_Y,
            DVec3::new(0.3, -0.9, 0.1).normalize(),
            DVec3::Z,
        ] {
            let f = bone_frame(d);
            assert!((f * DVec3::Y - d).length() < 1e-12, "{d}");
            let z = f * DVec3::Z;
            assert!(z.dot(d).abs() < 1e-12);
            if d.z.abs() <= 0.9 {
                assert!(z.z > 0.0, "{d}: {z}");
            }
        }
    }
}
