//! The glTF reader: the container, the JSON, the skin's skeleton, then every animation
//! resampled at one frame rate into a [`Motion`] of posefield's conventions (see `skin.rs`).

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use super::accessor::{short, Buffers, Kind, Resolve};
use super::json::Root;
use super::sample::{frame_grid, quat, vec3, Interpolation, Track};
use super::skin::{node_label, Rig};
use crate::error::{Error, Result};
use crate::hierarchy::{Channel, Hierarchy};
use crate::math::Axis;
use crate::motion::Motion;
use crate::rig::{RigOverrides, Units, UpAxis};
use crate::skeleton::Skeleton;

/// Which animations to read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Select {
    /// Every animation, each one clip.
    All,
    /// Clip `k` only.
    One(usize),
    /// None: the skeleton alone.
    Skeleton,
}

/// A motion stores every joint at every frame: like the BVH reader, allow eight joint-frames per
/// byte of the file (and a million whatever its size), so that a small file cannot declare a
/// huge motion.
const JOINT_FRAMES_PER_BYTE: usize = 8;
const JOINT_FRAMES_ALWAYS: usize = 1 << 20;

/// Extensions a file may require that change nothing posefield reads (meshes, materials,
/// textures, lights).
const HARMLESS: [&str; 5] = [
    "KHR_materials_",
    "KHR_texture_",
    "KHR_draco_mesh_compression",
    "KHR_lights_punctual",
    "EXT_texture_webp",
];

/// What a file holds, parsed.
pub(crate) struct Parsed {
    pub skeleton: Skeleton,
    pub clips: Vec<Motion>,
}

/// The JSON of a `.glb` or `.gltf`, and the GLB's BIN chunk.
pub(crate) fn document<'a>(bytes: &'a [u8], file: &str) -> Result<(Root, Option<&'a [u8]>)> {
    let (json, bin) = if super::glb::is_glb(bytes) {
        super::glb::unpack(bytes, file)?
    } else if bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{') {
        (bytes, None)
    } else if bytes.is_empty() {
        return Err(Error::gltf(
            file,
            "the file is empty; expected a GLB header or glTF JSON",
        ));
    } else {
        return Err(Error::gltf(
            file,
            "not a glTF file: expected the 'glTF' magic of a GLB file or a JSON object",
        ));
    };
    let json = json.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(json);
    let root: Root = serde_json::from_slice(json)
        .map_err(|e| Error::gltf(file, format!("the JSON is not valid glTF: {e}")))?;
    if !root.asset.version.starts_with("2.") {
        return Err(Error::gltf(
            file,
            format!(
                "glTF version '{}'; posefield reads glTF 2.0",
                short(&root.asset.version)
            ),
        ));
    }
    if let Some(ext) = root
        .extensions_required
        .iter()
        .find(|e| !HARMLESS.iter().any(|h| e.starts_with(h)))
    {
        return Err(Error::gltf(
            file,
            format!(
                "the file requires extension '{}', which posefield does not read",
                short(ext)
            ),
        ));
    }
    Ok((root, bin))
}

/// The skin to read: the first one whose joints an animation targets, else the first.
fn choose_skin(root: &Root, file: &str) -> Result<usize> {
    if root.skins.is_empty() {
        return Err(Error::gltf(
            file,
            "the file has no skin; posefield reads skinned characters (the skin's joints are the skeleton)",
        ));
    }
    let targets = root
        .animations
        .iter()
        .flat_map(|a| a.channels.iter().filter_map(|c| c.target.node));
    for node in targets {
        if let Some(s) = root.skins.iter().position(|s| s.joints.contains(&node)) {
            return Ok(s);
        }
    }
    Ok(0)
}

/// Every accessor the reader will read: the skin's inverse bind matrices and the chosen
/// animations' samplers.
fn needed_accessors(root: &Root, skin: usize, animations: &[usize]) -> Vec<usize> {
    let mut out: Vec<usize> = root.skins[skin].inverse_bind_matrices.into_iter().collect();
    for &a in animations {
        for s in &root.animations[a].samplers {
            out.extend([s.input, s.output]);
        }
    }
    out
}

