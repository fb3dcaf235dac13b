//! The motion index a database holds: every library clip as a headset and two controllers would
//! have seen it ([`ClipTrack`]: the trackers at the index's rate) and the body below them (the
//! root, the legs, the feet's contacts), with what the build learnt from them: which features
//! to search by, how much each weighs ([`MatchWeights`]), and a predictor of the body from the
//! trackers' past ([`Predictor`]).
//!
//! Whole clips, not separate poses: a match plays its clip on, which is what carries a gait's
//! phase and the commitment to a squat. The build writes it and the runtime reads it
//! (`solver/matching.rs`); both compute features with [`Features`](super::Features).
//!
//! [`pack_rotation`]: crate::packing::pack_rotation

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::{FeatureLayout, HeadingModel, Trackers};
use crate::character::Slot;
use crate::packing::{unpack_rotation, PACKED_BYTES};
use crate::roles::{LimbPart, Side};

/// The leg slots the index stores, per side (left then right): thigh, shin, foot, toe.
pub const LEG_SLOTS: [Slot; 8] = [
    Slot::Limb(LimbPart::Thigh, Side::Left),
    Slot::Limb(LimbPart::Shin, Side::Left),
    Slot::Limb(LimbPart::Foot, Side::Left),
    Slot::Limb(LimbPart::Toe, Side::Left),
    Slot::Limb(LimbPart::Thigh, Side::Right),
    Slot::Limb(LimbPart::Shin, Side::Right),
    Slot::Limb(LimbPart::Foot, Side::Right),
    Slot::Limb(LimbPart::Toe, Side::Right),
];

/// A foot's contact bit in [`ClipTrack::contacts`]: left 1, right 2.
pub const LEFT_FOOT: u8 = 1;
/// See [`LEFT_FOOT`].
pub const RIGHT_FOOT: u8 = 2;

/// One library clip at the index's rate, in the tracker space (y up, floor at 0, cm at the
/// library's body size).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClipTrack {
    /// The clip (its index in the database's sources).
    pub clip: u32,
    /// The trackers at each index frame, the head calibrated on the clip's first frame.
    pub trackers: Vec<Trackers>,
    /// The character frame (`x` left, `y` up, `z` forward, at the root) at each index frame.
    pub roots: Vec<(DVec3, DQuat)>,
    /// The leg slots' canonical orientations ([`LEG_SLOTS`]) at each index frame, packed as the
    /// database packs its rotations ([`pack_rotation`](crate::packing::pack_rotation): the stored
    /// form is the only one).
    pub legs: Vec<[[u8; PACKED_BYTES]; 8]>,
    /// Which feet stand planted at each index frame ([`LEFT_FOOT`], [`RIGHT_FOOT`]).
    pub contacts: Vec<u8>,
}

impl ClipTrack {
    /// Index frames.
    pub fn len(&self) -> usize {
        self.trackers.len()
    }

    /// Whether it has none.
    pub fn is_empty(&self) -> bool {
        self.trackers.is_empty()
    }

    /// The leg slots' canonical orientations at index frame `f`.
    pub fn legs_at(&self, f: usize) -> [DQuat; 8] {
        self.legs[f].map(unpack_rotation)
    }
}

/// How the match weighs each feature: `(x - mean) * scale` per number (the scale the inverse
/// spread times the feature's learnt weight), so a query's distance to an entry is a plain
/// Euclidean one.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MatchWeights {
    /// Per feature number.
    pub mean: Vec<f32>,
    /// Per feature number.
    pub scale: Vec<f32>,
}

/// A linear predictor of the body below the trackers from their features (ridge regression,
/// fitted at build time): `y = W (x - mean) + bias`, read as extra query numbers whose entries'
/// true values the match compares (what plain matching on the trackers cannot tell).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Predictor {
    /// Outputs × features, row-major.
    pub weights: Vec<f32>,
    /// Per output.
    pub bias: Vec<f32>,
    /// How much each output weighs in the match (per output, in its own units).
    pub scale: Vec<f32>,
}

impl Predictor {
    /// Outputs.
    pub fn outputs(&self) -> usize {
        self.bias.len()
    }

    /// The prediction from normalised features `x` into `out` (one per output).
    pub fn predict(&self, x: &[f32], out: &mut [f32]) {
        let d = x.len();
        for (o, (row, b)) in out
            .iter_mut()
            .zip(self.weights.chunks_exact(d).zip(&self.bias))
        {
            *o = b + row.iter().zip(x).map(|(w, v)| w * v).sum::<f32>();
        }
    }
}

/// The settings and what the build learnt: how the index reads the trackers and weighs them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IndexHeader {
    /// Index frames per second.
    pub rate_hz: f64,
    /// The features searched by.
    pub layout: FeatureLayout,
    /// Their weights.
    pub weights: MatchWeights,
    /// The predictor of the body's outputs (empty: none).
    pub predictor: Predictor,
    /// The learned predictor of the body's heading (None in databases built before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<HeadingModel>,
}

/// A database's motion index.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionIndex {
    /// How it reads and weighs the trackers.
    pub header: IndexHeader,
    /// Every clip, in source order.
    pub clips: Vec<ClipTrack>,
}

impl MotionIndex {
    /// Index frames over every clip.
    pub fn frames(&self) -> usize {
        self.clips.iter().map(ClipTrack::len).sum()
    }
}
