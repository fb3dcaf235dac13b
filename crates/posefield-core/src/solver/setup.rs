//! How a solver is put together from a database and its settings: which effectors, which chains
//! move them, with which joint weights.

use super::ik::chain::Chain;
use super::ik::tasks::TaskJoints;
use super::settings::RigSettings;
use crate::character::Character;
use crate::database::PoseDatabase;
use crate::error::{Error, Result};
use crate::pose::Transform;
use crate::roles::{Role, Side};
use crate::skeleton::Skeleton;

/// IK weight of the neck in the head's chain (the spine joints have 1).
const NECK_WEIGHT: f64 = 0.3;

/// One effector with the root given: the fast path's chains.
#[derive(Clone, Debug)]
pub struct SingleChain {
    /// The effector's own chain (clavicle to hand): what `dls` moves.
    pub arm: Chain,
    /// The same chain extended by the spine at a small weight: what `apf`'s IK moves.
    pub reach: Chain,
}

/// The joints the stacked apf solve moves.
#[derive(Clone, Debug, Default)]
pub struct ApfJoints {
    /// The joints and their weights.
    pub task: TaskJoints,
    /// Which of them are spine joints (slower when they only help the arms).
    pub spine: Vec<bool>,
}

/// A hand's arm, for how straight or folded it is.
#[derive(Clone, Copy, Debug)]
pub struct ArmReach {
    /// The upper arm.
    pub base: usize,
    /// Upper arm plus forearm length, rig units.
    pub reach: f64,
}

impl ArmReach {
    /// The arm of `effector` when it is a hand (or foot: its leg).
    pub fn of(skeleton: &Skeleton, effector: usize) -> Option<ArmReach> {
        let base = limb_base(skeleton, effector)?;
        let chain = skeleton.chain(base, effector)?;
        let reach = chain[1..]
            .iter()
            .map(|&j| skeleton.offsets()[j].length())
            .sum();
        Some(ArmReach { base, reach })
    }

    /// The base-to-effector distance as a fraction of the reach (root-space `frames`).
    pub fn extension(&self, frames: &[Transform], effector: usize) -> f64 {
        (frames[effector].translation - frames[self.base].translation).length() / self.reach
    }
}

/// The effectors a solver drives.
#[derive(Clone, Debug)]
pub struct Effectors {
    /// Effector joints.
    pub joints: Vec<usize>,
    /// Their indices in the database's effector list.
    pub slots: Vec<usize>,
    /// Their task weights.
    pub weights: Vec<f64>,
}

/// Resolves the settings' effectors (joint names of the character, or role names) against the
/// database's effector slots; the joints are the character body's.
pub fn effectors(
    db: &PoseDatabase,
    character: &Character,
    settings: &RigSettings,
) -> Result<Effectors> {
    let names: Vec<String> = if !settings.effectors.is_empty() {
        settings.effectors.clone()
    } else if let Some(name) = &settings.effector {
        vec![name.clone()]
    } else {
        vec![db.effectors()[0].name()]
    };
    let mut joints = Vec::new();
    let mut slots = Vec::new();
    for name in &names {
        let slot = character.effector_slot(name)?;
        let index = db.effectors().iter().position(|&e| e == slot).ok_or_else(|| {
            let known: Vec<String> = db.effectors().iter().map(|s| s.name()).collect();
            Error::invalid(format!(
                "effector '{name}' ({}) is not in this database; its effectors are: {} (build it with --effector)",
                slot.name(),
                known.join(", ")
            ))
        })?;
        let joint = character
            .body()
            .slot(slot)
            .ok_or_else(|| Error::Rig(format!("the character has no {}", slot.name())))?;
        if joints.contains(&joint) {
            return Err(Error::invalid(format!("effector '{name}' is listed twice")));
        }
        joints.push(joint);
        slots.push(index);
    }
    let weights = if settings.effector_weights.is_empty() {
        vec![1.0; joints.len()]
    } else {
        settings.effector_weights.clone()
    };
    Ok(Effectors {
        joints,
        slots,
        weights,
    })
}

/// The side whose hand (or foot) `effector` is.
fn limb_side(skeleton: &Skeleton, effector: usize, hand: bool) -> Option<Side> {
    let roles = skeleton.roles();
    [Side::Left, Side::Right].into_iter().find(|&side| {
        let role = if hand {
            Role::Hand(side)
        } else {
            Role::Foot(side)
        };
        roles.get(role) == Some(effector)
    })
}

