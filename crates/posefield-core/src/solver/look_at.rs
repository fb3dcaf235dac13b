//! Look-at: a joint's forward axis (by default the head's) turns to face a point. Within the
//! cone the neck and head turn; beyond it the chest turns by the excess first (before the
//! effectors' IK, which then keeps the hands on their targets), each within its learned limits,
//! so the gaze saturates where the limits stop it, continuously in the point.
//!
//! The forward axis is found from the rig and the library: the character's forward direction
//! (square to the line of its thighs, in its rest pose) carried into the look-at joint's frame in
//! the database's neutral pose (a standing pose of the library, which looks ahead). Not the rest
//! pose: a rig's rest fixes where its joints are, not how their frames turn (a spine joint may
//! carry a quarter turn about its bone that the head's frame inherits). The `look_at_axis`
//! setting overrides it.

use glam::{DQuat, DVec3};

use super::frame::StepFrame;
use super::rig::Rig;
use super::settings::SolverSettings;
use super::speed::hold_travel;
use super::state::State;
use super::step::Step;
use crate::character::{Character, Slot};
use crate::error::{Error, Result};
use crate::pose::{world_from_joints, Transform};

/// Rounds of turning the neck and head (each projected into the limits).
const LOOK_ITERATIONS: usize = 4;

/// The gaze is on the point when within this, radians (0.01°).
const LOOK_TOLERANCE: f64 = 0.01 * std::f64::consts::PI / 180.0;

/// Share of the head in the turn of the neck and head (the neck joints share the rest).
const HEAD_SHARE: f64 = 0.5;

/// A look-at point nearer the joint than this (cm) has no direction.
const NEAREST_LOOK_CM: f64 = 1.0;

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
        settings: &SolverSettings,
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

/// Beyond the cone, the chest turns toward the look-at point (anchor space) by the excess angle,
/// within its limits and this step's travel.
pub(super) fn with_chest(step: &Step, state: &mut State, frame: &StepFrame, point: DVec3) {
    let rig = step.rig;
    let Some(gaze) = &rig.gaze else {
        return;
    };
    let Some(chest) = gaze.chest.filter(|_| !rig.head_is_effector) else {
        return;
    };
    let cone = step.settings.look_at_cone_deg.to_radians();
    let (turn, angle) = gaze_turn(rig, state, gaze, point);
    if angle <= cone {
        return;
    }
    turn_joint(
        rig,
        state,
        chest,
        DQuat::IDENTITY.slerp(turn, (angle - cone) / angle),
    );
    hold_travel(
        &mut state.rotations,
        &frame.previous,
        [chest],
        step.budget.soft,
    );
    step.limits().project_joints(&[chest], &mut state.rotations);
}

/// The neck and head turn the gaze onto the look-at point (anchor space), within their limits
/// and this step's travel (the head alone when it is an effector: the neck would move it off
/// its target).
pub(super) fn with_neck(step: &Step, state: &mut State, frame: &StepFrame, point: DVec3) {
    let rig = step.rig;
    let Some(gaze) = &rig.gaze else {
        return;
    };
    let (joints, shares): (&[usize], &[f64]) = if rig.head_is_effector {
        (std::slice::from_ref(&gaze.joint), &[1.0])
    } else {
        (&gaze.turners, &gaze.shares)
    };
    for _ in 0..LOOK_ITERATIONS {
        if gaze_turn(rig, state, gaze, point).1 <= LOOK_TOLERANCE {
            return;
        }
        for (&j, &share) in joints.iter().zip(shares) {
            let (turn, _) = gaze_turn(rig, state, gaze, point);
            turn_joint(rig, state, j, DQuat::IDENTITY.slerp(turn, share));
        }
        let previous = &frame.previous;
        hold_travel(
            &mut state.rotations,
            previous,
            joints.iter().copied(),
            step.budget.soft,
        );
        step.limits().project_joints(joints, &mut state.rotations);
    }
}

/// The rotation (anchor space) taking the gaze onto `point`, and its angle.
fn gaze_turn(rig: &Rig, state: &State, gaze: &Gaze, point: DVec3) -> (DQuat, f64) {
    let at = state.in_anchor(rig, gaze.joint);
    let forward = at.rotation * gaze.axis;
    let Some(to) = (point - at.translation).try_normalize() else {
        return (DQuat::IDENTITY, 0.0);
    };
    let turn = DQuat::from_rotation_arc(forward, to);
    (turn, forward.angle_between(to))
}

/// Turns joint `j` by `turn` (anchor space) in place.
fn turn_joint(rig: &Rig, state: &mut State, j: usize, turn: DQuat) {
    let world = state.in_anchor(rig, j).rotation;
    let parent = world * state.rotations[j].conjugate();
    state.rotations[j] = (parent.conjugate() * turn * world).normalize();
}

/// The angle between the gaze and the direction to `point` (world space) now, degrees; an error
/// when the rig has no look-at joint or the point is at it.
pub(super) fn error_deg(rig: &Rig, state: &State, point: DVec3) -> Result<f64> {
    let gaze = rig.gaze.as_ref().ok_or_else(no_gaze)?;
    let at = state.transform_of(rig, state.world_from_root(), gaze.joint);
    if (point - at.translation).length() * rig.cm() < NEAREST_LOOK_CM {
        return Err(Error::invalid(format!(
            "the look-at point {point} is at the look-at joint (within {NEAREST_LOOK_CM} \
             cm): it has no direction"
        )));
    }
    let forward = at.rotation * gaze.axis;
    Ok(forward.angle_between(point - at.translation).to_degrees())
}

/// The error of a look-at point on a character without the look-at joint.
pub fn no_gaze() -> Error {
    Error::invalid(
        "this character has no look-at joint (no head; name one with the look_at_joint setting)",
    )
}
