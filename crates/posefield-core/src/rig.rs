//! What a rig's numbers mean: its units and up axis, detected from the character's height and
//! posture, or given by the user; and the mapping file that overrides any of it.

use std::collections::BTreeMap;

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::hierarchy::Hierarchy;
use crate::roles::{LimbPart, Roles};

/// Length units of a rig.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Centimetres.
    Cm,
    /// Metres.
    M,
    /// Inches.
    Inches,
    /// Millimetres.
    Mm,
}

impl Units {
    /// Centimetres per unit.
    pub fn cm_per_unit(self) -> f64 {
        match self {
            Units::Cm => 1.0,
            Units::M => 100.0,
            Units::Inches => 2.54,
            Units::Mm => 0.1,
        }
    }

    /// "cm", "m", "inches", "mm".
    pub fn name(self) -> &'static str {
        match self {
            Units::Cm => "cm",
            Units::M => "m",
            Units::Inches => "inches",
            Units::Mm => "mm",
        }
    }

    /// Parses "cm", "m", "in"/"inches", "mm" (and long forms).
    pub fn parse(text: &str) -> Result<Units> {
        match text.trim().to_ascii_lowercase().as_str() {
            "cm" | "centimetres" | "centimeters" => Ok(Units::Cm),
            "m" | "metres" | "meters" => Ok(Units::M),
            "in" | "inch" | "inches" => Ok(Units::Inches),
            "mm" | "millimetres" | "millimeters" => Ok(Units::Mm),
            other => Err(Error::invalid(format!(
                "units '{other}' unknown; units are: cm, m, inches, mm"
            ))),
        }
    }

    /// The units under which a character `height` units tall is most plausibly human
    /// (nearest 170 cm on a log scale).
    pub fn from_height(height: f64) -> Units {
        let candidates = [Units::Cm, Units::M, Units::Inches, Units::Mm];
        let misfit = |u: &Units| (height * u.cm_per_unit() / 170.0).ln().abs();
        candidates
            .into_iter()
            .min_by(|a, b| misfit(a).total_cmp(&misfit(b)))
            .unwrap_or(Units::Cm)
    }
}

/// The world axis that points up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum UpAxis {
    /// +Y up (BVH's usual convention).
    Y,
    /// +Z up (some exporters, robotics).
    Z,
}

impl UpAxis {
    /// The unit vector.
    pub fn vector(self) -> DVec3 {
        match self {
            UpAxis::Y => DVec3::Y,
            UpAxis::Z => DVec3::Z,
        }
    }

    /// "y" or "z".
    pub fn name(self) -> &'static str {
        match self {
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        }
    }

    /// Parses "y", "z", "y-up", "+z", ...
    pub fn parse(text: &str) -> Result<UpAxis> {
        let t = text.trim().to_ascii_lowercase();
        match t
            .trim_start_matches('+')
            .trim_end_matches("-up")
            .trim_end_matches("up")
        {
            "y" => Ok(UpAxis::Y),
            "z" => Ok(UpAxis::Z),
            _ => Err(Error::invalid(format!(
                "up axis '{text}' unknown; choices are: y, z"
            ))),
        }
    }
}

/// What the user says about a rig, overriding detection. `Default` detects everything.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RigOverrides {
    /// Units, instead of detecting them from the height.
    #[serde(default)]
    pub units: Option<Units>,
    /// Up axis, instead of detecting it from the posture.
    #[serde(default)]
    pub up: Option<UpAxis>,
    /// Role name to joint name (`"right_hand": "Wrist_R"`); an empty joint name removes a role.
    #[serde(default)]
    pub roles: BTreeMap<String, String>,
}

