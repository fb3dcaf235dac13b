//! Candidate importance: near the target, near the current pose, and (near arm singularities)
//! near the target above all.
//!
//! Walked for the machine: a candidate's features (its shape and its effectors' recent paths,
//! single precision, one row of vectors: [`FieldData::features`]) are compared with the step's in
//! one pass a row at a time, then the log weights four candidates at a time.

use glam::DQuat;
use wide::f32x4;

use super::FieldData;
use crate::database::Candidate;

/// How importance is computed. Lengths in rig units.
#[derive(Clone, Copy, Debug)]
pub struct ImportanceParams {
    /// Candidates whose effector is farther than this beyond the nearest one get no weight.
    pub radius: f64,
    /// Pose closeness scale: a candidate this far (RMS over the shape joints) from the current
    /// pose weighs `e^-1/2` of one that matches it.
    pub pose_sigma: f64,
    /// 0 (comfortable arm) to 1 (straight or folded arm): how much target satisfaction wins over
    /// closeness to the current pose.
    pub singularity: f64,
    /// Path closeness scale: a candidate whose effector came by a path this far (RMS over the
    /// history lags) from the target's recent path weighs `e^-1/2` of one that came the same way.
    pub history_sigma: f64,
    /// The path scale is at least this many times the best candidate's path distance: a target
    /// path unlike every stored one (a drag, not a person's motion) sorts candidates only as
    /// far as their paths tell them apart (0: the scale is fixed).
    pub history_widen: f64,
    /// Orientation closeness scale, radians: a candidate whose effector is turned this far from
    /// an orientation goal weighs `e^-1/2` of one that matches it.
    pub orientation_sigma: f64,
    /// At most this many candidates keep a weight (a soft cut: the weight of the first one left
    /// out is subtracted from all, so the cut never jumps).
    pub top_k: usize,
}

/// A candidate and its normalised importance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weighted {
    /// Stored pose index.
    pub pose: u32,
    /// Importance, summing to 1 over the list.
    pub weight: f64,
}

/// The effector orientations a step asks for (root space, per attracting effector; None where
/// it asks none), each with its weight.
pub type OrientationGoals<'a> = &'a [Option<(DQuat, f64)>];

/// What the candidates are compared with: the current pose's features laid out as the field's
/// rows ([`FieldData::features`]: its shape joints' positions, then the targets' recent paths,
/// root space), whether it has a path, and the orientation goals.
#[derive(Clone, Copy, Debug)]
pub struct Query<'a> {
    /// The features, one row.
    pub features: &'a [f32x4],
    /// The row holds the targets' recent paths (without, no path is compared).
    pub history: bool,
    /// The orientation goals (empty for none).
    pub orientations: OrientationGoals<'a>,
}

/// A step's buffers for [`importance`]: each candidate's squared distances and log weight.
#[derive(Clone, Debug, Default)]
pub struct ImportanceScratch {
    path: Vec<f32>,
    shape: Vec<f32>,
    distance: Vec<f32>,
}

/// Normalised importance of `candidates` given `query` (the current pose, the targets' recent
/// path and orientations). `out` is cleared first; it stays empty only when `candidates` is.
///
/// A candidate's log weight is its target kernel's, less its path's, orientation's and pose's
/// distances, each scaled; the `top_k` largest are kept, less the next one's (a soft cut).
pub fn importance(
    candidates: &[Candidate],
    field: &FieldData,
    query: &Query,
    params: &ImportanceParams,
    scratch: &mut ImportanceScratch,
    out: &mut Vec<Weighted>,
) {
    out.clear();
    let Some(nearest) = candidates.iter().map(|c| c.distance).min_by(f64::total_cmp) else {
        return;
    };
    distances(candidates, field, query, scratch);
    let best_path = scratch.path.iter().copied().fold(f32::INFINITY, f32::min);
    let terms = Terms::new(field, query, params, f64::from(best_path));
    log_weights(candidates, nearest, &terms, scratch, out);
    if !query.orientations.is_empty() {
        for w in out.iter_mut() {
            let stored = field.orientations.row(w.pose as usize);
            w.weight -= orientation_penalty(stored, query.orientations) * terms.orientation_scale;
        }
    }
    soft_top_k(out, params.top_k);
    let total: f64 = out.iter().map(|w| w.weight).sum();
    if total > 0.0 && total.is_finite() {
        out.iter_mut().for_each(|w| w.weight /= total);
    } else {
        out.clear();
    }
}

