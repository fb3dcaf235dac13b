//! Joint roles (hips, spine, hands, ...) found by name across common rig conventions, and the
//! structure around them: the character root is the joint joining legs and spine, the spine chain
//! is everything between it and the neck.
//!
//! Names are split into lower-case tokens (camelCase, `_`, `.`, `:`, spaces), side tokens (`l`,
//! `left`, `r`, `right`) and filler (`mixamorig`, `cc`, `base`, `bip`, digits) are removed, and the
//! rest is matched as one word: `mixamorig:RightForeArm`, `LowerArm_R`, `lowerarm_r` and
//! `CC_Base_R_Forearm` all become a right `forearm`. Helper bones (twist, share, roll, end, ...)
//! are recognised and kept out of the roles.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{list_choices, Error, Result};
use crate::hierarchy::Hierarchy;

/// Left or right.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
pub enum Side {
    /// The character's left.
    Left,
    /// The character's right.
    Right,
}

impl Side {
    /// "left" or "right".
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// What a joint is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
pub enum Role {
    /// The character root: the hips.
    Root,
    /// The spine chain between hips and neck (as a role it names the whole chain).
    Spine,
    /// The neck.
    Neck,
    /// The head.
    Head,
    /// The clavicle.
    Shoulder(Side),
    /// The upper arm.
    UpperArm(Side),
    /// The forearm.
    Forearm(Side),
    /// The hand (wrist).
    Hand(Side),
    /// The thigh.
    Thigh(Side),
    /// The shin.
    Shin(Side),
    /// The foot (ankle).
    Foot(Side),
    /// The toe.
    Toe(Side),
}

/// A part of a limb, shoulder to toe: with a [`Side`], the role of one joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LimbPart {
    /// The clavicle.
    Shoulder,
    /// The upper arm.
    UpperArm,
    /// The forearm.
    Forearm,
    /// The hand (wrist).
    Hand,
    /// The thigh.
    Thigh,
    /// The shin.
    Shin,
    /// The foot (ankle).
    Foot,
    /// The toe.
    Toe,
}

impl LimbPart {
    /// Every part, shoulder to toe.
    pub const ALL: [LimbPart; 8] = [
        LimbPart::Shoulder,
        LimbPart::UpperArm,
        LimbPart::Forearm,
        LimbPart::Hand,
        LimbPart::Thigh,
        LimbPart::Shin,
        LimbPart::Foot,
        LimbPart::Toe,
    ];

    /// `shoulder`, `upper_arm`, ...
    pub fn name(self) -> &'static str {
        match self {
            LimbPart::Shoulder => "shoulder",
            LimbPart::UpperArm => "upper_arm",
            LimbPart::Forearm => "forearm",
            LimbPart::Hand => "hand",
            LimbPart::Thigh => "thigh",
            LimbPart::Shin => "shin",
            LimbPart::Foot => "foot",
            LimbPart::Toe => "toe",
        }
    }

    /// The role of this part on `side`.
    pub fn role(self, side: Side) -> Role {
        match self {
            LimbPart::Shoulder => Role::Shoulder(side),
            LimbPart::UpperArm => Role::UpperArm(side),
            LimbPart::Forearm => Role::Forearm(side),
            LimbPart::Hand => Role::Hand(side),
            LimbPart::Thigh => Role::Thigh(side),
            LimbPart::Shin => Role::Shin(side),
            LimbPart::Foot => Role::Foot(side),
            LimbPart::Toe => Role::Toe(side),
        }
    }
}

/// The joints of one side's limbs, by part (`None` where the rig has no such joint); stored (and
/// serialised) as the eight parts in order, shoulder to toe.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Limb([Option<usize>; 8]);

impl Limb {
    /// The joint of `part`.
    pub fn get(&self, part: LimbPart) -> Option<usize> {
        self.0[part as usize]
    }

    fn set(&mut self, part: LimbPart, joint: Option<usize>) {
        self.0[part as usize] = joint;
    }

