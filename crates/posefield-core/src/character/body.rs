//! The compact body the solver moves: the root, the slots and the joints that link them (a
//! pelvis under the hips, spine joints between the lowest and the chest, a second neck joint),
//! without what sits above the root, fingers, face or helper bones. And the way back to every
//! joint of the rig.

use glam::{DQuat, DVec3};

use super::slot::{Slot, SLOTS};
use crate::error::Result;
use crate::hierarchy::Hierarchy;
use crate::roles::{Limb, Roles};
use crate::skeleton::Skeleton;

/// The body of a character: a skeleton of its own whose joint 0 is the root, and where each of
/// its joints is in the full rig.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    skeleton: Skeleton,
    /// Body joint -> rig joint.
    full: Vec<usize>,
    /// Spine joints between the lowest and the chest, with how far up the chain each lies
    /// (0 at the lowest, 1 at the chest): their orientation is interpolated.
    spine_between: Vec<(usize, f64)>,
    /// Per slot, its body joint.
    slots: [Option<usize>; SLOTS],
    /// Helper bones that carry part of a limb's twist.
    twists: Vec<TwistHelper>,
}

impl Body {
    /// The body of `skeleton` given its slots' joints.
    pub fn new(skeleton: &Skeleton, slots: &[Option<usize>; SLOTS]) -> Result<Body> {
        let root = skeleton.roles().root;
        let mut keep = vec![false; skeleton.len()];
        keep[root] = true;
        for &j in slots.iter().flatten() {
            let mut k = j;
            while !keep[k] {
                keep[k] = true;
                match skeleton.parent(k) {
                    Some(p) => k = p,
                    None => break,
                }
            }
        }
        // The root first, then every kept joint below it in rig order (parents before children).
        let full: Vec<usize> = std::iter::once(root)
            .chain(
                (0..skeleton.len())
                    .filter(|&j| keep[j] && j != root && skeleton.is_ancestor(root, j)),
            )
            .collect();
        let of_full = |j: usize| full.iter().position(|&k| k == j);
        let hierarchy = Hierarchy {
            names: full.iter().map(|&j| skeleton.name(j).to_string()).collect(),
            parents: full
                .iter()
                .map(|&j| {
                    if j == root {
                        None
                    } else {
                        skeleton.parent(j).and_then(of_full)
                    }
                })
                .collect(),
            offsets: full
                .iter()
                .map(|&j| {
                    if j == root {
                        DVec3::ZERO
                    } else {
                        skeleton.offsets()[j]
                    }
                })
                .collect(),
            channels: full
                .iter()
                .map(|&j| skeleton.channels(j).to_vec())
                .collect(),
            end_sites: full
                .iter()
                .map(|&j| skeleton.hierarchy().end_sites[j])
                .collect(),
        };
        let roles = compact_roles(skeleton.roles(), &of_full);
        let body_slots = slots.map(|s| s.and_then(of_full));
        let spine = &roles.spine;
        let spine_between = spine
            .iter()
            .enumerate()
            .filter(|&(k, _)| k > 0 && k + 1 < spine.len())
            .map(|(k, &j)| (j, k as f64 / (spine.len() - 1) as f64))
            .collect();
        Ok(Body {
            skeleton: Skeleton::new(hierarchy, skeleton.units(), skeleton.up(), roles)?,
            twists: twist_helpers(skeleton, slots),
            full,
            spine_between,
            slots: body_slots,
        })
    }

    /// The body as a skeleton of its own (joint 0 is the root).
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The rig joint of each body joint.
    pub fn full_joints(&self) -> &[usize] {
        &self.full
    }

    /// The body joint playing `slot`.
    pub fn slot(&self, slot: Slot) -> Option<usize> {
        self.slots[slot.index()]
    }

    /// Body local rotations (joint 0, the root, at identity) that give every present slot its
    /// canonical orientation: `frame` is the character frame, `rest` the slots' rest
    /// orientations. Spine joints between the lowest and the chest turn part of the way between
    /// them; other linking joints (a pelvis, a second neck joint) keep their rest.
    pub fn from_canonical(
        &self,
        frame: DQuat,
        rest: &[DQuat; SLOTS],
        canonical: &[DQuat; SLOTS],
        out: &mut [DQuat],
    ) {
        let n = self.skeleton.len();
        let from_character = frame.conjugate();
        // Root-space rotation of each body joint, parents first.
        let mut model = vec![DQuat::IDENTITY; n];
        let mut wanted: Vec<Option<DQuat>> = vec![None; n];
        for slot in Slot::ALL {
            if let Some(j) = self.slots[slot.index()] {
                let s = slot.index();
                wanted[j] = Some(from_character * canonical[s] * rest[s].conjugate() * frame);
            }
        }
        let (low, chest) = (Slot::Spine.index(), Slot::Chest.index());
        for &(j, t) in &self.spine_between {
            let between = canonical[low].slerp(canonical[chest], t);
            wanted[j] = Some(from_character * between * frame);
        }
        out[0] = DQuat::IDENTITY;
        for j in 1..n {
            let parent = self
                .skeleton
                .parent(j)
                .map_or(DQuat::IDENTITY, |p| model[p]);
            model[j] = wanted[j].unwrap_or(parent).normalize();
            out[j] = (parent.conjugate() * model[j]).normalize();
        }
    }

