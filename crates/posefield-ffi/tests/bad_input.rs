//! Every kind of bad input through the ABI is a status and a message, never a crash, and a
//! failed call changes nothing.

// A test calls the ABI as a C program would: several calls under one stated contract.
#![allow(clippy::multiple_unsafe_ops_per_block)]

mod common;

use std::ptr::{null, null_mut};

use common::*;
use posefield_ffi::*;

#[test]
fn null_handles_and_out_parameters_are_a_status() {
    let mut n = 0;
    // SAFETY: every pointer is null or a local.
    unsafe {
        fails(
            posefield_states_sizes(null(), &mut n, null_mut(), null_mut()),
            PosefieldStatus::NullPointer,
            "states is null",
        );
        fails(
            step_aimed(null_mut(), &[0.0; 3], (&[], 1.0), &[], KEEP, &[]),
            PosefieldStatus::NullPointer,
            "states is null",
        );
        fails(
            posefield_rig_sizes(null(), &mut n, null_mut()),
            PosefieldStatus::NullPointer,
            "rig is null",
        );
        fails(
            posefield_database_pose_count(null(), &mut n),
            PosefieldStatus::NullPointer,
            "db is null",
        );
        fails(
            posefield_database_load(null(), &mut null_mut()),
            PosefieldStatus::NullPointer,
            "path is null",
        );
        fails(
            posefield_database_load(c"x.pfdb".as_ptr(), null_mut()),
            PosefieldStatus::NullPointer,
            "out is null",
        );
        fails(
            posefield_rig_new(null(), null(), null(), &mut null_mut()),
            PosefieldStatus::NullPointer,
            "db is null",
        );
        fails(
            posefield_states_new(null(), null(), null(), 1, 0, &mut null_mut()),
            PosefieldStatus::NullPointer,
            "rig is null",
        );
    }
    // Freeing null is a no-op, as free(NULL) is.
    assert_eq!(posefield_states_free(null_mut()), OK);
    assert_eq!(posefield_rig_free(null_mut()), OK);
}

