//! BVH motion files: the only place that knows the format.
//!
//! Reads any channel count (0 to 6) and order per joint, position channels on any joint (their
//! value replaces the rest offset, as Blender and bvhio read them), End Sites, CRLF, tabs and
//! scientific notation. Errors name the file, the line and what was expected.

mod read;
mod write;

use std::path::Path;

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::hierarchy::{Channel, Hierarchy};
use crate::math::Axis;
use crate::motion::Motion;
use crate::pose::{world_from_joints, Transform};
use crate::rig::{detect_height, detect_up, PostureSample, RigOverrides, Units};

pub use write::to_string;

/// Reads a BVH file.
pub fn read(path: impl AsRef<Path>, overrides: &RigOverrides) -> Result<Motion> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(&bytes, &path.display().to_string(), overrides)
}

/// Parses BVH text; `file` names it in error messages.
pub fn parse(bytes: &[u8], file: &str, overrides: &RigOverrides) -> Result<Motion> {
    let raw = read::parse(bytes, file)?;
    let (rotations, translations) = pose_arrays(&raw.hierarchy, &raw.values, raw.frames);
    let joints = raw.hierarchy.len();
    let sample = posture_sample(&raw.hierarchy, &rotations, &translations, raw.frames);
    let posture = PostureSample { frames: &sample };
    debug_assert_eq!(rotations.len(), raw.frames * joints);
    let skeleton = crate::io::rig_skeleton(raw.hierarchy, file, overrides, |hierarchy, roles| {
        let up = overrides.up.unwrap_or_else(|| detect_up(roles, &posture));
        let units = match overrides.units {
            Some(units) => units,
            None => {
                detect_height(hierarchy, roles, up, &posture).map_or(Units::Cm, Units::from_height)
            }
        };
        (up, units)
    })?;
    Motion::new(skeleton, raw.frame_time, rotations, translations)
}

/// Reads only the joint hierarchy of a BVH file (the first part of the file where possible):
/// enough to tell which rig a clip is of without parsing its frames.
pub fn read_hierarchy(path: impl AsRef<Path>) -> Result<Hierarchy> {
    use std::io::Read;
    let path = path.as_ref();
    let label = path.display().to_string();
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut head = Vec::with_capacity(1 << 16);
    (&mut file)
        .take(1 << 18)
        .read_to_end(&mut head)
        .map_err(|e| Error::io(path, e))?;
    if memchr::memmem::find(&head, b"MOTION").is_none() {
        file.read_to_end(&mut head)
            .map_err(|e| Error::io(path, e))?;
    }
    let hierarchy = read::parse_header(&head, &label)?;
    hierarchy
        .validate()
        .map_err(|e| Error::Rig(format!("{label}: {e}")))?;
    Ok(hierarchy)
}

/// Writes `motion` to `path` atomically.
pub fn save(motion: &Motion, path: impl AsRef<Path>) -> Result<()> {
    crate::io::atomic::write(path.as_ref(), to_string(motion).as_bytes())
}

/// Where each joint's channels start in a frame's values, and what they are.
fn channel_starts(h: &Hierarchy) -> Vec<usize> {
    let mut starts = Vec::with_capacity(h.len());
    let mut at = 0;
    for channels in &h.channels {
        starts.push(at);
        at += channels.len();
    }
    starts
}

/// Converts channel values into local rotations and translations, frame-major.
fn pose_arrays(h: &Hierarchy, values: &[f64], frames: usize) -> (Vec<DQuat>, Vec<DVec3>) {
    let joints = h.len();
    let per_frame: usize = h.channels.iter().map(Vec::len).sum();
    let starts = channel_starts(h);
    let mut rotations = vec![DQuat::IDENTITY; frames * joints];
    let mut translations = vec![DVec3::ZERO; frames * joints];
    let convert = |f: usize, rot: &mut [DQuat], trans: &mut [DVec3]| {
        let frame = &values[f * per_frame..(f + 1) * per_frame];
        for j in 0..joints {
            let (r, t) = joint_local(&h.channels[j], &frame[starts[j]..], h.offsets[j]);
            rot[j] = r;
            trans[j] = t;
        }
    };
    if per_frame == 0 || joints == 0 {
        for f in 0..frames {
            let (r, t) = (f * joints, (f + 1) * joints);
            convert(f, &mut rotations[r..t], &mut translations[r..t]);
        }
    } else {
        rotations
            .par_chunks_mut(joints)
            .zip(translations.par_chunks_mut(joints))
            .enumerate()
            .for_each(|(f, (rot, trans))| convert(f, rot, trans));
    }
    (rotations, translations)
}

/// One joint's local rotation and translation from its channel values.
#[inline]
fn joint_local(channels: &[Channel], values: &[f64], offset: DVec3) -> (DQuat, DVec3) {
    let mut rotation = DQuat::IDENTITY;
    let mut translation = offset;
    for (channel, &v) in channels.iter().zip(values) {
        match *channel {
            Channel::Position(axis) => translation[axis.index()] = v,
            Channel::Rotation(axis) => rotation *= crate::math::axis_rotation(axis, v),
        }
    }
    (rotation.normalize(), translation)
}

/// The rotation axes of a channel list, in order.
pub(crate) fn rotation_axes(channels: &[Channel]) -> Vec<Axis> {
    channels
        .iter()
        .filter_map(|c| match c {
            Channel::Rotation(a) => Some(*a),
            Channel::Position(_) => None,
        })
        .collect()
}

/// World positions (and end-site positions) of up to 32 evenly spaced frames, or of the rest
/// pose when the file has no frames.
#[allow(clippy::type_complexity)]
fn posture_sample(
    h: &Hierarchy,
    rotations: &[DQuat],
    translations: &[DVec3],
    frames: usize,
) -> Vec<Vec<DVec3>> {
    let joints = h.len();
    let rest_rot = vec![DQuat::IDENTITY; joints];
    let picks: Vec<usize> = if frames == 0 {
        Vec::new()
    } else {
        let n = frames.min(32);
        (0..n)
            .map(|i| {
                if n == 1 {
                    0
                } else {
                    i * (frames - 1) / (n - 1)
                }
            })
            .collect()
    };
    let mut world = vec![Transform::IDENTITY; joints];
    let mut positions = Vec::new();
    let mut sample = |rot: &[DQuat], trans: &[DVec3]| {
        world_from_joints(&h.parents, rot, trans, &mut world);
        positions.push(world.iter().map(|t| t.translation).collect());
    };
    if picks.is_empty() {
        sample(&rest_rot, &h.offsets);
    }
    for f in picks {
        let r = f * joints;
        sample(&rotations[r..r + joints], &translations[r..r + joints]);
    }
    positions
}

/// The rig description `posefield info` prints, computed from a motion.
pub fn height_cm(motion: &Motion) -> Option<f64> {
    let h = motion.skeleton().hierarchy();
    let positions = posture_sample(
        h,
        motion.rotations(),
        motion.translations(),
        motion.num_frames(),
    );
    let sample = PostureSample { frames: &positions };
    let skeleton = motion.skeleton();
    detect_height(h, skeleton.roles(), skeleton.up(), &sample).map(|h| h * skeleton.cm_per_unit())
}
