//! The joint hierarchy as a file describes it, before any interpretation: names, parent indices,
//! rest offsets and channel layouts, parents before children.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::Axis;

/// One animated degree of freedom of a joint, as a BVH `CHANNELS` entry names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Channel {
    /// Translation along an axis (the joint's local translation replaces its rest offset).
    Position(Axis),
    /// Rotation about an axis, in degrees.
    Rotation(Axis),
}

impl Channel {
    /// The BVH spelling: `Xposition`, `Zrotation`, ...
    pub fn bvh_name(self) -> String {
        match self {
            Channel::Position(a) => format!("{}position", a.letter()),
            Channel::Rotation(a) => format!("{}rotation", a.letter()),
        }
    }

    /// Parses a BVH channel name (case-insensitive).
    pub fn from_bvh_name(name: &str) -> Option<Channel> {
        let lower = name.to_ascii_lowercase();
        let axis = match lower.chars().next()? {
            'x' => Axis::X,
            'y' => Axis::Y,
            'z' => Axis::Z,
            _ => return None,
        };
        match &lower[1..] {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }
}

/// Deepest joint chain accepted: far beyond any character rig (a human has about 12 joints from
/// root to fingertip), small enough to rule out pathological files.
pub const MAX_DEPTH: usize = 256;

/// The joint hierarchy without interpretation: what a file describes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Hierarchy {
    /// Joint names, unique.
    pub names: Vec<String>,
    /// Parent index of each joint (`None` for a top joint); parents come before children.
    pub parents: Vec<Option<usize>>,
    /// Rest offset of each joint in its parent's space (rig units).
    pub offsets: Vec<DVec3>,
    /// Animated channels of each joint, in file order.
    pub channels: Vec<Vec<Channel>>,
    /// `End Site` offset below a joint, where the file has one.
    pub end_sites: Vec<Option<DVec3>>,
}

impl Hierarchy {
    /// Number of joints.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True when there are no joints.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// A short fingerprint of the joint names and parents: equal for clips of one rig.
    pub fn rig_id(&self) -> String {
        let mut hasher = blake3::Hasher::new();
        for (name, parent) in self.names.iter().zip(&self.parents) {
            hasher.update(name.as_bytes());
            hasher.update(&[0]);
            hasher.update(&parent.map_or(u64::MAX, |p| p as u64).to_le_bytes());
        }
        hasher.finalize().to_hex()[..12].to_string()
    }

    /// Checks the invariants the rest of the core relies on.
    pub fn validate(&self) -> Result<()> {
        let n = self.names.len();
        if n == 0 {
            return Err(Error::Rig("the skeleton has no joints".into()));
        }
        if [
            self.parents.len(),
            self.offsets.len(),
            self.channels.len(),
            self.end_sites.len(),
        ]
        .iter()
        .any(|&len| len != n)
        {
            return Err(Error::Rig("skeleton arrays have different lengths".into()));
        }
        for (j, parent) in self.parents.iter().enumerate() {
            if matches!(parent, Some(p) if *p >= j) {
                return Err(Error::Rig(format!(
                    "joint '{}' comes before its parent",
                    self.names[j]
                )));
            }
        }
        let mut seen = std::collections::HashSet::new();
        for name in &self.names {
            if !seen.insert(name.as_str()) {
                return Err(Error::Rig(format!("duplicate joint name '{name}'")));
            }
        }
        let mut depth = vec![0usize; n];
        for j in 0..n {
            depth[j] = self.parents[j].map_or(1, |p| depth[p] + 1);
            if depth[j] > MAX_DEPTH {
                return Err(Error::Rig(format!(
                    "the hierarchy is more than {MAX_DEPTH} joints deep at '{}'; no character rig is",
                    self.names[j]
                )));
            }
        }
        let finite = |v: &DVec3| v.is_finite();
        if !self.offsets.iter().all(finite) || !self.end_sites.iter().flatten().all(finite) {
            return Err(Error::Rig("the skeleton has a non-finite offset".into()));
        }
        let zero = |v: &DVec3| v.length_squared() == 0.0;
        if n > 1 && self.offsets[1..].iter().all(zero) && self.end_sites.iter().flatten().all(zero)
        {
            return Err(Error::Rig(
                "every bone of the skeleton has zero length".into(),
            ));
        }
        Ok(())
    }
}
