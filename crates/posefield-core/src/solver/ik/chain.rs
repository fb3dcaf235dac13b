//! Damped least-squares IK on a joint chain (for a hand: clavicle, upper arm, forearm).
//!
//! Every chain joint is a ball joint: its Jacobian block maps a root-space angular velocity `ω`
//! to the effector velocity `ω × r` (`r` from the joint to the effector). So `J W Jᵀ` is the
//! 3×3 sum of `w (|r|² I − r rᵀ)` and one iteration costs one 3×3 solve however long the chain;
//! the update of joint `k` is `ω_k = w_k r_k × y` with `y = (J W Jᵀ + λ² I)⁻¹ e`. Joint weights
//! `w` let a chain prefer some joints (a clavicle moves less than a shoulder).

use glam::{DMat3, DQuat, DVec3};

use super::{IkParams, IkReport, OrientationGoal, ORIENTATION_TOLERANCE};
use crate::math;
use crate::pose::Transform;
use crate::skeleton::Skeleton;

/// Most joints a chain may have (a hand chain has 3; a spine-extended one about 6).
pub const MAX_CHAIN: usize = 12;

/// A joint with less travel left than this (radians) has spent it: it takes no more of the step.
pub const TRAVEL_SPENT: f64 = 1e-9;

/// An effector and the joints that move it.
#[derive(Clone, Debug)]
pub struct Chain {
    /// The effector joint.
    pub effector: usize,
    /// Joints that rotate, from the base outward.
    pub joints: Vec<usize>,
    /// The joint the chain hangs from (its transform is fixed during a solve).
    pub base: usize,
    /// Weight of each joint in the solve (higher moves more).
    pub weights: Vec<f64>,
    /// Local translation of each chain joint, then of the effector.
    translations: Vec<DVec3>,
    /// Sum of the link lengths from the first joint to the effector.
    pub reach: f64,
}

impl Chain {
    /// The chain from `first` down to `effector` (`first` an ancestor of `effector`, not the
    /// effector itself). `weights` per joint from `first` outward; missing ones are 1.
    pub fn new(
        skeleton: &Skeleton,
        first: usize,
        effector: usize,
        weights: &[f64],
    ) -> Option<Chain> {
        let path = skeleton.chain(first, effector)?;
        let joints: Vec<usize> = path[..path.len() - 1].to_vec();
        if joints.is_empty() || joints.len() > MAX_CHAIN {
            return None;
        }
        let base = skeleton.parent(first)?;
        let translations: Vec<DVec3> = path.iter().map(|&j| skeleton.offsets()[j]).collect();
        let reach = translations[1..].iter().map(|t| t.length()).sum();
        let weights = (0..joints.len())
            .map(|k| weights.get(k).copied().unwrap_or(1.0))
            .collect();
        Some(Chain {
            effector,
            joints,
            base,
            weights,
            translations,
            reach,
        })
    }

    /// Root-space transforms of the chain joints (into `out`) and the effector position.
    #[inline]
    pub fn forward(&self, base: &Transform, rotations: &[DQuat], out: &mut [Transform]) -> DVec3 {
        let mut parent = *base;
        for (k, &j) in self.joints.iter().enumerate() {
            parent = parent.mul(&Transform::new(rotations[j], self.translations[k]));
            out[k] = parent;
        }
        parent.point(self.translations[self.joints.len()])
    }

