//! The gaze a rig turns: the look-at joint (by default the head), its forward axis and the
//! joints that turn it (the neck and head within the cone, the chest beyond it). Part of the
//! rig, read by the look-at stages (`look_at.rs`).
//!
//! The forward axis is found from the rig and the library: the character's forward direction
//! (square to the line of its thighs, in its rest pose) carried into the look-at joint's frame in
//! the database's neutral pose (a standing pose of the library, which looks ahead). Not the rest
//! pose: a rig's rest fixes where its joints are, not how their frames turn (a spine joint may
//! carry a quarter turn about its bone that the head's frame inherits). The `look_at_axis`
//! setting overrides it.

use glam::{DQuat, DVec3};

use super::settings::RigSettings;
use crate::character::{Character, Slot};
use crate::error::{Error, Result};
use crate::pose::{world_from_joints, Transform};

/// Share of the head in the turn of the neck and head (the neck joints share the rest).
const HEAD_SHARE: f64 = 0.5;

/// The look-at joint, its forward axis and the joints that turn it.
#[derive(Clone, Debug)]
pub struct Gaze {
    /// The joint whose axis faces the point.
    pub joint: usize,
    /// Its forward axis, in its own frame (unit).
    pub axis: DVec3,
    /// The joints that turn it within the cone, from the lowest (a neck joint) to the joint
    /// itself, and each one's share of what is left to turn when its turn comes.
    pub(super) turners: Vec<usize>,
    pub(super) shares: Vec<f64>,
    /// The chest, which turns beyond the cone.
    pub(super) chest: Option<usize>,
}

impl Gaze {
    /// The gaze of `character`'s body under `settings` (None when the body has no such joint);
    /// `neutral` the body's neutral pose (local rotations).
    pub fn of(
        character: &Character,
        neutral: &[DQuat],
        settings: &RigSettings,
    ) -> Result<Option<Gaze>> {
        let body = character.body();
        let slot = match &settings.look_at_joint {
            Some(name) => character.effector_slot(name)?,
            None => Slot::Head,
        };
        let Some(joint) = body.slot(slot) else {
            return Ok(None);
        };
        let skeleton = body.skeleton();
        let axis = match settings.look_at_axis.as_slice() {
            [] => forward_axis(character, neutral, joint),
            [x, y, z] => DVec3::new(*x, *y, *z).normalize(),
            other => {
                return Err(Error::invalid(format!(
                    "look_at_axis must have 3 components, got {}",
                    other.len()
                )))
            }
        };
        let chest = body.slot(Slot::Chest).filter(|&c| c != joint);
        let path = chest
            .and_then(|c| skeleton.chain(c, joint))
            .map_or_else(|| vec![joint], |p| p[1..].to_vec());
        let neck = path.len().saturating_sub(1).max(1) as f64;
        let weight = |k: usize| {
            if k == joint {
                HEAD_SHARE
            } else {
                (1.0 - HEAD_SHARE) / neck
            }
        };
        // Each joint's share of what is left to turn when its turn comes (the head's is 1).
        let shares = (0..path.len())
            .map(|i| weight(path[i]) / path[i..].iter().map(|&k| weight(k)).sum::<f64>())
            .collect();
        Ok(Some(Gaze {
            joint,
            axis,
            turners: path,
            shares,
            chest,
        }))
    }
}

/// The character's forward direction in `joint`'s frame in the body pose `neutral`.
fn forward_axis(character: &Character, neutral: &[DQuat], joint: usize) -> DVec3 {
    let skeleton = character.body().skeleton();
    let mut frames = vec![Transform::IDENTITY; skeleton.len()];
    world_from_joints(skeleton.parents(), neutral, skeleton.offsets(), &mut frames);
    let root_from_joint = frames[0].inverse().mul(&frames[joint]).rotation;
    let forward = character.frame().conjugate() * DVec3::Z;
    (root_from_joint.conjugate() * forward).normalize()
}

/// The error of a look-at point on a character without the look-at joint.
pub fn no_gaze() -> Error {
    Error::invalid(
        "this character has no look-at joint (no head; name one with the look_at_joint setting)",
    )
}
