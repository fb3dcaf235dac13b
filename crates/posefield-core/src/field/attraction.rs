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
        v += field.chart.row(w.pose as usize)[j] * w.weight;
    }
    field.reference[j] * math::exp(v)
}

/// The blend of every joint of `field.moved` into `out[j]` (other entries left as they are).
/// The candidates' whole chart rows are summed at once (contiguous: what vectorises), then each
/// joint's sum mapped back; the same sums as [`blended`]'s, in the same order.
pub fn blend_into(field: &FieldData, weights: &[Weighted], out: &mut [DQuat]) {
    let width = field.reference.len();
    let mut sums = [DVec3::ZERO; MAX_BLEND_JOINTS];
    if width > MAX_BLEND_JOINTS {
        for &j in &field.moved {
            out[j] = blended(field, weights, j);
        }
        return;
    }
    for w in weights {
        let row = field.chart.row(w.pose as usize);
        for (sum, v) in sums[..width].iter_mut().zip(row) {
            *sum += *v * w.weight;
        }
    }
    for &j in &field.moved {
        out[j] = field.reference[j] * math::exp(sums[j]);
    }
}

/// Body joints [`blend_into`] sums on the stack (a compact body has about 20; more fall back to
/// a joint at a time).
const MAX_BLEND_JOINTS: usize = 64;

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