    /// The same limb with every joint renumbered by `to` (`None` where it gives none).
    pub fn renumbered(&self, to: impl Fn(usize) -> Option<usize>) -> Limb {
        Limb(self.0.map(|j| j.and_then(&to)))
    }
}

impl Role {
    /// All roles, in a stable order.
    pub fn all() -> Vec<Role> {
        let mut roles = vec![Role::Root, Role::Spine, Role::Neck, Role::Head];
        for side in [Side::Left, Side::Right] {
            roles.extend(LimbPart::ALL.map(|part| part.role(side)));
        }
        roles
    }

    /// The limb part and side, for limb roles.
    pub fn limb_part(self) -> Option<(LimbPart, Side)> {
        match self {
            Role::Shoulder(s) => Some((LimbPart::Shoulder, s)),
            Role::UpperArm(s) => Some((LimbPart::UpperArm, s)),
            Role::Forearm(s) => Some((LimbPart::Forearm, s)),
            Role::Hand(s) => Some((LimbPart::Hand, s)),
            Role::Thigh(s) => Some((LimbPart::Thigh, s)),
            Role::Shin(s) => Some((LimbPart::Shin, s)),
            Role::Foot(s) => Some((LimbPart::Foot, s)),
            Role::Toe(s) => Some((LimbPart::Toe, s)),
            _ => None,
        }
    }

    /// The canonical name: `root`, `spine`, `neck`, `head`, `right_hand`, `left_upper_arm`, ...
    pub fn name(self) -> String {
        match self {
            Role::Root => "root".into(),
            Role::Spine => "spine".into(),
            Role::Neck => "neck".into(),
            Role::Head => "head".into(),
            _ => {
                let (part, side) = self.limb_part().unwrap_or((LimbPart::Shoulder, Side::Left));
                format!("{}_{}", side.name(), part.name())
            }
        }
    }

    /// Parses a canonical role name (also `hips` for the root and `hand_r` / `r_hand` forms).
    pub fn parse(name: &str) -> Option<Role> {
        let lower = name.trim().to_ascii_lowercase().replace(['-', ' '], "_");
        if lower == "hips" || lower == "pelvis" {
            return Some(Role::Root);
        }
        Role::all().into_iter().find(|r| {
            let canonical = r.name();
            canonical == lower
                || r.limb_part().is_some_and(|(part, side)| {
                    let s = &side.name()[..1];
                    let p = part.name();
                    lower == format!("{p}_{s}") || lower == format!("{s}_{p}")
                })
        })
    }

    /// "role 'x' unknown; roles are: ..." for messages.
    pub fn unknown(name: &str) -> Error {
        let names: Vec<String> = Role::all().iter().map(|r| r.name()).collect();
        Error::invalid(format!(
            "role '{name}' unknown; roles are: {}",
            list_choices(names.iter().map(String::as_str))
        ))
    }
}

/// The joints playing each role. Missing roles are `None` (an upper-body rig has no legs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Roles {
    /// The character root (hips).
    pub root: usize,
    /// Spine joints from the hips (exclusive) up to the neck (exclusive).
    pub spine: Vec<usize>,
    /// The neck.
    pub neck: Option<usize>,
    /// The head.
    pub head: Option<usize>,
    /// Per side (left, right): shoulder, upper arm, forearm, hand, thigh, shin, foot, toe.
    pub limbs: [Limb; 2],
    /// Helper bones recognised by name (twist, share, roll, end bones): never given a role.
    pub helpers: Vec<usize>,
}

impl Roles {
    /// The limbs of `side`.
    pub fn limb(&self, side: Side) -> &Limb {
        &self.limbs[side.index()]
    }

    /// The joint playing `role` (the first spine joint for [`Role::Spine`]).
    pub fn get(&self, role: Role) -> Option<usize> {
        match role {
            Role::Root => Some(self.root),
            Role::Spine => self.spine.first().copied(),
            Role::Neck => self.neck,
            Role::Head => self.head,
            _ => {
                let (part, side) = role.limb_part()?;
                self.limb(side).get(part)
            }
        }
    }

