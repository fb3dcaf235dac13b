//! glTF reading and writing: BVH → glTF → motion keeps every joint's world position and local
//! rotation (in glTF's metres and +Y up), glTF → BVH → glTF keeps rotations, and broken files
//! give one clear error each.

use glam::{DQuat, DVec3};
use posefield_core::io::{bvh, gltf};
use posefield_core::math::angle_between;
use posefield_core::{Error, Motion, Space, UpAxis};

fn data(name: &str) -> String {
    format!("{}/../../tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn bvh_clips() -> Vec<(String, Motion)> {
    let dir = data("");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".bvh"))
        .collect();
    names.sort();
    assert!(names.len() >= 4);
    names
        .into_iter()
        .map(|n| {
            let m = bvh::read(data(&n), &Default::default()).unwrap();
            (n, m)
        })
        .collect()
}

/// The rotation taking a rig's up axis to glTF's +Y.
fn to_y_up(up: UpAxis) -> DQuat {
    match up {
        UpAxis::Y => DQuat::IDENTITY,
        UpAxis::Z => DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
    }
}

/// Largest world-position distance (metres) and local-rotation angle (radians) between a rig's
/// motion and its glTF reading.
fn differences(original: &Motion, back: &Motion) -> (f64, f64) {
    let s = original.skeleton();
    let a = to_y_up(s.up());
    let metres = s.cm_per_unit() / 100.0;
    assert_eq!(back.skeleton().names(), s.names());
    assert_eq!(back.skeleton().parents(), s.parents());
    assert_eq!(back.num_frames(), original.num_frames());
    let ours = original.positions(Space::World);
    let theirs = back.positions(Space::World);
    let position = ours
        .iter()
        .zip(&theirs)
        .map(|(p, q)| (a * (metres * *p) - *q).length())
        .fold(0.0, f64::max);
    let rotation = original
        .rotations()
        .iter()
        .zip(back.rotations())
        .map(|(p, q)| angle_between(a * *p * a.conjugate(), *q))
        .fold(0.0, f64::max);
    (position, rotation)
}

#[test]
fn bvh_to_gltf_keeps_world_positions_and_rotations() {
    for (name, m) in bvh_clips() {
        let glb = gltf::to_glb(&m).unwrap();
        let clips = gltf::parse(&glb, &name, &Default::default()).unwrap();
        assert_eq!(clips.len(), 1, "{name}");
        let back = &clips[0];
        let (position, rotation) = differences(&m, back);
        println!("{name}: {position:.2e} m, {rotation:.2e} rad");
        assert!(position < 1e-6, "{name}: world positions {position} m off");
        assert!(
            rotation < 1e-6,
            "{name}: local rotations {rotation} rad off"
        );
        // One frame has no key spacing to tell its frame time by.
        let rate = (back.frame_time() - m.frame_time()).abs() / m.frame_time();
        let frames = m.num_frames();
        assert!(
            frames < 2 || rate < 1e-6,
            "{name}: frame time {} for {}",
            back.frame_time(),
            m.frame_time()
        );
        assert_eq!(back.skeleton().units().name(), "m");
        assert_eq!(back.skeleton().up(), UpAxis::Y);
        assert_eq!(back.skeleton().roles().root, m.skeleton().roles().root);
        assert_eq!(
            back.skeleton()
                .hierarchy()
                .end_sites
                .iter()
                .filter(|e| e.is_some())
                .count(),
            m.skeleton()
                .hierarchy()
                .end_sites
                .iter()
                .filter(|e| e.is_some())
                .count(),
        );
    }
}

#[test]
fn gltf_to_bvh_to_gltf_keeps_rotations() {
    for (name, m) in bvh_clips() {
        let first = gltf::parse(&gltf::to_glb(&m).unwrap(), &name, &Default::default()).unwrap();
        let text = bvh::to_string(&first[0]);
        let via_bvh = bvh::parse(text.as_bytes(), &name, &Default::default()).unwrap();
        let again =
            gltf::parse(&gltf::to_glb(&via_bvh).unwrap(), &name, &Default::default()).unwrap();
        let worst = first[0]
            .rotations()
            .iter()
            .zip(again[0].rotations())
            .map(|(p, q)| angle_between(*p, *q))
            .fold(0.0, f64::max);
        println!("{name}: glTF -> BVH -> glTF rotations within {worst:.2e} rad");
        assert!(worst < 1e-6, "{name}: {worst} rad");
        assert_eq!(again[0].skeleton().names(), first[0].skeleton().names());
    }
}

