//! Pose database: build, retrieval, the file format and its failure modes.

#[path = "../benches/common/mod.rs"]
mod common;

use std::path::PathBuf;

use glam::DVec3;
use posefield_core::io::library::{find_clips, read_clip};
use posefield_core::offline::{BuildSettings, Builder, FORMAT_VERSION};
use posefield_core::settings::Settings;
use posefield_core::{archive, Candidate, Error, PoseDatabase};
use proptest::prelude::*;

/// A database from the first `n` clips of dataset-2 (in the order given).
fn build(clips: &[posefield_core::io::library::ClipFile], settings: BuildSettings) -> PoseDatabase {
    let (first, _) = read_clip(&clips[0], &Default::default()).unwrap();
    let mut builder = Builder::new(settings, first.skeleton()).unwrap();
    let mut sorted = clips.to_vec();
    sorted.sort();
    let batch = clips
        .iter()
        .map(|c| {
            let index = sorted.iter().position(|s| s == c).unwrap() as u32;
            let (m, s) = read_clip(c, &Default::default()).unwrap();
            (index, m, s)
        })
        .collect();
    builder.add_many(batch).unwrap();
    builder.finish().unwrap()
}

fn small_library() -> Option<Vec<posefield_core::io::library::ClipFile>> {
    let dir = common::shared_motion("bandai-namco/dataset-2")?;
    let clips = find_clips(&[dir]).unwrap();
    Some(clips.into_iter().step_by(35).collect())
}

#[test]
fn build_is_deterministic_and_order_independent() {
    let Some(clips) = small_library() else { return };
    let a = archive::to_bytes(&build(&clips, BuildSettings::default())).unwrap();
    let mut reversed = clips.clone();
    reversed.reverse();
    let b = archive::to_bytes(&build(&reversed, BuildSettings::default())).unwrap();
    assert!(a == b, "same inputs, other order: byte-identical");
    let other = BuildSettings {
        seed: 1,
        ..Default::default()
    };
    let c = archive::to_bytes(&build(&clips, other)).unwrap();
    assert!(a != c, "the seed matters");
}

#[test]
fn stored_poses_are_real_library_frames_in_their_cells() {
    let Some(clips) = small_library() else { return };
    let db = build(&clips, BuildSettings::default());
    assert!(
        db.len() > 50 && db.num_cells() > 10,
        "{} poses {} cells",
        db.len(),
        db.num_cells()
    );
    let cell = db.cell_size_cm();
    let a = db.arrays();
    for c in 0..db.num_cells() {
        let key = a.cell_keys[c];
        let (s, e) = (a.cell_starts[c] as usize, a.cell_starts[c + 1] as usize);
        assert!(e - s <= BuildSettings::default().poses_per_cell);
        for p in s..e {
            let eff = db.effector_positions(p)[0];
            let k = (eff / cell).floor();
            assert_eq!([k.x as i32, k.y as i32, k.z as i32], key);
            // The effector stored equals FK of the stored rotations on the default character (a
            // real, consistent pose; the library's rig, so no rescaling).
            let hand = db.character().slot(db.effectors()[0]).unwrap();
            assert!(
                (db.model_positions(p)[hand] - eff).length() < 0.5,
                "pose {p}"
            );
        }
    }
    // The pose comes from the clip and frame it says it does.
    let [clip, frame] = a.origins[0];
    let source = &db.header().sources[clip as usize];
    let found = clips.iter().find(|c| c.label == source.path).unwrap();
    let (m, _) = read_clip(found, &Default::default()).unwrap();
    let q = m.frame_rotations(frame as usize);
    let hand = db.character().slot(db.effectors()[0]).unwrap();
    let hand_parent = db.skeleton().parent(hand).unwrap();
    let stored = db.pose(0).rotations[hand_parent];
    // To within the packing of a stored rotation (0.06°; the twice packed forearm's twice that).
    let angle = posefield_core::math::angle_between(stored, q[hand_parent]).to_degrees();
    assert!(angle < 0.12, "{angle}°");
}

