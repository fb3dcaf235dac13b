//! Forward kinematics against answers worked out by hand on the tiny files in tests/data
//! (see tests/data/make_synthetic.py for how they are laid out).

use glam::DVec3;
use posefield_core::{io::bvh, Motion, Role, Side, Space, Units, UpAxis};

fn data(name: &str) -> String {
    format!("{}/../../tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn load(name: &str) -> Motion {
    bvh::read(data(name), &Default::default()).unwrap()
}

fn world(motion: &Motion, frame: usize, joint: &str) -> DVec3 {
    let j = motion.skeleton().joint(joint).unwrap();
    let p = motion.positions(Space::World);
    p[frame * motion.skeleton().len() + j]
}

fn close(a: DVec3, b: DVec3) {
    assert!((a - b).length() < 1e-9, "{a} != {b}");
}

#[test]
fn yup_cm_three_and_six_channels() {
    for file in ["arm_yup_cm.bvh", "arm_yup_cm_crlf.bvh"] {
        let m = load(file);
        assert_eq!(m.num_frames(), 3);
        assert_eq!(m.skeleton().units(), Units::Cm);
        assert_eq!(m.skeleton().up(), UpAxis::Y);
        // Frame 0: T-pose, hips at (0, 90, 0): positions are summed offsets.
        close(world(&m, 0, "RightHand"), DVec3::new(-75.0, 135.0, 0.0));
        close(world(&m, 0, "Head"), DVec3::new(0.0, 150.0, 0.0));
        close(world(&m, 0, "RightToeBase"), DVec3::new(-10.0, 0.0, 12.0));
        // Frame 1: hips at (10, 90, 5) turned +90 about Y (x -> -z), right arm raised by
        // Zrotation -90: in hips space the hand is at (-20, 100, 0), in world (10, 190, 25).
        close(world(&m, 1, "RightArm"), DVec3::new(10.0, 135.0, 25.0));
        close(world(&m, 1, "RightForeArm"), DVec3::new(10.0, 165.0, 25.0));
        close(world(&m, 1, "RightHand"), DVec3::new(10.0, 190.0, 25.0));
        close(world(&m, 1, "Head"), DVec3::new(10.0, 150.0, 5.0));
        close(world(&m, 1, "LeftHand"), DVec3::new(10.0, 135.0, -70.0));
        // Frame 2: forearm R = Rz(90) Rx(90): the hand bone (-25, 0, 0) maps to (0, -25, 0).
        // (The other order, Rx(90) Rz(90), would put it at (0, 0, -25).)
        close(world(&m, 2, "RightHand"), DVec3::new(-50.0, 110.0, 0.0));
    }
}

#[test]
fn zup_metres_position_channels_on_every_joint() {
    let m = load("arm_zup_m.bvh");
    let s = m.skeleton();
    assert_eq!(s.units(), Units::M);
    assert_eq!(s.up(), UpAxis::Z);
    // The static `root` above the pelvis is not the character root.
    assert_eq!(s.name(s.roles().root), "pelvis");
    close(world(&m, 0, "hand_r"), DVec3::new(-0.75, 0.0, 1.35));
    close(world(&m, 0, "head"), DVec3::new(0.0, 0.0, 1.5));
    close(
        world(&m, 0, "upperarm_twist_01_r"),
        DVec3::new(-0.30, 0.0, 1.35),
    );
    // Frame 1: spine_01's position channels say (0, 0, 0.12), not its offset 0.10; the lower
    // arm turns 90 about Z: the hand bone (-0.25, 0, 0) maps to (0, -0.25, 0).
    close(world(&m, 1, "lowerarm_r"), DVec3::new(-0.50, 0.0, 1.37));
    close(world(&m, 1, "hand_r"), DVec3::new(-0.50, -0.25, 1.37));
    // Frame 2: upper arm X 90 then Z 90, R = Rx(90) Rz(90): (-0.3, 0, 0) -> (0, 0, -0.3).
    close(world(&m, 2, "lowerarm_r"), DVec3::new(-0.20, 0.0, 1.05));
    close(world(&m, 2, "hand_r"), DVec3::new(-0.20, 0.0, 0.80));
    // The twist bone is a helper, kept out of the roles and of the body joints.
    let twist = s.joint("upperarm_twist_01_r").unwrap();
    assert!(s.roles().helpers.contains(&twist));
    assert!(!s.roles().body_joints().contains(&twist));
    assert_eq!(s.roles().get(Role::Shin(Side::Right)), s.find("calf_r"));
    assert_eq!(s.roles().get(Role::Toe(Side::Left)), s.find("ball_l"));
}

#[test]
fn mixamo_inches() {
    let m = load("mixamo_inches.bvh");
    let s = m.skeleton();
    assert_eq!(s.units(), Units::Inches);
    close(
        world(&m, 0, "mixamorig:RightHand"),
        DVec3::new(-75.0, 135.0, 0.0) / 2.54,
    );
    assert_eq!(
        s.roles().get(Role::Hand(Side::Right)),
        s.find("mixamorig:RightHand")
    );
    assert_eq!(s.roles().get(Role::Head), s.find("mixamorig:Head"));
    let top = s.joint("mixamorig:HeadTop_End").unwrap();
    assert!(s.roles().helpers.contains(&top));
    let finger = s.joint("mixamorig:RightHandIndex1").unwrap();
    assert_eq!(s.roles().role_of(finger), None);
    let height = bvh::height_cm(&m).unwrap();
    assert!((150.0..200.0).contains(&height), "{height}");
}

#[test]
fn character_creator_helpers_and_structure() {
    let m = load("cc_base.bvh");
    let s = m.skeleton();
    let roles = s.roles();
    assert_eq!(s.name(roles.root), "CC_Base_Hip");
    let spine: Vec<&str> = roles.spine.iter().map(|&j| s.name(j)).collect();
    assert_eq!(spine, ["CC_Base_Waist", "CC_Base_Spine01"]);
    // Character Creator's only neck joint is called a twist: it still becomes the neck.
    assert_eq!(roles.neck, s.find("CC_Base_NeckTwist01"));
    for helper in ["CC_Base_R_UpperarmTwist01", "CC_Base_R_ElbowShareBone"] {
        assert!(
            roles.helpers.contains(&s.joint(helper).unwrap()),
            "{helper}"
        );
    }
    assert_eq!(
        roles.get(Role::UpperArm(Side::Right)),
        s.find("CC_Base_R_Upperarm")
    );
    close(
        world(&m, 0, "CC_Base_R_Hand"),
        DVec3::new(-75.0, 140.0, 0.0),
    );
}

#[test]
fn model_space_is_the_character_frame_at_the_root() {
    let m = load("arm_yup_cm.bvh");
    let s = m.skeleton();
    let model = m.positions(Space::Model);
    let j = s.joint("RightHand").unwrap();
    // This rig's rest stands up along +y with its left at +x: its character frame is its hips'
    // own axes. Frame 1: hips turned and moved; in their space the hand is at (-20, 100, 0): 20 cm
    // to the character's right (x is its left), 100 up.
    assert!(s.character_frame().angle_between(glam::DQuat::IDENTITY) < 1e-12);
    close(model[s.len() + j], DVec3::new(-20.0, 100.0, 0.0));
    close(model[s.len() + s.roles().root], DVec3::ZERO);
    // A rig whose hips have other axes (Z up, metres) gets the same kind of frame: its head is
    // up, its left hand to its left.
    let z = load("arm_zup_m.bvh");
    let rest = z.skeleton().character_frame();
    let up = rest * z.skeleton().offsets()[z.skeleton().joint("neck_01").unwrap()];
    assert!(up.normalize().y > 0.9, "{up}");
}

#[test]
fn role_mapping_overrides() {
    let mut overrides = posefield_core::RigOverrides::default();
    overrides
        .roles
        .insert("right_hand".into(), "RightForeArm".into());
    overrides.units = Some(Units::Inches);
    overrides.up = Some(UpAxis::Z);
    let m = bvh::read(data("arm_yup_cm.bvh"), &overrides).unwrap();
    let s = m.skeleton();
    assert_eq!(
        s.roles().get(Role::Hand(Side::Right)),
        s.find("RightForeArm")
    );
    assert_eq!(s.units(), Units::Inches);
    assert_eq!(s.up(), UpAxis::Z);
    overrides.roles.insert("right_hand".into(), "Nope".into());
    let err = bvh::read(data("arm_yup_cm.bvh"), &overrides)
        .unwrap_err()
        .to_string();
    assert!(err.contains("'Nope'") && err.contains("RightHand"), "{err}");
}