#[test]
fn several_clips_in_one_file() {
    let m = bvh::read(data("arm_yup_cm.bvh"), &Default::default()).unwrap();
    let short = m.slice(0, 2).unwrap();
    let glb = gltf::clips_to_glb(&[m.clone(), short]).unwrap();
    let clips = gltf::parse(&glb, "two.glb", &Default::default()).unwrap();
    assert_eq!(clips.len(), 2);
    assert_eq!(clips[0].num_frames(), m.num_frames());
    assert_eq!(clips[1].num_frames(), 2);
}

#[test]
fn a_rigged_file_without_animation_is_one_frame_of_its_bind_pose() {
    let m = bvh::read(data("arm_yup_cm.bvh"), &Default::default()).unwrap();
    let empty = m.slice(0, 0).unwrap();
    let clips = gltf::parse(
        &gltf::to_glb(&empty).unwrap(),
        "rig.glb",
        &Default::default(),
    )
    .unwrap();
    assert_eq!(clips.len(), 1);
    assert_eq!(clips[0].num_frames(), 1);
    assert!(clips[0]
        .rotations()
        .iter()
        .all(|q| angle_between(*q, DQuat::IDENTITY) < 1e-9));
    let rest: Vec<DVec3> = m.skeleton().offsets().iter().map(|o| *o * 0.01).collect();
    for (a, b) in clips[0].skeleton().offsets().iter().zip(&rest) {
        assert!((*a - *b).length() < 1e-12);
    }
}

