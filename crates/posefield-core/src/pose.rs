//! Poses and forward kinematics.
//!
//! A [`Pose`] holds every joint's local rotation and local translation (the rest offset, or the
//! value of the joint's position channels). Forward kinematics composes them down the hierarchy:
//! `world_from_joint = world_from_parent * parent_from_joint`.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::skeleton::Skeleton;

/// A rigid transform: rotate, then translate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Unit quaternion.
    pub rotation: DQuat,
    /// Translation.
    pub translation: DVec3,
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

impl Transform {
    /// No rotation, no translation.
    pub const IDENTITY: Transform = Transform {
        rotation: DQuat::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// A transform from its parts.
    pub fn new(rotation: DQuat, translation: DVec3) -> Self {
        Transform {
            rotation,
            translation,
        }
    }

    /// `self * other`: apply `other`, then `self`.
    #[inline]
    pub fn mul(&self, other: &Transform) -> Transform {
        Transform {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }

    /// The inverse transform.
    #[inline]
    pub fn inverse(&self) -> Transform {
        let r = self.rotation.conjugate();
        Transform {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    /// Maps a point.
    #[inline]
    pub fn point(&self, p: DVec3) -> DVec3 {
        self.translation + self.rotation * p
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.rotation.is_finite() && self.translation.is_finite()
    }
}

/// Which space joint transforms are expressed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Space {
    /// The parent joint's space.
    Local,
    /// The character's space: origin at its root joint (the hips), axes the character frame's
    /// (`x` its left, `y` up, `z` forward), whatever the rig's joint axes.
    Model,
    /// The file's global space.
    World,
}

impl Space {
    /// Every space.
    pub const ALL: [Space; 3] = [Space::World, Space::Model, Space::Local];

    /// "world", "model" or "local".
    pub fn name(self) -> &'static str {
        match self {
            Space::Local => "local",
            Space::Model => "model",
            Space::World => "world",
        }
    }

    /// Parses a space's name.
    pub fn parse(text: &str) -> crate::Result<Space> {
        Space::ALL
            .into_iter()
            .find(|s| s.name() == text)
            .ok_or_else(|| {
                crate::Error::invalid(format!(
                    "space '{text}' unknown; spaces are: {}",
                    crate::error::list_choices(Space::ALL.map(Space::name))
                ))
            })
    }
}

/// Local rotations and translations of every joint of one skeleton.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Local rotation of each joint (unit quaternions).
    pub rotations: Vec<DQuat>,
    /// Local translation of each joint (rig units).
    pub translations: Vec<DVec3>,
}

impl Pose {
    /// The skeleton's rest pose: no rotation, translations at the rest offsets.
    pub fn rest(skeleton: &Skeleton) -> Pose {
        Pose {
            rotations: vec![DQuat::IDENTITY; skeleton.len()],
            translations: skeleton.offsets().to_vec(),
        }
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.rotations.len()
    }

    /// True for a pose of no joints.
    pub fn is_empty(&self) -> bool {
        self.rotations.is_empty()
    }

    /// Joint transforms in `space`.
    pub fn transforms(&self, skeleton: &Skeleton, space: Space) -> Vec<Transform> {
        let mut out = vec![Transform::IDENTITY; self.len()];
        transforms_into(
            skeleton,
            &self.rotations,
            &self.translations,
            space,
            &mut out,
        );
        out
    }

    /// Joint positions in `space`.
    pub fn positions(&self, skeleton: &Skeleton, space: Space) -> Vec<DVec3> {
        self.transforms(skeleton, space)
            .into_iter()
            .map(|t| t.translation)
            .collect()
    }

    /// True when every value is finite and every rotation is a unit quaternion.
    pub fn is_valid(&self) -> bool {
        self.rotations
            .iter()
            .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-6)
            && self.translations.iter().all(|t| t.is_finite())
    }
}

/// `world_from_joint` for every joint, from local rotations and translations.
#[inline]
pub fn world_from_joints(
    parents: &[Option<usize>],
    rotations: &[DQuat],
    translations: &[DVec3],
    out: &mut [Transform],
) {
    for j in 0..parents.len() {
        let local = Transform::new(rotations[j], translations[j]);
        out[j] = match parents[j] {
            Some(p) => out[p].mul(&local),
            None => local,
        };
    }
}

/// Most joints on the path from a root to a joint that [`transform_below`] follows.
pub const MAX_PATH: usize = 64;

/// Joint `j`'s transform when joint `root`'s is `root_transform`: the local transforms composed
/// down the path from `root` to `j` only, the same products in the same order as forward
/// kinematics of the whole skeleton (so the same bits), without the joints off the path. `None`
/// when `j` is not `root` or below it, lies more than [`MAX_PATH`] joints below it, or the
/// path holds a joint index beyond `u16::MAX`.
#[inline]
pub fn transform_below(
    parents: &[Option<usize>],
    rotations: &[DQuat],
    translations: &[DVec3],
    root: usize,
    root_transform: Transform,
    j: usize,
) -> Option<Transform> {
    // Joint indices as u16 keep the path a few cache lines (a larger skeleton takes `None`).
    let mut path = [0u16; MAX_PATH];
    let mut depth = 0;
    let mut k = j;
    while k != root {
        *path.get_mut(depth)? = u16::try_from(k).ok()?;
        depth += 1;
        k = (*parents.get(k)?)?;
    }
    let mut out = root_transform;
    for &k in path[..depth].iter().rev() {
        let k = usize::from(k);
        out = out.mul(&Transform::new(*rotations.get(k)?, *translations.get(k)?));
    }
    Some(out)
}

/// Joint transforms in `space` written to `out` (one per joint).
pub fn transforms_into(
    skeleton: &Skeleton,
    rotations: &[DQuat],
    translations: &[DVec3],
    space: Space,
    out: &mut [Transform],
) {
    match space {
        Space::Local => {
            for j in 0..skeleton.len() {
                out[j] = Transform::new(rotations[j], translations[j]);
            }
        }
        Space::World => world_from_joints(skeleton.parents(), rotations, translations, out),
        Space::Model => {
            world_from_joints(skeleton.parents(), rotations, translations, out);
            let root_from_world = out[skeleton.roles().root].inverse();
            let model_from_world =
                Transform::new(skeleton.character_frame(), DVec3::ZERO).mul(&root_from_world);
            for t in out.iter_mut() {
                *t = model_from_world.mul(t);
            }
        }
    }
}
