//! What the benches share: pose databases of the shared library.

use std::path::PathBuf;

use posefield_core::io::library::{find_clips, read_clip};
use posefield_core::offline::{BuildSettings, Builder};
use posefield_core::PoseDatabase;

/// The training split (everything but dataset-2 clip ids 009 and 010), default settings.
#[allow(dead_code)]
pub fn training_database() -> PoseDatabase {
    database(false, BuildSettings::default())
}

/// A database of the shared library (all of it, or the training split) built with `settings`.
pub fn database(whole_library: bool, settings: BuildSettings) -> PoseDatabase {
    let library = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/motion/bandai-namco"
    ));
    let held_out = |label: &str| {
        label.contains("dataset-2_") && (label.ends_with("_009.bvh") || label.ends_with("_010.bvh"))
    };
    let clips: Vec<_> = find_clips(&[library])
        .expect("../shared/motion/bandai-namco is needed for this benchmark")
        .into_iter()
        .filter(|c| whole_library || !held_out(&c.label))
        .collect();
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