fn gltf_error(bytes: &[u8]) -> String {
    match gltf::parse(bytes, "bad.glb", &Default::default()) {
        Err(e @ Error::Gltf { .. }) => e.to_string(),
        Err(e) => panic!("expected a glTF error, got {e:?}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[test]
fn broken_containers() {
    let m = bvh::read(data("arm_yup_cm.bvh"), &Default::default()).unwrap();
    let glb = gltf::to_glb(&m).unwrap();
    assert!(gltf_error(&glb[..7]).contains("truncated"));
    assert!(gltf_error(&glb[..glb.len() / 2]).contains("truncated"));
    assert!(gltf_error(b"").contains("empty"));
    assert!(gltf_error(b"PK\x03\x04 not a glTF").contains("not a glTF file"));
    let mut version = glb.clone();
    version[4] = 1;
    assert!(gltf_error(&version).contains("GLB version 1"));
    let mut chunk = glb.clone();
    chunk[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(gltf_error(&chunk).contains("wrong chunk length"));
    for message in [gltf_error(&glb[..7]), gltf_error(&chunk)] {
        assert!(
            message.starts_with("bad.glb: ") && !message.contains('\n'),
            "{message}"
        );
    }
}

/// The GLB as glTF JSON whose buffer is the file `uri` in `dir`.
fn with_external_buffer(glb: &[u8], dir: &std::path::Path, uri: &str) -> Vec<u8> {
    let json_length = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut root: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_length]).unwrap();
    let bin = &glb[20 + json_length + 8..];
    std::fs::write(dir.join("clip data.bin"), bin).unwrap();
    root["buffers"][0]["uri"] = serde_json::json!(uri);
    serde_json::to_vec(&root).unwrap()
}

#[test]
fn a_gltf_file_reads_its_buffer_from_beside_it() {
    let dir = std::env::temp_dir().join(format!("posefield-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let m = bvh::read(data("arm_zup_m.bvh"), &Default::default()).unwrap();
    let glb = gltf::to_glb(&m).unwrap();
    let path = dir.join("clip.gltf");
    std::fs::write(&path, with_external_buffer(&glb, &dir, "clip%20data.bin")).unwrap();
    let from_file = gltf::read(&path, &Default::default()).unwrap();
    assert_eq!(
        from_file,
        gltf::parse(&glb, "clip.glb", &Default::default()).unwrap()
    );
    let bytes = std::fs::read(&path).unwrap();
    let err = gltf::parse(&bytes, "clip.gltf", &Default::default()).unwrap_err();
    assert!(
        err.to_string().contains("read the file from its path"),
        "{err}"
    );
    for uri in ["../clip%20data.bin", "/etc/passwd", "file:///etc/passwd"] {
        std::fs::write(&path, with_external_buffer(&glb, &dir, uri)).unwrap();
        let err = gltf::read(&path, &Default::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("only from the glTF file's folder"),
            "{uri}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A GLB file with its JSON changed by `change`.
fn edited(glb: &[u8], change: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let json_length = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut root: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_length]).unwrap();
    change(&mut root);
    let text = serde_json::to_vec(&root).unwrap();
    let padded = text.len().next_multiple_of(4);
    let bin = &glb[20 + json_length..];
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((20 + padded + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(padded as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.resize(20 + padded, b' ');
    out.extend_from_slice(bin);
    out
}

fn arm_glb() -> (Motion, Vec<u8>) {
    let m = bvh::read(data("arm_yup_cm.bvh"), &Default::default()).unwrap();
    let glb = gltf::to_glb(&m).unwrap();
    (m, glb)
}

#[test]
fn non_uniform_scale_is_an_error_naming_the_joint() {
    let (m, glb) = arm_glb();
    let message = gltf_error(&edited(&glb, |r| {
        r["nodes"][1]["scale"] = serde_json::json!([1.0, 2.0, 1.0])
    }));
    let name = m.skeleton().name(1);
    assert!(
        message.contains(&format!("joint '{name}'")) && message.contains("non-uniform scale"),
        "{message}"
    );
}

type Change = Box<dyn FnOnce(&mut serde_json::Value)>;

/// Each broken file gives its own one-line message naming what was expected.
#[test]
fn broken_documents() {
    let (m, glb) = arm_glb();
    let s = m.skeleton();
    let body = s.len() + s.hierarchy().end_sites.iter().flatten().count();
    for (change, expected) in breaks(body) {
        let message = gltf_error(&edited(&glb, change));
        assert!(
            message.starts_with("bad.glb: ") && message.contains(expected),
            "{expected}: {message}"
        );
        assert!(!message.contains('\n'), "{message}");
    }
}

/// Edits that break a document, each with what its error must say; `body` is the first node
/// index past the skin's joints and end sites.
fn breaks(body: usize) -> Vec<(Change, &'static str)> {
    use serde_json::json;
    vec![
        (
            Box::new(|r| r["asset"]["version"] = json!("1.0")),
            "glTF version '1.0'",
        ),
        (
            Box::new(|r| r["extensionsRequired"] = json!(["EXT_meshopt_compression"])),
            "requires extension",
        ),
        (Box::new(|r| r["skins"] = json!([])), "no skin"),
        (
            Box::new(|r| r["skins"][0]["joints"] = json!([])),
            "skin 0 has no joints",
        ),
        (
            Box::new(|r| r["skins"][0]["joints"][1] = json!(0)),
            "lists joint",
        ),
        (
            Box::new(|r| r["skins"][0]["joints"][1] = json!(9999)),
            "out of range",
        ),
        (
            Box::new(|r| r["nodes"][2]["children"] = json!([0])),
            "do not form a tree",
        ),
        (
            Box::new(move |r| r["animations"][0]["channels"][0]["target"]["node"] = json!(body)),
            "not a joint of the skin",
        ),
        (
            Box::new(|r| r["animations"][0]["samplers"][0]["interpolation"] = json!("SMOOTH")),
            "interpolation 'SMOOTH' unknown",
        ),
        (
            Box::new(|r| r["animations"][0]["samplers"][0]["input"] = json!(999)),
            "accessor 999 out of range",
        ),
        (
            Box::new(|r| r["accessors"][0]["componentType"] = json!(5123)),
            "expected FLOAT",
        ),
        (
            Box::new(|r| r["accessors"][0]["count"] = json!(1_000_000)),
            "reads past the end of its buffer",
        ),
        (
            Box::new(|r| r["accessors"][0]["sparse"] = json!({})),
            "sparse",
        ),
        (
            Box::new(|r| r["accessors"][0]["type"] = json!("VEC2")),
            "has type VEC2; expected MAT4",
        ),
        (
            Box::new(|r| r["bufferViews"][0]["byteLength"] = json!(1u64 << 40)),
            "reaches past the end of buffer 0",
        ),
        (
            Box::new(|r| r["buffers"][0]["byteLength"] = json!(1u64 << 40)),
            "declares 1099511627776 bytes",
        ),
        (
            Box::new(|r| r["nodes"][0]["rotation"] = json!([0, 0, 0, 0])),
            "not a unit quaternion",
        ),
        (
            Box::new(|r| r["nodes"][0]["translation"] = json!("up")),
            "the JSON is not valid glTF",
        ),
    ]
}

#[test]
fn step_samplers_read_keyed_frames_exactly() {
    let (m, glb) = arm_glb();
    let linear = gltf::parse(&glb, "a.glb", &Default::default()).unwrap();
    let step = edited(&glb, |r| {
        for s in r["animations"][0]["samplers"].as_array_mut().unwrap() {
            s["interpolation"] = serde_json::json!("STEP");
        }
    });
    assert_eq!(
        gltf::parse(&step, "a.glb", &Default::default()).unwrap(),
        linear
    );
    assert_eq!(linear[0].num_frames(), m.num_frames());
}