    /// Runs DLS iterations moving `rotations` (the whole pose's local rotations) until the
    /// effector is within tolerance of `goal` (root space: a position, or a position and an
    /// orientation) or the budget is spent. `travel[k]` bounds how far chain joint `k` may turn
    /// over the whole solve (radians; `f64::INFINITY` for no limit, missing entries unlimited;
    /// entry `joints.len()` is the effector's own, which turns only for an orientation);
    /// `gain(error)` scales each step (1 is plain DLS).
    pub fn solve(
        &self,
        base: &Transform,
        rotations: &mut [DQuat],
        goal: impl Into<ChainGoal>,
        params: &IkParams,
        travel: &[f64],
        gain: impl Fn(f64) -> f64,
    ) -> IkReport {
        let goal = goal.into();
        let n = self.joints.len();
        let moving = n + usize::from(goal.orientation.is_some());
        let mut frames = [Transform::IDENTITY; MAX_CHAIN];
        let mut report = IkReport::default();
        let mut start = [DQuat::IDENTITY; MAX_CHAIN + 1];
        for (k, q) in start.iter_mut().enumerate().take(moving) {
            *q = rotations[self.moving_joint(k)];
        }
        let target = if params.clamp_to_reach {
            self.within_reach(base, goal.position)
        } else {
            goal.position
        };
        report.beyond_reach = target != goal.position;
        loop {
            let effector = self.forward(base, rotations, &mut frames[..n]);
            let error = target - effector;
            let hand = frames[n - 1].rotation * rotations[self.effector];
            let turn = goal.orientation.map(|o| (o.error(hand), o.weight));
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
            let weights = self.free_weights(rotations, &start, travel);
            let Some(omegas) = self.iteration(&frames[..n], effector, step, turn, params, &weights)
            else {
                return report;
            };
            self.apply(
                base,
                &frames,
                rotations,
                &omegas[..moving],
                &start,
                travel,
                params,
            );
        }
    }

    /// Each chain joint's weight this iteration: its own, or 0 once it has turned as far as its
    /// travel allows (the joints that can still move take the step instead of one that cannot).
    fn free_weights(
        &self,
        rotations: &[DQuat],
        start: &[DQuat],
        travel: &[f64],
    ) -> [f64; MAX_CHAIN] {
        let mut weights = [0.0; MAX_CHAIN];
        for (k, &j) in self.joints.iter().enumerate() {
            let allowed = travel.get(k).copied().unwrap_or(f64::INFINITY);
            let free = allowed == f64::INFINITY
                || allowed - math::angle_between(start[k], rotations[j]) > TRAVEL_SPENT;
            weights[k] = if free { self.weights[k] } else { 0.0 };
        }
        weights
    }

    /// Chain joint `k` from the base outward; `k == joints.len()` is the effector itself.
    fn moving_joint(&self, k: usize) -> usize {
        self.joints.get(k).copied().unwrap_or(self.effector)
    }