/// Each candidate's squared path distance and mean squared shape distance (single precision)
/// into `scratch`, a features row at a time, and its distance.
fn distances(
    candidates: &[Candidate],
    field: &FieldData,
    query: &Query,
    scratch: &mut ImportanceScratch,
) {
    let (q, split) = (query.features, field.shape_lanes);
    let (q_shape, q_path) = q.split_at(split.min(q.len()));
    let per_joint = 1.0 / field.shape_joints.len().max(1) as f32;
    let ImportanceScratch {
        path,
        shape,
        distance,
    } = scratch;
    path.clear();
    shape.clear();
    distance.clear();
    for c in candidates {
        let (stored_shape, stored_path) = field.features.row(c.pose as usize).split_at(split);
        shape.push(squared_distance(stored_shape, q_shape) * per_joint);
        path.push(match query.history {
            true => squared_distance(stored_path, q_path),
            false => 0.0,
        });
        distance.push(c.distance as f32);
    }
}

/// `Σ (a - b)²` over two rows of vectors.
#[inline]
fn squared_distance(a: &[f32x4], b: &[f32x4]) -> f32 {
    let mut sum = f32x4::ZERO;
    for (a, b) in a.iter().zip(b) {
        let d = *a - *b;
        sum = d.mul_add(d, sum);
    }
    sum.reduce_add()
}

/// The candidates' log weights (the kernel's, less the scaled path and pose distances) into
/// `out`, four at a time; those beyond the kernel's support left out.
fn log_weights(
    candidates: &[Candidate],
    nearest: f64,
    terms: &Terms,
    scratch: &ImportanceScratch,
    out: &mut Vec<Weighted>,
) {
    let lanes = |v: f64| f32x4::splat(v as f32);
    let (nearest, inverse_radius) = (lanes(nearest), lanes(1.0 / terms.radius));
    let (power, path_scale, pose_scale) = (
        lanes(terms.target_power),
        lanes(terms.history_scale),
        lanes(terms.pose_scale),
    );
    let chunk = |v: &[f32], i: usize| {
        f32x4::from_array(std::array::from_fn(|k| {
            v.get(4 * i + k).copied().unwrap_or(0.0)
        }))
    };
    let s = scratch;
    for (i, four) in candidates.chunks(4).enumerate() {
        let u = (chunk(&s.distance, i) - nearest) * inverse_radius;
        let kernel = (f32x4::ONE - u * u).max(f32x4::splat(KERNEL_FLOOR));
        // ln((1 - u²)²) = 2 ln(1 - u²)
        let log_w = power * (kernel.ln() + kernel.ln())
            - path_scale * chunk(&s.path, i)
            - pose_scale * chunk(&s.shape, i);
        let (u, log_w) = (u.to_array(), log_w.to_array());
        for (k, c) in four.iter().enumerate() {
            if u[k] < 1.0 {
                out.push(Weighted {
                    pose: c.pose,
                    weight: f64::from(log_w[k]),
                });
            }
        }
    }
}

/// The kernel's least value (its logarithm stays finite: a candidate at the support's edge
/// weighs `e^-80` of the nearest, as good as nothing, and never NaN).
const KERNEL_FLOOR: f32 = 1e-35;

/// The scales of a candidate's log-weight terms, for one step.
struct Terms {
    radius: f64,
    /// Exponent of the target kernel, scales of the pose, path and orientation distances.
    target_power: f64,
    pose_scale: f64,
    history_scale: f64,
    orientation_scale: f64,
}