impl RigOverrides {
    /// Reads a mapping file: JSON such as
    /// `{"units": "cm", "up": "y", "roles": {"right_hand": "Wrist_R"}}` (every key optional).
    pub fn from_json(text: &str, path: &str) -> Result<RigOverrides> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            units: Option<String>,
            up: Option<String>,
            #[serde(default)]
            roles: BTreeMap<String, String>,
        }
        let file: File = serde_json::from_str(text).map_err(|e| {
            Error::Rig(format!(
                "{path}:{}: mapping file is not valid ({e}); expected JSON like \
                 {{\"units\": \"cm\", \"up\": \"y\", \"roles\": {{\"right_hand\": \"Hand_R\"}}}}",
                e.line()
            ))
        })?;
        Ok(RigOverrides {
            units: file.units.as_deref().map(Units::parse).transpose()?,
            up: file.up.as_deref().map(UpAxis::parse).transpose()?,
            roles: file.roles,
        })
    }
}

/// Rest positions of every joint in the root's space (identity rotations; zero above the root).
pub fn rest_positions(hierarchy: &Hierarchy, root: usize) -> Vec<DVec3> {
    let mut p = vec![DVec3::ZERO; hierarchy.len()];
    let mut below = vec![false; hierarchy.len()];
    for j in 0..hierarchy.len() {
        let Some(parent) = hierarchy.parents[j] else {
            continue;
        };
        below[j] = parent == root || below[parent];
        if below[j] {
            p[j] = p[parent] + hierarchy.offsets[j];
        }
    }
    p
}

/// `character_from_root`: up along the rest spine (root to neck, head, chest or the clavicles'
/// middle), left from the right thigh to the left (or the right clavicle to the left),
/// forward = left × up.
pub fn character_frame(hierarchy: &Hierarchy, roles: &Roles) -> Result<DQuat> {
    let p = rest_positions(hierarchy, roles.root);
    let [left, right] = roles.limbs;
    let both = |part| left.get(part).zip(right.get(part));
    let shoulders = both(LimbPart::Shoulder);
    let top = roles
        .neck
        .or(roles.head)
        .or(roles.spine.last().copied())
        .map(|j| p[j])
        .or(shoulders.map(|(l, r)| (p[l] + p[r]) / 2.0));
    let up = top
        .filter(|v| v.length() > 1e-9)
        .ok_or_else(|| {
            Error::Rig(format!(
                "the character has no spine, neck or head above its root '{}' to stand up by \
                 (is it a human? name its joints' roles with a mapping file, --mapping)",
                hierarchy.names[roles.root]
            ))
        })?
        .normalize();
    let pair = both(LimbPart::Thigh)
        .or(both(LimbPart::UpperArm))
        .or(shoulders);
    let across = pair.map_or(DVec3::ZERO, |(l, r)| p[l] - p[r]);
    let left_axis = across - up * across.dot(up);
    if left_axis.length() < 1e-6 * across.length().max(1e-9) || left_axis.length() < 1e-12 {
        return Err(Error::Rig(
            "the character has no left and right thighs (or clavicles) beside its spine: \
             which way it faces is unknown (name them with a mapping file, --mapping)"
                .into(),
        ));
    }
    let left_axis = left_axis.normalize();
    let forward = left_axis.cross(up);
    // Rows are the character axes in root coordinates: v_character = M v_root.
    Ok(DQuat::from_mat3(&DMat3::from_cols(left_axis, up, forward).transpose()).normalize())
}

/// World positions of a few frames, used to detect up axis and height.
pub struct PostureSample<'a> {
    /// Per frame, world positions of every joint.
    pub frames: &'a [Vec<DVec3>],
}

/// The up axis: the axis along which the head sits above the root (or feet) most consistently.
pub fn detect_up(roles: &Roles, sample: &PostureSample) -> UpAxis {
    let top = roles.head.or(roles.neck).or(roles.spine.last().copied());
    let Some(top) = top else { return UpAxis::Y };
    let mut sum = DVec3::ZERO;
    for frame in sample.frames {
        let d = frame[top] - frame[roles.root];
        if d.length() > 0.0 {
            sum += d.normalize();
        }
    }
    if sum.z.abs() > sum.y.abs() {
        UpAxis::Z
    } else {
        UpAxis::Y
    }
}