/// Parses a glTF file (GLB or JSON) into its skeleton and the selected clips.
pub(crate) fn parse(
    bytes: &[u8],
    file: &str,
    overrides: &RigOverrides,
    resolve: Resolve,
    select: Select,
) -> Result<Parsed> {
    let (root, bin) = document(bytes, file)?;
    let skin = choose_skin(&root, file)?;
    let count = root.animations.len();
    let animations: Vec<usize> = match select {
        Select::All => (0..count).collect(),
        Select::Skeleton => Vec::new(),
        Select::One(k) if k < count.max(1) => (k..count.min(k + 1)).collect(),
        Select::One(k) => {
            return Err(Error::gltf(
                file,
                format!("clip {k} out of range: the file has {} clips", count.max(1)),
            ))
        }
    };
    let buffers = Buffers::load(
        &root,
        &needed_accessors(&root, skin, &animations),
        bin,
        file,
        bytes.len(),
        resolve,
    )?;
    let rig = Rig::new(&root, skin, &buffers, file)?;
    let tracks = animations
        .iter()
        .map(|&a| joint_tracks(&root, &buffers, &rig, a, file))
        .collect::<Result<Vec<_>>>()?;
    let skeleton = skeleton(&root, &rig, file, overrides)?;
    let limit = bytes
        .len()
        .saturating_add(buffers.size())
        .saturating_mul(JOINT_FRAMES_PER_BYTE)
        .max(JOINT_FRAMES_ALWAYS);
    let mut clips = Vec::with_capacity(tracks.len().max(1));
    for (tracks, &a) in tracks.iter().zip(&animations) {
        clips.push(
            resample(&rig, &skeleton, tracks, limit)
                .map_err(|m| Error::gltf(file, format!("{}: {m}", animation_label(&root, a))))?,
        );
    }
    if clips.is_empty() && select != Select::Skeleton {
        clips.push(bind_clip(&rig, &skeleton)?);
    }
    Ok(Parsed { skeleton, clips })
}

fn animation_label(root: &Root, a: usize) -> String {
    match root.animations[a].name.as_deref() {
        Some(name) => format!("animation {a} ('{}')", short(name)),
        None => format!("animation {a}"),
    }
}

/// The skeleton of the rig: joint names, parents, rest offsets, BVH-like channels (6 on top
/// joints and joints whose translation any animation moves, else 3 in Z X Y order), metres and
/// +Y up unless the overrides say otherwise, roles by name.
fn skeleton(root: &Root, rig: &Rig, file: &str, overrides: &RigOverrides) -> Result<Skeleton> {
    let mut moves = vec![false; rig.nodes.len()];
    for channel in root.animations.iter().flat_map(|a| &a.channels) {
        if let (Some(n), "translation") = (channel.target.node, channel.target.path.as_str()) {
            if let Some(j) = rig.joint_of.get(n).copied().flatten() {
                moves[j] = true;
            }
        }
    }
    let rotation = [Axis::Z, Axis::X, Axis::Y].map(Channel::Rotation);
    let position = [Axis::X, Axis::Y, Axis::Z].map(Channel::Position);
    let channels = (0..rig.nodes.len())
        .map(|j| match rig.parents[j].is_none() || moves[j] {
            true => position.iter().chain(&rotation).copied().collect(),
            false => rotation.to_vec(),
        })
        .collect();
    let hierarchy = Hierarchy {
        names: rig.names.clone(),
        parents: rig.parents.clone(),
        offsets: rig.offsets(),
        channels,
        end_sites: rig.end_sites.clone(),
    };
    crate::io::rig_skeleton(hierarchy, file, overrides, |_, _| {
        (
            overrides.up.unwrap_or(UpAxis::Y),
            overrides.units.unwrap_or(Units::M),
        )
    })
}

/// The animated translation and rotation of each joint in one animation.
struct JointTracks {
    translation: Vec<Option<Track>>,
    rotation: Vec<Option<Track>>,
}

/// The tracks of animation `a`, by joint, checked: every channel targets a joint of the rig,
/// once per property; a scale may be animated only where it stays the joint's own.
fn joint_tracks(
    root: &Root,
    buffers: &Buffers,
    rig: &Rig,
    a: usize,
    file: &str,
) -> Result<JointTracks> {
    let animation = &root.animations[a];
    let label = animation_label(root, a);
    let fail = |m: String| Error::gltf(file, format!("{label}: {m}"));
    let joints = rig.nodes.len();
    let mut tracks = JointTracks {
        translation: (0..joints).map(|_| None).collect(),
        rotation: (0..joints).map(|_| None).collect(),
    };
    for (c, channel) in animation.channels.iter().enumerate() {
        let path = channel.target.path.as_str();
        let (Some(node), true) = (
            channel.target.node,
            matches!(path, "translation" | "rotation" | "scale"),
        ) else {
            continue; // morph weights and extension targets move no joint
        };
        if node >= root.nodes.len() {
            return Err(fail(format!(
                "channel {c} targets node {node}, out of range (the file has {} nodes)",
                root.nodes.len()
            )));
        }
        let Some(j) = rig.joint_of[node] else {
            return Err(fail(format!(
                "channel {c} targets {}, which is not a joint of the skin",
                node_label(root, node, "node")
            )));
        };
        let sampler = animation.samplers.get(channel.sampler).ok_or_else(|| {
            fail(format!(
                "channel {c} uses sampler {}, out of range ({} samplers)",
                channel.sampler,
                animation.samplers.len()
            ))
        })?;
        let track = read_track(
            buffers,
            sampler,
            path,
            &format!("{label} sampler {}", channel.sampler),
            file,
        )?;
        let joint = node_label(root, node, "joint");
        let slot = match path {
            "translation" => &mut tracks.translation[j],
            "rotation" => &mut tracks.rotation[j],
            _ => {
                check_scale(&track, rig.defaults[j].scale)
                    .map_err(|m| fail(format!("{m} on {joint}")))?;
                continue;
            }
        };
        if slot.replace(track).is_some() {
            return Err(fail(format!("two channels animate the {path} of {joint}")));
        }
    }
    Ok(tracks)
}

