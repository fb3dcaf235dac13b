//! The artificial potential field: candidate poses attract the character with a dynamically
//! adjusted importance.
//!
//! - [`importance`]: each candidate's weight, from how well its effector meets the target and how
//!   close it is to the current pose (with target satisfaction counting for more near arm
//!   singularities). Weights are continuous in the target and the pose, so candidates entering or
//!   leaving the neighbourhood never cause a jump.
//! - [`attraction`]: the pull of every joint toward the importance-weighted candidates, blending
//!   rotations in a fixed tangent chart (the neutral pose's), rate-limited per step.

pub mod attraction;
pub mod importance;

use glam::{DQuat, DVec3};

use crate::database::PoseDatabase;
use crate::math;

/// Per-database data the field needs, derived once when a solver is made.
#[derive(Clone, Debug)]
pub struct FieldData {
    /// Joints the field moves: everything below the character root.
    pub moved: Vec<usize>,
    /// Chart centre of each joint: the neutral pose's rotation.
    pub reference: Vec<DQuat>,
    /// Chart coordinates `log(reference⁻¹ q)` of every stored pose, `poses × joints`.
    pub chart: Vec<DVec3>,
    /// Joints whose root-space positions measure how close two poses are.
    pub shape_joints: Vec<usize>,
    /// Their positions in every stored pose, `poses × shape joints`.
    pub shape: Vec<DVec3>,
    /// The attracting effector's recent path in every stored pose (root space, `poses × lags`).
    pub history: Vec<DVec3>,
    /// History lags, seconds.
    pub lags_s: Vec<f64>,
}

impl FieldData {
    /// Derives the field data of `db`, measuring pose closeness over `shape_joints`, for the
    /// database's `effector`-th effector.
    pub fn new(db: &PoseDatabase, shape_joints: Vec<usize>, effector: usize) -> FieldData {
        let skeleton = db.skeleton();
        let root = skeleton.roles().root;
        let joints = skeleton.len();
        let moved: Vec<usize> = (0..joints)
            .filter(|&j| j != root && skeleton.is_ancestor(root, j))
            .collect();
        let reference = db.rotations(db.neutral()).to_vec();
        let mut chart = Vec::with_capacity(db.len() * joints);
        let mut shape = Vec::with_capacity(db.len() * shape_joints.len());
        let lags_s = db.header().settings.history_s.clone();
        let mut history = Vec::with_capacity(db.len() * lags_s.len());
        let effector = effector.min(db.effectors().len() - 1);
        for p in 0..db.len() {
            history.extend_from_slice(db.effector_history(p, effector));
            let rotations = db.rotations(p);
            chart.extend((0..joints).map(|j| math::log(reference[j].conjugate() * rotations[j])));
            let positions = db.model_positions(p);
            shape.extend(shape_joints.iter().map(|&j| positions[j]));
        }
        FieldData {
            moved,
            reference,
            chart,
            shape_joints,
            shape,
            history,
            lags_s,
        }
    }

    /// Chart coordinates of stored pose `p`.
    #[inline]
    pub fn chart_of(&self, p: usize) -> &[DVec3] {
        let j = self.reference.len();
        &self.chart[p * j..(p + 1) * j]
    }

    /// The effector's recent path in stored pose `p`.
    #[inline]
    pub fn history_of(&self, p: usize) -> &[DVec3] {
        let h = self.lags_s.len();
        &self.history[p * h..(p + 1) * h]
    }

    /// Shape-joint positions of stored pose `p`.
    #[inline]
    pub fn shape_of(&self, p: usize) -> &[DVec3] {
        let s = self.shape_joints.len();
        &self.shape[p * s..(p + 1) * s]
    }
}
