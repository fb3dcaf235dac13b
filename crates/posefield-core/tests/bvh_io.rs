//! BVH reading and writing: round trips, and one clear error per kind of bad input.

#[path = "../benches/common/mod.rs"]
mod common;

use glam::{DQuat, DVec3};
use posefield_core::io::bvh;
use posefield_core::math::angle_between;
use posefield_core::{Error, Motion};
use proptest::prelude::*;

fn data(name: &str) -> String {
    format!("{}/../../tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn shared_clip(name: &str) -> Option<std::path::PathBuf> {
    common::shared_motion(&format!("bandai-namco/{name}"))
}

/// Write then read gives the same motion: offsets and translations exactly, rotations to 1e-4°.
fn assert_round_trip(m: &Motion) {
    let text = bvh::to_string(m);
    let back = bvh::parse(text.as_bytes(), "round-trip", &Default::default()).unwrap();
    assert_eq!(back.skeleton().names(), m.skeleton().names());
    assert_eq!(back.skeleton().parents(), m.skeleton().parents());
    assert_eq!(back.skeleton().offsets(), m.skeleton().offsets());
    assert_eq!(
        back.skeleton().hierarchy().end_sites,
        m.skeleton().hierarchy().end_sites
    );
    assert_eq!(back.num_frames(), m.num_frames());
    assert_eq!(back.frame_time(), m.frame_time());
    assert_eq!(back.translations(), m.translations());
    let worst = m
        .rotations()
        .iter()
        .zip(back.rotations())
        .map(|(a, b)| angle_between(*a, *b).to_degrees())
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "rotation off by {worst} degrees");
}

#[test]
fn synthetic_files_round_trip() {
    for name in [
        "arm_yup_cm.bvh",
        "arm_yup_cm_crlf.bvh",
        "arm_zup_m.bvh",
        "mixamo_inches.bvh",
        "cc_base.bvh",
    ] {
        let m = bvh::read(data(name), &Default::default()).unwrap();
        assert_round_trip(&m);
    }
}

#[test]
fn real_clip_round_trips() {
    let Some(path) = shared_clip("dataset-1/dataset-1_dance-short_normal_001.bvh") else {
        return;
    };
    let m = bvh::read(path, &Default::default()).unwrap();
    assert!(m.num_frames() > 100);
    assert_round_trip(&m);
}

#[test]
fn written_curves_do_not_jump() {
    // A joint turning steadily past 180 degrees keeps increasing angles in the file.
    let m = bvh::read(data("arm_yup_cm.bvh"), &Default::default()).unwrap();
    let s = m.skeleton().clone();
    let spin: Vec<_> = (0..40)
        .map(|f| {
            let mut pose = m.pose(0);
            pose.rotations[1] = DQuat::from_rotation_y((f as f64 * 10.0).to_radians());
            pose
        })
        .collect();
    let motion = Motion::from_poses(s, 1.0 / 30.0, &spin).unwrap();
    let text = bvh::to_string(&motion);
    let spine_y: Vec<f64> = text
        .lines()
        .skip_while(|l| !l.starts_with("Frame Time"))
        .skip(1)
        .map(|l| l.split_whitespace().nth(8).unwrap().parse().unwrap())
        .collect();
    for pair in spine_y.windows(2) {
        assert!((pair[1] - pair[0] - 10.0).abs() < 1e-3, "{pair:?}");
    }
    assert_round_trip(&motion);
}

fn parse_err(text: &str) -> (usize, String) {
    match bvh::parse(text.as_bytes(), "bad.bvh", &Default::default()) {
        Err(Error::Bvh {
            file,
            line,
            message,
        }) => {
            assert_eq!(file, "bad.bvh");
            (line, message)
        }
        other => panic!("expected a BVH error, got {other:?}"),
    }
}

