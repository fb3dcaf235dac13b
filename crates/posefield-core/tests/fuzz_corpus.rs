//! Replays the fuzz corpora (`fuzz/corpus/`) through the fuzz targets' own code
//! (`fuzz/harness.rs`), on stable Rust: every file must give `Ok` or `Err`, never a panic.

use std::path::{Path, PathBuf};

#[path = "../../../fuzz/harness.rs"]
mod harness;

fn corpus(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// Runs `run` on every file of the corpus, then fails naming each file that panicked.
fn replay(target: &str, run: fn(&[u8])) {
    let files = corpus(target);
    assert!(files.len() >= 5, "{target}: the corpus is missing");
    let failed: Vec<String> = files
        .iter()
        .filter(|path| {
            let bytes = std::fs::read(path).unwrap();
            std::panic::catch_unwind(|| run(&bytes)).is_err()
        })
        .map(|path| path.display().to_string())
        .collect();
    assert!(
        failed.is_empty(),
        "{target}: {} of {} corpus files panicked:\n{}",
        failed.len(),
        files.len(),
        failed.join("\n")
    );
}

#[test]
fn bvh_parse_corpus() {
    replay("bvh_parse", harness::bvh_parse);
}

#[test]
fn database_load_corpus() {
    replay("database_load", harness::database_load);
}

#[test]
fn gltf_parse_corpus() {
    replay("gltf_parse", harness::gltf_parse);
}

/// The named seeds of the `database_load` target (`fuzz/corpus/database_load/*.pfdb`): small
/// databases of tests/data, written again whenever the file format changes:
/// `cargo test -p posefield-core --test fuzz_corpus write_database_seeds -- --ignored`.
#[test]
#[ignore]
fn write_database_seeds() {
    use posefield_core::io::bvh;
    use posefield_core::offline::{BuildSettings, Builder, SourceClip};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let seeds: [(&str, &str, BuildSettings); 5] = [
        ("arm_yup_cm", "default", BuildSettings::default()),
        (
            "arm_yup_cm",
            "no-history-cell5",
            BuildSettings {
                history_s: Vec::new(),
                cell_size_cm: 5.0,
                ..BuildSettings::default()
            },
        ),
        ("arm_zup_m", "default", BuildSettings::default()),
        ("cc_base", "default", BuildSettings::default()),
        (
            "mixamo_inches",
            "two-effectors",
            BuildSettings {
                effectors: vec!["right_hand".into(), "left_hand".into()],
                ..BuildSettings::default()
            },
        ),
    ];
    for (clip, name, settings) in seeds {
        let path = root.join(format!("tests/data/{clip}.bvh"));
        let motion = bvh::read(&path, &Default::default()).unwrap();
        let mut builder = Builder::new(settings, motion.skeleton()).unwrap();
        let source = SourceClip::of(format!("{clip}.bvh"), "00".repeat(32), &motion);
        builder.add(0, &motion, source).unwrap();
        let out = root.join(format!("fuzz/corpus/database_load/{clip}-{name}.pfdb"));
        posefield_core::archive::save(&builder.finish().unwrap(), &out).unwrap();
    }
}
