//! Offline: a motion library becomes a pose database.
//!
//! The build is a map and a reduce, so that it streams locally and distributes unchanged:
//! - **map** ([`clip_samples`]): per clip, every `stride`-th frame aligned in the character
//!   root's space, assigned to a grid cell by effector position, with a pose feature;
//! - **shuffle** ([`CellReservoir`]): per cell, a bounded, order-independent sample of the poses
//!   that fell in it (the ones with the smallest content-derived priorities: merging reservoirs in
//!   any order gives the same result);
//! - **reduce** ([`representatives`]): per cell, k-means over the pose features, keeping for each
//!   cluster the real library pose nearest its centre;
//! - **assemble** ([`assemble`]): the cells become a [`PoseDatabase`](crate::PoseDatabase).
//!
//! [`Builder`] runs the four steps in one process. A distributed build runs the same functions
//! elsewhere: [`Builder::samples`] per clip, [`bottom_k`] to merge one cell's samples,
//! [`reduce_cell`] per cell and [`assemble_build`] once, which [`Builder::finish`] calls too.

mod builder;
mod kmeans;
mod reservoir;
mod sample;

use serde::{Deserialize, Serialize};

pub use builder::{
    assemble, assemble_build, chosen_frames, fill_in, median_skeleton, reduce_cell, Builder,
    ClipOffsets, Reduced, SourceClip, FORMAT_VERSION, OFFSET_CLIPS,
};
pub use kmeans::representatives;
pub use reservoir::{bottom_k, CellReservoir};
pub use sample::{
    clip_samples, heading_pair, heading_rotation, reference_forward, resolve_effector, yaw_between,
    CellKey, Detail, PoseSample, RigPlan, SampleSpec,
};

/// How a pose database is built. Every field has a unit and a default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildSettings {
    /// Effector joints or roles; the first one's position picks the cell. Default: right hand.
    pub effectors: Vec<String>,
    /// Edge of a grid cell, centimetres. Default 10.
    pub cell_size_cm: f64,
    /// Representative poses kept per cell (k of k-means, at most). Default 8.
    pub poses_per_cell: usize,
    /// Use every `stride`-th frame. Default 1.
    pub stride: usize,
    /// Poses per cell fed to k-means at most (a bounded, order-independent sample of the cell's
    /// poses; bounds the build's memory whatever the library size). Default 512.
    pub samples_per_cell: usize,
    /// Seed of the k-means initialisation. Default 0.
    pub seed: u64,
    /// Lloyd iterations at most. Default 30.
    pub kmeans_iterations: usize,
    /// How far back, in seconds, each stored pose remembers where its effectors were (in the
    /// pose's root space): the recent path that tells a wave from a reach. Default 1/15, 1/6, 1/3.
    #[serde(default = "default_history")]
    pub history_s: Vec<f64>,
}

fn default_history() -> Vec<f64> {
    vec![1.0 / 15.0, 1.0 / 6.0, 1.0 / 3.0]
}

impl Default for BuildSettings {
    fn default() -> Self {
        BuildSettings {
            effectors: vec!["right_hand".into()],
            cell_size_cm: 10.0,
            poses_per_cell: 8,
            stride: 1,
            samples_per_cell: 512,
            seed: 0,
            kmeans_iterations: 30,
            history_s: default_history(),
        }
    }
}

impl BuildSettings {
    /// Checks ranges, so that a bad setting is an error before any work starts.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |m: String| Err(crate::Error::invalid(m));
        if self.effectors.is_empty() {
            return bad("at least one effector is needed".into());
        }
        if !(self.cell_size_cm.is_finite() && self.cell_size_cm > 0.0) {
            return bad(format!(
                "cell size must be a positive number of cm, got {}",
                self.cell_size_cm
            ));
        }
        if self.poses_per_cell == 0 || self.stride == 0 || self.samples_per_cell == 0 {
            return bad("poses per cell, stride and samples per cell must be at least 1".into());
        }
        if self.history_s.len() > 8
            || self
                .history_s
                .iter()
                .any(|&h| !(h.is_finite() && h > 0.0 && h < 10.0))
        {
            return bad(format!(
                "history lags must be at most 8 values in (0, 10) s, got {:?}",
                self.history_s
            ));
        }
        if self.samples_per_cell < self.poses_per_cell {
            return bad(format!(
                "samples per cell ({}) must be at least poses per cell ({})",
                self.samples_per_cell, self.poses_per_cell
            ));
        }
        Ok(())
    }
}
