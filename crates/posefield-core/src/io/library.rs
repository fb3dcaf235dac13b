//! A motion library on disk: clips found under folders, read with their content hashes.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::format::SourceClip;
use crate::io::bvh;
use crate::motion::Motion;
use crate::rig::RigOverrides;

/// A clip file and the name the database records for it.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ClipFile {
    /// Relative to the folder it was found under (that folder's name first), or the file name.
    pub label: String,
    /// Where it is.
    pub path: PathBuf,
}

/// Every `.bvh` file under `inputs` (folders are searched recursively; files are taken as they
/// are), sorted by label so that the order never depends on the file system.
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
            clips.push(ClipFile {
                label,
                path: input.clone(),
            });
        }
    }
    clips.sort();
    clips.dedup_by(|a, b| a.path == b.path);
    Ok(clips)
}

fn walk(root: &Path, dir: &Path, base: &str, out: &mut Vec<ClipFile>) -> Result<()> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths {
        if path.is_dir() {
            walk(root, &path, base, out)?;
        } else if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
        {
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
            out.push(ClipFile { label, path });
        }
    }
    Ok(())
}

/// Reads a clip and describes it as a database source (content hash included).
pub fn read_clip(clip: &ClipFile, overrides: &RigOverrides) -> Result<(Motion, SourceClip)> {
    let bytes = std::fs::read(&clip.path).map_err(|e| Error::io(&clip.path, e))?;
    let hash = blake3::hash(&bytes).to_hex().to_string();
    let motion = bvh::parse(&bytes, &clip.path.display().to_string(), overrides)?;
    let source = SourceClip::of(clip.label.clone(), hash, &motion);
    Ok((motion, source))
}

/// blake3 of a file's bytes, hex.
pub fn hash_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(blake3::hash(&bytes).to_hex().to_string())
}
