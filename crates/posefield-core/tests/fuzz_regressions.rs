//! Inputs that fuzzing (`fuzz/`) found to panic, each named for its bug, plus the limits the
//! fuzzers check (a file declaring 10^9 of something allocates nothing up front). The crashing
//! files themselves are kept under `tests/fuzz_regressions/` and replayed through the fuzz harness.

use std::collections::BTreeMap;

use posefield_core::io::{bvh, gltf};
use posefield_core::offline::{BuildSettings, Builder, SourceClip, FORMAT_VERSION};
use posefield_core::{archive, Motion, PoseDatabase};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde_json::Value;

#[path = "../../../fuzz/harness.rs"]
mod harness;

fn parse(text: &[u8]) -> posefield_core::Result<Motion> {
    bvh::parse(text, "case.bvh", &Default::default())
}

fn bvh_error(text: &[u8]) -> String {
    harness::bvh_parse(text);
    parse(text).unwrap_err().to_string()
}

#[test]
fn replay_saved_crashes() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fuzz_regressions");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(&path).unwrap();
        if name.starts_with("bvh_parse-") {
            harness::bvh_parse(&bytes);
        } else if name.starts_with("database_load-") {
            harness::database_load(&bytes);
        } else if name.starts_with("gltf_parse-") {
            harness::gltf_parse(&bytes);
        } else {
            panic!("{name}: name it bvh_parse-*, database_load-* or gltf_parse-*");
        }
    }
}

// --- BVH ---------------------------------------------------------------------------------------

/// Panicked in `roles::parse_name`: `split_at(1)` inside the two bytes of `é`.
#[test]
fn joint_name_starting_with_a_multibyte_letter() {
    let text = "HIERARCHY\nROOT \u{e9}abcd\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n";
    harness::bvh_parse(text.as_bytes());
    let motion = parse(text.as_bytes()).unwrap();
    assert_eq!(motion.skeleton().name(0), "\u{e9}abcd");
}

/// `ROOT a{ {` named the joint `a{`, which the writer wrote as `ROOT a{` and the reader then
/// read back as `a`, followed by a stray `{`: the written file did not parse.
#[test]
fn joint_name_ending_with_a_brace() {
    let text =
        b"HIERARCHY\nROOT a{ {\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n";
    assert_eq!(bvh_error(text), "case.bvh:2: joint name 'a{' ends with '{'");
}

#[test]
fn a_billion_frames_declared_allocate_nothing_up_front() {
    let text = b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1000000000\nFrame Time: 0.1\n0\n";
    assert_eq!(
        bvh_error(text),
        "case.bvh:10: file ends after 1 frames, but 'Frames:' declares 1000000000"
    );
    let text = b"HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 18446744073709551615\nFrame Time: 0.1\n";
    assert!(bvh_error(text).contains("file ends after 0 frames"));
}

// --- glTF --------------------------------------------------------------------------------------

fn saved(name: &str) -> Vec<u8> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fuzz_regressions");
    std::fs::read(format!("{dir}/{name}")).unwrap()
}

/// A skin listing its joints parents-first but not depth-first (a leg's joints after the
/// other leg's thigh) kept that order, which BVH cannot write: the clip came back from BVH with
/// its joints renumbered. Joints are now numbered depth first, as a BVH file numbers them.
#[test]
fn skin_order_that_is_not_depth_first() {
    let bytes = saved("gltf_parse-skin-order-not-depth-first.gltf");
    harness::gltf_parse(&bytes);
    let clips = gltf::parse(&bytes, "case.gltf", &Default::default()).unwrap();
    let skeleton = clips[0].skeleton();
    let text = bvh::to_string(&clips[0]);
    let again = bvh::parse(text.as_bytes(), "again.bvh", &Default::default()).unwrap();
    assert_eq!(again.skeleton().names(), skeleton.names());
}

// --- pose database -----------------------------------------------------------------------------

/// The tensors of a database file: name to (dtype, shape, bytes).
type Tensors = BTreeMap<String, (Dtype, Vec<usize>, Vec<u8>)>;

/// A small database built from `tests/data/arm_yup_cm.bvh` (3 poses in 3 cells, 20 joints).
fn seed() -> Vec<u8> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/arm_yup_cm.bvh"
    );
    let motion = bvh::read(path, &Default::default()).unwrap();
    let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
    let source = SourceClip::of("arm_yup_cm.bvh", "00".repeat(32), &motion);
    builder.add(0, &motion, source).unwrap();
    archive::to_bytes(&builder.finish().unwrap()).unwrap()
}

/// The seed database with `edit` applied to its header and tensors, written with a valid
/// checksum (so that the checks behind the checksum are reached, as the fuzz harness does).
fn edited(edit: impl FnOnce(&mut Value, &mut Tensors)) -> Vec<u8> {
    let bytes = seed();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
    let mut envelope: Value =
        serde_json::from_str(&meta.metadata().as_ref().unwrap()["posefield"]).unwrap();
    let mut tensors: Tensors = st
        .tensors()
        .into_iter()
        .map(|(n, v)| (n, (v.dtype(), v.shape().to_vec(), v.data().to_vec())))
        .collect();
    edit(&mut envelope["header"], &mut tensors);
    envelope["checksum"] = Value::String("0".repeat(64));
    let views: Vec<(String, TensorView)> = tensors
        .iter()
        .map(|(n, (d, s, b))| (n.clone(), TensorView::new(*d, s.clone(), b).unwrap()))
        .collect();
    let metadata =
        std::collections::HashMap::from([("posefield".to_string(), envelope.to_string())]);
    let file = safetensors::serialize(views, Some(metadata)).unwrap();
    harness::with_valid_checksum(&file).unwrap()
}