#[test]
fn file_round_trip_and_failure_modes() {
    let Some(clips) = small_library() else { return };
    let db = build(&clips, BuildSettings::default());
    let bytes = archive::to_bytes(&db).unwrap();
    let back = archive::from_bytes(&bytes, "x.pfdb").unwrap();
    assert_eq!(back.header(), db.header());
    assert!(
        archive::to_bytes(&back).unwrap() == bytes,
        "load then save is the identity"
    );
    let saved = std::env::temp_dir().join(format!("posefield-save-{}.pfdb", std::process::id()));
    archive::save(&db, &saved).unwrap();
    let written = std::fs::read(&saved).unwrap();
    std::fs::remove_file(&saved).unwrap();
    assert!(written == bytes, "the streamed file is the same bytes");

    let is_db_error = |r: Result<PoseDatabase, Error>, what: &str| match r {
        Err(Error::Database { path, message }) => {
            assert_eq!(path, "x.pfdb");
            assert!(message.contains(what), "{message} should say {what}");
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("loaded a broken file"),
    };
    is_db_error(
        archive::from_bytes(&bytes[..bytes.len() - 100], "x.pfdb"),
        "truncated",
    );
    let mut flipped = bytes.clone();
    let last = flipped.len() - 10;
    flipped[last] ^= 0x40;
    is_db_error(archive::from_bytes(&flipped, "x.pfdb"), "checksum");
    let text = String::from_utf8_lossy(&bytes[8..200]).into_owned();
    let version = format!(r#"\"format_version\":{FORMAT_VERSION}"#);
    assert!(text.contains(&version), "{text}");
    let version_at =
        |b: &[u8]| find(b, version.as_bytes()).unwrap() + br#"\"format_version\":"#.len();
    let mut bumped = bytes.clone();
    let at = version_at(&bumped);
    bumped[at] = b'9';
    is_db_error(
        archive::from_bytes(&bumped, "x.pfdb"),
        "newer posefield (format 9)",
    );
    let mut old = bytes.clone();
    old[at] = b'1';
    is_db_error(
        archive::from_bytes(&old, "x.pfdb"),
        "older posefield (format 1",
    );
    is_db_error(
        archive::from_bytes(b"hello", "x.pfdb"),
        "not a pose database",
    );
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

fn brute_force(db: &PoseDatabase, target: DVec3, radius: f64) -> Vec<Candidate> {
    (0..db.len())
        .filter_map(|p| {
            let d = db.effector_positions(p)[0].distance(target);
            (d <= radius).then_some(Candidate {
                pose: p as u32,
                distance: d,
            })
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn candidates_are_exactly_the_poses_within_the_radius(
        x in -80.0f64..80.0, y in -60.0f64..100.0, z in -60.0f64..80.0, r in 0.0f64..40.0
    ) {
        let db = test_db();
        let target = DVec3::new(x, y, z);
        let mut got = Vec::new();
        db.candidates(target, r, &mut got);
        let mut got: Vec<u32> = got.iter().map(|c| c.pose).collect();
        got.sort();
        let want: Vec<u32> = brute_force(db, target, r).iter().map(|c| c.pose).collect();
        prop_assert_eq!(got, want);
    }
}

fn test_db() -> &'static PoseDatabase {
    static DB: std::sync::OnceLock<PoseDatabase> = std::sync::OnceLock::new();
    DB.get_or_init(|| match small_library() {
        Some(clips) => build(&clips, BuildSettings::default()),
        None => {
            let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data"));
            build(
                &find_clips(&[data.join("arm_yup_cm.bvh")]).unwrap(),
                BuildSettings::default(),
            )
        }
    })
}

#[test]
fn settings_are_checked() {
    let bad = BuildSettings {
        cell_size_cm: 0.0,
        ..Default::default()
    };
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("setting cell_size_cm must be a positive number"));
    let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data"));
    let clips = find_clips(&[data.join("arm_yup_cm.bvh")]).unwrap();
    let (m, _) = read_clip(&clips[0], &Default::default()).unwrap();
    let s = BuildSettings {
        effectors: vec!["left_pinky".into()],
        ..Default::default()
    };
    let err = Builder::new(s, m.skeleton()).err().unwrap().to_string();
    assert!(
        err.contains("effector 'left_pinky'") && err.contains("right_hand"),
        "{err}"
    );
}

/// A format 3 file (four f32 per rotation; `tests/data/arm_yup_cm_format3.pfdb`, written by the
/// build of before) still reads, and holds the poses a format 4 build of the same clip holds to
/// within what packing a rotation in 40 bits keeps (0.06°); saved, it is a format 4 file that
/// reads back (a regression: it was saved packed under its old version, and refused).
#[test]
fn a_format_3_file_reads_as_a_format_4_build_of_the_same_clip() {
    let data = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data"));
    let old = archive::load(&data.join("arm_yup_cm_format3.pfdb")).unwrap();
    assert_eq!(old.header().format_version, FORMAT_VERSION);
    let resaved = archive::from_bytes(&archive::to_bytes(&old).unwrap(), "old.pfdb").unwrap();
    assert_eq!(resaved.len(), old.len());
    let clips = find_clips(&[data.join("arm_yup_cm.bvh")]).unwrap();
    let new = build(&clips, BuildSettings::default());
    assert_eq!(new.header().format_version, FORMAT_VERSION);
    assert_eq!(old.len(), new.len());
    for p in 0..new.len() {
        for (a, b) in old.rotations(p).iter().zip(new.rotations(p)) {
            let angle = posefield_core::math::angle_between(*a, *b).to_degrees();
            assert!(angle < 0.06, "pose {p}: {angle}°");
        }
    }
    // Packed, a build is what it reads back: the same poses whether saved or not.
    let again = archive::from_bytes(&archive::to_bytes(&new).unwrap(), "x.pfdb").unwrap();
    for p in 0..new.len() {
        assert_eq!(again.rotations(p), new.rotations(p));
    }
}

proptest! {
    /// Packing keeps every unit quaternion to within 0.06° (its sign aside: one rotation).
    #[test]
    fn a_packed_rotation_is_the_rotation(x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, w in -1.0f64..1.0) {
        let q = glam::DQuat::from_xyzw(x, y, z, w);
        prop_assume!(q.length() > 1e-3);
        let q = q.normalize();
        let back = posefield_core::format::unpack_rotation(posefield_core::format::pack_rotation(q));
        let angle = posefield_core::math::angle_between(q, back).to_degrees();
        prop_assert!(angle < 0.06, "{q}: {angle}°");
    }
}

/// A library of two rigs (Bandai clips, then CMU takes): the main rig's characters keep the
/// database's neutral pose, one of the main rig's; a character of the other rig starts from and
/// stands as a pose of its own rig (regression: every character started from the main rig's,
/// and the CMU people were 2.6% worse for it with the three points, the Bandai people 7% with the
/// mix's all-poses neutral).
#[test]
fn each_rig_of_a_mix_has_its_own_neutral_pose() {
    use posefield_core::character::Character;
    use posefield_core::solver::{Solver, SolverSettings};
    use std::sync::Arc;
    let (Some(library), Some(cmu)) = (common::library_clips(), common::shared_motion("cmu-cc"))
    else {
        panic!("../shared/motion is needed");
    };
    let mut clips: Vec<_> = library.into_iter().step_by(15).collect();
    let takes = find_clips(&[cmu]).unwrap();
    let mixed_in: Vec<_> = takes
        .into_iter()
        .filter(|c| c.label.contains("005_0"))
        .collect();
    clips.extend(mixed_in.iter().cloned());
    let db = Arc::new(common::build(&clips, BuildSettings::default()));
    let clip_of = |p: usize| &db.header().sources[db.arrays().origins[p][0] as usize].path;
    assert!(clip_of(db.neutral()).contains("bandai-namco"));
    let neutral_of = |motion: &posefield_core::Motion| {
        let character = Arc::new(Character::new(motion.skeleton().clone()).unwrap());
        let solver =
            Solver::with_character(Arc::clone(&db), character, SolverSettings::default()).unwrap();
        solver.field().neutral
    };
    let (bandai, _) = read_clip(&clips[0], &Default::default()).unwrap();
    assert_eq!(neutral_of(&bandai), db.neutral());
    let (take, _) = read_clip(&mixed_in[0], &Default::default()).unwrap();
    let own = neutral_of(&take);
    assert!(clip_of(own).contains("005_0"), "{}", clip_of(own));
}
