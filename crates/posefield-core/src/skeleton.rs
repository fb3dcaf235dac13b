//! The skeleton: a frozen joint hierarchy as flat arrays (names, parent indices, rest offsets,
//! channel layouts), parents before children, plus what the rig means: units, up axis, roles.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{list_choices, Error, Result};
use crate::math::Axis;
use crate::rig::{Units, UpAxis};
use crate::roles::Roles;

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

/// A frozen skeleton: the hierarchy plus its units, up axis and joint roles.
///
/// ```
/// # use posefield_core::{io::bvh, Role, Side};
/// # let text = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh")).unwrap();
/// let motion = bvh::parse(&text, "arm_yup_cm.bvh", &Default::default()).unwrap();
/// let skeleton = motion.skeleton();
/// let hand = skeleton.roles().get(Role::Hand(Side::Right)).unwrap();
/// assert_eq!(skeleton.name(hand), "RightHand");
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    hierarchy: Hierarchy,
    units: Units,
    up: UpAxis,
    roles: Roles,
}

impl Skeleton {
    /// A skeleton from a validated hierarchy and its interpretation.
    pub fn new(hierarchy: Hierarchy, units: Units, up: UpAxis, roles: Roles) -> Result<Self> {
        hierarchy.validate()?;
        roles.validate(hierarchy.len())?;
        Ok(Skeleton {
            hierarchy,
            units,
            up,
            roles,
        })
    }

    /// The raw hierarchy.
    pub fn hierarchy(&self) -> &Hierarchy {
        &self.hierarchy
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.hierarchy.len()
    }

    /// Never true for a constructed skeleton; here for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.hierarchy.is_empty()
    }

    /// Joint names.
    pub fn names(&self) -> &[String] {
        &self.hierarchy.names
    }

    /// Name of joint `j`.
    pub fn name(&self, j: usize) -> &str {
        &self.hierarchy.names[j]
    }

    /// Parent indices.
    pub fn parents(&self) -> &[Option<usize>] {
        &self.hierarchy.parents
    }

    /// Parent of joint `j`.
    pub fn parent(&self, j: usize) -> Option<usize> {
        self.hierarchy.parents[j]
    }

    /// Rest offsets in parent space (rig units).
    pub fn offsets(&self) -> &[DVec3] {
        &self.hierarchy.offsets
    }

    /// Channels of joint `j`.
    pub fn channels(&self, j: usize) -> &[Channel] {
        &self.hierarchy.channels[j]
    }

    /// Units of the rig.
    pub fn units(&self) -> Units {
        self.units
    }

    /// Centimetres per rig unit.
    pub fn cm_per_unit(&self) -> f64 {
        self.units.cm_per_unit()
    }

    /// The up axis of the rig.
    pub fn up(&self) -> UpAxis {
        self.up
    }

    /// Joint roles.
    pub fn roles(&self) -> &Roles {
        &self.roles
    }

    /// Index of the joint called `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.hierarchy.names.iter().position(|n| n == name)
    }

    /// Index of the joint called `name`, or an error listing the joints.
    pub fn joint(&self, name: &str) -> Result<usize> {
        self.find(name).ok_or_else(|| {
            Error::invalid(format!(
                "joint '{name}' not found; joints are: {}",
                list_choices(self.names().iter().map(String::as_str))
            ))
        })
    }

    /// True when `ancestor` is `j` or above it.
    pub fn is_ancestor(&self, ancestor: usize, mut j: usize) -> bool {
        loop {
            if j == ancestor {
                return true;
            }
            match self.parent(j) {
                Some(p) => j = p,
                None => return false,
            }
        }
    }

    /// Joints from `from` (inclusive) down to `to` (inclusive), or `None` if `from` is not an
    /// ancestor of `to`.
    pub fn chain(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        let mut path = vec![to];
        let mut j = to;
        while j != from {
            j = self.parent(j)?;
            path.push(j);
        }
        path.reverse();
        Some(path)
    }

    /// Same joint names and parents: poses of one can be used with the other.
    pub fn same_rig(&self, other: &Skeleton) -> bool {
        self.hierarchy.names == other.hierarchy.names
            && self.hierarchy.parents == other.hierarchy.parents
    }

    /// A short fingerprint of the joint names and parents, for "which rig is this" messages.
    pub fn rig_id(&self) -> String {
        self.hierarchy.rig_id()
    }

    /// The same skeleton with other rest offsets (for instance the median over a library).
    pub fn with_offsets(&self, offsets: Vec<DVec3>, end_sites: Vec<Option<DVec3>>) -> Result<Self> {
        let mut hierarchy = self.hierarchy.clone();
        hierarchy.offsets = offsets;
        hierarchy.end_sites = end_sites;
        Skeleton::new(hierarchy, self.units, self.up, self.roles.clone())
    }
}
