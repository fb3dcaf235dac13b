//! The character: a skeleton seen as a human body, whatever its rig's conventions.
//!
//! - **The character frame** ([`Character::frame`]): axes derived from the rig's rest pose,
//!   `x` the character's left, `y` up (the rest spine line, root to neck), `z` forward (glTF's
//!   convention; right-handed, so the character's right is `-x`). Every root-space coordinate a
//!   user sees or gives is in this frame (origin at the root joint); the root joint's own axes,
//!   which differ from rig to rig (Bandai-Namco's hips have `x` up, Character Creator's `y`), stay
//!   internal.
//! - **Slots** ([`Slot`]): the body joints every human rig has, whatever sits above the hips or
//!   beside the limbs: lower spine, chest, neck, head, and per side clavicle to toe.
//! - **Canonical orientations** ([`retarget`]): each slot's orientation in the character frame,
//!   aligned through the rest pose so that two rigs with the same canonical orientations point
//!   every bone the same way. This is how the pose database stores poses of any rig, and how a
//!   pose moves from one rig to another.
//! - **The body** ([`body`]): the compact skeleton the solver works on (the root, the slots and the
//!   joints that link them), and the way back to every joint of the rig (helper bones take a share
//!   of their limb's twist, fingers keep the character's own pose).
//!
//! ARCHITECTURE.md ("Any character") tells why.

pub mod body;
mod frame;
pub mod heading;
pub mod retarget;
mod slot;

use glam::{DQuat, DVec3};

pub use body::Body;
pub use slot::{Slot, SLOTS};

use crate::error::{list_choices, Error, Result};
use crate::pose::{Pose, Transform};
use crate::rig::UpAxis;
use crate::skeleton::Skeleton;

/// A skeleton as a human body: its frame, its slots, how its joints align with the canonical
/// ones, its size and its compact body.
///
/// ```
/// # use posefield_core::{io::bvh, character::{Character, Slot}, Side, roles::LimbPart};
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh");
/// let motion = bvh::read(path, &Default::default()).unwrap();
/// let character = Character::new(motion.skeleton().clone()).unwrap();
/// let hand = character.slot(Slot::Limb(LimbPart::Hand, Side::Right)).unwrap();
/// assert_eq!(character.skeleton().name(hand), "RightHand");
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Character {
    skeleton: Skeleton,
    /// `character_from_root`: the root joint's axes into the character frame's.
    frame: DQuat,
    /// The joint of each slot (full skeleton indices).
    slots: [Option<usize>; SLOTS],
    /// Per slot, the joint's rest orientation in the character frame (`F`): canonical
    /// orientations are measured from it.
    rest: [DQuat; SLOTS],
    /// Body size, rig units: spine, arm and leg lengths summed (what reach positions are
    /// normalised by).
    size: f64,
    body: Body,
    /// The character's own pose, for the joints no pose database moves (fingers, face, what sits
    /// above the root): local rotations and translations.
    base: (Vec<DQuat>, Vec<DVec3>),
    /// The world transform of the root's parent at the base pose (identity when the root is the
    /// top joint): what the root's local transform is taken under.
    above_root: Transform,
}

impl Character {
    /// The character of `skeleton`, whose roles must make a human body (a root, a spine or neck
    /// above it, and thighs or clavicles beside it).
    pub fn new(skeleton: Skeleton) -> Result<Character> {
        let frame = crate::rig::character_frame(skeleton.hierarchy(), skeleton.roles())?;
        let slots = Slot::ALL.map(|s| s.joint(&skeleton));
        let rest = frame::rest_orientations(&skeleton, frame, &slots);
        let size = frame::body_size(&skeleton);
        if !(size.is_finite() && size > 0.0) {
            return Err(Error::Rig(
                "the body has no length: its spine, arms and legs are all zero-length".into(),
            ));
        }
        let body = Body::new(&skeleton, &slots)?;
        let base = (
            vec![DQuat::IDENTITY; skeleton.len()],
            skeleton.offsets().to_vec(),
        );
        let above_root = above_root(&skeleton, &base);
        Ok(Character {
            base,
            above_root,
            skeleton,
            frame,
            slots,
            rest,
            size,
            body,
        })
    }

    /// The fingerprint of the character's canonical conventions: its slots' rest orientations in
    /// the character frame (rounded), which are all that decides how a pose of this rig reads as
    /// canonical orientations. Two rigs sharing it read the same pose the same way (the two
    /// exports of one character, one with a static joint above the hips; characters of one
    /// creator tool with other proportions), so what a library shows of one (its joint limits)
    /// holds for the other; rigs whose rest poses differ do not share it.
    pub fn conventions(&self) -> String {
        let mut hasher = blake3::Hasher::new();
        for (slot, rest) in self.slots.iter().zip(&self.rest) {
            let q = if rest.w < 0.0 { -*rest } else { *rest };
            let rounded = q.to_array().map(|v| (v * 1000.0).round() as i32);
            let known = i32::from(slot.is_some());
            for v in std::iter::once(known).chain(rounded) {
                hasher.update(&v.to_le_bytes());
            }
        }
        hasher.finalize().to_hex()[..12].to_string()
    }