const GOOD: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Chest\n  {\n    OFFSET 0 50 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n0 91 0 0 0 0 0 0 0\n";

#[test]
fn the_good_file_parses() {
    let m = bvh::parse(GOOD.as_bytes(), "good.bvh", &Default::default()).unwrap();
    assert_eq!(m.num_frames(), 2);
}

/// Edits of the good file that break it: (replace, with, error line, message). One edit a line.
#[rustfmt::skip]
const BAD_EDITS: &[(&str, &str, usize, &str)] = &[
    ("0 91 0 0 0 0 0 0 0", "0 91 0 0 0 0 0 0", 20, "expected 9 values"),
    ("0 91 0 0 0", "0 91 abc 0 0", 20, "expected a number, found 'abc'"),
    ("Frames: 2", "Frames: 3", 20, "file ends after 2 frames, but 'Frames:' declares 3"),
    ("JOINT Chest", "JOINT Hips", 6, "duplicate joint name 'Hips'"),
    ("Xrotation Yrotation\n    End", "Wrotation Yrotation\n    End", 9, "unknown channel 'Wrotation'"),
    ("MOTION", "MOTIONS", 16, "found 'MOTIONS'"),
    ("0 90 0 0", "0 nan 0 0", 19, "not finite"),
    ("0.033333", "0", 18, "frame time must be a positive"),
    ("0.033333", "-1", 18, "frame time must be a positive"),
    ("CHANNELS 3", "CHANNELS 7", 9, "channel count from 0 to 6"),
    ("Frames: 2", "Frames: two", 17, "whole number of frames"),
    ("OFFSET 0 50 0", "OFFSET 0 50", 9, "found 'CHANNELS'"),
];

#[test]
fn each_bad_input_gets_one_clear_error() {
    let mut cases: Vec<(String, usize, &str)> = vec![
        (String::new(), 1, "the file is empty"),
        (GOOD[..60].to_string(), 5, "file ends"),
        (
            GOOD.split("MOTION").next().unwrap().to_string(),
            16,
            "expected 'MOTION'",
        ),
        (
            GOOD.to_string() + "1 2 3 4 5 6 7 8 9\n",
            21,
            "more frame data",
        ),
    ];
    for &(from, to, line, expected) in BAD_EDITS {
        assert!(GOOD.contains(from), "{from:?} is not in the good file");
        cases.push((GOOD.replace(from, to), line, expected));
    }
    for (text, line, expected) in cases {
        let (got_line, message) = parse_err(&text);
        assert!(
            message.contains(expected),
            "{message:?} should contain {expected:?}"
        );
        assert_eq!(got_line, line, "{message}");
        assert!(!message.contains('\n'), "one line: {message}");
    }
}

#[test]
fn huge_declared_counts_do_not_allocate_up_front() {
    let text = GOOD.replace("Frames: 2", "Frames: 1000000000000");
    let (_, message) = parse_err(&text);
    assert!(message.contains("file ends after 2 frames"), "{message}");
}

/// A BVH text of one frame of a chain of `depth` joints, each 1 unit above its parent.
fn chain_of_joints(depth: usize) -> String {
    let mut text = String::from(
        "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n",
    );
    for i in 1..depth {
        text.push_str(&format!(
            "JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ));
    }
    text.push_str(&"}\n".repeat(depth));
    text.push_str(&format!(
        "MOTION\nFrames: 1\nFrame Time: 0.1\n{}\n",
        vec!["0"; 3 * depth].join(" ")
    ));
    text
}

#[test]
fn deep_hierarchies_do_not_overflow() {
    let depth = 250;
    let text = chain_of_joints(depth);
    let m = bvh::parse(text.as_bytes(), "deep.bvh", &Default::default()).unwrap();
    let p = m.positions(posefield_core::Space::World);
    assert!((p[depth - 1] - DVec3::new(0.0, (depth - 1) as f64, 0.0)).length() < 1e-9);
    assert_round_trip(&m);
}

#[test]
fn a_thousand_deep_hierarchy_is_refused_clearly() {
    let depth = 1000;
    let text = chain_of_joints(depth);
    let err = bvh::parse(text.as_bytes(), "deep.bvh", &Default::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("deep.bvh: the hierarchy is more than 256 joints deep"),
        "{err}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn random_rotations_round_trip(angles in proptest::collection::vec(-720.0f64..720.0, 18)) {
        let m = bvh::parse(GOOD.as_bytes(), "p.bvh", &Default::default()).unwrap();
        let mut poses = vec![m.pose(0), m.pose(1)];
        for (i, pose) in poses.iter_mut().enumerate() {
            for (j, q) in pose.rotations.iter_mut().enumerate() {
                let a = &angles[(i * 2 + j) * 3..(i * 2 + j) * 3 + 3];
                *q = posefield_core::math::quat_from_euler(
                    &[posefield_core::math::Axis::Y, posefield_core::math::Axis::X, posefield_core::math::Axis::Z], a);
            }
        }
        let motion = Motion::from_poses(m.skeleton().clone(), m.frame_time(), &poses).unwrap();
        assert_round_trip(&motion);
    }
}
