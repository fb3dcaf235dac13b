//! A motion library on disk: clips found under folders, read with their content hashes.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::format::SourceClip;
use crate::io::{bvh, gltf, Format};
use crate::motion::Motion;
use crate::rig::RigOverrides;

/// A clip file and the name the database records for it.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ClipFile {
    /// Relative to the folder it was found under (that folder's name first), or the file name.
    /// A glTF file of several animations gives one clip each, labelled `file.glb#0`,
    /// `file.glb#1`, ... (0-based, in the file's order).
    pub label: String,
    /// Where it is.
    pub path: PathBuf,
}

/// Every clip of the `.bvh`, `.glb` and `.gltf` files under `inputs` (folders are searched
/// recursively; files are taken as they are), sorted by label so that the order never depends
/// on the file system.
pub fn find_clips(inputs: &[PathBuf]) -> Result<Vec<ClipFile>> {
    let mut clips = Vec::new();
    for input in inputs {
        let meta = std::fs::metadata(input).map_err(|e| Error::io(input, e))?;
        if meta.is_dir() {
            let base = input
                .canonicalize()
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                .unwrap_or_default();
            walk(input, input, &base, &mut clips)?;
        } else {
            let label = input
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            push_clips(label, input.clone(), &mut clips);
        }
    }
    clips.sort();
    clips.dedup_by(|a, b| a.path == b.path && clip_index(a) == clip_index(b));
    Ok(clips)
}

fn walk(root: &Path, dir: &Path, base: &str, out: &mut Vec<ClipFile>) -> Result<()> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths {
        if path.is_dir() {
            walk(root, &path, base, out)?;
        } else if Format::of(&path).is_some() {
            let rel = path
                .strip_prefix(root)
                .unwrap_or(&path)
                .to_string_lossy()
                .replace('\\', "/");
            let label = if base.is_empty() {
                rel
            } else {
                format!("{base}/{rel}")
            };
            push_clips(label, path, out);
        }
    }
    Ok(())
}

/// A file's clips: one for a BVH file or a glTF file of at most one animation, else one per
/// animation, `#k` after the label. A glTF file that does not parse is listed once, so that
/// reading it reports the error.
fn push_clips(label: String, path: PathBuf, out: &mut Vec<ClipFile>) {
    let count = match Format::of(&path) {
        Some(Format::Gltf) => gltf::count_clips(&path).unwrap_or(1),
        _ => 1,
    };
    if count == 1 {
        out.push(ClipFile { label, path });
        return;
    }
    for k in 0..count {
        out.push(ClipFile {
            label: format!("{label}#{k}"),
            path: path.clone(),
        });
    }
}

/// Which clip of its file a label names (`file.glb#2`: 2; 0 without a `#k`).
fn clip_index(clip: &ClipFile) -> usize {
    if Format::of(&clip.path) != Some(Format::Gltf) {
        return 0;
    }
    clip.label
        .rsplit_once('#')
        .and_then(|(_, k)| k.parse().ok())
        .unwrap_or(0)
}

/// Reads a clip and describes it as a database source (content hash included). Clip `k > 0` of
/// a glTF file hashes the file's bytes followed by `#k`, so that every clip of one file has a
/// hash of its own (the database's sampling keys derive from it).
pub fn read_clip(clip: &ClipFile, overrides: &RigOverrides) -> Result<(Motion, SourceClip)> {
    let bytes = std::fs::read(&clip.path).map_err(|e| Error::io(&clip.path, e))?;
    let file = clip.path.display().to_string();
    let (motion, hash) = match Format::of(&clip.path) {
        Some(Format::Gltf) => {
            let k = clip_index(clip);
            let mut hasher = blake3::Hasher::new();
            hasher.update(&bytes);
            if k > 0 {
                hasher.update(format!("#{k}").as_bytes());
            }
            let motion = gltf::parse_clip(&bytes, &clip.path, k, overrides)?;
            (motion, hasher.finalize())
        }
        _ => (bvh::parse(&bytes, &file, overrides)?, blake3::hash(&bytes)),
    };
    let source = SourceClip::of(clip.label.clone(), hash.to_hex().to_string(), &motion);
    Ok((motion, source))
}

/// blake3 of a file's bytes, hex.
pub fn hash_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(blake3::hash(&bytes).to_hex().to_string())
}