/// The joint whose distance to the effector tells how straight the limb is (upper arm, thigh).
pub fn limb_base(skeleton: &Skeleton, effector: usize) -> Option<usize> {
    let roles = skeleton.roles();
    if let Some(side) = limb_side(skeleton, effector, true) {
        return roles.get(Role::UpperArm(side));
    }
    limb_side(skeleton, effector, false).and_then(|side| roles.get(Role::Thigh(side)))
}

/// The IK chain of an effector: clavicle to hand for a hand, thigh to foot for a foot, the spine
/// and neck for the head, else the three joints above it.
pub fn effector_chain(skeleton: &Skeleton, effector: usize, clavicle_weight: f64) -> Result<Chain> {
    let roles = skeleton.roles();
    let root = roles.root;
    let mut first = None;
    let mut weights = vec![];
    if let Some(side) = limb_side(skeleton, effector, true) {
        first = roles
            .get(Role::Shoulder(side))
            .or(roles.get(Role::UpperArm(side)));
        if roles.get(Role::Shoulder(side)).is_some() {
            weights = vec![clavicle_weight];
        }
    } else if let Some(side) = limb_side(skeleton, effector, false) {
        first = roles.get(Role::Thigh(side));
    } else if roles.head == Some(effector) {
        // The spine carries the head; the neck, a short lever, only finishes the job.
        first = roles.spine.first().copied().or(roles.neck);
        let spine = roles
            .spine
            .iter()
            .filter(|&&s| skeleton.is_ancestor(s, effector))
            .count();
        weights = vec![1.0; spine];
        weights.push(NECK_WEIGHT);
    }
    let first = first
        .filter(|&f| f != root && skeleton.is_ancestor(f, effector))
        .unwrap_or_else(|| {
            let mut j = effector;
            for _ in 0..3 {
                match skeleton.parent(j) {
                    Some(p) if p != root && skeleton.is_ancestor(root, p) => j = p,
                    _ => break,
                }
            }
            j
        });
    Chain::new(skeleton, first, effector, &weights).ok_or_else(|| {
        Error::Rig(format!(
            "effector '{}' has no joints above it to move",
            skeleton.name(effector)
        ))
    })
}

/// `chain` with the spine joints above it prepended at `weight`; the chain itself when the weight
/// is 0 or no spine lies between it and the root.
pub fn spine_extended(skeleton: &Skeleton, chain: &Chain, weight: f64) -> Chain {
    let first = chain.joints[0];
    let above: Vec<usize> = skeleton
        .roles()
        .spine
        .iter()
        .copied()
        .filter(|&s| skeleton.is_ancestor(s, first) && s != first)
        .collect();
    if weight <= 0.0 || above.is_empty() {
        return chain.clone();
    }
    let mut weights = vec![weight; above.len()];
    weights.extend_from_slice(&chain.weights);
    Chain::new(skeleton, above[0], chain.effector, &weights).unwrap_or_else(|| chain.clone())
}

/// The union of several chains' joints, parents first, each at its largest weight; spine joints
/// flagged (their travel is limited per step).
pub fn union_joints(skeleton: &Skeleton, chains: &[Chain]) -> ApfJoints {
    let mut joints: Vec<(usize, f64)> = Vec::new();
    for chain in chains {
        for (k, &j) in chain.joints.iter().enumerate() {
            match joints.iter_mut().find(|(x, _)| *x == j) {
                Some(entry) => entry.1 = entry.1.max(chain.weights[k]),
                None => joints.push((j, chain.weights[k])),
            }
        }
    }
    joints.sort_by_key(|&(j, _)| j);
    let spine = &skeleton.roles().spine;
    let is_spine = joints.iter().map(|(j, _)| spine.contains(j)).collect();
    let (joints, weights) = joints.into_iter().unzip();
    ApfJoints {
        task: TaskJoints { joints, weights },
        spine: is_spine,
    }
}

/// The leg chains (thigh to foot) of the feet that are not effectors, and their toes, for
/// planting.
pub fn free_feet(skeleton: &Skeleton, effectors: &[usize]) -> Vec<(Chain, Option<usize>)> {
    let roles = skeleton.roles();
    [Side::Left, Side::Right]
        .into_iter()
        .filter_map(|side| roles.get(Role::Foot(side)).map(|foot| (side, foot)))
        .filter(|(_, foot)| !effectors.contains(foot))
        .filter_map(|(side, foot)| {
            let toe = roles
                .get(Role::Toe(side))
                .filter(|&t| skeleton.parent(t) == Some(foot));
            effector_chain(skeleton, foot, 1.0).ok().map(|c| (c, toe))
        })
        .collect()
}
