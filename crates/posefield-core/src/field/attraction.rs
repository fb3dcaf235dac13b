//! The attraction term: every joint is pulled toward the importance-weighted blend of the
//! candidates' rotations, computed in the tangent chart at the neutral pose (a weighted mean of
//! rotation vectors), at a rate set by a time constant and capped per step.

use glam::{DQuat, DVec3};

use super::importance::Weighted;
use super::FieldData;
use crate::math;

/// The blended rotation of joint `j`.
#[inline]
pub fn blended(field: &FieldData, weights: &[Weighted], j: usize) -> DQuat {
    let mut v = DVec3::ZERO;
    for w in weights {
        v += field.chart_of(w.pose as usize)[j] * w.weight;
    }
    field.reference[j] * math::exp(v)
}

/// Moves each joint of `field.moved` for which `moved` is true a fraction `rate` of the way to
/// its blended rotation, at most `max_angle` radians. Returns the largest rotation applied.
pub fn pull(
    rotations: &mut [DQuat],
    field: &FieldData,
    weights: &[Weighted],
    rate: f64,
    max_angle: f64,
    moved: impl Fn(usize) -> bool,
) -> f64 {
    if weights.is_empty() {
        return 0.0;
    }
    let mut largest: f64 = 0.0;
    for &j in &field.moved {
        if !moved(j) {
            continue;
        }
        let target = blended(field, weights, j);
        let mut step = math::log(rotations[j].conjugate() * target) * rate;
        let angle = step.length();
        if angle > max_angle {
            step *= max_angle / angle;
        }
        largest = largest.max(angle.min(max_angle));
        rotations[j] = (rotations[j] * math::exp(step)).normalize();
    }
    largest
}
