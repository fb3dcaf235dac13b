//! The pose database's file format, as both sides read it: the offline build writes these types
//! and the runtime reads them, so neither imports the other (as ozz-animation's runtime never
//! includes its offline headers). The container itself is [`archive`](crate::archive).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::settings::{define_settings, Settings};
use crate::skeleton::Skeleton;

/// Database file format version written by this build. Version 4 packs each stored rotation in
/// 40 bits ([`pack_rotation`]: the file is under half of version 3's) and records each source's body
/// conventions; version 3 (still read) added the ranges of every slot's rotation the stored poses
/// show (the joint limits, `seen_ranges`); version 2 stored
/// poses in a rig-independent form (canonical orientations, positions in the character frame
/// normalised to one body size); version 1 files stored one rig's local rotations. Older files
/// must be rebuilt.
pub const FORMAT_VERSION: u32 = 4;

/// The oldest format this build reads.
pub const OLDEST_FORMAT: u32 = 3;

/// Bits of each of a packed rotation's three smallest components.
const PACK_BITS: u32 = 12;
/// Bytes of a packed rotation: 2 bits of index and three components, in 5 bytes.
pub const PACKED_BYTES: usize = 5;
/// Their range: the largest component of a unit quaternion is at least 1/2, so the others lie
/// within ±1/√2.
const PACK_RANGE: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Levels of a component: an odd count, so that 0 is one of them.
const PACK_LEVELS: f64 = ((1u32 << PACK_BITS) - 2) as f64;

/// A unit quaternion in 40 bits, "smallest three": the index of its largest component (2 bits)
/// and the other three (12 bits each, within ±1/√2), the largest taken positive (`q` and `-q`
/// are one rotation). Within 0.06° of `q`: a stored pose's hand moves less than 1 mm.
pub fn pack_rotation(q: glam::DQuat) -> [u8; PACKED_BYTES] {
    let c = q.to_array();
    // The largest component, the last of those within a packing step of it: the largest an
    // unpacked rotation reconstructs comes out that far off the others, and the same index then
    // packs it again the same way.
    let most = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let largest = (0..4)
        .rev()
        .find(|&k| c[k].abs() >= most - 1e-3)
        .unwrap_or(3);
    let sign = if c[largest] < 0.0 { -1.0 } else { 1.0 };
    let mut packed = largest as u64;
    for (slot, &v) in c
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != largest)
        .map(|(_, v)| v)
        .enumerate()
    {
        let unit = ((sign * v / PACK_RANGE).clamp(-1.0, 1.0) + 1.0) * 0.5;
        let level = (unit * PACK_LEVELS).round() as u64;
        packed |= level << (2 + PACK_BITS as usize * slot);
    }
    let bytes = packed.to_le_bytes();
    std::array::from_fn(|k| bytes[k])
}

/// The unit quaternion [`pack_rotation`] packed.
pub fn unpack_rotation(bytes: [u8; PACKED_BYTES]) -> glam::DQuat {
    let mut wide = [0u8; 8];
    wide[..PACKED_BYTES].copy_from_slice(&bytes);
    let packed = u64::from_le_bytes(wide);
    let largest = (packed & 3) as usize;
    let mut c = [0.0; 4];
    let mut sum = 0.0;
    let others = (0..4).filter(|&k| k != largest);
    for (slot, k) in others.enumerate() {
        let level = (packed >> (2 + PACK_BITS as usize * slot)) & ((1 << PACK_BITS) - 1);
        c[k] = (level as f64 / PACK_LEVELS * 2.0 - 1.0) * PACK_RANGE;
        sum += c[k] * c[k];
    }
    c[largest] = (1.0 - sum).max(0.0).sqrt();
    glam::DQuat::from_array(c).normalize()
}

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
        /// Representative poses kept per cell (k of k-means, at most).
        poses_per_cell: usize = 32, "";
        /// Use every stride-th frame of each clip.
        stride: usize = 1, "";
        /// Poses per cell fed to k-means at most (a bounded, order-independent sample: bounds the build's memory).
        samples_per_cell: usize = 512, "";
        /// Seed of the k-means initialisation.
        seed: u64 = 0, "";
        /// Lloyd iterations of k-means at most.
        kmeans_iterations: usize = 30, "";
        /// How far back each stored pose remembers where its effectors were: the recent path that tells a wave from a reach.
        history_s: Vec<f64> = vec![1.0 / 15.0, 1.0 / 6.0, 1.0 / 3.0], "s";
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
    /// Index of the neutral pose: the stored pose nearest the mean of all stored poses.
    pub neutral: usize,
    /// Library frames that went into the build.
    pub frames: u64,
    /// Where the library was read from: the build's inputs (folders or files), absolute. The
    /// drag evaluation's default reference of real poses; nothing else reads it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub library: Vec<String>,
}