    /// One DLS iteration's root-space angular velocities (the chain's joints, then the
    /// effector's), for a position `step` and optionally an orientation `turn` with its weight.
    /// With orientation rows `s I` for every joint (`s` the weighted orientation lever), the
    /// normal matrix is `[[A, B], [Bᵀ, c I]]` with `B = -s [Σ w r]×`: its solve is the 3×3 Schur
    /// complement `(A - B Bᵀ / c) y_p = e_p - B e_o / c`, then `y_o = (e_o - Bᵀ y_p) / c`, and
    /// joint `k` turns by `w_k (r_k × y_p + s y_o)`.
    fn iteration(
        &self,
        frames: &[Transform],
        effector: DVec3,
        step: DVec3,
        turn: Option<(DVec3, f64)>,
        params: &IkParams,
        weights: &[f64],
    ) -> Option<[DVec3; MAX_CHAIN + 1]> {
        let n = self.joints.len();
        let lambda2 = params.damping * params.damping;
        let mut a = DMat3::from_diagonal(DVec3::splat(lambda2));
        let mut r = [DVec3::ZERO; MAX_CHAIN];
        let mut lever_sum = DVec3::ZERO;
        for k in 0..n {
            r[k] = effector - frames[k].translation;
            let (rk, w) = (r[k], weights[k]);
            a += DMat3::from_diagonal(DVec3::splat(w * rk.length_squared())) - outer(rk, rk * w);
            lever_sum += rk * w;
        }
        let mut omegas = [DVec3::ZERO; MAX_CHAIN + 1];
        let (y, y_o, s) = match turn {
            None => (a.inverse() * step, DVec3::ZERO, 0.0),
            Some((turn, weight)) => {
                let s = params.orientation_lever() * weight.sqrt();
                // The effector's own joint has weight 1 and no lever.
                let c = lambda2 + s * s * (weights[..n].iter().sum::<f64>() + 1.0);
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
        for k in 0..n {
            omegas[k] = (r[k].cross(y) + y_o * s) * weights[k];
        }
        omegas[n] = y_o * s;
        Some(omegas)
    }

    /// Turns each moving joint by its angular velocity (clamped to `max_step`), within its
    /// travel over the whole solve.
    #[allow(clippy::too_many_arguments)]
    fn apply(
        &self,
        base: &Transform,
        frames: &[Transform],
        rotations: &mut [DQuat],
        omegas: &[DVec3],
        start: &[DQuat],
        travel: &[f64],
        params: &IkParams,
    ) {
        for (k, &omega) in omegas.iter().enumerate() {
            let omega = params.clamp_turn(omega);
            let parent_rotation = if k == 0 {
                base.rotation
            } else {
                frames[k - 1].rotation
            };
            let j = self.moving_joint(k);
            let local = parent_rotation.conjugate() * omega;
            rotations[j] = (math::exp(local) * rotations[j]).normalize();
            let allowed = travel.get(k).copied().unwrap_or(f64::INFINITY);
            if allowed == f64::INFINITY {
                continue;
            }
            rotations[j] = math::turn_at_most(start[k], rotations[j], allowed);
        }
    }
}

/// What a chain solve aims at (root space): the effector's position, and optionally its
/// orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainGoal {
    /// Where the effector should be.
    pub position: DVec3,
    /// How it should be turned, if that matters.
    pub orientation: Option<OrientationGoal>,
}

impl From<DVec3> for ChainGoal {
    fn from(position: DVec3) -> ChainGoal {
        ChainGoal {
            position,
            orientation: None,
        }
    }
}

impl Chain {
    /// The largest effector correction per iteration that suits this chain: a tenth of its
    /// reach.
    pub fn error_step(&self) -> f64 {
        0.1 * self.reach.max(1e-9)
    }

    /// `target`, or the point nearest it within 98% of the chain's reach from its first joint.
    fn within_reach(&self, base: &Transform, target: DVec3) -> DVec3 {
        let pivot = base.point(self.translations[0]);
        let offset = target - pivot;
        let reach = 0.98 * self.reach;
        if offset.length() > reach {
            pivot + offset * (reach / offset.length())
        } else {
            target
        }
    }