    fn set(&mut self, role: Role, joint: Option<usize>) {
        match role {
            Role::Root => self.root = joint.unwrap_or(self.root),
            Role::Spine => self.spine = joint.into_iter().collect(),
            Role::Neck => self.neck = joint,
            Role::Head => self.head = joint,
            _ => {
                if let Some((part, side)) = role.limb_part() {
                    self.limbs[side.index()].set(part, joint);
                }
            }
        }
    }

    /// Every (role, joint) that is assigned, spine joints included.
    pub fn assigned(&self) -> Vec<(Role, usize)> {
        let mut out = vec![(Role::Root, self.root)];
        out.extend(self.spine.iter().map(|&j| (Role::Spine, j)));
        for role in Role::all().into_iter().skip(2) {
            if let Some(j) = self.get(role) {
                out.push((role, j));
            }
        }
        out
    }

    /// The 22 body joints the learned trackers' papers measure (SMPL's: AGRoL's
    /// `utils/metrics.py` indexes them), each with whether it is of the upper body: the root, the
    /// spine chain's lowest, middle and highest joints (fewer on a shorter spine), the neck, the
    /// head, and per side the clavicle, upper arm, forearm and hand (upper), thigh, shin, foot and
    /// toe (lower). A rig without a role has fewer.
    pub fn tracked_body(&self) -> Vec<(usize, bool)> {
        let spine = match self.spine.as_slice() {
            [] => vec![],
            s => vec![s[0], s[s.len() / 2], s[s.len() - 1]],
        };
        let mut out = vec![(self.root, false)];
        let mut add = |j: Option<usize>, upper: bool| {
            if let Some(j) = j.filter(|j| !out.iter().any(|(k, _)| k == j)) {
                out.push((j, upper));
            }
        };
        spine.into_iter().for_each(|j| add(Some(j), true));
        add(self.neck, true);
        add(self.head, true);
        for side in [Side::Left, Side::Right] {
            for part in LimbPart::ALL {
                let upper = part < LimbPart::Thigh;
                add(self.limb(side).get(part), upper);
            }
        }
        out
    }

    /// The joints the evaluation protocol calls the body: every role but the toes.
    pub fn body_joints(&self) -> Vec<usize> {
        let mut joints: Vec<usize> = self
            .assigned()
            .into_iter()
            .filter(|(r, _)| !matches!(r, Role::Toe(_)))
            .map(|(_, j)| j)
            .collect();
        joints.sort_unstable();
        joints.dedup();
        joints
    }

    /// The upper body: spine and above (spine, neck, head, both arms).
    pub fn upper_body_joints(&self) -> Vec<usize> {
        let mut joints: Vec<usize> = self
            .assigned()
            .into_iter()
            .filter(|(r, _)| {
                matches!(
                    r,
                    Role::Spine
                        | Role::Neck
                        | Role::Head
                        | Role::Shoulder(_)
                        | Role::UpperArm(_)
                        | Role::Forearm(_)
                        | Role::Hand(_)
                )
            })
            .map(|(_, j)| j)
            .collect();
        joints.sort_unstable();
        joints.dedup();
        joints
    }

    /// The role of joint `j`, if any.
    pub fn role_of(&self, j: usize) -> Option<Role> {
        self.assigned()
            .into_iter()
            .find(|&(_, k)| k == j)
            .map(|(r, _)| r)
    }

    pub(crate) fn validate(&self, joints: usize) -> Result<()> {
        let ok = |j: &usize| *j < joints;
        let all = self.assigned();
        if !all.iter().all(|(_, j)| ok(j)) || !self.helpers.iter().all(ok) {
            return Err(Error::Rig(
                "a role names a joint outside the skeleton".into(),
            ));
        }
        Ok(())
    }
}

