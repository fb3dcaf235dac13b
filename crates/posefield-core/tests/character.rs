//! The character frame, canonical orientations and retargeting: round trips, bone directions
//! carried across rigs, random rigs.

#[path = "../benches/common/mod.rs"]
mod common;

use glam::{DQuat, DVec3};
use posefield_core::character::{Character, Slot};
use posefield_core::io::bvh;
use posefield_core::math::{angle_between, Axis};
use posefield_core::pose::{world_from_joints, Transform};
use posefield_core::LimbPart;
use posefield_core::{roles, Motion, Side, Skeleton, Space, Units, UpAxis};
use posefield_core::{Channel, Hierarchy};
use proptest::prelude::*;

fn data(name: &str) -> Motion {
    let path = format!("{}/../../tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    bvh::read(path, &Default::default()).unwrap()
}

fn shared(path: &str) -> Option<Motion> {
    common::shared_motion(path).map(|full| bvh::read(full, &Default::default()).unwrap())
}

/// Root-space positions of every joint of `character`'s rig for local rotations `local`.
fn model_positions(character: &Character, local: &[DQuat]) -> Vec<DVec3> {
    let s = character.skeleton();
    let mut t = vec![Transform::IDENTITY; s.len()];
    world_from_joints(s.parents(), local, s.offsets(), &mut t);
    let root = t[s.roles().root].inverse();
    t.iter().map(|x| root.point(x.translation)).collect()
}

/// Each present slot's bone direction in the character frame: from the joint to its next slot.
fn bone_directions(character: &Character, local: &[DQuat]) -> Vec<(Slot, DVec3)> {
    let p = model_positions(character, local);
    Slot::ALL
        .iter()
        .filter_map(|&slot| {
            let j = character.slot(slot)?;
            let next = character.slot(slot.child()?)?;
            let d = character.frame() * (p[next] - p[j]);
            Some((slot, d.normalize()))
        })
        .collect()
}

fn full_from_body(character: &Character, body: &[DQuat]) -> Vec<DQuat> {
    character.full_pose(body, Transform::IDENTITY).0
}

#[test]
fn the_character_frame_is_left_up_forward_on_both_shared_rigs() {
    // Both rest poses are "pencils" (every bone along one axis), yet the frame comes out right:
    // on a walking clip the body moves along its forward axis, and its up axis points up.
    for (path, walk) in [
        ("bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh", true),
        ("cmu-cc/003_01.bvh", true),
    ] {
        let Some(m) = shared(path) else { return };
        let c = Character::new(m.skeleton().clone()).unwrap();
        let world = m.transforms(Space::World);
        let (j, root) = (m.skeleton().len(), m.skeleton().roles().root);
        let at = |f: usize| c.world_from_character(world[f * j + root]);
        let (first, last) = (at(0), at(m.num_frames() - 1));
        let up = m.skeleton().up().vector();
        assert!((first.rotation * DVec3::Y).dot(up) > 0.9, "{path}: up");
        if walk {
            let travel = last.translation - first.translation;
            let travel = (travel - up * travel.dot(up)).normalize();
            let forward = first.rotation * DVec3::Z;
            let forward = (forward - up * forward.dot(up)).normalize();
            assert!(
                travel.dot(forward) > 0.8,
                "{path}: walks along {forward}, not {travel}"
            );
        }
    }
}

#[test]
fn canonical_orientations_round_trip_on_every_test_rig() {
    for name in [
        "arm_yup_cm.bvh",
        "arm_zup_m.bvh",
        "mixamo_inches.bvh",
        "cc_base.bvh",
    ] {
        let m = data(name);
        let c = Character::new(m.skeleton().clone()).unwrap();
        let mut body = vec![DQuat::IDENTITY; c.body().skeleton().len()];
        for f in 0..m.num_frames() {
            let canonical = c.canonical(m.frame_rotations(f));
            c.body_rotations(&canonical, &mut body);
            let back = c.canonical_of_body(&body);
            for (a, b) in canonical.iter().zip(&back) {
                assert!(a.dot(*b).abs() > 1.0 - 1e-12, "{name} frame {f}");
            }
        }
    }
}

#[test]
fn bones_point_the_same_way_on_another_rig() {
    let (Some(bandai), Some(cmu)) = (
        shared("bandai-namco/dataset-2/dataset-2_wave-right-hand_normal_001.bvh"),
        shared("cmu-cc/005_02.bvh"),
    ) else {
        return;
    };
    let source = Character::new(bandai.skeleton().clone()).unwrap();
    let target = Character::new(cmu.skeleton().clone()).unwrap();
    let mut body = vec![DQuat::IDENTITY; target.body().skeleton().len()];
    let mut back = vec![DQuat::IDENTITY; source.body().skeleton().len()];
    for f in (0..bandai.num_frames()).step_by(7) {
        let local = bandai.frame_rotations(f);
        let canonical = source.canonical(local);
        target.body_rotations(&canonical, &mut body);
        let on_target = full_from_body(&target, &body);
        let ours = bone_directions(&source, local);
        let theirs = bone_directions(&target, &on_target);
        for ((slot, a), (_, b)) in ours.iter().zip(&theirs) {
            assert!(a.dot(*b) > 1.0 - 1e-9, "frame {f} {slot:?}: {a} vs {b}");
        }
        // And back: the Bandai-Namco body joints' rotations, exactly.
        source.body_rotations(&target.canonical(&on_target), &mut back);
        let again = full_from_body(&source, &back);
        for j in bandai.skeleton().roles().body_joints() {
            if j != bandai.skeleton().roles().root {
                let angle = angle_between(local[j], again[j]);
                assert!(angle < 1e-9, "frame {f} joint {j}: {angle}");
            }
        }
    }
}

#[test]
fn the_body_keeps_only_the_root_the_slots_and_their_links() {
    let m = data("cc_base.bvh");
    let c = Character::new(m.skeleton().clone()).unwrap();
    let body = c.body().skeleton();
    assert_eq!(body.roles().root, 0);
    assert!(body.len() < m.skeleton().len());
    for slot in Slot::ALL {
        assert_eq!(
            c.slot(slot).map(|j| m.skeleton().name(j)),
            c.body().slot(slot).map(|b| body.name(b)),
            "{slot:?}"
        );
    }
    assert_eq!(
        c.slot(Slot::Limb(LimbPart::Hand, Side::Right))
            .map(|j| m.skeleton().name(j)),
        Some("CC_Base_R_Hand")
    );
}

/// A random humanoid: a chain of `spine` joints, a neck and head, two arms (clavicle, upper arm,
/// forearm, hand) and two legs (thigh, shin, foot, toe), with random bone lengths and directions
/// (every rest pose a different "pencil" or splay), and an extra static joint above the root.
fn random_rig(spine: usize, lengths: &[f64], dirs: &[DVec3], up: UpAxis) -> Skeleton {
    let mut h = Hierarchy::default();
    let mut at = 0;
    let mut add = |name: String, parent: Option<usize>, h: &mut Hierarchy| {
        let offset = dirs[at % dirs.len()].normalize() * lengths[at % lengths.len()];
        at += 1;
        h.names.push(name);
        h.parents.push(parent);
        h.offsets.push(if parent.is_some() {
            offset
        } else {
            DVec3::ZERO
        });
        h.channels.push(vec![
            Channel::Rotation(Axis::Z),
            Channel::Rotation(Axis::X),
            Channel::Rotation(Axis::Y),
        ]);
        h.end_sites.push(None);
        h.len() - 1
    };
    let top = add("Reference".into(), None, &mut h);
    let hips = add("Hips".into(), Some(top), &mut h);
    let mut chest = hips;
    for k in 0..spine {
        chest = add(format!("Spine{k}"), Some(chest), &mut h);
    }
    let neck = add("Neck".into(), Some(chest), &mut h);
    add("Head".into(), Some(neck), &mut h);
    for side in ["Left", "Right"] {
        let mut j = add(format!("{side}Shoulder"), Some(chest), &mut h);
        for part in ["Arm", "ForeArm", "Hand"] {
            j = add(format!("{side}{part}"), Some(j), &mut h);
        }
        let mut j = add(format!("{side}UpLeg"), Some(hips), &mut h);
        for part in ["Leg", "Foot", "ToeBase"] {
            j = add(format!("{side}{part}"), Some(j), &mut h);
        }
    }
    // Thighs either side of the hips, the spine above them: what makes the frame.
    let across = dirs[0].cross(dirs[1]).normalize();
    let (l, r) = (
        h.names.iter().position(|n| n == "LeftUpLeg").unwrap(),
        h.names.iter().position(|n| n == "RightUpLeg").unwrap(),
    );
    h.offsets[l] = across * 9.0;
    h.offsets[r] = -across * 9.0;
    let roles = roles::detect(&h, &Default::default()).unwrap();
    Skeleton::new(h, Units::Cm, up, roles).unwrap()
}

fn random_quat(v: [f64; 4]) -> DQuat {
    let q = DQuat::from_xyzw(v[0], v[1], v[2], v[3] + 0.1);
    q.normalize()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Rig A -> rig B -> rig A returns A's body rotations (random rigs: spine lengths 1 to 4,
    /// random rest directions and bone lengths), and on B every bone points as on A.
    #[test]
    fn retargeting_round_trips_on_random_rigs(
        spine_a in 1usize..5,
        spine_b in 1usize..5,
        lengths in prop::collection::vec(2.0f64..40.0, 8),
        dirs in prop::collection::vec(prop::array::uniform3(-1.0f64..1.0), 6),
        pose in prop::collection::vec(prop::array::uniform4(-1.0f64..1.0), 40),
    ) {
        let dirs: Vec<DVec3> = dirs.iter().map(|d| DVec3::from_array(*d) + DVec3::new(0.01, 0.02, 0.03)).collect();
        prop_assume!(dirs.iter().all(|d| d.length() > 0.1));
        prop_assume!(dirs[0].normalize().cross(dirs[1].normalize()).length() > 0.1);
        let a = Character::new(random_rig(spine_a, &lengths, &dirs, UpAxis::Y));
        let b = Character::new(random_rig(spine_b, &lengths[3..], &dirs[2..], UpAxis::Z));
        let (Ok(a), Ok(b)) = (a, b) else { return Ok(()) };
        let local: Vec<DQuat> = (0..a.skeleton().len()).map(|j| random_quat(pose[j % pose.len()])).collect();
        let mut on_b = vec![DQuat::IDENTITY; b.body().skeleton().len()];
        b.body_rotations(&a.canonical(&local), &mut on_b);
        let b_full = full_from_body(&b, &on_b);
        for ((slot, x), (_, y)) in bone_directions(&a, &local).iter().zip(&bone_directions(&b, &b_full)) {
            prop_assert!(x.dot(*y) > 1.0 - 1e-9, "{:?}: {} vs {}", slot, x, y);
        }
        let mut back = vec![DQuat::IDENTITY; a.body().skeleton().len()];
        a.body_rotations(&b.canonical(&b_full), &mut back);
        let again = full_from_body(&a, &back);
        // Every slot's canonical orientation comes back where B tells A's lower spine from its
        // chest; so do the body joints' own rotations where no spine joint of A was
        // interpolated (a spine of one or two joints).
        prop_assume!(spine_b >= spine_a.min(2));
        for (x, y) in a.canonical(&local).iter().zip(&a.canonical(&again)) {
            prop_assert!(angle_between(*x, *y) < 1e-9);
        }
        if spine_a <= 2 {
            for j in a.skeleton().roles().body_joints() {
                if j != a.skeleton().roles().root {
                    prop_assert!(angle_between(local[j], again[j]) < 1e-9, "joint {}", j);
                }
            }
        }
    }
}
