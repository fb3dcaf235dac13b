//! What the benches (and the tests that need the shared library) share: paths into `../shared`
//! and pose databases of the shared library.

#![allow(dead_code)]

use std::path::PathBuf;

use posefield_core::io::library::{find_clips, read_clip, ClipFile};
use posefield_core::offline::{BuildSettings, Builder};
use posefield_core::PoseDatabase;

/// The training split (everything but dataset-2 clip ids 009 and 010), default settings.
pub fn training_database() -> PoseDatabase {
    database(false, BuildSettings::default())
}

/// Whether a library clip (by its label) is one of the split's held-out validation clips:
/// dataset-2 clip ids 009 and 010.
pub fn held_out(label: &str) -> bool {
    label.contains("dataset-2_") && (label.ends_with("_009.bvh") || label.ends_with("_010.bvh"))
}

/// A database of the shared library (all of it, or the training split) built with `settings`.
pub fn database(whole_library: bool, settings: BuildSettings) -> PoseDatabase {
    let clips: Vec<ClipFile> = library_clips()
        .expect("../shared/motion/bandai-namco is needed for this benchmark")
        .into_iter()
        .filter(|c| whole_library || !held_out(&c.label))
        .collect();
    build(&clips, settings)
}

/// `../shared/motion/PATH` where it exists. Where it does not, None (the test or bench skips),
/// except under `POSEFIELD_REQUIRE_SHARED=1` (CI), where a missing library fails the run.
pub fn shared_motion(path: &str) -> Option<PathBuf> {
    let full = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/motion"
    ))
    .join(path);
    if full.exists() {
        return Some(full);
    }
    if std::env::var("POSEFIELD_REQUIRE_SHARED").as_deref() == Ok("1") {
        panic!(
            "POSEFIELD_REQUIRE_SHARED=1 but {} does not exist",
            full.display()
        );
    }
    eprintln!("{} not found; skipped", full.display());
    None
}

/// Every clip of the shared library (None where ../shared/motion/bandai-namco is missing).
pub fn library_clips() -> Option<Vec<ClipFile>> {
    shared_motion("bandai-namco").map(|library| find_clips(&[library]).unwrap())
}

/// The database of `clips`, built with `settings`.
pub fn build(clips: &[ClipFile], settings: BuildSettings) -> PoseDatabase {
    let (first, _) = read_clip(&clips[0], &Default::default()).unwrap();
    let mut builder = Builder::new(settings, first.skeleton()).unwrap();
    let batch = clips
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (m, s) = read_clip(c, &Default::default()).unwrap();
            (i as u32, m, s)
        })
        .collect();
    builder.add_many(batch).unwrap();
    builder.finish().unwrap()
}
