//! Flat arrays of doubles to and from the core's types, in the layouts the header documents:
//! points (x, y, z), quaternions (x, y, z, w), transforms (x, y, z, qx, qy, qz, qw).

use glam::{DQuat, DVec3};
use posefield_core::pose::Transform;
use posefield_core::solver::Solution;

/// A transform from 7 numbers: translation x, y, z, then the rotation qx, qy, qz, qw (as the
/// Python `root=` argument takes it).
pub(crate) fn transform7(c: &[f64]) -> Transform {
    Transform::new(
        DQuat::from_xyzw(c[3], c[4], c[5], c[6]),
        DVec3::new(c[0], c[1], c[2]),
    )
}

pub(crate) fn put_quats(quats: impl Iterator<Item = DQuat>, out: &mut [f64]) {
    for (q, o) in quats.zip(out.chunks_exact_mut(4)) {
        o.copy_from_slice(&q.to_array());
    }
}

pub(crate) fn put_points(points: impl Iterator<Item = DVec3>, out: &mut [f64]) {
    for (p, o) in points.zip(out.chunks_exact_mut(3)) {
        o.copy_from_slice(&p.to_array());
    }
}

pub(crate) fn put_transforms(transforms: impl Iterator<Item = Transform>, out: &mut [f64]) {
    for (t, o) in transforms.zip(out.chunks_exact_mut(7)) {
        o[..3].copy_from_slice(&t.translation.to_array());
        o[3..].copy_from_slice(&t.rotation.to_array());
    }
}

/// What one step did, as the Python `StepReport` holds it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PosefieldStepReport {
    /// IK iterations run.
    pub iterations: u64,
    /// Largest distance from an effector to its target after the step, cm.
    pub residual_cm: f64,
    /// Candidates (stored poses) that attracted the pose this step.
    pub candidates: u64,
    /// Largest angle between an effector and its orientation goal after the step, degrees (0
    /// without goals).
    pub orientation_error_deg: f64,
    /// Angle between the gaze and the look-at point after the step, degrees (0 without one).
    pub look_at_error_deg: f64,
    /// 1 when every target was met (within 0.5 cm); 0 means valid but out of reach.
    pub reached: u32,
}

impl From<Solution> for PosefieldStepReport {
    fn from(s: Solution) -> Self {
        PosefieldStepReport {
            iterations: s.iterations as u64,
            residual_cm: s.residual_cm,
            candidates: s.candidates as u64,
            orientation_error_deg: s.orientation_error_deg,
            look_at_error_deg: s.look_at_error_deg,
            reached: u32::from(s.reached),
        }
    }
}
