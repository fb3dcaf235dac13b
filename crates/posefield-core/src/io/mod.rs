//! Files: the only place that knows paths and formats. Core math never sees a path.

pub mod atomic;
pub mod bvh;
pub mod gltf;
pub mod library;

use std::path::Path;

use crate::error::{Error, Result};
use crate::hierarchy::Hierarchy;
use crate::motion::Motion;
use crate::rig::{RigOverrides, Units, UpAxis};
use crate::roles::{self, Roles};
use crate::skeleton::Skeleton;

/// The motion file formats posefield reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.bvh`
    Bvh,
    /// `.glb` and `.gltf`
    Gltf,
}

impl Format {
    /// The format a file's extension names (case-insensitive), if any.
    pub fn of(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "bvh" => Some(Format::Bvh),
            "glb" | "gltf" => Some(Format::Gltf),
            _ => None,
        }
    }
}

/// Every clip of a motion file (BVH: one; glTF: one per animation). Files that are neither
/// `.glb` nor `.gltf` are read as BVH.
pub fn read_clips(path: impl AsRef<Path>, overrides: &RigOverrides) -> Result<Vec<Motion>> {
    let path = path.as_ref();
    match Format::of(path) {
        Some(Format::Gltf) => gltf::read(path, overrides),
        _ => Ok(vec![bvh::read(path, overrides)?]),
    }
}

/// The first clip of a motion file.
pub fn read_motion(path: impl AsRef<Path>, overrides: &RigOverrides) -> Result<Motion> {
    let path = path.as_ref();
    match Format::of(path) {
        Some(Format::Gltf) => gltf::read_clip(path, 0, overrides),
        _ => bvh::read(path, overrides),
    }
}

/// The joint hierarchy of a motion file, without its frames.
pub fn read_hierarchy(path: impl AsRef<Path>) -> Result<Hierarchy> {
    let path = path.as_ref();
    match Format::of(path) {
        Some(Format::Gltf) => gltf::read_hierarchy(path),
        _ => bvh::read_hierarchy(path),
    }
}

/// Writes `motion` atomically in the format `path`'s extension names: `.bvh` or `.glb`.
pub fn save(motion: &Motion, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("bvh") => bvh::save(motion, path),
        Some("glb") => gltf::write(motion, path),
        _ => Err(Error::invalid(format!(
            "{}: cannot tell the format to write from the extension; extensions are: .bvh, .glb",
            path.display()
        ))),
    }
}

/// A skeleton from a file's hierarchy: roles detected by name (or as the overrides map them),
/// then the up axis and units `interpret` decides from the roles. Shared by every reader.
pub(crate) fn rig_skeleton(
    hierarchy: Hierarchy,
    file: &str,
    overrides: &RigOverrides,
    interpret: impl FnOnce(&Hierarchy, &Roles) -> (UpAxis, Units),
) -> Result<Skeleton> {
    let roles = roles::detect(&hierarchy, &overrides.roles)
        .map_err(|e| Error::Rig(format!("{file}: {e}")))?;
    let (up, units) = interpret(&hierarchy, &roles);
    Skeleton::new(hierarchy, units, up, roles).map_err(|e| Error::Rig(format!("{file}: {e}")))
}
