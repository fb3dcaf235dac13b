//! What the benches share: a pose database of the shared library's training split.

use std::path::PathBuf;

use posefield_core::io::library::{find_clips, read_clip};
use posefield_core::offline::{BuildSettings, Builder};
use posefield_core::PoseDatabase;

/// The training split: everything but dataset-2 clip ids 009 and 010.
pub fn training_database() -> PoseDatabase {
    let library = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/motion/bandai-namco"
    ));
    let clips: Vec<_> = find_clips(&[library])
        .expect("../shared/motion/bandai-namco is needed for this benchmark")
        .into_iter()
        .filter(|c| {
            !(c.label.contains("dataset-2_")
                && (c.label.ends_with("_009.bvh") || c.label.ends_with("_010.bvh")))
        })
        .collect();
    let (first, _) = read_clip(&clips[0], &Default::default()).unwrap();
    let mut builder = Builder::new(BuildSettings::default(), first.skeleton()).unwrap();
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
