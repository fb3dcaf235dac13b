//! What the ABI's tests share: databases (a tiny one of the repository's test data, and ones of
//! the shared library), a safe face over the calls, and figure-eight targets.

#![allow(dead_code)]

use std::ffi::{c_char, CStr, CString};
use std::path::PathBuf;
use std::ptr::{null, null_mut};

use posefield_core::io::library::{find_clips, read_clip};
use posefield_core::offline::{BuildSettings, Builder, SourceClip};
use posefield_core::{archive, io::bvh, settings::Settings};
use posefield_ffi::*;

pub const OK: PosefieldStatus = PosefieldStatus::Ok;

pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// `../shared/motion/PATH` where it exists; None where it does not (the test skips), except
/// under `POSEFIELD_REQUIRE_SHARED=1` (CI), where a missing library fails the test.
pub fn shared_motion(path: &str) -> Option<PathBuf> {
    let full = repo("../shared/motion").join(path);
    if full.exists() {
        return Some(full);
    }
    if std::env::var("POSEFIELD_REQUIRE_SHARED").as_deref() == Ok("1") {
        panic!(
            "POSEFIELD_REQUIRE_SHARED=1 but {} does not exist",
            full.display()
        );
    }
    eprintln!("{} not found; skipped", full.display());
    None
}

/// A database of one synthetic arm clip (tests/data/arm_yup_cm.bvh), as bytes.
pub fn tiny_database() -> Vec<u8> {
    let motion = bvh::read(repo("tests/data/arm_yup_cm.bvh"), &Default::default()).unwrap();
    let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
    let source = SourceClip::of("arm_yup_cm.bvh", "00".repeat(32), &motion);
    builder.add(0, &motion, source).unwrap();
    archive::to_bytes(&builder.finish().unwrap()).unwrap()
}

/// A database of every `stride`-th clip of the shared library's dataset-2 for `effectors`, as
/// bytes (None where ../shared is missing).
pub fn shared_database(effectors: &[&str], stride: usize) -> Option<Vec<u8>> {
    let library = shared_motion("bandai-namco/dataset-2")?;
    let clips: Vec<_> = find_clips(&[library])
        .unwrap()
        .into_iter()
        .step_by(stride)
        .collect();
    let given = serde_json::json!({ "effectors": effectors });
    let settings = BuildSettings::merged(given.as_object().unwrap()).unwrap();
    let (first, _) = read_clip(&clips[0], &Default::default()).unwrap();
    let mut builder = Builder::new(settings, first.skeleton()).unwrap();
    let batch = clips
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (m, s) = read_clip(c, &Default::default()).unwrap();
            (i as u32, m, s)
        })
        .collect();
    builder.add_many(batch).unwrap();
    Some(archive::to_bytes(&builder.finish().unwrap()).unwrap())
}

/// The calling thread's last error message.
pub fn last_error() -> String {
    let mut needed = 0;
    // SAFETY: a size query (null buffer, length 0), `needed` a local.
    let status = unsafe { posefield_last_error_message(null_mut(), 0, &mut needed) };
    assert_eq!(status, OK);
    let mut buf = vec![0u8; needed];
    // SAFETY: `buf` holds `needed` bytes.
    let status =
        unsafe { posefield_last_error_message(buf.as_mut_ptr().cast(), needed, null_mut()) };
    assert_eq!(status, OK);
    CStr::from_bytes_until_nul(&buf)
        .unwrap()
        .to_str()
        .unwrap()
        .to_string()
}

/// Asserts `status` is `expected` and the message says `says`.
#[track_caller]
pub fn fails(status: PosefieldStatus, expected: PosefieldStatus, says: &str) {
    let message = last_error();
    assert_eq!(status, expected, "{message}");
    assert!(message.contains(says), "'{message}' does not say '{says}'");
}

pub fn c(text: &str) -> CString {
    CString::new(text).unwrap()
}

pub fn optional(text: &Option<CString>) -> *const c_char {
    text.as_ref().map_or(null(), |t| t.as_ptr())
}

pub fn database(bytes: &[u8]) -> *mut PosefieldDatabase {
    let mut db = null_mut();
    // SAFETY: `bytes` is a live slice, `db` a local.
    let status = unsafe { posefield_database_from_bytes(bytes.as_ptr(), bytes.len(), &mut db) };
    assert_eq!(status, OK, "{}", last_error());
    db
}

