//! Look-at: a joint's forward axis (by default the head's, see [`Gaze`]) turns to face a
//! point. Within the cone the neck and head turn; beyond it the chest turns by the excess first
//! (before the effectors' IK, which then keeps the hands on their targets), each within its
//! learned limits, so the gaze saturates where the limits stop it, continuously in the point.

use glam::{DQuat, DVec3};

use super::context::Step;
use super::frame::StepFrame;
use super::gaze::{no_gaze, Gaze};
use super::rig::Rig;
use super::speed::hold_travel;
use super::state::State;
use crate::error::{Error, Result};

/// Rounds of turning the neck and head (each projected into the limits).
const LOOK_ITERATIONS: usize = 4;

/// The gaze is on the point when within this, radians (0.01°).
const LOOK_TOLERANCE: f64 = 0.01 * std::f64::consts::PI / 180.0;

/// A look-at point nearer the joint than this (cm) has no direction.
const NEAREST_LOOK_CM: f64 = 1.0;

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
