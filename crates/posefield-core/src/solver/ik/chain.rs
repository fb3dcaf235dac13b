//! Damped least-squares IK on a joint chain (for a hand: clavicle, upper arm, forearm).
//!
//! Every chain joint is a ball joint: its Jacobian block maps a root-space angular velocity `ω`
//! to the effector velocity `ω × r` (`r` from the joint to the effector). So `J W Jᵀ` is the
//! 3×3 sum of `w (|r|² I − r rᵀ)` and one iteration costs one 3×3 solve however long the chain;
//! the update of joint `k` is `ω_k = w_k r_k × y` with `y = (J W Jᵀ + λ² I)⁻¹ e`. Joint weights
//! `w` let a chain prefer some joints (a clavicle moves less than a shoulder).

mod sized;

use glam::{DMat3, DQuat, DVec3};

use super::{IkParams, IkReport, OrientationGoal};
use crate::pose::Transform;
use crate::skeleton::Skeleton;
use sized::ChainAt;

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

    /// The effector's root-space position ([`Chain::forward`]'s, without the joints' transforms).
    #[inline]
    pub fn effector_position(&self, base: &Transform, rotations: &[DQuat]) -> DVec3 {
        let mut parent = *base;
        for (k, &j) in self.joints.iter().enumerate() {
            parent = parent.mul(&Transform::new(rotations[j], self.translations[k]));
        }
        parent.point(self.translations[self.joints.len()])
    }

    /// Runs DLS iterations moving `rotations` (the whole pose's local rotations) until the
    /// effector is within tolerance of `goal` (root space: a position, or a position and an
    /// orientation) or the budget is spent. `travel[k]` bounds how far chain joint `k` may turn
    /// over the whole solve (radians; `f64::INFINITY` for no limit, missing entries unlimited;
    /// entry `joints.len()` is the effector's own, which turns only for an orientation);
    /// `gain(error)` scales each step (1 is plain DLS).
    ///
    /// Each iteration's root-space angular velocities: with orientation rows `s I` for every
    /// joint (`s` the weighted orientation lever), the normal matrix is `[[A, B], [Bᵀ, c I]]`
    /// with `B = -s [Σ w r]×`: its solve is the 3×3 Schur complement
    /// `(A - B Bᵀ / c) y_p = e_p - B e_o / c`, then `y_o = (e_o - Bᵀ y_p) / c`, and joint `k`
    /// turns by `w_k (r_k × y_p + s y_o)` (the effector's own by `s y_o`), clamped to
    /// `max_step`, within its travel. The solve runs at the chain's own size (`sized`).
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
        let target = if params.clamp_to_reach {
            self.within_reach(base, goal.position)
        } else {
            goal.position
        };
        let aim = (goal, target);
        macro_rules! at_size {
            ($($n:literal)+) => {
                match self.joints.len() {
                    $($n => match ChainAt::<$n>::of(self, travel) {
                        Some(sized) => sized.solve(base, rotations, aim, params, gain),
                        None => IkReport::default(),
                    },)+
                    _ => IkReport::default(),
                }
            };
        }
        // `Chain::new` keeps every chain within 1..=MAX_CHAIN joints.
        const _: () = assert!(MAX_CHAIN == 12);
        at_size!(1 2 3 4 5 6 7 8 9 10 11 12)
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
    use crate::math;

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
