//! The learned joint limits on a character's body: every slot joint's rotation relative to its
//! parent slot kept within what the library shows.
//!
//! Body rotations are local; limits hold on canonical orientations (`O = C · M · C⁻¹ · F`, with
//! `M` the joint's rotation in the root's space, `C` the character frame, `F` the slot's rest
//! orientation). A slot outside its limits is moved onto them by the least swing and twist, and
//! its joint's local rotation set to match; the joints below it keep their local rotations.

use glam::DQuat;

use super::{JointLimits, SeenRanges, SlotLimit};
use crate::character::{Character, Slot, SLOTS};
use crate::skeleton::Skeleton;

/// The limits of a character's compact body.
#[derive(Clone, Debug)]
pub struct BodyLimits {
    /// Per limited slot, parents first: the slot, its body joint, its parent slot's body joint
    /// (None for the slots hanging from the root), its limit and rest orientation.
    slots: Vec<LimitedSlot>,
    frame: DQuat,
    limits: JointLimits,
}

#[derive(Clone, Debug)]
struct LimitedSlot {
    joint: usize,
    /// The parent slot's body joint and rest orientation.
    parent: Option<(usize, DQuat)>,
    limit: SlotLimit,
    rest: DQuat,
}

impl BodyLimits {
    /// The limits `seen` (widened by `margin` radians) on `character`'s body.
    pub fn new(character: &Character, seen: &SeenRanges, margin: f64) -> BodyLimits {
        let limits = JointLimits::new(&seen.with_mirror(), margin);
        let body = character.body();
        let slots = Slot::ALL
            .into_iter()
            .filter_map(|slot| {
                let joint = body.slot(slot)?;
                let limit = *limits.slot(slot)?;
                let parent = match slot.parent() {
                    Some(p) => Some((body.slot(p)?, character.rest_orientation(p))),
                    None => None,
                };
                Some(LimitedSlot {
                    joint,
                    parent,
                    limit,
                    rest: character.rest_orientation(slot),
                })
            })
            .collect();
        BodyLimits {
            slots,
            frame: character.frame(),
            limits,
        }
    }

    /// Moves every limited slot joint for which `moved` is true into its limits; true when one
    /// moved. `model` is scratch for the joints' root-space rotations.
    pub fn project(
        &self,
        skeleton: &Skeleton,
        rotations: &mut [DQuat],
        model: &mut Vec<DQuat>,
        moved: impl Fn(usize) -> bool,
    ) -> bool {
        model_rotations(skeleton, rotations, model);
        let mut changed = false;
        for s in &self.slots {
            if !moved(s.joint) {
                continue;
            }
            let own = self.canonical(model[s.joint], s.rest);
            let base = self.parent_canonical(s, model);
            let Some(q) = s.limit.project(base.conjugate() * own) else {
                continue;
            };
            // The slot's new root-space rotation, then its joint's local rotation under its
            // parent joint.
            let wanted = self.frame.conjugate() * (base * q) * s.rest.conjugate() * self.frame;
            let above = skeleton
                .parent(s.joint)
                .map_or(DQuat::IDENTITY, |p| model[p]);
            rotations[s.joint] = (above.conjugate() * wanted).normalize();
            model_rotations(skeleton, rotations, model);
            changed = true;
        }
        changed
    }

    /// How far (radians) the worst limited slot of body rotations `rotations` lies outside its
    /// limits (0 inside).
    pub fn excess(&self, skeleton: &Skeleton, rotations: &[DQuat], model: &mut Vec<DQuat>) -> f64 {
        model_rotations(skeleton, rotations, model);
        self.slots
            .iter()
            .map(|s| self.slot_excess(s, model))
            .fold(0.0, f64::max)
    }

    /// How far (radians) the worst limited slot of `joints` lies outside its limits, given every
    /// body joint's root-space rotation `model` (what a choice among a few placements of those
    /// joints weighs).
    pub fn excess_of_joints(&self, model: &[DQuat], joints: &[usize]) -> f64 {
        self.slots
            .iter()
            .filter(|s| joints.contains(&s.joint))
            .map(|s| self.slot_excess(s, model))
            .fold(0.0, f64::max)
    }

    fn slot_excess(&self, s: &LimitedSlot, model: &[DQuat]) -> f64 {
        let own = self.canonical(model[s.joint], s.rest);
        s.limit
            .excess(self.parent_canonical(s, model).conjugate() * own)
    }

    /// How far (radians) the worst slot of a pose given by its canonical orientations lies
    /// outside its limits (0 inside): a real pose measured against the limits.
    pub fn excess_of_canonical(&self, canonical: &[DQuat; SLOTS]) -> f64 {
        self.limits.excess(canonical)
    }

    fn canonical(&self, model: DQuat, rest: DQuat) -> DQuat {
        (self.frame * model * self.frame.conjugate() * rest).normalize()
    }

    /// The canonical orientation of a slot's parent slot (the character frame's, identity, for
    /// the slots hanging from the root).
    fn parent_canonical(&self, s: &LimitedSlot, model: &[DQuat]) -> DQuat {
        s.parent
            .map_or(DQuat::IDENTITY, |(p, rest)| self.canonical(model[p], rest))
    }
}

/// Every body joint's rotation in the root's space (the body's root, joint 0, at identity;
/// parents come first).
fn model_rotations(skeleton: &Skeleton, local: &[DQuat], out: &mut Vec<DQuat>) {
    out.clear();
    out.resize(skeleton.len(), DQuat::IDENTITY);
    for j in 1..skeleton.len() {
        let parent = skeleton.parent(j).map_or(DQuat::IDENTITY, |p| out[p]);
        out[j] = parent * local[j];
    }
}
