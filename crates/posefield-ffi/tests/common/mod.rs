//! What the ABI's tests share: databases (a tiny one of the repository's test data, and ones of
//! the shared library), a safe face over the calls, and figure-eight targets.

#![allow(dead_code)]

// The core's benches' helpers: paths into ../shared, building a database of clips.
#[path = "../../../posefield-core/benches/common/mod.rs"]
mod library;

use std::ffi::{c_char, CStr, CString};
use std::path::PathBuf;
use std::ptr::{null, null_mut};

use posefield_core::io::library::find_clips;
use posefield_core::offline::{BuildSettings, Builder, SourceClip};
use posefield_core::{archive, io::bvh, settings::Settings};
use posefield_ffi::*;

pub use library::shared_motion;

pub const OK: PosefieldStatus = PosefieldStatus::Ok;
pub const ALL: usize = POSEFIELD_ALL_STATES;
pub const KEEP: u32 = PosefieldRoot::Keep as u32;

pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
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
    Some(archive::to_bytes(&library::build(&clips, settings)).unwrap())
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

#[track_caller]
pub fn ok(status: PosefieldStatus) {
    assert_eq!(status, OK, "{}", last_error());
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
    ok(unsafe { posefield_database_from_bytes(bytes.as_ptr(), bytes.len(), &mut db) });
    db
}

pub fn character(path: &str) -> *mut PosefieldCharacter {
    let (path, mut out) = (c(path), null_mut());
    // SAFETY: a NUL-terminated path, no mapping, `out` a local.
    ok(unsafe { posefield_character_load(path.as_ptr(), null(), &mut out) });
    out
}

/// The rig of `db` on `character` (null: the database's own) with the rig's `settings`.
pub fn rig(
    db: *const PosefieldDatabase,
    character: *const PosefieldCharacter,
    settings: Option<&str>,
) -> *mut PosefieldRig {
    let settings = settings.map(c);
    let mut out = null_mut();
    // SAFETY: a NUL-terminated string (or null), `out` a local.
    ok(unsafe { posefield_rig_new(db, character, optional(&settings), &mut out) });
    out
}

/// `count` apf states on `rig` with the characters' own `settings`, on `threads` threads.
pub fn states(
    rig: *const PosefieldRig,
    settings: Option<&str>,
    count: usize,
    threads: usize,
) -> *mut PosefieldStates {
    let settings = settings.map(c);
    let mut out = null_mut();
    let json = optional(&settings);
    // SAFETY: NUL-terminated strings (or null), `out` a local.
    ok(unsafe { posefield_states_new(rig, c"apf".as_ptr(), json, count, threads, &mut out) });
    out
}

/// One state on the database's own rig, default settings: what a lone solver was. The rig's
/// handle is freed at once (the state keeps what it needs).
pub fn one(db: *const PosefieldDatabase) -> *mut PosefieldStates {
    let rig = rig(db, null(), None);
    let one = states(rig, None, 1, 0);
    ok(posefield_rig_free(rig));
    one
}

/// The handle's states, joints (per state) and effectors (per state).
pub fn sizes(states: *const PosefieldStates) -> (usize, usize, usize) {
    let (mut n, mut j, mut e) = (0, 0, 0);
    // SAFETY: locals.
    ok(unsafe { posefield_states_sizes(states, &mut n, &mut j, &mut e) });
    (n, j, e)
}

/// A result function of the family (`*const states, index, out, len`).
pub type Reader =
    unsafe extern "C" fn(*const PosefieldStates, usize, *mut f64, usize) -> PosefieldStatus;

/// `f`'s numbers (`len` of them) of state `index` (or of all).
pub fn read(f: Reader, states: *const PosefieldStates, index: usize, len: usize) -> Vec<f64> {
    let mut out = vec![0.0; len];
    // SAFETY: `out` holds `len` doubles.
    ok(unsafe { f(states, index, out.as_mut_ptr(), len) });
    out
}

/// The local rotations of state `index` (or of every state).
pub fn rotations(states: *const PosefieldStates, index: usize) -> Vec<f64> {
    let (n, joints, _) = sizes(states);
    let of = if index == ALL { n } else { 1 };
    read(posefield_states_rotations, states, index, 4 * joints * of)
}

/// State `index`'s effectors' positions now.
pub fn effector_positions(states: *const PosefieldStates, index: usize) -> Vec<f64> {
    let (_, _, e) = sizes(states);
    read(posefield_states_effector_positions, states, index, 3 * e)
}

/// State `index`'s root now.
pub fn root(states: *const PosefieldStates, index: usize) -> Vec<f64> {
    read(posefield_states_roots, states, index, 7)
}

/// `posefield_states_step` with slices (empty for none).
pub fn step_aimed(
    states: *mut PosefieldStates,
    targets: &[f64],
    (orientations, weight): (&[f64], f64),
    look_at: &[f64],
    mode: u32,
    roots: &[f64],
) -> PosefieldStatus {
    let (t, o, l, r) = (targets, orientations, look_at, roots);
    // SAFETY: each slice is live and holds as many doubles as its length.
    unsafe {
        posefield_states_step(
            states,
            t.as_ptr(),
            t.len(),
            o.as_ptr(),
            o.len(),
            weight,
            l.as_ptr(),
            l.len(),
            mode,
            r.as_ptr(),
            r.len(),
        )
    }
}

/// One step of every state toward `targets` (each state's in turn), the roots kept.
pub fn step_all(states: *mut PosefieldStates, targets: &[f64]) {
    ok(step_aimed(states, targets, (&[], 1.0), &[], KEEP, &[]));
}

/// One step of a one-state handle toward `targets`, the root kept: its report.
pub fn step(states: *mut PosefieldStates, targets: &[f64]) -> PosefieldStepReport {
    step_all(states, targets);
    report(states, 0)
}

/// State `index`'s last step.
pub fn report(states: *const PosefieldStates, index: usize) -> PosefieldStepReport {
    let mut report = PosefieldStepReport::default();
    // SAFETY: `report` a local.
    ok(unsafe { posefield_states_reports(states, index, &mut report, 1) });
    report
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

pub fn live_handles() -> usize {
    let mut n = 0;
    // SAFETY: `n` a local.
    assert_eq!(unsafe { posefield_live_handles(&mut n) }, OK);
    n
}
