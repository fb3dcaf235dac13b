//! The learned joint limits on a character's body: every slot joint's rotation relative to its
//! parent slot kept within what the library shows.
//!
//! Body rotations are local; limits hold on canonical orientations (`O = C · M · C⁻¹ · F`, with
//! `M` the joint's rotation in the root's space, `C` the character frame, `F` the slot's rest
//! orientation). A slot's rotation relative to its parent slot is then `Q = O_p⁻¹ · O =
//! F_p⁻¹ · C · L · C⁻¹ · F` with `L` the product of the local rotations from the parent slot's
//! joint (exclusive) down to the slot's: `Q = A · L · B` with `A` and `B` fixed per slot, so it
//! reads no other joint's rotation, and most slots (well inside) are checked without a
//! trigonometric call ([`SlotLimit::surely_inside`]). A slot outside its limits is moved onto
//! them by the least swing and twist, and its joint's local rotation set to match; the joints
//! below it keep their local rotations.

use glam::DQuat;

use super::{JointLimits, SeenRanges, SlotLimit};
use crate::character::{Character, Slot, SLOTS};
use crate::skeleton::Skeleton;

/// The limits of a character's compact body.
#[derive(Clone, Debug)]
pub struct BodyLimits {
    /// Per limited slot, parents first.
    slots: Vec<LimitedSlot>,
    /// Per body joint, the indices in `slots` of the slots whose rotation reads its local
    /// rotation: its own, and those it lies between (a twist bone, a spine joint between slots).
    read_by: Vec<Vec<usize>>,
    limits: JointLimits,
}

#[derive(Clone, Debug)]
struct LimitedSlot {
    joint: usize,
    /// The body joints between the parent slot's joint (exclusive) and this one (exclusive),
    /// from the top: their local rotations come before the joint's in `L`.
    between: Vec<usize>,
    /// `Q = A · L · B`.
    a: DQuat,
    b: DQuat,
    limit: SlotLimit,
}

impl BodyLimits {
    /// The limits `seen` (widened by `margin` radians) on `character`'s body.
    pub fn new(character: &Character, seen: &SeenRanges, margin: f64) -> BodyLimits {
        let limits = JointLimits::new(&seen.with_mirror(), margin);
        let body = character.body();
        let skeleton = body.skeleton();
        let frame = character.frame();
        let slots = Slot::ALL
            .into_iter()
            .filter_map(|slot| {
                let joint = body.slot(slot)?;
                let limit = *limits.slot(slot)?;
                let (top, a) = match slot.parent() {
                    Some(p) => (
                        body.slot(p)?,
                        character.rest_orientation(p).conjugate() * frame,
                    ),
                    None => (skeleton.roles().root, frame),
                };
                Some(LimitedSlot {
                    joint,
                    between: between(skeleton, top, joint)?,
                    a,
                    b: frame.conjugate() * character.rest_orientation(slot),
                    limit,
                })
            })
            .collect::<Vec<LimitedSlot>>();
        let mut read_by = vec![Vec::new(); skeleton.len()];
        for (k, s) in slots.iter().enumerate() {
            for &j in s.between.iter().chain([&s.joint]) {
                read_by[j].push(k);
            }
        }
        BodyLimits {
            slots,
            read_by,
            limits,
        }
    }

    /// Moves every limited slot joint for which `moved` is true into its limits; true when one
    /// moved.
    pub fn project(&self, rotations: &mut [DQuat], moved: impl Fn(usize) -> bool) -> bool {
        let mut changed = false;
        for s in self.slots.iter().filter(|s| moved(s.joint)) {
            changed |= s.project(rotations);
        }
        changed
    }

    /// [`BodyLimits::project`] of the slots that read `joints` only (parents first, as given),
    /// the joints `skip` picks left as they are: what a solve that moved those joints checks.
    pub fn project_joints(
        &self,
        rotations: &mut [DQuat],
        joints: impl Iterator<Item = usize>,
        skip: impl Fn(usize) -> bool,
    ) -> bool {
        let mut changed = false;
        for j in joints {
            for &k in self.read_by.get(j).map_or(&[][..], Vec::as_slice) {
                let slot = &self.slots[k];
                if !skip(slot.joint) {
                    changed |= slot.project(rotations);
                }
            }
        }
        changed
    }

    /// How far (radians) the worst limited slot of body rotations `rotations` lies outside its
    /// limits (0 inside).
    pub fn excess(&self, rotations: &[DQuat]) -> f64 {
        self.excess_of_joints(rotations, |_| true)
    }

    /// How far (radians) the worst limited slot whose joint `of` picks lies outside its limits,
    /// given the body's local rotations (what a choice among a few placements of those joints
    /// weighs).
    pub fn excess_of_joints(&self, rotations: &[DQuat], of: impl Fn(usize) -> bool) -> f64 {
        self.slots
            .iter()
            .filter(|s| of(s.joint))
            .map(|s| {
                let q = s.relative(s.above(rotations), rotations).normalize();
                s.limit.excess(q)
            })
            .fold(0.0, f64::max)
    }

    /// How far (radians) the worst slot of a pose given by its canonical orientations lies
    /// outside its limits (0 inside): a real pose measured against the limits.
    pub fn excess_of_canonical(&self, canonical: &[DQuat; SLOTS]) -> f64 {
        self.limits.excess(canonical)
    }
}

impl LimitedSlot {
    /// Moves this slot into its limits; true when it moved.
    #[inline]
    fn project(&self, rotations: &mut [DQuat]) -> bool {
        let above = self.above(rotations);
        let q = self.relative(above, rotations);
        // The quick test needs no normalisation; the exact one does.
        if self.limit.surely_inside(q) {
            return false;
        }
        let Some(q) = self.limit.project(q.normalize()) else {
            return false;
        };
        // The joint's local rotation that gives the slot `q`: `L = above · local`.
        let local = above.conjugate() * self.a.conjugate() * q * self.b.conjugate();
        rotations[self.joint] = local.normalize();
        true
    }

    /// The product of the local rotations of the joints between the parent slot's and this
    /// one's.
    #[inline]
    fn above(&self, rotations: &[DQuat]) -> DQuat {
        self.between
            .iter()
            .fold(DQuat::IDENTITY, |q, &j| q * rotations[j])
    }

    /// The slot's relative rotation `Q = A · L · B` (`above` the product of the joints' between),
    /// not normalised.
    #[inline]
    fn relative(&self, above: DQuat, rotations: &[DQuat]) -> DQuat {
        // Most slots have no joint between: A times the identity is A, to the bit.
        let a = if self.between.is_empty() {
            self.a
        } else {
            self.a * above
        };
        a * rotations[self.joint] * self.b
    }
}

/// The joints strictly between `top` and its descendant `joint`, from the top (None when `top`
/// is not above it).
fn between(skeleton: &Skeleton, top: usize, joint: usize) -> Option<Vec<usize>> {
    let mut path = Vec::new();
    let mut j = skeleton.parent(joint)?;
    while j != top {
        path.push(j);
        j = skeleton.parent(j)?;
    }
    path.reverse();
    Some(path)
}
