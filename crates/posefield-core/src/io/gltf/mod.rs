//! glTF 2.0 motion files (`.glb`, and `.gltf` with embedded or external buffers): the only
//! place that knows the format.
//!
//! **Writing** gives binary glTF: the skeleton as a skin (a node per joint, translation the rest
//! offset, rotation the first frame, inverse bind matrices of the rest pose), a simple skinned
//! body (a shape per bone) so that any viewer shows a figure, and one animation per motion with
//! a LINEAR rotation channel for every joint and a translation channel for the joints that move
//! (position channels, the character root). glTF is metres and +Y up: lengths are converted
//! from the rig's units, and a Z-up rig is turned by the rotation taking +Z to +Y, (x, y, z) →
//! (x, z, −y); local rotations are conjugated by it, which is exact because posefield's joint
//! spaces are world-aligned at rest. BVH End Sites become child nodes named `<joint>_end`.
//!
//! **Reading** takes the first skin (or the one the animations move) as the skeleton and every
//! animation as one clip, resampled at one frame rate (the median key spacing; 30 fps without
//! one) from its first to its last key; a rigged file without animation gives one frame, its
//! bind pose. The bind pose becomes the rest pose: every joint's space is world-aligned at bind
//! (see `skin.rs` for the formula), non-joint ancestors (an "Armature" node) and uniform scales
//! are baked into the top joint and the lengths. The result is metres and +Y up (unless
//! [`RigOverrides`] say otherwise), with roles detected by name as for BVH.
//!
//! Errors name the file and what was expected; nothing panics on a malformed file, and no
//! allocation exceeds what the file's size can mean. The JSON is read with serde into the part
//! of the schema that skeletons and animations need (`json.rs`); accessors are read with every
//! index and byte range checked (`accessor.rs`).

mod accessor;
mod glb;
mod json;
mod mesh;
mod read;
mod sample;
mod skin;
mod transform;
mod write;

use std::path::{Component, Path};

use crate::error::{Error, Result};
use crate::hierarchy::Hierarchy;
use crate::motion::Motion;
use crate::rig::RigOverrides;

pub(crate) use read::Select;

/// The motion as a binary glTF file.
pub fn to_glb(motion: &Motion) -> Result<Vec<u8>> {
    write::to_glb(std::slice::from_ref(motion), &write::Layout::default())
}

/// Several motions of one rig as one binary glTF file, one animation each (in order).
pub fn clips_to_glb(motions: &[Motion]) -> Result<Vec<u8>> {
    write::to_glb(motions, &write::Layout::default())
}

/// Writes `motion` to `path` as binary glTF, atomically.
pub fn write(motion: &Motion, path: &Path) -> Result<()> {
    crate::io::atomic::write(path, &to_glb(motion)?)
}

/// Parses a `.glb` or a `.gltf` whose buffers are embedded (base64 data URIs): every clip, in
/// the file's order. `label` names the file in error messages.
pub fn parse(bytes: &[u8], label: &str, overrides: &RigOverrides) -> Result<Vec<Motion>> {
    Ok(read::parse(bytes, label, overrides, &no_files, Select::All)?.clips)
}

/// Reads every clip of a `.glb` or `.gltf` file (external buffers are read from beside it).
pub fn read(path: impl AsRef<Path>, overrides: &RigOverrides) -> Result<Vec<Motion>> {
    Ok(read_selected(path.as_ref(), overrides, Select::All)?.clips)
}

/// Reads clip `clip` (0-based) of a glTF file.
pub fn read_clip(path: impl AsRef<Path>, clip: usize, overrides: &RigOverrides) -> Result<Motion> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_clip(&bytes, path, clip, overrides)
}

/// Clip `clip` of a glTF file whose bytes are read already; external buffers are read from
/// beside `path`.
pub fn parse_clip(
    bytes: &[u8],
    path: &Path,
    clip: usize,
    overrides: &RigOverrides,
) -> Result<Motion> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let beside = |uri: &str| external(dir, uri);
    let file = path.display().to_string();
    let mut clips = read::parse(bytes, &file, overrides, &beside, Select::One(clip))?.clips;
    clips.pop().ok_or_else(|| Error::gltf(file, "no clip read"))
}

