//! A character from a file's bytes (`posefield_character_from_bytes`: what a web page or a game's
//! asset system holds) is the character of the same file read by path, BVH and glTF; bad bytes
//! are a status with a message.

// A test calls the ABI as a C program would: several calls under one stated contract.
#![allow(clippy::multiple_unsafe_ops_per_block)]

mod common;

use std::ptr::{null, null_mut};

use common::*;
use posefield_core::io::{bvh, gltf};
use posefield_ffi::*;

fn from_bytes(bytes: &[u8], name: Option<&str>) -> (PosefieldStatus, *mut PosefieldCharacter) {
    let name = name.map(c);
    let mut out = null_mut();
    // SAFETY: a live slice, a NUL-terminated name (or null), `out` a local.
    let status = unsafe {
        posefield_character_from_bytes(
            bytes.as_ptr(),
            bytes.len(),
            optional(&name),
            null(),
            &mut out,
        )
    };
    (status, out)
}

/// The world transforms after one step of a state of the tiny database on `character`.
fn one_step(db: *const PosefieldDatabase, character: *const PosefieldCharacter) -> Vec<f64> {
    let rig = rig(db, character, None);
    let one = states(rig, None, 1, 0);
    let (_, joints, _) = sizes(one);
    let mut start = effector_positions(one, 0);
    start[1] += 3.0;
    step(one, &start);
    let mut out = vec![0.0; 7 * joints];
    // SAFETY: `out` holds 7 doubles a joint.
    let status = unsafe { posefield_states_transforms(one, 0, 0, out.as_mut_ptr(), out.len()) };
    assert_eq!(status, OK, "{}", last_error());
    for status in [posefield_states_free(one), posefield_rig_free(rig)] {
        assert_eq!(status, OK);
    }
    out
}

#[test]
fn bvh_text_and_glb_bytes_are_the_characters_their_files_are() {
    let db = database(&tiny_database());
    let path = repo("tests/data/arm_yup_cm.bvh");
    let text = std::fs::read(&path).unwrap();
    let by_path = character(path.to_str().unwrap());
    let (status, by_bytes) = from_bytes(&text, Some("arm_yup_cm.bvh"));
    assert_eq!(status, OK, "{}", last_error());
    let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
    assert_eq!(bits(one_step(db, by_path)), bits(one_step(db, by_bytes)));

    let glb = gltf::to_glb(&bvh::read(&path, &Default::default()).unwrap()).unwrap();
    let file = std::env::temp_dir().join(format!("posefield-ffi-bytes-{}.glb", std::process::id()));
    std::fs::write(&file, &glb).unwrap();
    let glb_by_path = character(file.to_str().unwrap());
    // No name: GLB's magic says glTF.
    let (status, glb_by_bytes) = from_bytes(&glb, None);
    assert_eq!(status, OK, "{}", last_error());
    assert_eq!(
        bits(one_step(db, glb_by_path)),
        bits(one_step(db, glb_by_bytes))
    );
    std::fs::remove_file(file).unwrap();
    for c in [by_path, by_bytes, glb_by_path, glb_by_bytes] {
        assert_eq!(posefield_character_free(c), OK);
    }
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn bad_bytes_are_a_status_that_names_the_file() {
    let mut out = null_mut();
    // SAFETY: null bytes, `out` a local.
    let status = unsafe { posefield_character_from_bytes(null(), 4, null(), null(), &mut out) };
    fails(status, PosefieldStatus::NullPointer, "bytes is null");
    let (status, out) = from_bytes(b"HIERARCHY\nROOT Hips\n{", Some("cut.bvh"));
    fails(status, PosefieldStatus::Bvh, "cut.bvh");
    assert!(out.is_null());
    let truncated = std::fs::read(repo("tests/bad_inputs/truncated.glb")).unwrap();
    let (status, _) = from_bytes(&truncated, Some("truncated.glb"));
    fails(status, PosefieldStatus::Gltf, "truncated.glb");
    let json =
        br#"{"asset": {"version": "2.0"}, "nodes": [{"name": "a"}], "scenes": [{"nodes": [0]}]}"#;
    let (status, _) = from_bytes(json, Some("plain.gltf"));
    fails(status, PosefieldStatus::Gltf, "no skin");
}
