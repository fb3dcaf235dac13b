//! What the map step needs to know: of the build (its effector slots, the body size every pose
//! is normalised to), and of each clip's rig (its character, which joints play the effectors and
//! the feature's slots, how its lengths scale).

use crate::character::{Character, Slot};
use crate::error::{Error, Result};
use crate::roles::LimbPart;
use crate::skeleton::Skeleton;

/// The build's own plan, resolved once from its reference rig (the library's main rig).
#[derive(Clone, Debug, PartialEq)]
pub struct BuildPlan {
    /// Effector slots; the first picks the cell.
    pub effectors: Vec<Slot>,
    /// Every stored length is normalised to this body size, cm: the reference rig's.
    pub body_size_cm: f64,
}

/// The slots whose positions make a pose's feature for k-means: the body as the evaluation
/// measures it (every slot but the toes).
pub fn feature_slots() -> impl Iterator<Item = Slot> {
    Slot::body()
}

impl BuildPlan {
    /// Resolves effector names (joint names of the reference rig, or role names such as
    /// `right_hand`) to body slots.
    pub fn new(reference: &Skeleton, effectors: &[String]) -> Result<BuildPlan> {
        let character = Character::new(reference.clone())?;
        let effectors = effectors
            .iter()
            .map(|name| character.effector_slot(name))
            .collect::<Result<Vec<_>>>()?;
        Ok(BuildPlan {
            effectors,
            body_size_cm: character.size_cm(),
        })
    }
}

/// One clip's rig, as the map step reads it.
#[derive(Clone, Debug)]
pub struct ClipRig {
    /// The clip's character.
    pub character: Character,
    /// The effectors' joints.
    pub effectors: Vec<usize>,
    /// Per feature slot, the joint whose position stands for it (its own, or the nearest slot's
    /// above it where the rig lacks it: every rig's feature has the same length).
    pub feature: Vec<usize>,
    /// Foot and toe joints, for the floor.
    pub feet: Vec<usize>,
    /// Centimetres at the build's body size per rig unit of this clip.
    pub scale: f64,
    /// The rig's group in a cell: its fingerprint ([`Skeleton::rig_id`]) as a number.
    pub group: u64,
}

impl ClipRig {
    /// The plan of a clip of `skeleton`'s rig.
    pub fn new(skeleton: &Skeleton, plan: &BuildPlan) -> Result<ClipRig> {
        let character = Character::new(skeleton.clone())?;
        let effectors = plan
            .effectors
            .iter()
            .map(|&slot| {
                character.slot(slot).ok_or_else(|| {
                    Error::Rig(format!(
                        "the rig has no {} (an effector of the build); map it with a mapping file",
                        slot.name()
                    ))
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let feature = feature_slots().map(|s| s.stand_in(skeleton)).collect();
        let feet = [LimbPart::Foot, LimbPart::Toe]
            .into_iter()
            .flat_map(|p| {
                [crate::roles::Side::Left, crate::roles::Side::Right]
                    .map(|side| Slot::Limb(p, side))
            })
            .filter_map(|s| character.slot(s))
            .collect();
        let scale = skeleton.cm_per_unit() * plan.body_size_cm / character.size_cm();
        Ok(ClipRig {
            character,
            effectors,
            feature,
            feet,
            scale,
            group: rig_group(skeleton),
        })
    }
}

/// A rig's fingerprint ([`Skeleton::rig_id`], hexadecimal) as a number: the group its clips'
/// samples fall in within a cell (every clip of one rig in one group, in every build path).
pub fn rig_group(skeleton: &Skeleton) -> u64 {
    u64::from_str_radix(&skeleton.rig_id(), 16).unwrap_or(0)
}