pub fn character(path: &str) -> *mut PosefieldCharacter {
    let (path, mut out) = (c(path), null_mut());
    // SAFETY: a NUL-terminated path, no mapping, `out` a local.
    let status = unsafe { posefield_character_load(path.as_ptr(), null(), &mut out) };
    assert_eq!(status, OK, "{}", last_error());
    out
}

pub fn solver(
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    settings: Option<&str>,
) -> *mut PosefieldSolver {
    let settings = settings.map(c);
    let mut out = null_mut();
    // SAFETY: NUL-terminated strings (or null), `out` a local.
    let status = unsafe {
        posefield_solver_new(
            db,
            character,
            c"apf".as_ptr(),
            optional(&settings),
            &mut out,
        )
    };
    assert_eq!(status, OK, "{}", last_error());
    out
}

pub fn count(
    f: unsafe extern "C" fn(*const PosefieldSolver, *mut usize) -> PosefieldStatus,
    solver: *const PosefieldSolver,
) -> usize {
    let mut n = 0;
    // SAFETY: `n` a local.
    assert_eq!(unsafe { f(solver, &mut n) }, OK, "{}", last_error());
    n
}

/// `f`'s numbers (`len` of them) from the solver.
pub fn read(
    f: unsafe extern "C" fn(*const PosefieldSolver, *mut f64, usize) -> PosefieldStatus,
    solver: *const PosefieldSolver,
    len: usize,
) -> Vec<f64> {
    let mut out = vec![0.0; len];
    // SAFETY: `out` holds `len` doubles.
    let status = unsafe { f(solver, out.as_mut_ptr(), len) };
    assert_eq!(status, OK, "{}", last_error());
    out
}

pub fn rotations(solver: *const PosefieldSolver) -> Vec<f64> {
    let joints = count(posefield_solver_joint_count, solver);
    read(posefield_solver_rotations, solver, 4 * joints)
}

/// One step toward `targets`, the root kept.
pub fn step(solver: *mut PosefieldSolver, targets: &[f64]) -> PosefieldStepReport {
    let mut report = PosefieldStepReport::default();
    // SAFETY: `targets` is a live slice, `report` a local.
    let status =
        unsafe { posefield_solver_step(solver, targets.as_ptr(), targets.len(), &mut report) };
    assert_eq!(status, OK, "{}", last_error());
    report
}

/// `posefield_solver_step_aimed` with slices (empty for none), the orientation weight 1.
pub fn step_aimed(
    solver: *mut PosefieldSolver,
    targets: &[f64],
    orientations: &[f64],
    look_at: &[f64],
    mode: u32,
    root: &[f64],
) -> PosefieldStatus {
    let (t, o, l, r) = (targets, orientations, look_at, root);
    // SAFETY: each slice is live and holds as many doubles as its length.
    unsafe {
        posefield_solver_step_aimed(
            solver,
            t.as_ptr(),
            t.len(),
            o.as_ptr(),
            o.len(),
            1.0,
            l.as_ptr(),
            l.len(),
            mode,
            r.as_ptr(),
            r.len(),
            null_mut(),
        )
    }
}

/// `frames` frames of targets (3 per effector each): every effector traces a figure-eight 24 cm
/// wide, 16 cm tall about where it starts, in the world's x and y, a phase of its own.
pub fn figure_eight(start: &[f64], frames: usize, cm_per_unit: f64) -> Vec<Vec<f64>> {
    (0..frames)
        .map(|f| {
            let t = std::f64::consts::TAU * f as f64 / frames as f64;
            start
                .chunks_exact(3)
                .enumerate()
                .flat_map(|(k, p)| {
                    let phase = t + k as f64;
                    let dx = 12.0 * phase.sin() / cm_per_unit;
                    let dy = 8.0 * (2.0 * phase).sin() / cm_per_unit;
                    [p[0] + dx, p[1] + dy, p[2]]
                })
                .collect()
        })
        .collect()
}

/// The solver's effectors' positions now.
pub fn effector_positions(solver: *const PosefieldSolver) -> Vec<f64> {
    let e = count(posefield_solver_effector_count, solver);
    read(posefield_solver_effector_positions, solver, 3 * e)
}

pub fn live_handles() -> usize {
    let mut n = 0;
    // SAFETY: `n` a local.
    assert_eq!(unsafe { posefield_live_handles(&mut n) }, OK);
    n
}