impl Terms {
    /// The scales of `params`, the path's widened after the best candidate's path distance.
    fn new(field: &FieldData, query: &Query, params: &ImportanceParams, best_path: f64) -> Terms {
        let s = params.singularity.clamp(0.0, 1.0);
        let points = (field.lags_s.len() * field.effectors.len()).max(1) as f64;
        let widen = match query.history {
            true => params.history_widen,
            false => 0.0,
        };
        let best = if widen > 0.0 { best_path } else { 0.0 };
        let sigma2 = (params.history_sigma * params.history_sigma).max(widen * best / points);
        Terms {
            radius: params.radius,
            // Near a singularity the target kernel sharpens and pose closeness counts for less.
            target_power: 1.0 + 2.0 * s,
            pose_scale: (1.0 - 0.8 * s) / (2.0 * params.pose_sigma * params.pose_sigma),
            history_scale: 1.0 / (2.0 * sigma2 * points),
            orientation_scale: 1.0 / (2.0 * params.orientation_sigma * params.orientation_sigma),
        }
    }
}

/// The weighted squared angles between a stored pose's effector rotations and the goals
/// (`4 (1 - (p·q)²)`: the squared angle to second order, without a trigonometric call).
fn orientation_penalty(stored: &[DQuat], goals: OrientationGoals) -> f64 {
    stored
        .iter()
        .zip(goals)
        .filter_map(|(p, goal)| goal.map(|(q, w)| w * 4.0 * (1.0 - p.dot(q).powi(2)).max(0.0)))
        .sum()
}

/// The log weights of `weights` made weights: the `k` largest kept, less the (k+1)-th largest
/// (continuous in the weights), relative to the largest.
fn soft_top_k(weights: &mut Vec<Weighted>, k: usize) {
    let best = weights
        .iter()
        .map(|w| w.weight)
        .fold(f64::NEG_INFINITY, f64::max);
    let mut cut = 0.0;
    if k > 0 && weights.len() > k {
        weights.select_nth_unstable_by(k, |a, b| b.weight.total_cmp(&a.weight));
        cut = crate::math::fast_exp(weights[k].weight - best);
        weights.truncate(k);
    }
    for w in weights.iter_mut() {
        w.weight = crate::math::fast_exp(w.weight - best) - cut;
    }
    weights.retain(|w| w.weight > 0.0);
}

/// 0 for a comfortably bent arm, rising smoothly to 1 as the arm straightens (extension above
/// 90% of its reach) or folds (hand within 25% of the reach from the shoulder).
pub fn arm_singularity(extension: f64) -> f64 {
    let straight = smoothstep(0.9, 0.99, extension);
    let folded = 1.0 - smoothstep(0.15, 0.3, extension);
    straight.max(folded)
}

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn soft_top_k_is_continuous() {
        let mk = |ws: &[f64]| {
            ws.iter()
                .enumerate()
                .map(|(i, &w)| Weighted {
                    pose: i as u32,
                    weight: w,
                })
                .collect::<Vec<_>>()
        };
        let mut a = mk(&[0.9f64, 0.5, 0.3, 0.3 + 1e-9].map(f64::ln));
        soft_top_k(&mut a, 3);
        // The third and fourth nearly tie: the one kept has almost no weight left.
        let tail: f64 = a.iter().filter(|w| w.pose >= 2).map(|w| w.weight).sum();
        assert!(tail < 1e-8, "{a:?}");
        assert_eq!(a.len(), 3);
    }

    #[test]
    fn singularity_is_high_when_straight_or_folded() {
        assert_eq!(arm_singularity(0.6), 0.0);
        assert!(arm_singularity(1.0) > 0.99);
        assert!(arm_singularity(0.1) > 0.99);
        assert!(arm_singularity(0.95) > 0.3 && arm_singularity(0.95) < 0.7);
    }
}
