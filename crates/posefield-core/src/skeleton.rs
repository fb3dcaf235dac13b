//! The skeleton: a frozen [`Hierarchy`] plus what the rig means: units, up axis, roles.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{list_choices, Error, Result};
use crate::hierarchy::{Channel, Hierarchy};
use crate::rig::{Units, UpAxis};
use crate::roles::{Role, Roles};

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
#[serde(try_from = "SkeletonData", into = "SkeletonData")]
pub struct Skeleton {
    hierarchy: Hierarchy,
    units: Units,
    up: UpAxis,
    roles: Roles,
    /// `character_from_root`, derived from the rest pose (identity for a rig that is not a
    /// human body: its model space is then the root's own).
    frame: DQuat,
}

/// What a skeleton stores: the derived frame is derived again (and everything checked) when it
/// is read back.
#[derive(Clone, Serialize, Deserialize)]
struct SkeletonData {
    hierarchy: Hierarchy,
    units: Units,
    up: UpAxis,
    roles: Roles,
}

impl TryFrom<SkeletonData> for Skeleton {
    type Error = Error;
    fn try_from(d: SkeletonData) -> Result<Skeleton> {
        Skeleton::new(d.hierarchy, d.units, d.up, d.roles)
    }
}

impl From<Skeleton> for SkeletonData {
    fn from(s: Skeleton) -> SkeletonData {
        SkeletonData {
            hierarchy: s.hierarchy,
            units: s.units,
            up: s.up,
            roles: s.roles,
        }
    }
}

impl Skeleton {
    /// A skeleton from a validated hierarchy and its interpretation.
    pub fn new(hierarchy: Hierarchy, units: Units, up: UpAxis, roles: Roles) -> Result<Self> {
        hierarchy.validate()?;
        roles.validate(hierarchy.len())?;
        let frame = crate::rig::character_frame(&hierarchy, &roles).unwrap_or(DQuat::IDENTITY);
        Ok(Skeleton {
            hierarchy,
            units,
            up,
            roles,
            frame,
        })
    }

    /// `character_from_root`: the rotation taking the root joint's axes to the character
    /// frame's (`x` the character's left, `y` up, `z` forward; see
    /// [`character`](crate::character)). Model space is the character frame at the root.
    pub fn character_frame(&self) -> DQuat {
        self.frame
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

    /// A joint by name or by role, which must lie below the character root.
    pub fn effector(&self, name: &str) -> Result<usize> {
        let roles = self.roles();
        let joint = self
            .find(name)
            .or_else(|| Role::parse(name).and_then(|r| roles.get(r)));
        let Some(joint) = joint else {
            let role_names: Vec<String> = roles.assigned().iter().map(|(r, _)| r.name()).collect();
            return Err(Error::invalid(format!(
                "effector '{name}' is neither a joint nor a role of this rig; roles: {}; joints: {}",
                list_choices(role_names.iter().map(String::as_str)),
                list_choices(self.names().iter().map(String::as_str))
            )));
        };
        if joint == roles.root || !self.is_ancestor(roles.root, joint) {
            return Err(Error::invalid(format!(
                "effector '{name}' ({}) must lie below the character root '{}'",
                self.name(joint),
                self.name(roles.root)
            )));
        }
        Ok(joint)
    }
}