/// Standing height in rig units, from bone lengths so that it does not depend on the clip's
/// posture (a sad walk and a proud one give the same rig height): shin, thigh, the drop from hips
/// to thighs and the spine chain up to the head, scaled by the anthropometric fractions of stature
/// that the ankle and the head joint sit at.
///
/// Rigs often end the head at the skull base with a zero-length or stub end site. The top of the
/// head is then extrapolated: the head joint (top of the neck) sits at about 87% of stature in
/// standard anthropometric tables.
pub fn detect_height(
    hierarchy: &Hierarchy,
    roles: &Roles,
    up: UpAxis,
    sample: &PostureSample,
) -> Option<f64> {
    let head = roles.head.or(roles.neck)?;
    let up = up.vector();
    let len = |j: usize| hierarchy.offsets[j].length();
    let mut torso = 0.0;
    let mut j = head;
    while j != roles.root {
        torso += len(j);
        j = hierarchy.parents[j]?;
    }
    let legs: Vec<f64> = roles
        .limbs
        .iter()
        .filter_map(|limb| {
            match [LimbPart::Thigh, LimbPart::Shin, LimbPart::Foot].map(|p| limb.get(p)) {
                [Some(thigh), Some(shin), Some(foot)] => {
                    let drop = median(
                        sample
                            .frames
                            .iter()
                            .map(|f| (f[roles.root] - f[thigh]).dot(up)),
                    );
                    Some(len(shin) + len(foot) + drop.max(0.0))
                }
                _ => None,
            }
        })
        .collect();
    let (below, bottom_fraction) = match legs.is_empty() {
        false => (
            legs.iter().sum::<f64>() / legs.len() as f64,
            ANKLE_PER_STATURE,
        ),
        // No legs: an upper-body rig, whose root sits at about 53% of the stature.
        true => (0.0, ROOT_PER_STATURE),
    };
    // A head end site is sometimes the top of the skull and sometimes a short stub: trust it only
    // where it reaches higher than the extrapolation.
    let head_end = hierarchy.end_sites[head].map_or(0.0, |e| e.length());
    let from_joint = (below + torso) / (HEAD_JOINT_PER_STATURE - bottom_fraction);
    let from_end = (below + torso + head_end) / (1.0 - bottom_fraction);
    let height = from_joint.max(from_end);
    (height.is_finite() && height > 0.0).then_some(height)
}

fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Height of the head joint (top of the neck) as a fraction of stature.
const HEAD_JOINT_PER_STATURE: f64 = 0.87;

/// Height of the ankle as a fraction of stature.
const ANKLE_PER_STATURE: f64 = 0.045;

/// Height of the hips joint as a fraction of stature.
const ROOT_PER_STATURE: f64 = 0.53;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_from_height() {
        assert_eq!(Units::from_height(175.0), Units::Cm);
        assert_eq!(Units::from_height(1.75), Units::M);
        assert_eq!(Units::from_height(68.0), Units::Inches);
        assert_eq!(Units::from_height(1750.0), Units::Mm);
        assert_eq!(Units::from_height(150.0), Units::Cm);
    }

    #[test]
    fn parse_names() {
        assert_eq!(Units::parse("Inches").unwrap(), Units::Inches);
        assert!(Units::parse("furlongs")
            .unwrap_err()
            .to_string()
            .contains("cm, m, inches"));
        assert_eq!(UpAxis::parse("Z-up").unwrap(), UpAxis::Z);
        assert_eq!(UpAxis::parse("+y").unwrap(), UpAxis::Y);
    }

    #[test]
    fn mapping_file() {
        let o = RigOverrides::from_json(
            r#"{"units": "m", "roles": {"right_hand": "W"}}"#,
            "map.json",
        )
        .unwrap();
        assert_eq!(o.units, Some(Units::M));
        assert_eq!(o.roles["right_hand"], "W");
        let err = RigOverrides::from_json(r#"{"unit": "m"}"#, "map.json").unwrap_err();
        assert!(err.to_string().starts_with("map.json:1:"), "{err}");
    }
}