/// Finds roles in a hierarchy by name, then applies `overrides` (role name to joint name; an
/// empty joint name removes the role).
pub fn detect(hierarchy: &Hierarchy, overrides: &BTreeMap<String, String>) -> Result<Roles> {
    let names = &hierarchy.names;
    let parsed: Vec<Parsed> = names.iter().map(|n| parse_name(n)).collect();
    let helpers: Vec<usize> = (0..names.len()).filter(|&j| parsed[j].helper).collect();
    let mut roles = Roles {
        helpers,
        ..Roles::default()
    };
    assign_limbs(&parsed, &mut roles);
    roles.head = best(&parsed, Kind::Head, None, false);
    roles.neck =
        best(&parsed, Kind::Neck, None, false).or_else(|| best(&parsed, Kind::Neck, None, true));
    let named_hips = best(&parsed, Kind::Hips, None, false);
    apply_overrides(hierarchy, overrides, &mut roles, false)?;
    roles.root = find_root(hierarchy, &roles, named_hips);
    roles.spine = spine_chain(hierarchy, &roles);
    apply_overrides(hierarchy, overrides, &mut roles, true)?;
    let assigned: Vec<usize> = roles.assigned().into_iter().map(|(_, j)| j).collect();
    roles.helpers.retain(|h| !assigned.contains(h));
    Ok(roles)
}

fn apply_overrides(
    hierarchy: &Hierarchy,
    overrides: &BTreeMap<String, String>,
    roles: &mut Roles,
    structural: bool,
) -> Result<()> {
    for (role_name, joint_name) in overrides {
        let role = Role::parse(role_name).ok_or_else(|| Role::unknown(role_name))?;
        if matches!(role, Role::Root | Role::Spine) != structural {
            continue;
        }
        if role == Role::Spine {
            roles.spine = joint_name
                .split(',')
                .map(|n| find_joint(hierarchy, n.trim()))
                .collect::<Result<_>>()?;
            continue;
        }
        let joint = if joint_name.is_empty() {
            None
        } else {
            Some(find_joint(hierarchy, joint_name)?)
        };
        roles.set(role, joint);
    }
    Ok(())
}

fn find_joint(hierarchy: &Hierarchy, name: &str) -> Result<usize> {
    hierarchy
        .names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| {
            Error::Rig(format!(
                "role mapping names joint '{name}', which is not in the skeleton; joints are: {}",
                list_choices(hierarchy.names.iter().map(String::as_str))
            ))
        })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Hips,
    Neck,
    Head,
    Limb(LimbPart),
}

#[derive(Clone, Debug)]
struct Parsed {
    kind: Option<(Kind, u8)>,
    side: Option<Side>,
    helper: bool,
}

/// Words that mean a joint is a helper bone, never a body joint.
const HELPER_WORDS: &[&str] = &[
    "twist",
    "share",
    "sharebone",
    "roll",
    "end",
    "nub",
    "site",
    "top",
    "ik",
    "pole",
    "target",
    "helper",
    "corrective",
    "jiggle",
    "dummy",
    "ctrl",
    "aux",
    "adjust",
    "bend",
    "ribs",
    "breast",
    "null",
    "socket",
    "attach",
    "weapon",
    "prop",
    "holster",
    "mch",
    "fk",
];

/// Filler that says nothing about the role.
const FILLER_WORDS: &[&str] = &[
    "mixamorig",
    "cc",
    "base",
    "bip",
    "def",
    "org",
    "jnt",
    "jt",
    "bone",
    "b",
    "joint",
    "bn",
    "sk",
    "skel",
    "j",
];

