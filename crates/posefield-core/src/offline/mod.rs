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

pub use builder::{
    assemble, assemble_build, chosen_frames, fill_in, median_skeleton, reduce_cell, Builder,
    ClipOffsets, Reduced, OFFSET_CLIPS,
};
pub use kmeans::representatives;
pub use reservoir::{bottom_k, CellReservoir};
pub use sample::{clip_samples, Detail, PoseSample, RigPlan, SampleSpec};

pub use crate::format::{BuildSettings, CellKey, SourceClip, FORMAT_VERSION};
