//! The canonical body joints: what every human rig has, whatever its naming, spine length or
//! helper bones.

use crate::error::{list_choices, Error, Result};
use crate::roles::{LimbPart, Role, Side};
use crate::skeleton::Skeleton;

/// Number of slots.
pub const SLOTS: usize = 20;

/// A canonical body joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Slot {
    /// The lowest spine joint (above the root).
    Spine,
    /// The highest spine joint (below the neck): the chest. A rig of one spine joint has it
    /// play both.
    Chest,
    /// The neck.
    Neck,
    /// The head.
    Head,
    /// A limb joint, clavicle to toe.
    Limb(LimbPart, Side),
}

impl Slot {
    /// Every slot, in storage order: the spine upward, then the left limbs, then the right.
    pub const ALL: [Slot; SLOTS] = {
        let mut all = [Slot::Spine; SLOTS];
        all[1] = Slot::Chest;
        all[2] = Slot::Neck;
        all[3] = Slot::Head;
        let mut k = 0;
        while k < 8 {
            all[4 + k] = Slot::Limb(LimbPart::ALL[k], Side::Left);
            all[12 + k] = Slot::Limb(LimbPart::ALL[k], Side::Right);
            k += 1;
        }
        all
    };

    /// The body as the evaluation measures it: every slot but the toes.
    pub fn body() -> impl Iterator<Item = Slot> {
        Slot::ALL
            .into_iter()
            .filter(|s| !matches!(s, Slot::Limb(LimbPart::Toe, _)))
    }

    /// The upper body: spine and above (spine, chest, neck, head, both arms).
    pub fn upper_body() -> impl Iterator<Item = Slot> {
        Slot::ALL.into_iter().filter(|s| match s {
            Slot::Limb(part, _) => (*part as usize) <= LimbPart::Hand as usize,
            _ => true,
        })
    }

    /// The same slot on the other side (a torso slot itself).
    pub fn mirrored(self) -> Slot {
        match self {
            Slot::Limb(part, Side::Left) => Slot::Limb(part, Side::Right),
            Slot::Limb(part, Side::Right) => Slot::Limb(part, Side::Left),
            torso => torso,
        }
    }

    /// Position in [`Slot::ALL`].
    pub fn index(self) -> usize {
        match self {
            Slot::Spine => 0,
            Slot::Chest => 1,
            Slot::Neck => 2,
            Slot::Head => 3,
            Slot::Limb(part, Side::Left) => 4 + part as usize,
            Slot::Limb(part, Side::Right) => 12 + part as usize,
        }
    }

    /// `spine`, `chest`, `neck`, `head`, `left_hand`, ...: the role names, and `chest`.
    pub fn name(self) -> String {
        match self {
            Slot::Spine => "spine".into(),
            Slot::Chest => "chest".into(),
            Slot::Neck => Role::Neck.name(),
            Slot::Head => Role::Head.name(),
            Slot::Limb(part, side) => part.role(side).name(),
        }
    }

    /// The slot a role names (`spine` is the lowest spine joint; `chest` names the highest).
    pub fn of_role(role: Role) -> Option<Slot> {
        match role {
            Role::Root => None,
            Role::Spine => Some(Slot::Spine),
            Role::Neck => Some(Slot::Neck),
            Role::Head => Some(Slot::Head),
            _ => role.limb_part().map(|(part, side)| Slot::Limb(part, side)),
        }
    }

    /// Parses a slot name (role names as [`Role::parse`] reads them, and `chest`).
    pub fn parse(name: &str) -> Result<Slot> {
        let lower = name.trim().to_ascii_lowercase();
        if lower == "chest" {
            return Ok(Slot::Chest);
        }
        Role::parse(&lower).and_then(Slot::of_role).ok_or_else(|| {
            let names: Vec<String> = Slot::ALL.iter().map(|s| s.name()).collect();
            Error::invalid(format!(
                "'{name}' is not a body joint; body joints are: {}",
                list_choices(names.iter().map(String::as_str))
            ))
        })
    }

    /// The slot above this one in the body (None for those hanging from the root).
    pub fn parent(self) -> Option<Slot> {
        match self {
            Slot::Spine => None,
            Slot::Chest => Some(Slot::Spine),
            Slot::Neck => Some(Slot::Chest),
            Slot::Head => Some(Slot::Neck),
            Slot::Limb(LimbPart::Shoulder, _) => Some(Slot::Chest),
            Slot::Limb(LimbPart::Thigh, _) => None,
            Slot::Limb(part, side) => {
                let above = LimbPart::ALL[part as usize - 1];
                Some(Slot::Limb(above, side))
            }
        }
    }

    /// The next slot down the limb (clavicle to upper arm, ..., foot to toe), where there is one.
    pub fn child(self) -> Option<Slot> {
        match self {
            Slot::Limb(LimbPart::Hand | LimbPart::Toe, _) => None,
            Slot::Limb(part, side) => Some(Slot::Limb(LimbPart::ALL[part as usize + 1], side)),
            _ => None,
        }
    }

    /// True for the spine, chest, neck and head: their canonical frame is the character frame.
    pub fn is_torso(self) -> bool {
        !matches!(self, Slot::Limb(..))
    }

    /// The joint that plays this slot in `skeleton`.
    pub fn joint(self, skeleton: &Skeleton) -> Option<usize> {
        let roles = skeleton.roles();
        match self {
            Slot::Spine => roles.spine.first().copied(),
            Slot::Chest => roles.spine.last().copied(),
            Slot::Neck => roles.neck,
            Slot::Head => roles.head,
            Slot::Limb(part, side) => roles.limb(side).get(part),
        }
    }

    /// The joint standing for this slot in `skeleton`: its own, else the nearest slot's above
    /// it, else the root (so that every rig gives the same number of points).
    pub fn stand_in(self, skeleton: &Skeleton) -> usize {
        let mut slot = Some(self);
        while let Some(at) = slot {
            if let Some(j) = at.joint(skeleton) {
                return j;
            }
            slot = at.parent();
        }
        skeleton.roles().root
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_are_indexed_in_storage_order_and_named_as_roles() {
        for (i, slot) in Slot::ALL.iter().enumerate() {
            assert_eq!(slot.index(), i);
            assert_eq!(Slot::parse(&slot.name()).unwrap(), *slot);
        }
        assert_eq!(
            Slot::parse("hand_r").unwrap(),
            Slot::Limb(LimbPart::Hand, Side::Right)
        );
        assert!(Slot::parse("elbow")
            .unwrap_err()
            .to_string()
            .contains("body joints are: spine, chest"));
        assert_eq!(
            Slot::Limb(LimbPart::Forearm, Side::Left).parent(),
            Some(Slot::Limb(LimbPart::UpperArm, Side::Left))
        );
    }
}
