//! Canonical orientations: how a pose of one rig becomes a pose of another.
//!
//! A slot's canonical orientation is its joint's rotation in the character frame measured from
//! the joint's rest orientation there: `O = C · M · C⁻¹ · F`, with `M` the joint's rotation in
//! the root's space, `C` the character frame and `F` the slot's rest orientation (the character
//! frame itself for the torso; for a limb, `y` along the bone). Two rigs whose slots have the
//! same canonical orientations point every bone the same way in the character frame (`O · y` is
//! the bone's direction), whatever their rest poses and joint axes; going to a rig and back gives
//! the same rotations, to rounding.

use glam::{DQuat, DVec3};

use super::slot::{Slot, SLOTS};
use super::{canonical_from_world, Character};
use crate::error::{Error, Result};
use crate::motion::Motion;
use crate::pose::Transform;
use crate::roles::{LimbPart, Side};

impl Character {
    /// The canonical orientation of every slot of a pose given by its local rotations (rig
    /// joints). A slot the rig lacks takes its parent slot's (a rig without toes: the toes go on
    /// along the foot), or the rest (none above it).
    pub fn canonical(&self, local: &[DQuat]) -> [DQuat; SLOTS] {
        let model = self.model_rotations(local);
        let mut out = [DQuat::IDENTITY; SLOTS];
        for slot in Slot::ALL {
            let s = slot.index();
            out[s] = match self.slots[s] {
                Some(j) => {
                    (self.frame * model[j] * self.frame.conjugate() * self.rest[s]).normalize()
                }
                None => slot.parent().map_or(DQuat::IDENTITY, |p| out[p.index()]),
            };
        }
        out
    }

    /// Every rig joint's rotation in the root's space (the root's and above: identity).
    fn model_rotations(&self, local: &[DQuat]) -> Vec<DQuat> {
        let s = &self.skeleton;
        let root = s.roles().root;
        let mut model = vec![DQuat::IDENTITY; s.len()];
        for j in 0..s.len() {
            if j != root && s.is_ancestor(root, j) {
                let parent = s.parent(j).map_or(DQuat::IDENTITY, |p| model[p]);
                model[j] = parent * local[j];
            }
        }
        model
    }

    /// Body local rotations (the compact body's joints, the root at identity) that give every
    /// slot `canonical`.
    pub fn body_rotations(&self, canonical: &[DQuat; SLOTS], out: &mut [DQuat]) {
        self.body
            .from_canonical(self.frame, &self.rest, canonical, out);
    }

    /// The canonical orientations of a body pose (body local rotations, as
    /// [`Character::body_rotations`] gives them).
    pub fn canonical_of_body(&self, body: &[DQuat]) -> [DQuat; SLOTS] {
        let mut full = vec![DQuat::IDENTITY; self.skeleton.len()];
        for (b, &j) in self.body.full_joints().iter().enumerate().skip(1) {
            full[j] = body[b];
        }
        self.canonical(&full)
    }

    /// `pose`'s world transform of the root of rig `self` for a body placed at
    /// `world_from_character` in canonical world coordinates (`y` up, cm) and normalised by
    /// size: the inverse of [`Character::canonical_placement`].
    pub fn placement_from_canonical(&self, world_from_character: Transform) -> Transform {
        let world_from_canonical = canonical_from_world(self.skeleton.up()).conjugate();
        let scale = self.size_cm() / self.skeleton.cm_per_unit();
        let rotation = world_from_canonical * world_from_character.rotation * self.frame;
        Transform::new(
            rotation.normalize(),
            world_from_canonical * world_from_character.translation * scale,
        )
    }

    /// `world_from_root` as a body placement in canonical world coordinates (`y` up, the
    /// character frame's axes) with lengths divided by the body size: what moves from rig to rig.
    pub fn canonical_placement(&self, world_from_root: Transform) -> Transform {
        let canonical = canonical_from_world(self.skeleton.up());
        let per_size = self.skeleton.cm_per_unit() / self.size_cm();
        Transform::new(
            (canonical * world_from_root.rotation * self.frame.conjugate()).normalize(),
            canonical * world_from_root.translation * per_size,
        )
    }

    /// The local rotation and translation of the root joint that put it at `world_from_root`
    /// under the joints above it, at their base pose.
    pub fn root_local(&self, world_from_root: Transform) -> Transform {
        let local = self.above_root.inverse().mul(&world_from_root);
        Transform::new(local.rotation.normalize(), local.translation)
    }