/// Compact names and the role they mean, with a score (higher wins when several joints match).
const PATTERNS: &[(&str, Kind, u8)] = &[
    ("hips", Kind::Hips, 3),
    ("pelvis", Kind::Hips, 2),
    ("hip", Kind::Hips, 1),
    ("neck", Kind::Neck, 2),
    ("head", Kind::Head, 2),
    ("shoulder", Kind::Limb(LimbPart::Shoulder), 2),
    ("clavicle", Kind::Limb(LimbPart::Shoulder), 3),
    ("collar", Kind::Limb(LimbPart::Shoulder), 3),
    ("collarbone", Kind::Limb(LimbPart::Shoulder), 3),
    ("clav", Kind::Limb(LimbPart::Shoulder), 3),
    ("upperarm", Kind::Limb(LimbPart::UpperArm), 3),
    ("uparm", Kind::Limb(LimbPart::UpperArm), 3),
    ("humerus", Kind::Limb(LimbPart::UpperArm), 3),
    ("arm", Kind::Limb(LimbPart::UpperArm), 2),
    ("forearm", Kind::Limb(LimbPart::Forearm), 3),
    ("lowerarm", Kind::Limb(LimbPart::Forearm), 3),
    ("lowarm", Kind::Limb(LimbPart::Forearm), 3),
    ("radius", Kind::Limb(LimbPart::Forearm), 2),
    ("elbow", Kind::Limb(LimbPart::Forearm), 1),
    ("hand", Kind::Limb(LimbPart::Hand), 3),
    ("wrist", Kind::Limb(LimbPart::Hand), 2),
    ("thigh", Kind::Limb(LimbPart::Thigh), 3),
    ("upleg", Kind::Limb(LimbPart::Thigh), 3),
    ("upperleg", Kind::Limb(LimbPart::Thigh), 3),
    ("femur", Kind::Limb(LimbPart::Thigh), 3),
    ("hip", Kind::Limb(LimbPart::Thigh), 1),
    ("shin", Kind::Limb(LimbPart::Shin), 3),
    ("calf", Kind::Limb(LimbPart::Shin), 3),
    ("lowerleg", Kind::Limb(LimbPart::Shin), 3),
    ("lowleg", Kind::Limb(LimbPart::Shin), 3),
    ("tibia", Kind::Limb(LimbPart::Shin), 3),
    ("shank", Kind::Limb(LimbPart::Shin), 3),
    ("leg", Kind::Limb(LimbPart::Shin), 2),
    ("knee", Kind::Limb(LimbPart::Shin), 1),
    ("foot", Kind::Limb(LimbPart::Foot), 3),
    ("ankle", Kind::Limb(LimbPart::Foot), 2),
    ("toe", Kind::Limb(LimbPart::Toe), 3),
    ("toes", Kind::Limb(LimbPart::Toe), 3),
    ("toebase", Kind::Limb(LimbPart::Toe), 3),
    ("ball", Kind::Limb(LimbPart::Toe), 2),
];

fn lookup(compact: &str, sided: bool) -> Option<(Kind, u8)> {
    PATTERNS
        .iter()
        .find(|(word, kind, _)| *word == compact && matches!(kind, Kind::Limb(_)) == sided)
        .map(|&(_, kind, score)| (kind, score))
}

/// Splits `RightForeArm_01`, `mixamorig:LeftUpLeg`, `CC_Base_R_Upperarm` into lower-case words.
fn tokens(name: &str) -> Vec<String> {
    let name = name.rsplit([':', '|']).next().unwrap_or(name);
    let chars: Vec<char> = name.chars().collect();
    let mut words = Vec::new();
    let mut word = String::new();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphanumeric() {
            if !word.is_empty() {
                words.push(std::mem::take(&mut word));
            }
            continue;
        }
        let prev = i.checked_sub(1).map(|p| chars[p]);
        let next = chars.get(i + 1).copied();
        let boundary = match prev {
            Some(p) if p.is_alphanumeric() => {
                (c.is_uppercase() && p.is_lowercase())
                    || (c.is_uppercase()
                        && p.is_uppercase()
                        && next.is_some_and(|n| n.is_lowercase()))
                    || (c.is_ascii_digit() != p.is_ascii_digit())
            }
            _ => false,
        };
        if boundary && !word.is_empty() {
            words.push(std::mem::take(&mut word));
        }
        word.extend(c.to_lowercase());
    }
    if !word.is_empty() {
        words.push(word);
    }
    words
}

