//! What the fuzz targets run on one input, shared with the stable replay test
//! (`crates/posefield-core/tests/fuzz_corpus.rs` includes this file), so that the corpus is
//! replayed through exactly the code that was fuzzed.
//!
//! Results may be `Ok` or `Err`; a panic (a failed assertion below included) is a bug.

// Each fuzz target uses only its half.
#![allow(dead_code)]

use posefield_core::io::{bvh, gltf};
use posefield_core::{archive, Motion, Space};

/// Parses `data` as BVH; on success does what callers do next (world positions, the rig
/// height, writing the file back) and checks that the written file reads back as the same rig.
pub fn bvh_parse(data: &[u8]) {
    let Ok(motion) = bvh::parse(data, "fuzz.bvh", &Default::default()) else {
        return;
    };
    let skeleton = motion.skeleton();
    let positions = motion.positions(Space::World);
    assert_eq!(positions.len(), motion.num_frames() * skeleton.len());
    let _ = bvh::height_cm(&motion);
    let text = bvh::to_string(&motion);
    let again = match bvh::parse(text.as_bytes(), "round-trip.bvh", &Default::default()) {
        Ok(again) => again,
        Err(e) => panic!("a parsed file, written back, does not parse: {e}\n{text}"),
    };
    let (a, b) = (skeleton.hierarchy(), again.skeleton().hierarchy());
    assert_eq!(a.names, b.names, "round trip changed the joint names");
    assert_eq!(a.parents, b.parents, "round trip changed the parents");
    assert_eq!(a.channels, b.channels, "round trip changed the channels");
    assert_eq!(a.offsets, b.offsets, "round trip changed the offsets");
    assert_eq!(motion.num_frames(), again.num_frames());
}

/// Parses `data` as glTF (GLB or JSON); on success does what callers do next with every clip
/// (world positions, the rig height) and checks that it writes as glTF and as BVH, each reading
/// back as the same rig with the same frame count.
pub fn gltf_parse(data: &[u8]) {
    let Ok(clips) = gltf::parse(data, "fuzz.glb", &Default::default()) else {
        return;
    };
    assert!(!clips.is_empty(), "a parsed file gave no clip");
    for motion in &clips {
        let positions = motion.positions(Space::World);
        assert_eq!(
            positions.len(),
            motion.num_frames() * motion.skeleton().len()
        );
        let _ = bvh::height_cm(motion);
        if let Ok(glb) = gltf::to_glb(motion) {
            let again = match gltf::parse(&glb, "round-trip.glb", &Default::default()) {
                Ok(again) => again,
                Err(e) => panic!("a parsed file, written back as glTF, does not parse: {e}"),
            };
            assert_eq!(
                again.len(),
                1,
                "one motion written gave {} clips",
                again.len()
            );
            assert_same_rig(motion, &again[0]);
        }
        let text = bvh::to_string(motion);
        match bvh::parse(text.as_bytes(), "round-trip.bvh", &Default::default()) {
            Ok(again) => assert_same_rig(motion, &again),
            Err(e) => panic!("a parsed glTF file, written as BVH, does not parse: {e}\n{text}"),
        }
    }
}

fn assert_same_rig(a: &Motion, b: &Motion) {
    let (sa, sb) = (a.skeleton(), b.skeleton());
    assert_eq!(sa.names(), sb.names(), "round trip changed the joint names");
    assert_eq!(sa.parents(), sb.parents(), "round trip changed the parents");
    assert_eq!(
        a.num_frames(),
        b.num_frames(),
        "round trip changed the frame count"
    );
}

/// Loads `data` as a pose database and uses it; then, since a fuzzer cannot forge a blake3
/// checksum, loads it once more with the checksum corrected so that every check behind the
/// checksum is reached too.
pub fn database_load(data: &[u8]) {
    let _ = load_and_use(data);
    if let Some(fixed) = with_valid_checksum(data) {
        if let Err(e) = load_and_use(&fixed) {
            assert!(
                !e.to_string().contains("checksum mismatch"),
                "the checksum fix-up no longer matches archive.rs: {e}"
            );
        }
    }
}

/// Loads a database, queries it the way the solver does and checks that saving it gives a file
/// that loads again.
fn load_and_use(bytes: &[u8]) -> posefield_core::Result<()> {
    let db = archive::from_bytes(bytes, "fuzz.pfdb")?;
    let neutral = db.neutral();
    let _ = db.pose(neutral);
    let _ = db.model_positions(neutral);
    let target = db.effector_positions(neutral)[0];
    for e in 0..db.effectors().len() {
        let _ = db.effector_history(neutral, e);
    }
    let mut found = Vec::new();
    db.candidates(target, db.cell_size_cm(), &mut found);
    let _ = db.nearest(target);
    // What a solver does with it: retarget it onto its default character, then step.
    let db = std::sync::Arc::new(db);
    let mut solver = posefield_core::solver::Solver::new(
        db.clone(),
        posefield_core::solver::SolverSettings::default(),
    )?;
    let hand = solver.effector_position();
    solver.step(hand, None)?;
    let saved = archive::to_bytes(&db).expect("a loaded database must save");
    if let Err(e) = archive::from_bytes(&saved, "saved.pfdb") {
        panic!("a loaded database, saved, does not load: {e}");
    }
    Ok(())
}

#[derive(serde::Deserialize)]
struct Envelope<'a> {
    checksum: String,
    #[serde(borrow)]
    header: &'a serde_json::value::RawValue,
}

/// `data` with the checksum in its `posefield` metadata replaced by the right one (the same
/// blake3 over header text and tensors that `archive.rs` computes), or `None` where it is right
/// already or there is no 64-character checksum to replace.
pub fn with_valid_checksum(data: &[u8]) -> Option<Vec<u8>> {
    const KEY: &[u8] = br#"checksum\":\""#;
    let (stored, sum) = checksums(data)?;
    if stored == sum {
        return None;
    }
    let at = data.windows(KEY.len()).position(|w| w == KEY)? + KEY.len();
    let mut fixed = data.to_vec();
    fixed.get_mut(at..at + 64)?.copy_from_slice(sum.as_bytes());
    // Only where the replaced bytes were the checksum that the loader reads.
    let (stored, sum) = checksums(&fixed)?;
    (stored == sum).then_some(fixed)
}

/// The checksum a database file states and the one its contents have.
fn checksums(data: &[u8]) -> Option<(String, String)> {
    let st = safetensors::SafeTensors::deserialize(data).ok()?;
    let (_, meta) = safetensors::SafeTensors::read_metadata(data).ok()?;
    let text = meta.metadata().as_ref()?.get("posefield")?;
    let envelope: Envelope = serde_json::from_str(text).ok()?;
    let mut tensors = st.tensors();
    tensors.sort_by(|a, b| a.0.cmp(&b.0));
    let mut h = blake3::Hasher::new();
    h.update(envelope.header.get().as_bytes());
    for (name, view) in &tensors {
        h.update(name.as_bytes());
        h.update(format!("{:?}{:?}", view.dtype(), view.shape()).as_bytes());
        h.update(&(view.data().len() as u64).to_le_bytes());
        h.update(view.data());
    }
    Some((envelope.checksum, h.finalize().to_hex().to_string()))
}
