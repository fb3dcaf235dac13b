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
pub mod index;

use glam::{DQuat, DVec3};

use crate::database::PoseDatabase;
use crate::math;
use index::EffectorIndex;

/// Per-database data the field needs, derived once when a solver is made.
#[derive(Debug)]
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
    /// Which of the database's effectors attract (indices into its effector list).
    pub effectors: Vec<usize>,
    /// Those effectors' recent paths in every stored pose (root space,
    /// `poses × effectors × lags`).
    pub history: Vec<DVec3>,
    /// History lags, seconds.
    pub lags_s: Vec<f64>,
    /// Chart centre of the root's tilt: the neutral pose's.
    pub tilt_reference: DQuat,
    /// Chart coordinates of every stored pose's root tilt.
    pub tilt_chart: Vec<DVec3>,
    /// Root height above the floor of every stored pose, rig units.
    pub root_heights: Vec<f64>,
    /// Stored poses by their effectors' positions, for several effectors at once.
    pub index: EffectorIndex,
}

impl FieldData {
    /// Derives the field data of `db`, measuring pose closeness over `shape_joints`, for the
    /// database's effectors at `effectors` (indices into its effector list).
    pub fn new(db: &PoseDatabase, shape_joints: Vec<usize>, effectors: &[usize]) -> FieldData {
        let skeleton = db.skeleton();
        let root = skeleton.roles().root;
        let joints = skeleton.len();
        let moved: Vec<usize> = (0..joints)
            .filter(|&j| j != root && skeleton.is_ancestor(root, j))
            .collect();
        let reference: Vec<DQuat> = db
            .rotations(db.neutral())
            .iter()
            .map(|q| q.normalize())
            .collect();
        let tilts = &db.arrays().root_tilts;
        let tilt_reference = tilts[db.neutral()].normalize();
        let lags_s = db.header().settings.history_s.clone();
        let mut chart = Vec::with_capacity(db.len() * joints);
        let mut shape = Vec::with_capacity(db.len() * shape_joints.len());
        let mut history = Vec::with_capacity(db.len() * lags_s.len() * effectors.len());
        let mut positions = Vec::with_capacity(db.len() * effectors.len());
        for p in 0..db.len() {
            for &e in effectors {
                history.extend_from_slice(db.effector_history(p, e));
                positions.push(db.effector_positions(p)[e]);
            }
            let rotations = db.rotations(p);
            chart.extend((0..joints).map(|j| math::log(reference[j].conjugate() * rotations[j])));
            let model = db.model_positions(p);
            shape.extend(shape_joints.iter().map(|&j| model[j]));
        }
        FieldData {
            moved,
            reference,
            chart,
            shape_joints,
            shape,
            effectors: effectors.to_vec(),
            history,
            lags_s,
            tilt_chart: tilts
                .iter()
                .map(|t| math::log(tilt_reference.conjugate() * *t))
                .collect(),
            tilt_reference,
            root_heights: db.arrays().root_heights.clone(),
            index: EffectorIndex::new(&positions, effectors.len()),
        }
    }

    /// Chart coordinates of stored pose `p`.
    #[inline]
    pub fn chart_of(&self, p: usize) -> &[DVec3] {
        let j = self.reference.len();
        &self.chart[p * j..(p + 1) * j]
    }

    /// The attracting effectors' recent paths in stored pose `p`, effector-major.
    #[inline]
    pub fn history_of(&self, p: usize) -> &[DVec3] {
        let h = self.lags_s.len() * self.effectors.len();
        &self.history[p * h..(p + 1) * h]
    }

    /// Shape-joint positions of stored pose `p`.
    #[inline]
    pub fn shape_of(&self, p: usize) -> &[DVec3] {
        let s = self.shape_joints.len();
        &self.shape[p * s..(p + 1) * s]
    }
}
