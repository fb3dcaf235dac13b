//! The pose database's file format, as both sides read it: the offline build writes these types
//! and the runtime reads them, so neither imports the other (as ozz-animation's runtime never
//! includes its offline headers). The container itself is [`archive`](crate::archive).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::settings::{define_settings, Settings};
use crate::skeleton::Skeleton;

/// Database file format version written by this build. Version 5 may hold a motion index (the
/// library's clips as three trackers saw them, and the body below: the three-point body's
/// match, [`crate::tracking::MotionIndex`]); version 4 packs each stored rotation in
/// 40 bits ([`pack_rotation`]: the file is under half of version 3's) and records each source's body
/// conventions; version 3 (still read) added the ranges of every slot's rotation the stored poses
/// show (the joint limits, `seen_ranges`); version 2 stored
/// poses in a rig-independent form (canonical orientations, positions in the character frame
/// normalised to one body size); version 1 files stored one rig's local rotations. Older files
/// must be rebuilt.
pub const FORMAT_VERSION: u32 = 5;

/// The oldest format this build reads.
pub const OLDEST_FORMAT: u32 = 3;

pub use crate::packing::{pack_rotation, unpack_rotation, PACKED_BYTES};

/// A grid cell: effector position (character frame, cm at the database's body size) divided by
/// the cell size, floored.
pub type CellKey = [i32; 3];

/// One library clip as the database records it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SourceClip {
    /// Path relative to the library folder it was found in (or the file name).
    pub path: String,
    /// blake3 of the file's bytes, hex.
    pub blake3: String,
    /// Frames in the clip.
    pub frames: u64,
    /// Its rig's fingerprint ([`Skeleton::rig_id`]).
    pub rig: String,
    /// Its body's canonical conventions ([`Character::conventions`](crate::character::Character::conventions));
    /// empty in files of before, and for a clip that is no human body.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub body: String,
}

impl SourceClip {
    /// The record of `motion`, read from `path` whose bytes hash to `blake3`.
    pub fn of(path: impl Into<String>, blake3: impl Into<String>, motion: &crate::Motion) -> Self {
        SourceClip {
            path: path.into(),
            blake3: blake3.into(),
            frames: motion.num_frames() as u64,
            rig: motion.skeleton().rig_id(),
            body: crate::character::Character::new(motion.skeleton().clone())
                .map_or_else(|_| String::new(), |c| c.conventions()),
        }
    }
}

define_settings! {
    /// How a pose database is built. Every field has a unit and a default.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    #[serde(default)]
    pub struct BuildSettings {
        /// Effector joints or roles; the first one's position picks the cell.
        effectors: Vec<String> = vec!["right_hand".into()], "";
        /// Edge of a grid cell.
        cell_size_cm: f64 = 10.0, "cm", Positive;
        /// Representative poses kept per cell and rig (k of k-means, at most): a library of several rigs keeps each rig's own.
        poses_per_cell: usize = 32, "";
        /// Use every stride-th frame of each clip.
        stride: usize = 1, "";
        /// Poses per cell and rig fed to k-means at most (a bounded, order-independent sample: bounds the build's memory).
        samples_per_cell: usize = 512, "";
        /// Seed of the k-means initialisation.
        seed: u64 = 0, "";
        /// Lloyd iterations of k-means at most.
        kmeans_iterations: usize = 30, "";
        /// How far back each stored pose remembers where its effectors were: the recent path that tells a wave from a reach.
        history_s: Vec<f64> = vec![1.0 / 15.0, 1.0 / 6.0, 1.0 / 3.0], "s";
        /// Frames per second of the motion index: the library's clips as a headset and two controllers saw them, which a three-point body's legs, heading and stride are matched in. Built where the effectors include the head and both hands; 0 builds none.
        index_hz: f64 = 30.0, "Hz", NonNegative;
    }
}

impl Settings for BuildSettings {
    const KIND: &'static str = "build";
    const FIELDS: &'static [crate::settings::SettingInfo] = Self::INFO;

    /// Checks ranges, so that a bad setting is an error before any work starts.
    fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::invalid(m));
        if self.effectors.is_empty() {
            return bad("at least one effector is needed".into());
        }
        self.check_ranges()?;
        if self.poses_per_cell == 0 || self.stride == 0 || self.samples_per_cell == 0 {
            return bad("poses per cell, stride and samples per cell must be at least 1".into());
        }
        if self.index_hz > 120.0 {
            return bad(format!(
                "setting index_hz must be 0 (no motion index) to 120, got {}",
                self.index_hz
            ));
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

/// A rig the library's clips were of.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RigSummary {
    /// Its fingerprint ([`Skeleton::rig_id`]).
    pub rig: String,
    /// Its joints.
    pub joints: usize,
    /// The library clips of it.
    pub clips: u64,
}

/// What the database file says about itself besides the pose arrays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// File format version.
    pub format_version: u32,
    /// The default character: the library's main rig (the rig of the most clips), rest offsets
    /// the median over its clips. A solver given no character animates it.
    pub skeleton: Skeleton,
    /// The body size every stored position is normalised to, cm (the main rig's).
    pub body_size_cm: f64,
    /// The rigs of the library's clips, main rig first.
    pub rigs: Vec<RigSummary>,
    /// Effector slots (body joint names: `right_hand`, `head`, ...); the first picks the cell.
    pub effectors: Vec<String>,
    /// How the database was built.
    pub settings: BuildSettings,
    /// The library clips, sorted, with content hashes.
    pub sources: Vec<SourceClip>,
    /// Index of the neutral pose: of the main rig's stored poses (the default character's), the
    /// one nearest their mean (all stored poses' in a library of one rig).
    pub neutral: usize,
    /// Library frames that went into the build.
    pub frames: u64,
    /// Where the library was read from: the build's inputs (folders or files), absolute. The
    /// drag evaluation's default reference of real poses; nothing else reads it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub library: Vec<String>,
    /// The motion index's header, where the database holds one (its tensors `index_*`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion_index: Option<crate::tracking::IndexHeader>,
}