fn parse_name(name: &str) -> Parsed {
    let words = tokens(name);
    let helper = words.iter().any(|w| HELPER_WORDS.contains(&w.as_str()))
        || words
            .iter()
            .any(|w| w.ends_with("twist") || w.ends_with("sharebone"));
    let mut side = None;
    let mut rest = Vec::new();
    for w in &words {
        match w.as_str() {
            "l" | "left" => side = Some(Side::Left),
            "r" | "right" => side = Some(Side::Right),
            w if w.chars().all(|c| c.is_ascii_digit()) => {}
            w if FILLER_WORDS.contains(&w) || HELPER_WORDS.contains(&w) => {}
            w => rest.push(w.strip_suffix("twist").unwrap_or(w).to_string()),
        }
    }
    let compact: String = rest.concat();
    let mut kind = match side {
        Some(_) => lookup(&compact, true),
        None => lookup(&compact, false),
    };
    // `lhumerus`, `RHand`-as-one-word: a side letter glued to a known limb word.
    if kind.is_none() && side.is_none() && compact.len() > 3 {
        // At a character boundary: a name may start with any letter, `é` included.
        let (first, tail) = compact.split_at_checked(1).unwrap_or(("", &compact));
        let glued = match first {
            "l" => Some(Side::Left),
            "r" => Some(Side::Right),
            _ => None,
        };
        if let (Some(s), Some(k)) = (glued, lookup(tail, true)) {
            side = Some(s);
            kind = Some(k);
        }
    }
    Parsed { kind, side, helper }
}

/// The best-scoring joint of `kind` (first in hierarchy order on ties).
fn best(parsed: &[Parsed], kind: Kind, side: Option<Side>, helpers: bool) -> Option<usize> {
    let mut found: Option<(usize, u8)> = None;
    for (j, p) in parsed.iter().enumerate() {
        if p.helper != helpers || p.side != side {
            continue;
        }
        if let Some((k, score)) = p.kind {
            if k == kind && found.is_none_or(|(_, s)| score > s) {
                found = Some((j, score));
            }
        }
    }
    found.map(|(j, _)| j)
}

fn assign_limbs(parsed: &[Parsed], roles: &mut Roles) {
    for side in [Side::Left, Side::Right] {
        for part in LimbPart::ALL {
            roles.limbs[side.index()].set(part, best(parsed, Kind::Limb(part), Some(side), false));
        }
    }
}

fn ancestors(hierarchy: &Hierarchy, mut j: usize) -> Vec<usize> {
    let mut out = vec![j];
    while let Some(p) = hierarchy.parents[j] {
        out.push(p);
        j = p;
    }
    out
}

fn common_ancestor(hierarchy: &Hierarchy, joints: &[usize]) -> Option<usize> {
    let (first, rest) = joints.split_first()?;
    let mut common = ancestors(hierarchy, *first);
    for &j in rest {
        let up = ancestors(hierarchy, j);
        common.retain(|a| up.contains(a));
    }
    common.first().copied()
}

/// The joint that joins legs and upper body; a static joint above the hips is never the root.
fn find_root(hierarchy: &Hierarchy, roles: &Roles, named_hips: Option<usize>) -> usize {
    let [left, right] = roles.limbs;
    let upper = roles
        .neck
        .or(roles.head)
        .or(left.get(LimbPart::Shoulder))
        .or(right.get(LimbPart::Shoulder));
    let thighs: Vec<usize> = [left, right]
        .iter()
        .filter_map(|l| l.get(LimbPart::Thigh))
        .collect();
    let mut joined: Vec<usize> = thighs.clone();
    joined.extend(upper);
    if !thighs.is_empty() && upper.is_some() {
        if let Some(root) = common_ancestor(hierarchy, &joined) {
            return root;
        }
    }
    named_hips.unwrap_or(0)
}

