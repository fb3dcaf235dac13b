//! Candidate importance: near the target, near the current pose, and (near arm singularities)
//! near the target above all.

use glam::{DQuat, DVec3};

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

/// Normalised importance of `candidates` given the current pose's shape-joint positions (and
/// the targets' recent path and orientations, when given). `out` is cleared first; it stays
/// empty only when `candidates` is.
///
/// A candidate's log weight is its target kernel's, less its path's, orientation's and pose's
/// distances, each scaled. The pose distance (over every shape joint) is most of the cost, and
/// it only lowers a weight: it is computed only for the candidates whose weight without it (an
/// upper bound) reaches the lowest of the `top_k + 1` best bounds' exact weights; the others
/// could not make the top `k + 1` that the soft cut keeps, so the result is the same.
pub fn importance(
    candidates: &[Candidate],
    field: &FieldData,
    current_shape: &[DVec3],
    history: Option<&[DVec3]>,
    orientations: OrientationGoals,
    params: &ImportanceParams,
    out: &mut Vec<Weighted>,
) {
    out.clear();
    let Some(nearest) = candidates.iter().map(|c| c.distance).min_by(f64::total_cmp) else {
        return;
    };
    let terms = Terms::new(field, current_shape, history, orientations, params);
    // Each candidate's path distance (the scale's widening needs the best of them), then its
    // bound in place; those beyond the kernel's support dropped.
    out.extend(candidates.iter().map(|c| Weighted {
        pose: c.pose,
        weight: terms.path_d2(c.pose),
    }));
    let best_path = out.iter().map(|w| w.weight).fold(f64::INFINITY, f64::min);
    let terms = terms.with_best_path(best_path);
    for (w, c) in out.iter_mut().zip(candidates) {
        let u = (c.distance - nearest) / params.radius;
        w.weight = match u < 1.0 {
            true => terms.bound(w.pose, (1.0 - u * u).powi(2), w.weight),
            false => f64::NEG_INFINITY,
        };
    }
    out.retain(|w| w.weight > f64::NEG_INFINITY);
    exact_weights(out, &terms, params.top_k);
    let best = out
        .iter()
        .map(|w| w.weight)
        .fold(f64::NEG_INFINITY, f64::max);
    for w in out.iter_mut() {
        w.weight = crate::math::fast_exp(w.weight - best);
    }
    soft_top_k(out, params.top_k);
    let total: f64 = out.iter().map(|w| w.weight).sum();
    if total > 0.0 && total.is_finite() {
        out.iter_mut().for_each(|w| w.weight /= total);
    } else {
        out.clear();
    }
}

/// The bounds of `out` made exact log weights (the pose distance subtracted) where they could
/// make the top `k + 1`; the others dropped (see [`importance`]).
fn exact_weights(out: &mut Vec<Weighted>, terms: &Terms, k: usize) {
    let by_bound = |a: &Weighted, b: &Weighted| b.weight.total_cmp(&a.weight);
    if out.len() > k + 1 {
        out.select_nth_unstable_by(k, by_bound);
    }
    let first = (k + 1).min(out.len());
    for w in &mut out[..first] {
        w.weight -= terms.pose_term(w.pose);
    }
    let lowest = out[..first]
        .iter()
        .map(|w| w.weight)
        .fold(f64::INFINITY, f64::min);
    for w in &mut out[first..] {
        w.weight = match w.weight >= lowest {
            true => w.weight - terms.pose_term(w.pose),
            false => f64::NEG_INFINITY,
        };
    }
    out.retain(|w| w.weight > f64::NEG_INFINITY);
}

/// What a candidate's log weight is made of, for one step.
struct Terms<'a> {
    field: &'a FieldData,
    shape: &'a [DVec3],
    history: Option<&'a [DVec3]>,
    orientations: OrientationGoals<'a>,
    /// Exponent of the target kernel, scales of the pose, path and orientation distances.
    target_power: f64,
    pose_scale: f64,
    history_scale: f64,
    orientation_scale: f64,
    /// The path scale's parts: its own, the widening and the points a path has.
    history_sigma2: f64,
    history_widen: f64,
    points: f64,
}

impl<'a> Terms<'a> {
    fn new(
        field: &'a FieldData,
        shape: &'a [DVec3],
        history: Option<&'a [DVec3]>,
        orientations: OrientationGoals<'a>,
        params: &ImportanceParams,
    ) -> Terms<'a> {
        let s = params.singularity.clamp(0.0, 1.0);
        let points = (field.lags_s.len() * field.effectors.len()).max(1) as f64;
        Terms {
            field,
            shape,
            history,
            orientations,
            // Near a singularity the target kernel sharpens and pose closeness counts for less.
            target_power: 1.0 + 2.0 * s,
            pose_scale: (1.0 - 0.8 * s) / (2.0 * params.pose_sigma * params.pose_sigma),
            history_scale: 0.0,
            orientation_scale: 1.0 / (2.0 * params.orientation_sigma * params.orientation_sigma),
            history_sigma2: params.history_sigma * params.history_sigma,
            history_widen: match history {
                Some(_) => params.history_widen,
                None => 0.0,
            },
            points,
        }
    }

    /// With the path scale widened after the best candidate's path distance.
    fn with_best_path(self, best_path: f64) -> Terms<'a> {
        let best = if self.history_widen > 0.0 {
            best_path
        } else {
            0.0
        };
        let sigma2 = self
            .history_sigma2
            .max(self.history_widen * best / self.points);
        Terms {
            history_scale: 1.0 / (2.0 * sigma2 * self.points),
            ..self
        }
    }

    /// Squared distance of a stored pose's effector paths to the targets' (0 without one).
    fn path_d2(&self, pose: u32) -> f64 {
        let Some(path) = self.history else {
            return 0.0;
        };
        let stored = self.field.history.row(pose as usize);
        stored
            .iter()
            .zip(path)
            .map(|(a, b)| a.distance_squared(*b))
            .sum()
    }

    /// A candidate's log weight without its pose distance (an upper bound of it).
    fn bound(&self, pose: u32, kernel: f64, path_d2: f64) -> f64 {
        let mut log_w = self.target_power * crate::math::fast_ln(kernel.max(1e-300));
        log_w -= self.history_scale * path_d2;
        if !self.orientations.is_empty() {
            let stored = self.field.orientations.row(pose as usize);
            log_w -= orientation_penalty(stored, self.orientations) * self.orientation_scale;
        }
        log_w
    }

    /// What a candidate's pose distance takes off its log weight.
    fn pose_term(&self, pose: u32) -> f64 {
        let stored = self.field.shape.row(pose as usize);
        let d2: f64 = stored
            .iter()
            .zip(self.shape)
            .map(|(a, b)| a.distance_squared(*b))
            .sum::<f64>()
            / self.shape.len().max(1) as f64;
        self.pose_scale * d2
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

/// Keeps the `k` largest weights, minus the (k+1)-th largest: continuous in the weights.
fn soft_top_k(weights: &mut Vec<Weighted>, k: usize) {
    if k == 0 || weights.len() <= k {
        return;
    }
    weights.select_nth_unstable_by(k, |a, b| b.weight.total_cmp(&a.weight));
    let cut = weights[k].weight;
    weights.truncate(k);
    for w in weights.iter_mut() {
        w.weight -= cut;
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
        let mut a = mk(&[0.9, 0.5, 0.3, 0.3 + 1e-9]);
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