/// Reads one sampler as a track of `path` values.
fn read_track(
    buffers: &Buffers,
    sampler: &super::json::Sampler,
    path: &str,
    what: &str,
    file: &str,
) -> Result<Track> {
    let fail = |m: String| Error::gltf(file, format!("{what}: {m}"));
    let interpolation =
        Interpolation::parse(sampler.interpolation.as_deref()).ok_or_else(|| {
            let found = short(sampler.interpolation.as_deref().unwrap_or(""));
            fail(format!(
                "interpolation '{found}' unknown; expected LINEAR, STEP or CUBICSPLINE"
            ))
        })?;
    let times = buffers.read(sampler.input, &format!("{what} input"), Kind::Scalar, false)?;
    let (kind, rotation) = if path == "rotation" {
        (Kind::Vec4, true)
    } else {
        (Kind::Vec3, false)
    };
    let values = buffers.read(sampler.output, &format!("{what} output"), kind, rotation)?;
    if times.is_empty() {
        return Err(fail("the input accessor has no key times".into()));
    }
    if let Some(k) = times.windows(2).position(|w| w[1] < w[0]) {
        return Err(fail(format!(
            "key times must increase, but key {} ({} s) comes after {} s",
            k + 1,
            times[k + 1],
            times[k]
        )));
    }
    let per_key = if interpolation == Interpolation::CubicSpline {
        3
    } else {
        1
    };
    if values.len() != times.len() * per_key * kind.width() {
        return Err(fail(format!(
            "{} output values for {} key times; expected {}",
            values.len() / kind.width(),
            times.len(),
            times.len() * per_key
        )));
    }
    Ok(Track {
        times,
        values,
        width: kind.width(),
        interpolation,
        rotation,
    })
}

/// An animated scale is accepted where every key equals the joint's own uniform scale.
fn check_scale(track: &Track, own: f64) -> std::result::Result<(), String> {
    let per_key = if track.interpolation == Interpolation::CubicSpline {
        3
    } else {
        1
    };
    for k in 0..track.times.len() {
        let at = (k * per_key + per_key / 2) * 3;
        let s = &track.values[at..at + 3];
        if s.iter()
            .any(|v| (v - own).abs() > 1e-4 * own.abs().max(1e-12))
        {
            return Err(format!(
                "animated scale ({}, {}, {}) at key {k} is not supported (only the joint's own scale {own})",
                s[0], s[1], s[2]
            ));
        }
    }
    Ok(())
}

/// One animation sampled on one frame grid, as a motion.
fn resample(
    rig: &Rig,
    skeleton: &Skeleton,
    tracks: &JointTracks,
    limit: usize,
) -> std::result::Result<Motion, String> {
    let all: Vec<&Track> = tracks
        .translation
        .iter()
        .chain(&tracks.rotation)
        .flatten()
        .collect();
    let joints = rig.nodes.len();
    let grid = frame_grid(&all);
    let joint_frames = (grid.steps + 1.0) * joints as f64;
    if joint_frames.is_nan() || joint_frames > limit as f64 {
        return Err(format!(
            "{} frames of {:.6} s for {joints} joints is more than the file can hold (at most {limit} joint-frames)",
            grid.steps + 1.0,
            grid.frame_time
        ));
    }
    let frames = grid.steps as usize + 1;
    let frame_time = grid.frame_time;
    let mut rotations = vec![DQuat::IDENTITY; frames * joints];
    let mut translations = vec![DVec3::ZERO; frames * joints];
    rotations
        .par_chunks_mut(joints)
        .zip(translations.par_chunks_mut(joints))
        .enumerate()
        .for_each(|(f, (r, t))| {
            let time = grid.time(f);
            for j in 0..joints {
                let default = &rig.defaults[j];
                let node_t = tracks.translation[j]
                    .as_ref()
                    .map_or(default.translation, |k| vec3(k.at(time, frame_time)));
                let node_r = tracks.rotation[j]
                    .as_ref()
                    .map_or(default.rotation, |k| quat(k.at(time, frame_time)));
                (r[j], t[j]) = rig.local(j, node_t, node_r);
            }
        });
    if !(rotations.iter().all(|q| q.is_finite()) && translations.iter().all(|t| t.is_finite())) {
        return Err("the poses are not finite (values too large to combine)".into());
    }
    Motion::new(skeleton.clone(), frame_time, rotations, translations).map_err(|e| e.to_string())
}

/// One frame: every joint in its node's own pose (the bind pose of a consistent file).
fn bind_clip(rig: &Rig, skeleton: &Skeleton) -> Result<Motion> {
    let (rotations, translations) = (0..rig.nodes.len())
        .map(|j| rig.local(j, rig.defaults[j].translation, rig.defaults[j].rotation))
        .unzip();
    Motion::new(skeleton.clone(), 1.0 / 30.0, rotations, translations)
}