/// How many clips a glTF file holds: its animations, or 1 for a rigged file without any.
/// Reads the JSON only: of a GLB file, its header and JSON chunk.
pub fn count_clips(path: impl AsRef<Path>) -> Result<usize> {
    let path = path.as_ref();
    let bytes = json_part(path).map_err(|e| Error::io(path, e))?;
    let file = path.display().to_string();
    let json = match glb::is_glb(&bytes) {
        true => glb::first_chunk(&bytes, &file)?,
        false => &bytes[..],
    };
    let (root, _) = read::document(json, &file)?;
    Ok(root.animations.len().max(1))
}

/// The start of a file up to the end of a GLB's JSON chunk (the whole file if it is not GLB).
fn json_part(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut file = std::fs::File::open(path)?;
    let mut head = Vec::with_capacity(20);
    (&mut file).take(20).read_to_end(&mut head)?;
    if !glb::is_glb(&head) || head.len() < 20 {
        file.read_to_end(&mut head)?;
        return Ok(head);
    }
    let json_length = u32::from_le_bytes([head[12], head[13], head[14], head[15]]);
    file.take(u64::from(json_length)).read_to_end(&mut head)?;
    Ok(head)
}

/// The skeleton of a glTF file, without its animations: enough to tell which rig it is of.
pub fn read_hierarchy(path: impl AsRef<Path>) -> Result<Hierarchy> {
    let parsed = read_selected(path.as_ref(), &RigOverrides::default(), Select::Skeleton)?;
    Ok(parsed.skeleton.hierarchy().clone())
}

fn read_selected(path: &Path, overrides: &RigOverrides, select: Select) -> Result<read::Parsed> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let beside = |uri: &str| external(dir, uri);
    read::parse(
        &bytes,
        &path.display().to_string(),
        overrides,
        &beside,
        select,
    )
}

fn no_files(uri: &str) -> std::result::Result<Vec<u8>, String> {
    Err(format!(
        "an external file ('{}') cannot be read from bytes alone; read the file from its path",
        accessor::short(uri)
    ))
}

/// The file an external buffer URI names, relative to the glTF file's folder: percent-decoded,
/// never absolute and never above that folder.
fn external(dir: &Path, uri: &str) -> std::result::Result<Vec<u8>, String> {
    let decoded = percent_decode(uri).ok_or("the URI is not valid percent-encoded UTF-8")?;
    let relative = Path::new(&decoded);
    if decoded.contains(':')
        || !relative
            .components()
            .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err("posefield reads external buffers only from the glTF file's folder (a relative path without '..')".into());
    }
    let path = dir.join(relative);
    std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))
}

fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::write::{to_glb, Layout};
    use crate::math::angle_between;
    use crate::{Motion, Space};

    fn clip() -> Motion {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/arm_yup_cm.bvh"
        );
        crate::io::bvh::read(path, &Default::default()).unwrap()
    }

    /// A file laid out as other exporters do (bind rotations that are not the identity, an
    /// armature node turning and scaling everything) reads as the same motion, the armature
    /// baked into the top joint (whose world is turned: every local rotation is conjugated).
    #[test]
    fn bind_rotations_and_an_armature_are_normalised_away() {
        let m = clip();
        let joints = m.skeleton().len();
        let bind: Vec<DQuat> = (0..joints)
            .map(|j| {
                DQuat::from_scaled_axis(DVec3::new(0.3 * j as f64, -0.7, 1.1 + 0.2 * j as f64))
            })
            .collect();
        let turn = DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2);
        let shift = DVec3::new(0.5, -0.25, 2.0);
        let layout = Layout {
            bind: Some(bind),
            armature: Some((turn, 0.01, shift)),
            without_body: false,
        };
        let glb = to_glb(std::slice::from_ref(&m), &layout).unwrap();
        let back = &super::parse(&glb, "foreign.glb", &Default::default()).unwrap()[0];
        let ours = m.positions(Space::World);
        let theirs = back.positions(Space::World);
        // cm → m by the writer, then the armature's 0.01, turn and shift.
        let worst = ours
            .iter()
            .zip(&theirs)
            .map(|(p, q)| (shift + turn * (1e-4 * *p) - *q).length())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "world positions {worst} m off");
        // Joint spaces are world-aligned in the file's world, which the armature turns: every
        // local rotation is the original one conjugated by the turn.
        for (f, (a, b)) in m.rotations().iter().zip(back.rotations()).enumerate() {
            let expected = turn * *a * turn.conjugate();
            assert!(angle_between(expected, *b) < 1e-6, "joint-frame {f}");
        }
    }

    /// The seeds of the `gltf_parse` fuzz target (`fuzz/corpus/gltf_parse/*.glb`, `*.gltf`),
    /// written from tests/data only:
    /// `cargo test -p posefield-core --lib write_fuzz_seeds -- --ignored`.
    #[test]
    #[ignore]
    fn write_fuzz_seeds() {
        let data = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data");
        let out =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/gltf_parse");
        std::fs::create_dir_all(&out).unwrap();
        let mut names: Vec<_> = std::fs::read_dir(data)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        for path in names
            .iter()
            // The CRLF copy of a clip gives the same glTF.
            .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
            .filter(|p| !p.to_string_lossy().contains("crlf"))
        {
            let m = crate::io::bvh::read(path, &Default::default()).unwrap();
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            let small = Layout {
                without_body: true,
                ..Layout::default()
            };
            let glb = to_glb(std::slice::from_ref(&m), &small).unwrap();
            std::fs::write(out.join(format!("{stem}.glb")), &glb).unwrap();
            std::fs::write(out.join(format!("{stem}.gltf")), embedded(&glb)).unwrap();
        }
        let m = clip();
        let joints = m.skeleton().len();
        let layout = Layout {
            bind: Some(
                (0..joints)
                    .map(|j| DQuat::from_rotation_y(0.1 * j as f64))
                    .collect(),
            ),
            armature: Some((
                DQuat::from_rotation_x(-1.0),
                0.01,
                DVec3::new(1.0, 0.0, 0.0),
            )),
            without_body: true,
        };
        let foreign = to_glb(&[m.clone(), m.slice(1, 3).unwrap()], &layout).unwrap();
        std::fs::write(out.join("foreign_two_clips.glb"), foreign).unwrap();
    }

    /// The same file as glTF JSON with its buffer as a base64 data URI.
    fn embedded(glb: &[u8]) -> Vec<u8> {
        let (json, bin) = super::glb::unpack(glb, "seed").unwrap();
        let mut root: serde_json::Value = serde_json::from_slice(json).unwrap();
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64(bin.unwrap())
        );
        root["buffers"][0]["uri"] = serde_json::json!(uri);
        serde_json::to_vec(&root).unwrap()
    }

    fn base64(bytes: &[u8]) -> String {
        const ALPHABET: &[u8; 64] =
            b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for chunk in bytes.chunks(3) {
            let b = [
                chunk[0],
                *chunk.get(1).unwrap_or(&0),
                *chunk.get(2).unwrap_or(&0),
            ];
            let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
            for i in 0..4 {
                if i <= chunk.len() {
                    out.push(ALPHABET[(n >> (18 - 6 * i)) as usize & 63] as char);
                } else {
                    out.push('=');
                }
            }
        }
        out
    }

    #[test]
    fn embedded_buffers_read_like_the_glb() {
        let m = clip();
        let glb = super::to_glb(&m).unwrap();
        let a = super::parse(&glb, "a.glb", &Default::default()).unwrap();
        let b = super::parse(&embedded(&glb), "a.gltf", &Default::default()).unwrap();
        assert_eq!(a, b);
    }
}