    /// Every rig joint's local rotation and translation for body rotations `body` and the root
    /// at `world_from_root`: fingers and the rest from the base pose, twist helpers a share of
    /// their limb's twist.
    pub fn full_pose(
        &self,
        body: &[DQuat],
        world_from_root: Transform,
    ) -> (Vec<DQuat>, Vec<DVec3>) {
        let joints = self.skeleton.len();
        let (mut rotations, mut translations) =
            (vec![DQuat::IDENTITY; joints], vec![DVec3::ZERO; joints]);
        self.full_pose_into(body, world_from_root, &mut rotations, &mut translations);
        (rotations, translations)
    }

    /// [`Character::full_pose`] into `rotations` and `translations` (one per rig joint each).
    pub fn full_pose_into(
        &self,
        body: &[DQuat],
        world_from_root: Transform,
        rotations: &mut [DQuat],
        translations: &mut [DVec3],
    ) {
        let local = self.root_local(world_from_root);
        self.body
            .to_full(body, local.rotation, &self.base.0, rotations);
        translations.copy_from_slice(&self.base.1);
        translations[self.skeleton.roles().root] = local.translation;
    }

    /// `motion` (of rig `source`) on this character: every frame's canonical orientations and
    /// body placement (scaled by the ratio of body sizes about the clip's floor) carried over.
    pub fn retarget(&self, source: &Character, motion: &Motion) -> Result<Motion> {
        if !motion.skeleton().same_rig(source.skeleton()) {
            return Err(Error::Mismatch(
                "the motion is not of the source character's rig".into(),
            ));
        }
        let world = motion.transforms(crate::pose::Space::World);
        let joints = motion.skeleton().len();
        let root = motion.skeleton().roles().root;
        let floor = source.floor(motion, &world);
        let mut body = vec![DQuat::IDENTITY; self.body.skeleton().len()];
        let mut rotations = Vec::with_capacity(motion.num_frames() * self.skeleton.len());
        let mut translations = Vec::with_capacity(rotations.capacity());
        for f in 0..motion.num_frames() {
            let canonical = source.canonical(motion.frame_rotations(f));
            self.body_rotations(&canonical, &mut body);
            let mut placement = source.canonical_placement(world[f * joints + root]);
            placement.translation -= floor;
            let mut world_from_root = self.placement_from_canonical(placement);
            world_from_root.translation += self.floor_of(floor, source);
            let (r, t) = self.full_pose(&body, world_from_root);
            rotations.extend(r);
            translations.extend(t);
        }
        Motion::new(
            self.skeleton.clone(),
            motion.frame_time(),
            rotations,
            translations,
        )
    }

    /// The clip's floor, in canonical world coordinates divided by the body size: its feet's low
    /// point under the first frame's root.
    fn floor(&self, motion: &Motion, world: &[Transform]) -> DVec3 {
        let s = motion.skeleton();
        let joints = s.len();
        let up = s.up().vector();
        let feet: Vec<usize> = [LimbPart::Foot, LimbPart::Toe]
            .into_iter()
            .flat_map(|part| [Side::Left, Side::Right].map(|side| Slot::Limb(part, side)))
            .filter_map(|slot| self.slot(slot))
            .collect();
        let mut lows: Vec<f64> = world
            .chunks(joints)
            .filter_map(|frame| {
                feet.iter()
                    .map(|&j| frame[j].translation.dot(up))
                    .reduce(f64::min)
            })
            .collect();
        if lows.is_empty() {
            return DVec3::ZERO;
        }
        lows.sort_by(f64::total_cmp);
        let height = lows[lows.len() / 20];
        let canonical = canonical_from_world(s.up());
        canonical * (up * height) * (s.cm_per_unit() / self.size_cm())
    }

    /// Where the retargeted clip's floor goes in this rig's world: at the height the source's
    /// stood at (so a clip stands on the floor it stood on; heights above it scale with size).
    fn floor_of(&self, floor: DVec3, source: &Character) -> DVec3 {
        let world_from_canonical = canonical_from_world(self.skeleton.up()).conjugate();
        world_from_canonical * floor * (source.size_cm() / self.skeleton.cm_per_unit())
    }
}