/// Loads through the fuzz harness (no panic) and returns the loader's error.
fn load_error(bytes: &[u8]) -> String {
    harness::database_load(bytes);
    archive::from_bytes(bytes, "case.pfdb")
        .unwrap_err()
        .to_string()
}

/// `bytes` are refused with a message that starts with `start`.
fn assert_refused(bytes: &[u8], start: &str) {
    let e = load_error(bytes);
    assert!(e.starts_with(start), "{e}");
}

fn set_cell_keys(tensors: &mut Tensors, keys: &[[i32; 3]]) {
    tensors.get_mut("cell_keys").unwrap().2 = keys
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
}

#[test]
fn edited_seed_loads() {
    let db: PoseDatabase = archive::from_bytes(&edited(|_, _| {}), "case.pfdb").unwrap();
    assert_eq!((db.len(), db.num_cells()), (3, 3));
}

/// Panicked with an i32 overflow in `database.rs` `Grid::new` (the grid's bounding box).
#[test]
fn cell_keys_spanning_the_whole_i32_range() {
    let file = edited(|_, t| set_cell_keys(t, &[[i32::MIN, 0, 0], [0, 0, 0], [i32::MAX, 0, 0]]));
    assert_refused(&file, "case.pfdb: the cell grid spans 4294967296 cells");
}

/// Would have allocated a 4 GB lookup grid for a 5 KB file.
#[test]
fn cell_keys_spanning_a_billion_cells() {
    let file = edited(|_, t| set_cell_keys(t, &[[0, 0, 0], [1, 0, 0], [999, 999, 999]]));
    let e = load_error(&file);
    assert!(e.contains("spans 1000000000 cells"), "{e}");
    assert!(e.contains("at most 16777216 are supported"), "{e}");
}

/// The envelope said format 1 and the header format 8: the file loaded, but saving it wrote
/// format 8, which then refused to load.
#[test]
fn header_format_version_unlike_the_files() {
    let file = edited(|h, _| h["format_version"] = 8.into());
    assert_eq!(
        load_error(&file),
        format!("case.pfdb: corrupted header (format 8 inside a file of format {FORMAT_VERSION})")
    );
}

/// No effector: retrieval indexed an empty array (`candidates`) and `nearest` stepped by 0.
#[test]
fn header_without_effectors() {
    let file = edited(|h, t| {
        h["effectors"] = Value::Array(vec![]);
        for name in ["effectors", "history"] {
            let (_, shape, data) = t.get_mut(name).unwrap();
            shape[1] = 0;
            data.clear();
        }
    });
    assert_eq!(load_error(&file), "case.pfdb: the header names no effector");
}

/// The header's skeleton was once deserialized without being built: a root role outside the
/// joints panicked in `PoseDatabase::new` (model positions), a short offsets array in forward
/// kinematics. A skeleton is now checked as it is read.
#[test]
fn header_with_an_invalid_rig() {
    let corrupted = |file: &[u8], what: &str| {
        let e = load_error(file);
        assert!(
            e.starts_with("case.pfdb: corrupted header (") && e.contains(what),
            "{e}"
        );
    };
    let file = edited(|h, _| h["skeleton"]["roles"]["root"] = 25.into());
    corrupted(&file, "a role names a joint outside the skeleton");
    let file = edited(|h, _| {
        h["skeleton"]["hierarchy"]["offsets"]
            .as_array_mut()
            .unwrap()
            .pop();
    });
    corrupted(&file, "skeleton arrays have different lengths");
}

/// A zero cell size divided by zero in every lookup.
#[test]
fn header_with_invalid_settings() {
    let file = edited(|h, _| h["settings"]["cell_size_cm"] = 0.0.into());
    assert_refused(
        &file,
        "case.pfdb: invalid build settings in the header (setting cell_size_cm must be a positive number, got 0",
    );
}

#[test]
fn a_billion_poses_declared_allocate_nothing_up_front() {
    // Rewrite the safetensors header by hand: a shape the data does not have.
    let bytes = seed();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header = String::from_utf8(bytes[8..8 + n].to_vec()).unwrap();
    let big = header.replacen("\"shape\":[3,20,5]", "\"shape\":[1000000000,20,5]", 1);
    assert_ne!(big, header);
    let mut file = (big.len() as u64).to_le_bytes().to_vec();
    file.extend_from_slice(big.as_bytes());
    file.extend_from_slice(&bytes[8 + n..]);
    assert_refused(&file, "case.pfdb: not a pose database, or truncated");
}

/// A motion stores every joint at every frame, and a joint without channels costs no text, so a
/// 71 KB file of 1,000 `CHANNELS 0` joints over 16,000 one-value frames held 16 million
/// joint-frames (about 1 GB) and took 28 s through the fuzz harness. The reader now bounds
/// joints × frames by the file's size.
#[test]
fn many_static_joints_over_many_frames() {
    let mut text = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n");
    for j in 0..1000 {
        text += &format!("JOINT j{j}\n{{\nOFFSET 0 0 0\nCHANNELS 0\n}}\n");
    }
    text += "}\nMOTION\nFrames: 16000\nFrame Time: 0.1\n";
    text += &"0\n".repeat(16000);
    let start = std::time::Instant::now();
    let result = parse(text.as_bytes());
    let seconds = start.elapsed().as_secs_f64();
    assert!(result.is_err() || seconds < 1.0, "{seconds:.1} s");
    let e = bvh_error(text.as_bytes());
    assert!(e.contains("more than a") && e.contains(":5008:"), "{e}");
}
