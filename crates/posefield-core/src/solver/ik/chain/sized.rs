//! The chain solve at the chain's own size `N` (a hand's chain has 3 joints): every buffer an
//! array of `N` on the stack, every loop of known length, no joint limit looked at when the
//! travel is unlimited. The arithmetic is [`Chain::solve`]'s as documented there, term for term
//! (the same bits whatever the size).

use glam::{DMat3, DQuat, DVec3};

use super::{cross_matrix, outer, Chain, ChainGoal, TRAVEL_SPENT};
use crate::math;
use crate::pose::Transform;
use crate::solver::ik::{IkParams, IkReport, ORIENTATION_TOLERANCE};

/// A chain of `N` joints borrowed at its size, with its travel for one solve.
pub(super) struct ChainAt<'c, const N: usize> {
    joints: &'c [usize; N],
    /// Each chain joint's local translation.
    offsets: &'c [DVec3; N],
    /// The effector's local translation.
    hand: DVec3,
    effector: usize,
    weights: &'c [f64; N],
    /// How far each chain joint, then the effector, may turn over the solve (infinite: no limit).
    travel: [f64; N],
    effector_travel: f64,
    /// Some joint's travel is finite.
    limited: bool,
}

/// One iteration's root-space angular velocities: the chain's joints', the effector's.
type Omegas<const N: usize> = ([DVec3; N], DVec3);

impl<'c, const N: usize> ChainAt<'c, N> {
    /// `chain` at size `N` (None unless it has `N` joints), `travel` as [`Chain::solve`] takes it.
    pub(super) fn of(chain: &'c Chain, travel: &[f64]) -> Option<ChainAt<'c, N>> {
        let allowed = |k: usize| travel.get(k).copied().unwrap_or(f64::INFINITY);
        let travel: [f64; N] = std::array::from_fn(allowed);
        Some(ChainAt {
            joints: chain.joints.as_slice().try_into().ok()?,
            offsets: chain.translations.get(..N)?.try_into().ok()?,
            hand: *chain.translations.get(N)?,
            effector: chain.effector,
            weights: chain.weights.as_slice().try_into().ok()?,
            limited: travel.iter().any(|&t| t != f64::INFINITY),
            travel,
            effector_travel: allowed(N),
        })
    }

    /// Root-space transforms of the chain joints (into `out`) and the effector position.
    #[inline]
    fn forward(&self, base: &Transform, rotations: &[DQuat], out: &mut [Transform; N]) -> DVec3 {
        let mut parent = *base;
        for k in 0..N {
            parent = parent.mul(&Transform::new(rotations[self.joints[k]], self.offsets[k]));
            out[k] = parent;
        }
        parent.point(self.hand)
    }

    /// [`Chain::solve`] toward `target` (the goal's position, or the nearest point within reach).
    pub(super) fn solve(
        &self,
        base: &Transform,
        rotations: &mut [DQuat],
        (goal, target): (ChainGoal, DVec3),
        params: &IkParams,
        gain: impl Fn(f64) -> f64,
    ) -> IkReport {
        let mut report = IkReport {
            beyond_reach: target != goal.position,
            ..IkReport::default()
        };
        let start: [DQuat; N] = std::array::from_fn(|k| rotations[self.joints[k]]);
        let start = (start, rotations[self.effector]);
        let mut frames = [Transform::IDENTITY; N];
        loop {
            let effector = self.forward(base, rotations, &mut frames);
            let error = target - effector;
            let turn = goal.orientation.map(|o| {
                let hand = frames[N - 1].rotation * rotations[self.effector];
                (o.error(hand), o.weight)
            });
            report.residual = error.length();
            report.angle = turn.map_or(0.0, |(t, _)| t.length());
            let met = report.residual <= params.tolerance && report.angle <= ORIENTATION_TOLERANCE;
            if met || report.iterations >= params.max_iterations {
                return report;
            }
            report.iterations += 1;
            // A far target (out of reach, or a jump) is approached a bounded distance at a time.
            let g = gain(report.residual).clamp(0.0, 1.0);
            let step = math::clamp_length(error * g, params.max_error_step);
            let turn = turn.map(|(t, w)| (params.clamp_turn(t * g), w));
            let weights = self.free_weights(rotations, &start.0);
            let Some(omegas) = iteration(&frames, effector, step, turn, params, &weights) else {
                return report;
            };
            self.apply(
                base,
                &frames,
                rotations,
                omegas,
                turn.is_some(),
                &start,
                params,
            );
        }
    }

    /// Each chain joint's weight this iteration: its own, or 0 once it has turned as far as its
    /// travel allows.
    #[inline]
    fn free_weights(&self, rotations: &[DQuat], start: &[DQuat; N]) -> [f64; N] {
        if !self.limited {
            return *self.weights;
        }
        std::array::from_fn(|k| {
            let allowed = self.travel[k];
            let free = allowed == f64::INFINITY
                || allowed - math::angle_between(start[k], rotations[self.joints[k]])
                    > TRAVEL_SPENT;
            if free {
                self.weights[k]
            } else {
                0.0
            }
        })
    }

    /// Turns each chain joint (and the effector when it `turns`) by its angular velocity
    /// (clamped to `max_step`), within its travel over the whole solve.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn apply(
        &self,
        base: &Transform,
        frames: &[Transform; N],
        rotations: &mut [DQuat],
        (omegas, own): Omegas<N>,
        turns: bool,
        (start, effector_start): &([DQuat; N], DQuat),
        params: &IkParams,
    ) {
        for k in 0..N {
            let parent = if k == 0 {
                &base.rotation
            } else {
                &frames[k - 1].rotation
            };
            let j = self.joints[k];
            rotations[j] = turned(rotations[j], parent, omegas[k], params);
            let allowed = self.travel[k];
            if allowed != f64::INFINITY {
                rotations[j] = math::turn_at_most(start[k], rotations[j], allowed);
            }
        }
        if !turns {
            return;
        }
        let e = self.effector;
        rotations[e] = turned(rotations[e], &frames[N - 1].rotation, own, params);
        if self.effector_travel != f64::INFINITY {
            rotations[e] = math::turn_at_most(*effector_start, rotations[e], self.effector_travel);
        }
    }
}