/// Joints strictly between the root and the neck (or head, or the clavicles' meeting point).
fn spine_chain(hierarchy: &Hierarchy, roles: &Roles) -> Vec<usize> {
    let [left, right] = roles.limbs;
    let clavicles: Vec<usize> = [left, right]
        .iter()
        .filter_map(|l| l.get(LimbPart::Shoulder))
        .collect();
    let chest = common_ancestor(hierarchy, &clavicles);
    let (top, inclusive) = match (roles.neck, roles.head, chest) {
        (Some(neck), _, _) => (neck, false),
        (None, Some(head), _) => (head, false),
        (None, None, Some(chest)) => (chest, true),
        _ => return Vec::new(),
    };
    let mut chain = Vec::new();
    let mut j = if inclusive {
        Some(top)
    } else {
        hierarchy.parents[top]
    };
    while let Some(k) = j {
        if k == roles.root {
            chain.reverse();
            return chain;
        }
        chain.push(k);
        j = hierarchy.parents[k];
    }
    Vec::new()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kind_of(name: &str) -> (Option<Kind>, Option<Side>, bool) {
        let p = parse_name(name);
        (p.kind.map(|k| k.0), p.side, p.helper)
    }

    #[test]
    fn conventions_map_to_the_same_roles() {
        let cases = [
            (
                LimbPart::Forearm,
                Side::Right,
                &[
                    "LowerArm_R",
                    "RightForeArm",
                    "mixamorig:RightForeArm",
                    "lowerarm_r",
                    "CC_Base_R_Forearm",
                    "Bip01 R Forearm",
                    "forearm.R",
                ][..],
            ),
            (
                LimbPart::UpperArm,
                Side::Left,
                &[
                    "UpperArm_L",
                    "LeftArm",
                    "mixamorig:LeftArm",
                    "upperarm_l",
                    "CC_Base_L_Upperarm",
                    "lhumerus",
                ][..],
            ),
        ];
        for (part, side, names) in cases {
            for name in names {
                assert_eq!(
                    kind_of(name),
                    (Some(Kind::Limb(part)), Some(side), false),
                    "{name}"
                );
            }
        }
        assert_eq!(kind_of("LeftUpLeg").0, Some(Kind::Limb(LimbPart::Thigh)));
        assert_eq!(kind_of("RightLeg").0, Some(Kind::Limb(LimbPart::Shin)));
        assert_eq!(kind_of("calf_r").0, Some(Kind::Limb(LimbPart::Shin)));
        assert_eq!(kind_of("RightToeBase").0, Some(Kind::Limb(LimbPart::Toe)));
        assert_eq!(kind_of("Toes_L").0, Some(Kind::Limb(LimbPart::Toe)));
    }

    #[test]
    fn helpers_are_recognised() {
        for name in [
            "upperarm_twist_01_r",
            "CC_Base_R_ElbowShareBone",
            "RightArmRoll",
            "HeadTop_End",
            "RightToe_End",
            "CC_Base_L_UpperarmTwist01",
            "ik_hand_r",
        ] {
            assert!(kind_of(name).2, "{name}");
        }
        assert!(!kind_of("RightHand").2);
    }

    #[test]
    fn fingers_get_no_role() {
        for name in [
            "RightHandIndex1",
            "mixamorig:LeftHandThumb2",
            "RightFingerBase",
            "CC_Base_R_Pinky1",
        ] {
            assert_eq!(kind_of(name).0, None, "{name}");
        }
    }

    #[test]
    fn role_names_parse() {
        assert_eq!(Role::parse("right_hand"), Some(Role::Hand(Side::Right)));
        assert_eq!(Role::parse("hand_l"), Some(Role::Hand(Side::Left)));
        assert_eq!(
            Role::parse("left-upper-arm"),
            Some(Role::UpperArm(Side::Left))
        );
        assert_eq!(Role::parse("hips"), Some(Role::Root));
        assert_eq!(Role::parse("elbow"), None);
        for role in Role::all() {
            assert_eq!(Role::parse(&role.name()), Some(role));
        }
    }
}