#[test]
fn freed_and_made_up_handles_are_a_status() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let rig = rig(db, null(), None);
    let one = states(rig, None, 1, 0);
    assert_eq!(posefield_rig_free(rig), OK);
    assert_eq!(sizes(one).0, 1, "states outlive their rig's handle");
    assert_eq!(posefield_states_free(one), OK);
    let mut n = 0;
    // SAFETY: `n` a local; the handles are only looked up.
    unsafe {
        fails(
            posefield_states_sizes(one, &mut n, null_mut(), null_mut()),
            PosefieldStatus::InvalidHandle,
            "freed already",
        );
        fails(
            posefield_rig_sizes(rig, &mut n, null_mut()),
            PosefieldStatus::InvalidHandle,
            "freed already",
        );
        let wrong_kind = db.cast::<PosefieldStates>();
        fails(
            posefield_states_sizes(wrong_kind, &mut n, null_mut(), null_mut()),
            PosefieldStatus::InvalidHandle,
            "is a PosefieldDatabase, not a PosefieldStates",
        );
        let made_up = 0x1234usize as *const PosefieldRig;
        fails(
            posefield_rig_sizes(made_up, &mut n, null_mut()),
            PosefieldStatus::InvalidHandle,
            "never made by posefield",
        );
    }
    fails(
        posefield_states_free(one),
        PosefieldStatus::InvalidHandle,
        "freed already",
    );
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_step_input_of_the_wrong_length_is_a_status_that_says_the_right_one() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let one = one(db);
    let t = [0.0, 100.0, 0.0];
    let status = step_aimed(one, &[0.0; 6], (&[], 1.0), &[], KEEP, &[]);
    let expected = "targets: 6 given, 3 (x, y, z for each of 1 effector(s) of 1 character(s))";
    fails(status, PosefieldStatus::WrongLength, expected);
    let status = step_aimed(one, &t, (&t, 1.0), &[], KEEP, &[]);
    fails(
        status,
        PosefieldStatus::WrongLength,
        "orientations: 3 given",
    );
    let status = step_aimed(one, &t, (&[], 1.0), &t[..2], KEEP, &[]);
    fails(status, PosefieldStatus::WrongLength, "look_at: 2 given");
    let status = step_aimed(one, &t, (&[], 1.0), &[], 1, &t);
    fails(status, PosefieldStatus::WrongLength, "roots: 3 given, 7");
    let status = step_aimed(one, &t, (&[], 1.0), &[], KEEP, &t);
    fails(
        status,
        PosefieldStatus::WrongLength,
        "root_mode is POSEFIELD_ROOT_KEEP",
    );
    let status = step_aimed(one, &t, (&[], 1.0), &[], 7, &[]);
    fails(
        status,
        PosefieldStatus::InvalidArgument,
        "root_mode 7 unknown",
    );
    // SAFETY: each array holds at least as many values as its length says.
    unsafe {
        fails(
            posefield_states_step(one, null(), 3, null(), 0, 1.0, null(), 0, KEEP, null(), 0),
            PosefieldStatus::NullPointer,
            "targets (of length 3) is null",
        );
    }
    assert_eq!(posefield_states_free(one), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_result_buffer_of_the_wrong_length_is_a_status_that_says_the_right_one() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let one = one(db);
    let mut out = [0.0; 4];
    // SAFETY: each array holds at least as many values as its length says.
    unsafe {
        fails(
            posefield_states_rotations(one, 0, out.as_mut_ptr(), 4),
            PosefieldStatus::WrongLength,
            "out: 4 given",
        );
        fails(
            posefield_states_roots(one, ALL, out.as_mut_ptr(), 4),
            PosefieldStatus::WrongLength,
            "7 (x, y, z, qx, qy, qz, qw per state, of 1 state(s))",
        );
        fails(
            posefield_states_rotations(one, 1, out.as_mut_ptr(), 4),
            PosefieldStatus::InvalidArgument,
            "state 1 out of range: the handle holds 1 (0 to 0), or POSEFIELD_ALL_STATES",
        );
        fails(
            posefield_states_transforms(one, 0, 9, out.as_mut_ptr(), 4),
            PosefieldStatus::InvalidArgument,
            "space 9 unknown",
        );
        let mut report = [PosefieldStepReport::default(); 2];
        fails(
            posefield_states_reports(one, ALL, report.as_mut_ptr(), 2),
            PosefieldStatus::WrongLength,
            "out: 2 given, 1 (one per state",
        );
        let mut name = [0 as std::ffi::c_char; 2];
        let rig = rig(db, null(), None);
        fails(
            posefield_rig_effector_name(rig, 0, name.as_mut_ptr(), 2, null_mut()),
            PosefieldStatus::WrongLength,
            "bytes (its NUL included)",
        );
        fails(
            posefield_rig_effector_name(rig, 5, name.as_mut_ptr(), 2, null_mut()),
            PosefieldStatus::InvalidArgument,
            "effector 5 out of range: the rig has 1",
        );
        assert_eq!(posefield_rig_free(rig), OK);
        let misaligned = (out.as_mut_ptr() as usize + 1) as *mut f64;
        fails(
            posefield_states_roots(one, 0, misaligned, 7),
            PosefieldStatus::InvalidArgument,
            "misaligned",
        );
        fails(
            posefield_states_settings_json(one, ALL, null_mut(), 0, null_mut()),
            PosefieldStatus::InvalidArgument,
            "one state's settings: give its index",
        );
    }
    assert_eq!(posefield_states_free(one), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_failed_step_leaves_the_states_as_they_were() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let (once, twice) = (one(db), one(db));
    let hand = effector_positions(once, 0);
    let path = figure_eight(&hand, 12, 1.0);
    let bad: [&[f64]; 4] = [
        &[f64::NAN, 0.0, 0.0],
        &[0.0, f64::INFINITY, 0.0],
        &[1e300, 0.0, 0.0],
        &[0.0; 6],
    ];
    for (f, targets) in path.iter().enumerate() {
        step(once, targets);
        let before = (rotations(twice, 0), root(twice, 0));
        let target = bad[f % bad.len()];
        let status = step_aimed(twice, target, (&[], 1.0), &[], KEEP, &[]);
        assert_ne!(status, OK);
        assert!(!last_error().is_empty());
        assert_eq!(before, (rotations(twice, 0), root(twice, 0)));
        step(twice, targets);
        // The failed step is as if it never was: the next step is the one the other state took.
        assert_eq!(rotations(once, 0), rotations(twice, 0), "frame {f}");
    }
    // A bad root, orientation or orientation weight changes nothing either.
    let before = rotations(twice, 0);
    let nan_root = [0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0, 1.0];
    let not_unit = [0.0, 0.0, 0.0, 3.0];
    let hand_up = [0.0, 0.0, 0.0, 1.0];
    let (t, given) = (&path[0], PosefieldRoot::Given as u32);
    fails(
        step_aimed(twice, t, (&[], 1.0), &[], given, &nan_root),
        PosefieldStatus::InvalidArgument,
        "root rotation must be a finite non-zero quaternion",
    );
    let status = step_aimed(twice, t, (&not_unit, 1.0), &[], KEEP, &[]);
    fails(status, PosefieldStatus::InvalidArgument, "orientation");
    for weight in [f64::NAN, f64::INFINITY, -1.0] {
        for orientations in [&[][..], &hand_up] {
            fails(
                step_aimed(twice, t, (orientations, weight), &[], KEEP, &[]),
                PosefieldStatus::InvalidArgument,
                "orientation_weight must be finite and non-negative",
            );
        }
    }
    // SAFETY: the root holds 7 doubles.
    let status = unsafe { posefield_states_reset(twice, 0, nan_root.as_ptr(), 7) };
    fails(status, PosefieldStatus::InvalidArgument, "root");
    assert_eq!(before, rotations(twice, 0));
    for s in [once, twice] {
        assert_eq!(posefield_states_free(s), OK);
    }
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_setting_given_to_the_wrong_owner_is_a_status_naming_the_right_one() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let mut out = null_mut();
    // SAFETY: NUL-terminated strings; `out` a local.
    unsafe {
        let json = c"{\"max_iterations\": 3, \"full_body\": true}";
        fails(
            posefield_rig_new(db, null(), json.as_ptr(), &mut out),
            PosefieldStatus::InvalidArgument,
            "setting max_iterations is each character's own (give it to posefield_states_new",
        );
        assert!(last_error().contains("a rig's settings are: effector, effectors"));
        let rig = rig(db, null(), None);
        let mut states = null_mut();
        let json = c"{\"full_body\": true}";
        fails(
            posefield_states_new(rig, null(), json.as_ptr(), 2, 0, &mut states),
            PosefieldStatus::InvalidArgument,
            "full_body cannot change per character",
        );
        assert!(states.is_null());
        let two = common::states(rig, None, 2, 0);
        fails(
            posefield_states_set_settings(two, ALL, c"{\"effectors\": []}".as_ptr()),
            PosefieldStatus::InvalidArgument,
            "effectors cannot change per character",
        );
        let json = c"{\"max_iterations\": 0}";
        fails(
            posefield_states_set_settings(two, 1, json.as_ptr()),
            PosefieldStatus::InvalidArgument,
            "max_iterations",
        );
        ok(posefield_states_set_settings(
            two,
            1,
            c"{\"max_iterations\": 3}".as_ptr(),
        ));
        let mut text = vec![0u8; 4096];
        let buf = text.as_mut_ptr().cast();
        ok(posefield_states_settings_json(
            two,
            1,
            buf,
            4096,
            null_mut(),
        ));
        let text = std::ffi::CStr::from_ptr(buf).to_str().unwrap().to_string();
        assert!(text.contains("\"max_iterations\":3") && text.contains("\"effectors\":"));
        assert_eq!(posefield_states_free(two), OK);
        assert_eq!(posefield_rig_free(rig), OK);
    }
    assert!(out.is_null());
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_truncated_or_foreign_database_is_a_status() {
    let bytes = tiny_database();
    let mut db = null_mut();
    // SAFETY: each slice is live; `db` a local.
    unsafe {
        let half = &bytes[..bytes.len() / 2];
        fails(
            posefield_database_from_bytes(half.as_ptr(), half.len(), &mut db),
            PosefieldStatus::Database,
            "truncated or corrupted",
        );
        assert!(db.is_null());
        let text = b"HIERARCHY\n";
        fails(
            posefield_database_from_bytes(text.as_ptr(), text.len(), &mut db),
            PosefieldStatus::Database,
            "not a pose database",
        );
        fails(
            posefield_database_from_bytes(null(), 0, &mut db),
            PosefieldStatus::NullPointer,
            "bytes is null",
        );
        fails(
            posefield_database_load(c"/nonexistent/poses.pfdb".as_ptr(), &mut db),
            PosefieldStatus::Io,
            "/nonexistent/poses.pfdb",
        );
    }
}

#[test]
fn bad_text_settings_and_files_are_a_status() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let mut out = null_mut();
    // SAFETY: NUL-terminated strings; `out` a local.
    unsafe {
        let rig = rig(db, null(), None);
        let new =
            |method: &std::ffi::CStr, json: &std::ffi::CStr, out: &mut *mut PosefieldStates| {
                let method = if method.is_empty() {
                    null()
                } else {
                    method.as_ptr()
                };
                posefield_states_new(rig, method, json.as_ptr(), 1, 0, out)
            };
        fails(
            new(c"fastest", c"{}", &mut out),
            PosefieldStatus::InvalidArgument,
            "method 'fastest' unknown; methods are: apf, dls, nearest",
        );
        fails(
            new(c"", c"[1, 2]", &mut out),
            PosefieldStatus::InvalidArgument,
            "settings_json must be a JSON object",
        );
        fails(
            new(c"", c"{\"max_iteratons\": 3}", &mut out),
            PosefieldStatus::InvalidArgument,
            "unknown solver setting 'max_iteratons'; settings are:",
        );
        fails(
            new(c"", c"{\"radius_cm\": -1}", &mut out),
            PosefieldStatus::InvalidArgument,
            "radius_cm",
        );
        let not_utf8 = [b'a', 0xff, 0];
        fails(
            posefield_states_new(rig, not_utf8.as_ptr().cast(), null(), 1, 0, &mut out),
            PosefieldStatus::InvalidArgument,
            "method is not UTF-8",
        );
        fails(
            posefield_states_new(rig, null(), null(), 0, 0, &mut out),
            PosefieldStatus::InvalidArgument,
            "1 to 1000000 characters, 0 asked for",
        );
        assert_eq!(posefield_rig_free(rig), OK);
        fails(
            posefield_character_load(c"/nonexistent.bvh".as_ptr(), null(), &mut null_mut()),
            PosefieldStatus::Io,
            "/nonexistent.bvh",
        );
        let truncated = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("ffi-truncated.bvh");
        std::fs::write(&truncated, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0").unwrap();
        let path = c(truncated.to_str().unwrap());
        fails(
            posefield_character_load(path.as_ptr(), null(), &mut null_mut()),
            PosefieldStatus::Bvh,
            "ffi-truncated.bvh:",
        );
        fails(
            posefield_character_load(path.as_ptr(), c"{\"roles\": 3}".as_ptr(), &mut null_mut()),
            PosefieldStatus::Rig,
            "mapping file is not valid",
        );
    }
    assert!(out.is_null());
    assert_eq!(posefield_database_free(db), OK);
}

/// An upper body's joint table: hips, spine, neck and head, and `arms` (names of the arms'
/// joints, in pairs with their parent).
fn table(arms: bool) -> (Vec<std::ffi::CString>, Vec<i32>, Vec<f64>) {
    let mut joints = vec![
        ("Hips", -1, [0.0, 100.0, 0.0]),
        ("Spine", 0, [0.0, 10.0, 0.0]),
        ("Chest", 1, [0.0, 15.0, 0.0]),
        ("Neck", 2, [0.0, 20.0, 0.0]),
        ("Head", 3, [0.0, 10.0, 0.0]),
        ("LeftUpLeg", 0, [10.0, -5.0, 0.0]),
        ("LeftLeg", 5, [0.0, -45.0, 0.0]),
        ("LeftFoot", 6, [0.0, -40.0, 0.0]),
        ("RightUpLeg", 0, [-10.0, -5.0, 0.0]),
        ("RightLeg", 8, [0.0, -45.0, 0.0]),
        ("RightFoot", 9, [0.0, -40.0, 0.0]),
    ];
    if arms {
        joints.extend([
            ("RightShoulder", 2, [-5.0, 15.0, 0.0]),
            ("RightArm", 11, [-12.0, 0.0, 0.0]),
            ("RightForeArm", 12, [-28.0, 0.0, 0.0]),
            ("RightHand", 13, [-25.0, 0.0, 0.0]),
        ]);
    }
    let names = joints.iter().map(|j| c(j.0)).collect();
    let parents = joints.iter().map(|j| j.1).collect();
    let offsets = joints.iter().flat_map(|j| j.2).collect();
    (names, parents, offsets)
}

fn from_table(
    names: &[std::ffi::CString],
    parents: &[i32],
    offsets: &[f64],
    units: &std::ffi::CStr,
) -> (PosefieldStatus, *mut PosefieldCharacter) {
    let pointers: Vec<_> = names.iter().map(|n| n.as_ptr()).collect();
    from_pointers(&pointers, parents, offsets, (units, Some(c"y")))
}

/// `posefield_character_from_joints` of names given as pointers (null ones too), in `units`
/// with `up` (None: not given).
fn from_pointers(
    names: &[*const std::ffi::c_char],
    parents: &[i32],
    offsets: &[f64],
    (units, up): (&std::ffi::CStr, Option<&std::ffi::CStr>),
) -> (PosefieldStatus, *mut PosefieldCharacter) {
    let mut out = null_mut();
    // SAFETY: every array holds as many values as its length says; each name is null or a
    // NUL-terminated string (a null one is refused before use).
    let status = unsafe {
        posefield_character_from_joints(
            names.as_ptr(),
            parents.as_ptr(),
            names.len(),
            offsets.as_ptr(),
            offsets.len(),
            units.as_ptr(),
            up.map_or(null(), |u| u.as_ptr()),
            null(),
            &mut out,
        )
    };
    (status, out)
}

#[test]
fn a_character_without_hands_cannot_reach_and_says_so() {
    let bytes = tiny_database();
    let db = database(&bytes);
    let (names, parents, offsets) = table(false);
    let (status, handless) = from_table(&names, &parents, &offsets, c"cm");
    assert_eq!(status, OK, "{}", last_error());
    let mut out = null_mut();
    // SAFETY: live handles; `out` a local.
    let status = unsafe { posefield_rig_new(db, handless, null(), &mut out) };
    fails(status, PosefieldStatus::Rig, "right_hand");
    assert!(out.is_null());
    let (names, parents, offsets) = table(true);
    let (status, armed) = from_table(&names, &parents, &offsets, c"cm");
    assert_eq!(status, OK, "{}", last_error());
    let rig = rig(db, armed, None);
    let mut joint = 0;
    // SAFETY: live handle; `joint` a local.
    let status =
        unsafe { posefield_character_role_joint(armed, c"right_hand".as_ptr(), &mut joint) };
    assert_eq!(status, OK);
    assert_eq!(joint, 14);
    for handle in [handless, armed] {
        assert_eq!(posefield_character_free(handle), OK);
    }
    assert_eq!(posefield_rig_free(rig), OK);
    assert_eq!(posefield_database_free(db), OK);
}

#[test]
fn a_bad_joint_table_is_a_status() {
    let (names, mut parents, offsets) = table(true);
    fails(
        from_table(&names, &parents, &offsets[1..], c"cm").0,
        PosefieldStatus::WrongLength,
        "offsets: 44 given, 3 per joint: 45 expected",
    );
    fails(
        from_table(&names, &parents, &offsets, c"furlongs").0,
        PosefieldStatus::InvalidArgument,
        "furlongs",
    );
    parents[3] = 7;
    fails(
        from_table(&names, &parents, &offsets, c"cm").0,
        PosefieldStatus::InvalidArgument,
        "parents[3] is 7",
    );
    parents[3] = 2;
    let mut nan = offsets.clone();
    nan[4] = f64::NAN;
    fails(
        from_table(&names, &parents, &nan, c"cm").0,
        PosefieldStatus::Rig,
        "non-finite offset",
    );
    let mut twice = names.clone();
    twice[2] = c("Spine");
    fails(
        from_table(&twice, &parents, &offsets, c"cm").0,
        PosefieldStatus::Rig,
        "duplicate joint name 'Spine'",
    );
    assert_eq!((parents.len(), offsets.len()), (15, 45));
    let (status, _) = from_pointers(&[null(); 15], &parents, &offsets, (c"cm", None));
    fails(status, PosefieldStatus::NullPointer, "names[0] is null");
    let pointers: Vec<_> = names.iter().map(|n| n.as_ptr()).collect();
    let (status, _) = from_pointers(&pointers, &parents, &offsets, (c"cm", None));
    fails(status, PosefieldStatus::InvalidArgument, "up not given");
}

#[test]
fn a_status_has_a_name() {
    let name = |s: i32| {
        // SAFETY: the function returns a static NUL-terminated string.
        unsafe { std::ffi::CStr::from_ptr(posefield_status_name(s)) }
            .to_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(
        name(PosefieldStatus::WrongLength as i32),
        "POSEFIELD_STATUS_WRONG_LENGTH"
    );
    assert_eq!(name(99), "POSEFIELD_STATUS_UNKNOWN");
}