    /// The Jacobian's 3×3 blocks, one per chain joint: effector velocity per root-space angular
    /// velocity of that joint (`ω ↦ ω × r`). What `solve` uses implicitly; for tests and tools.
    pub fn jacobian(&self, base: &Transform, rotations: &[DQuat]) -> Vec<DMat3> {
        let n = self.joints.len();
        let mut frames = [Transform::IDENTITY; MAX_CHAIN];
        let effector = self.forward(base, rotations, &mut frames[..n]);
        frames[..n]
            .iter()
            .map(|f| {
                let r = effector - f.translation;
                // ω × r = -r × ω = -[r]× ω
                DMat3::from_cols(DVec3::X.cross(r), DVec3::Y.cross(r), DVec3::Z.cross(r))
            })
            .collect()
    }
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// `[v]×`, the matrix of `u ↦ v × u`.
pub fn cross_matrix(v: DVec3) -> DMat3 {
    DMat3::from_cols(v.cross(DVec3::X), v.cross(DVec3::Y), v.cross(DVec3::Z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::bvh;

    fn arm() -> (Skeleton, Vec<DQuat>, Chain) {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/arm_yup_cm.bvh"
        );
        let m = bvh::read(path, &Default::default()).unwrap();
        let s = m.skeleton().clone();
        let first = s.joint("RightShoulder").unwrap();
        let hand = s.joint("RightHand").unwrap();
        let chain = Chain::new(&s, first, hand, &[]).unwrap();
        (s, m.frame_rotations(0).to_vec(), chain)
    }

    fn params(chain: &Chain, max_iterations: usize) -> IkParams {
        IkParams {
            damping: 1.0,
            tolerance: 1e-4,
            max_iterations,
            max_step: 0.5,
            max_error_step: chain.error_step(),
            clamp_to_reach: false,
        }
    }

    fn base(s: &Skeleton, rotations: &[DQuat], chain: &Chain) -> Transform {
        let mut t = vec![Transform::IDENTITY; s.len()];
        crate::pose::world_from_joints(s.parents(), rotations, s.offsets(), &mut t);
        t[s.roles().root].inverse().mul(&t[chain.base])
    }

    #[test]
    fn reaches_reachable_targets() {
        let (s, mut rot, chain) = arm();
        let params = params(&chain, 100);
        let b = base(&s, &rot, &chain);
        assert_eq!(chain.joints.len(), 3);
        assert!((chain.reach - 70.0).abs() < 1e-9);
        for target in [
            DVec3::new(-40.0, 20.0, 30.0),
            DVec3::new(-30.0, 80.0, -10.0),
            DVec3::new(-10.0, 10.0, 40.0),
        ] {
            let report = chain.solve(&b, &mut rot, target, &params, &[], |_| 1.0);
            assert!(report.residual < 1e-4, "{target}: {report:?}");
            let mut f = [Transform::IDENTITY; MAX_CHAIN];
            assert!((chain.forward(&b, &rot, &mut f) - target).length() < 1e-4);
        }
        assert!(rot.iter().all(|q| (q.length() - 1.0).abs() < 1e-9));
    }

    #[test]
    fn unreachable_targets_stretch_toward_them_without_nan() {
        let (s, mut rot, chain) = arm();
        let params = params(&chain, 50);
        let b = base(&s, &rot, &chain);
        let far = DVec3::new(-500.0, 45.0, 0.0);
        let report = chain.solve(&b, &mut rot, far, &params, &[], |_| 1.0);
        let shoulder = b.point(s.offsets()[chain.joints[0]]);
        let best = (far - shoulder).length() - chain.reach;
        assert!(report.residual < best + 1.0, "{report:?} vs {best}");
        assert!(rot.iter().all(|q| q.is_finite()));
    }

    #[test]
    fn meets_a_position_and_an_orientation_together() {
        let (s, mut rot, chain) = arm();
        let params = params(&chain, 200);
        let b = base(&s, &rot, &chain);
        // Goals a pose of the chain reaches: the hand's position and rotation in another pose.
        let mut other = rot.clone();
        for (k, &j) in chain.joints.iter().chain([&chain.effector]).enumerate() {
            let axis = DVec3::new(1.0, 0.5 * k as f64, -0.3).normalize();
            other[j] = DQuat::from_axis_angle(axis, 0.4 + 0.1 * k as f64) * other[j];
        }
        let mut f = [Transform::IDENTITY; MAX_CHAIN];
        let position = chain.forward(&b, &other, &mut f);
        let rotation = f[chain.joints.len() - 1].rotation * other[chain.effector];
        let goal = ChainGoal {
            position,
            orientation: Some(OrientationGoal {
                rotation,
                weight: 1.0,
            }),
        };
        let report = chain.solve(&b, &mut rot, goal, &params, &[], |_| 1.0);
        assert!(report.residual < 1e-4 && report.angle < 1e-3, "{report:?}");
        let at = chain.forward(&b, &rot, &mut f);
        let hand = f[chain.joints.len() - 1].rotation * rot[chain.effector];
        assert!((at - position).length() < 1e-4);
        assert!(math::angle_between(hand, rotation) < 1e-3);
        // Without the orientation the hand's own joint does not move.
        let mut plain = rot.clone();
        let before = plain[chain.effector];
        chain.solve(&b, &mut plain, position + DVec3::Y, &params, &[], |_| 1.0);
        assert_eq!(plain[chain.effector], before);
    }
}
