//! The attraction term: every joint is pulled toward the importance-weighted blend of the
//! candidates' rotations, computed in the tangent chart at the neutral pose (a weighted mean of
//! rotation vectors), at a rate set by a time constant and capped per step.

use glam::{DQuat, DVec3};
use wide::f32x4;

use super::importance::Weighted;
use super::FieldData;
use crate::math;

/// The blend of every joint of `field.moved` into `out[j]` (other entries left as they are):
/// the candidates' whole chart rows summed at once, four lanes at a time in single precision
/// (into `sums`), then each joint's sum mapped back.
pub fn blend_into(
    field: &FieldData,
    weights: &[Weighted],
    sums: &mut Vec<f32x4>,
    out: &mut [DQuat],
) {
    sums.clear();
    sums.resize(field.chart.width(), f32x4::ZERO);
    for w in weights {
        let weight = f32x4::splat(w.weight as f32);
        for (sum, v) in sums.iter_mut().zip(field.chart.row(w.pose as usize)) {
            *sum = v.mul_add(weight, *sum);
        }
    }
    let at = |i: usize| f64::from(sums[i / 4].as_array()[i % 4]);
    for &j in &field.moved {
        let v = DVec3::new(at(3 * j), at(3 * j + 1), at(3 * j + 2));
        out[j] = field.reference[j] * math::exp(v);
    }
}

/// Moves each smoothed target of `field.moved` a fraction `rate` of the way to `blend` (the
/// first of two cascaded low-pass stages: the pose's velocity then changes smoothly when the
/// candidates change, where one stage would make it jump).
pub fn smooth(smoothed: &mut [DQuat], blend: &[DQuat], field: &FieldData, rate: f64) {
    for &j in &field.moved {
        smoothed[j] = toward(smoothed[j], blend[j], rate, f64::INFINITY);
    }
}

/// Moves each joint of `field.moved` for which `moved` is true a fraction `rate` of the way to
/// its target in `targets`, at most `max_angle` radians. Returns the largest rotation applied.
pub fn pull(
    rotations: &mut [DQuat],
    targets: &[DQuat],
    field: &FieldData,
    rate: f64,
    max_angle: f64,
    moved: impl Fn(usize) -> bool,
) -> f64 {
    let mut largest: f64 = 0.0;
    for &j in &field.moved {
        if !moved(j) {
            continue;
        }
        let mut step = math::log(rotations[j].conjugate() * targets[j]) * rate;
        let angle = step.length();
        if angle > max_angle {
            step *= max_angle / angle;
        }
        largest = largest.max(angle.min(max_angle));
        rotations[j] = (rotations[j] * math::exp(step)).normalize();
    }
    largest
}

/// The blended root tilt (relative to the heading) and root height of the weighted candidates.
pub fn blended_root(field: &FieldData, weights: &[Weighted]) -> Option<(DQuat, f64)> {
    if weights.is_empty() {
        return None;
    }
    let mut v = DVec3::ZERO;
    let mut height = 0.0;
    for w in weights {
        v += field.tilt_chart[w.pose as usize] * w.weight;
        height += field.root_heights[w.pose as usize] * w.weight;
    }
    Some((field.tilt_reference * math::exp(v), height))
}

/// `from` moved a fraction `rate` of the way to `to`, at most `max_angle` radians.
pub fn toward(from: DQuat, to: DQuat, rate: f64, max_angle: f64) -> DQuat {
    let mut step = math::log(from.conjugate() * to) * rate;
    let angle = step.length();
    if angle > max_angle {
        step *= max_angle / angle;
    }
    (from * math::exp(step)).normalize()
}