/// `rotation` (a joint's local one, under `parent`'s root-space rotation) turned by root-space
/// angular velocity `omega`, clamped to `max_step`.
#[inline(always)]
fn turned(rotation: DQuat, parent: &DQuat, omega: DVec3, params: &IkParams) -> DQuat {
    let local = parent.conjugate() * params.clamp_turn(omega);
    (math::exp(local) * rotation).normalize()
}

/// One DLS iteration's root-space angular velocities (the chain's joints, then the effector's),
/// for a position `step` and optionally an orientation `turn` with its weight: see
/// [`Chain::solve`]'s notes on the 3×3 solve and its Schur complement.
#[inline]
fn iteration<const N: usize>(
    frames: &[Transform; N],
    effector: DVec3,
    step: DVec3,
    turn: Option<(DVec3, f64)>,
    params: &IkParams,
    weights: &[f64; N],
) -> Option<Omegas<N>> {
    let lambda2 = params.damping * params.damping;
    let mut a = DMat3::from_diagonal(DVec3::splat(lambda2));
    let r: [DVec3; N] = std::array::from_fn(|k| effector - frames[k].translation);
    let mut lever_sum = DVec3::ZERO;
    for k in 0..N {
        let (rk, w) = (r[k], weights[k]);
        a += DMat3::from_diagonal(DVec3::splat(w * rk.length_squared())) - outer(rk, rk * w);
        lever_sum += rk * w;
    }
    let (y, y_o, s) = match turn {
        None => (a.inverse() * step, DVec3::ZERO, 0.0),
        Some((turn, weight)) => {
            let s = params.orientation_lever() * weight.sqrt();
            // The effector's own joint has weight 1 and no lever.
            let c = lambda2 + s * s * (weights.iter().sum::<f64>() + 1.0);
            let b = cross_matrix(lever_sum) * -s;
            let e_o = turn * s;
            let schur = a - b * b.transpose() * (1.0 / c);
            let y = schur.inverse() * (step - b * e_o * (1.0 / c));
            (y, (e_o - b.transpose() * y) * (1.0 / c), s)
        }
    };
    if !(y.is_finite() && y_o.is_finite()) {
        return None;
    }
    let omegas = std::array::from_fn(|k| (r[k].cross(y) + y_o * s) * weights[k]);
    Some((omegas, y_o * s))
}
