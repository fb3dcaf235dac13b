//! Offline: a motion library becomes a pose database.
//!
//! The build is a map ([`clip_samples`]), a shuffle ([`CellReservoir`], [`bottom_k`]), a reduce
//! ([`representatives`], per cell) and an assemble ([`assemble_build`]); [`Builder`] runs them in
//! one process, a distributed build runs the same functions elsewhere. ARCHITECTURE.md
//! ("Offline: the pose database", "Distributed build") tells the design and why it makes every
//! build path byte-identical.

mod builder;
mod kmeans;
mod motion_index;
mod plan;
mod reservoir;
mod sample;

pub use builder::{
    assemble, assemble_build, chosen_frames, fill_in, median_skeleton, reduce_cell, Builder,
    ClipOffsets, Reduced, OFFSET_CLIPS,
};
pub use kmeans::representatives;
pub use motion_index::{clip_track, decode_track, default_layout, encode_track, fit_index};
pub use plan::{feature_slots, BuildPlan, ClipRig};
pub use reservoir::{bottom_k, CellReservoir};
pub use sample::{clip_samples, Detail, PoseSample, SampleSpec};

pub use crate::format::{BuildSettings, CellKey, RigSummary, SourceClip, FORMAT_VERSION};