    /// Every rig joint's local rotation: body joints from `body` (the root's from `root_local`),
    /// the others from `base` (the character's own pose: fingers, face), twist helpers a share of
    /// their limb's twist.
    pub fn to_full(&self, body: &[DQuat], root_local: DQuat, base: &[DQuat], out: &mut [DQuat]) {
        out.copy_from_slice(base);
        for (b, &j) in self.full.iter().enumerate().skip(1) {
            out[j] = body[b];
        }
        out[self.full[0]] = root_local;
        for t in &self.twists {
            out[t.joint] = DQuat::IDENTITY.slerp(twist_about(out[t.next], t.axis), t.share);
        }
    }
}

/// A helper bone (named for twist, hanging from a limb joint or from another such helper) that
/// takes an equal share of the twist the limb joint passes to the next one: the last of `n` such
/// bones down the limb carries `n / (n + 1)` of it, as skinning rigs spread a forearm's roll.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TwistHelper {
    /// The helper (rig joint).
    joint: usize,
    /// The next limb joint (the hand for a forearm's twist bones), whose local rotation's twist
    /// about the limb's bone is shared.
    next: usize,
    /// The limb's bone axis in the limb joint's space (the next joint's rest offset).
    axis: DVec3,
    /// This helper's share, relative to its parent.
    share: f64,
}

/// The twist helpers of the rig: helper bones named for twist under a limb slot joint that has
/// a next limb joint as a direct child.
fn twist_helpers(skeleton: &Skeleton, slots: &[Option<usize>; SLOTS]) -> Vec<TwistHelper> {
    let names_twist = |j: usize| skeleton.name(j).to_ascii_lowercase().contains("twist");
    let mut out = Vec::new();
    for slot in Slot::ALL {
        let (Some(limb), Some(next)) = (
            slots[slot.index()],
            slot.child().and_then(|c| slots[c.index()]),
        ) else {
            continue;
        };
        let axis = skeleton.offsets()[next];
        if skeleton.parent(next) != Some(limb) || axis.length() < 1e-9 {
            continue;
        }
        // Twist helpers below the limb joint, by depth (a chain Twist01 > Twist02, or siblings).
        let mut chain: Vec<(usize, usize)> = Vec::new();
        let mut frontier = vec![(limb, 0usize)];
        while let Some((j, depth)) = frontier.pop() {
            for c in (0..skeleton.len()).filter(|&c| skeleton.parent(c) == Some(j)) {
                if skeleton.roles().helpers.contains(&c) && names_twist(c) {
                    chain.push((c, depth + 1));
                    frontier.push((c, depth + 1));
                }
            }
        }
        let n = chain.iter().map(|&(_, d)| d).max().unwrap_or(0);
        out.extend(chain.into_iter().map(|(joint, _)| TwistHelper {
            joint,
            next,
            axis: axis.normalize(),
            share: 1.0 / (n as f64 + 1.0),
        }));
    }
    out.sort_by_key(|t| t.joint);
    out
}

/// The twist of `q` about the unit `axis` (swing-twist decomposition).
pub fn twist_about(q: DQuat, axis: DVec3) -> DQuat {
    let along = axis * DVec3::new(q.x, q.y, q.z).dot(axis);
    let twist = DQuat::from_xyzw(along.x, along.y, along.z, q.w);
    if twist.length() < 1e-12 {
        DQuat::IDENTITY
    } else {
        twist.normalize()
    }
}

/// The roles of the compact body, mapped from the rig's (helpers dropped: the body has none).
fn compact_roles(roles: &Roles, of_full: &impl Fn(usize) -> Option<usize>) -> Roles {
    let limb = |l: &Limb| l.renumbered(of_full);
    Roles {
        root: 0,
        spine: roles.spine.iter().filter_map(|&j| of_full(j)).collect(),
        neck: roles.neck.and_then(of_full),
        head: roles.head.and_then(of_full),
        limbs: [limb(&roles.limbs[0]), limb(&roles.limbs[1])],
        helpers: Vec::new(),
    }
}