    /// The same character with `pose` as its own pose (what fingers, face and the joints above
    /// the root keep): for instance the first frame of the character's own clip.
    pub fn with_base_pose(mut self, pose: &Pose) -> Result<Character> {
        if pose.len() != self.skeleton.len() || !pose.is_valid() {
            return Err(Error::invalid(format!(
                "the character's pose must have {} joints of unit rotations and finite values",
                self.skeleton.len()
            )));
        }
        self.base = (pose.rotations.clone(), pose.translations.clone());
        self.above_root = above_root(&self.skeleton, &self.base);
        Ok(self)
    }

    /// The character's own pose (local rotations, translations).
    pub fn base_pose(&self) -> (&[DQuat], &[DVec3]) {
        (&self.base.0, &self.base.1)
    }

    /// The rig.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// `character_from_root`: the rotation taking the root joint's axes to the character frame.
    pub fn frame(&self) -> DQuat {
        self.frame
    }

    /// `slot`'s rest orientation in the character frame (the frame its canonical orientation
    /// is measured from: the character frame itself for the torso, `y` along the bone for a
    /// limb).
    pub fn rest_orientation(&self, slot: Slot) -> DQuat {
        self.rest[slot.index()]
    }

    /// The joint playing `slot`, if the rig has one.
    pub fn slot(&self, slot: Slot) -> Option<usize> {
        self.slots[slot.index()]
    }

    /// Body size in rig units (spine, one arm and one leg, summed).
    pub fn size(&self) -> f64 {
        self.size
    }

    /// Body size in centimetres.
    pub fn size_cm(&self) -> f64 {
        self.size * self.skeleton.cm_per_unit()
    }

    /// The compact body the solver moves.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// `world_from_character` from `world_from_root`.
    pub fn world_from_character(&self, world_from_root: Transform) -> Transform {
        Transform::new(
            (world_from_root.rotation * self.frame.conjugate()).normalize(),
            world_from_root.translation,
        )
    }

    /// `world_from_root` from `world_from_character`.
    pub fn world_from_root(&self, world_from_character: Transform) -> Transform {
        Transform::new(
            (world_from_character.rotation * self.frame).normalize(),
            world_from_character.translation,
        )
    }

    /// The heading of a root placed at `world_from_root`: the rotation about the up axis that
    /// turns the rig's reference forward into the way the body faces, the horizontal line
    /// square to the body's left axis (its thigh line); the body's forward axis where the left
    /// one stands upright (lying on a side).
    pub fn heading(&self, world_from_root: DQuat) -> DQuat {
        let up = self.skeleton.up().vector();
        let world_from_character = world_from_root * self.frame.conjugate();
        let left = world_from_character * DVec3::X;
        let flat = |v: DVec3| v - up * v.dot(up);
        let forward = if flat(left).length() > 1e-6 {
            left.cross(up)
        } else {
            world_from_character * DVec3::Z
        };
        heading::yaw_between(heading::reference_forward(up), forward, up)
    }

    /// The slot an effector name means: a role name, or a joint of the rig that plays a slot.
    pub fn effector_slot(&self, name: &str) -> Result<Slot> {
        let character = self;
        let skeleton = character.skeleton();
        if let Some(j) = skeleton.find(name) {
            return Slot::ALL
                .into_iter()
                .find(|&s| character.slot(s) == Some(j))
                .ok_or_else(|| {
                    let names: Vec<String> = Slot::ALL.iter().map(|s| s.name()).collect();
                    Error::invalid(format!(
                        "effector '{name}' is a joint but not a body joint of the rig; effectors are \
                         body joints: {}",
                        list_choices(names.iter().map(String::as_str))
                    ))
                });
        }
        let slot = Slot::parse(name).map_err(|_| {
            // The message of a mistyped effector: the rig's joints too, for a rig with odd names.
            let joint = skeleton.effector(name).err();
            joint.unwrap_or_else(|| Error::invalid(format!("effector '{name}' unknown")))
        })?;
        if character.slot(slot).is_none() {
            return Err(Error::Rig(format!(
                "effector '{name}': the rig has no {} (map it with a mapping file)",
                slot.name()
            )));
        }
        Ok(slot)
    }
}

/// The rotation taking a rig's world axes to the canonical world's (`y` up, `z` the reference
/// forward): the identity for Y-up rigs, `(x, y, z) -> (x, z, -y)` for Z-up ones.
pub fn canonical_from_world(up: UpAxis) -> DQuat {
    match up {
        UpAxis::Y => DQuat::IDENTITY,
        UpAxis::Z => DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
    }
}

/// The world transform of `skeleton`'s root's parent at the pose `base` (identity when the root
/// is the top joint).
fn above_root(skeleton: &Skeleton, base: &(Vec<DQuat>, Vec<DVec3>)) -> Transform {
    let Some(parent) = skeleton.parent(skeleton.roles().root) else {
        return Transform::IDENTITY;
    };
    let mut above = vec![Transform::IDENTITY; skeleton.len()];
    crate::pose::world_from_joints(skeleton.parents(), &base.0, &base.1, &mut above);
    above[parent]
}
