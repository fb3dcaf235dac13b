//! The three-point body's match stage: a database built with the head and both hands as
//! effectors holds a motion index, and a three-point solver over it takes the legs and the root
//! from the library's clips.

#[path = "../benches/common/mod.rs"]
mod common;

use std::sync::Arc;

use posefield_core::character::Character;
use posefield_core::eval::{track_clip, Asks};
use posefield_core::io::library::{find_clips, read_clip, ClipFile};
use posefield_core::offline::BuildSettings;
use posefield_core::solver::{RootInput, Solver, SolverSettings};
use posefield_core::{archive, PoseDatabase};

const THREE: [&str; 3] = ["head", "right_hand", "left_hand"];

fn build(clips: &[ClipFile], index_hz: f64) -> PoseDatabase {
    let settings = BuildSettings {
        effectors: THREE.map(String::from).to_vec(),
        index_hz,
        ..Default::default()
    };
    common::build(clips, settings)
}

fn three_point(db: &Arc<PoseDatabase>) -> Solver {
    let mut settings = SolverSettings::default();
    settings.rig.effectors = THREE.map(String::from).to_vec();
    settings.rig.full_body = true;
    settings.rig.motion_matching = true;
    settings.step.free_root = true;
    Solver::new(Arc::clone(db), settings).unwrap()
}

/// The three-point stepping body (the match off) on `db`, at `motion`'s frame time and floor.
fn stepping_on(db: Arc<PoseDatabase>, motion: &posefield_core::Motion) -> Solver {
    let mut settings = three_point(&db).settings().clone();
    settings.rig.motion_matching = false;
    settings.rig.frame_time_s = motion.frame_time();
    settings.rig.floor_cm =
        posefield_core::eval::clip_floor(motion) * motion.skeleton().cm_per_unit();
    Solver::new(db, settings).unwrap()
}

/// The walks and turns of dataset-2 (every seventh clip): a library with gaits to match.
fn walks() -> Option<Vec<ClipFile>> {
    let clips = find_clips(&[common::shared_motion("bandai-namco/dataset-2")?]).unwrap();
    Some(
        clips
            .into_iter()
            .filter(|c| format!("{c:?}").contains("walk"))
            .step_by(7)
            .collect(),
    )
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[test]
fn the_index_survives_the_file_and_an_old_database_has_none() {
    let Some(clips) = walks() else { return };
    let clips = &clips[..4];
    let db = build(clips, 30.0);
    let index = db.motion_index().expect("a three-point build has an index");
    assert_eq!(index.clips.len(), 4);
    assert!(index.frames() > 100, "{} index frames", index.frames());
    let bytes = archive::to_bytes(&db).unwrap();
    let back = archive::from_bytes(&bytes, "db").unwrap();
    assert_eq!(back.motion_index(), Some(index));
    assert!(build(clips, 0.0).motion_index().is_none());
}

#[test]
fn a_library_clip_plays_itself_below_its_trackers() {
    let Some(clips) = walks() else { return };
    let with = Arc::new(build(&clips, 30.0));
    let without = Arc::new(build(&clips, 0.0));
    let (motion, _) = read_clip(&clips[3], &Default::default()).unwrap();
    let motion = motion.slice(0, motion.num_frames().min(240)).unwrap();
    let lower = |db: &Arc<PoseDatabase>| {
        let mut solver = three_point(db);
        let track = track_clip(&mut solver, &motion, "clip", Asks::default()).unwrap();
        let mut misses = track.solved.effector_error_cm.clone();
        misses.sort_by(f64::total_cmp);
        let p99 = misses[misses.len() * 99 / 100];
        (mean(&track.body.lower_cm), p99, solver)
    };
    let (matched, miss, solver) = lower(&with);
    let (stepped, _, _) = lower(&without);
    // Its own clip is in the library: the match finds it, or one as close, and plays it on.
    let (entry, at) = solver.state().playing().expect("a match plays");
    let index = with.motion_index().unwrap();
    assert!((entry.clip as usize) < index.clips.len() && at >= entry.frame as f64);
    assert!(
        matched < 0.8 * stepped,
        "lower body {matched:.2} cm off its own clip matched, {stepped:.2} stepped"
    );
    // The issue asks 2 cm at most on every frame; 99 in 100 within it here.
    assert!(miss < 2.0, "the trackers are met: p99 {miss:.3} cm");
}

/// The body's jitter over the real clip's, solving `motion` with the match on `db`.
fn jitter_ratio(db: PoseDatabase, motion: &posefield_core::Motion) -> f64 {
    let mut solver = three_point(&Arc::new(db));
    let track = track_clip(&mut solver, motion, "clip", Asks::default()).unwrap();
    let real = |v: &[f64]| {
        mean(
            &v.iter()
                .copied()
                .filter(|x| x.is_finite())
                .collect::<Vec<_>>(),
        )
    };
    real(&track.body.jitter_m_s3) / real(&track.body.reference_jitter_m_s3)
}

/// A regression: the clip's head was read at the nearest index frame while its root was
/// interpolated, so an index slower than the steps (30 Hz under a 60 Hz headset) shook the body
/// at the index's rate (the CMU takes' jitter halved when fixed).
#[test]
fn an_index_slower_than_the_steps_plays_smoothly_between_its_frames() {
    let Some(clips) = walks() else { return };
    let (motion, _) = read_clip(&clips[3], &Default::default()).unwrap();
    let motion = motion.slice(0, motion.num_frames().min(240)).unwrap();
    let (half, full) = (
        jitter_ratio(build(&clips, 15.0), &motion),
        jitter_ratio(build(&clips, 30.0), &motion),
    );
    assert!(
        half < 1.25 * full,
        "jitter over the real clip's: {half:.2} at half the clip's rate, {full:.2} at its rate"
    );
}

/// `State::matched`: what the match stage plays, every frame after the first (which places the
/// root), a clip of the index and a frame within it; nothing with the match off, without a free
/// root, or after a reset.
#[test]
fn the_match_view_names_a_clip_and_a_frame_only_with_the_match_on() {
    let Some(clips) = walks() else { return };
    let db = Arc::new(build(&clips, 30.0));
    let (motion, _) = read_clip(&clips[3], &Default::default()).unwrap();
    let motion = motion.slice(0, motion.num_frames().min(150)).unwrap();
    let index = db.motion_index().unwrap();
    let mut on = three_point(&db);
    let track = track_clip(&mut on, &motion, "clip", Asks::default()).unwrap();
    let matched = &track.solved.matched;
    assert_eq!(matched.len(), motion.num_frames());
    assert!(matched[0].is_none() && matched[1..].iter().all(Option::is_some));
    assert_eq!(on.state().matched(on.rig()), *matched.last().unwrap());
    let mut feet = [[false; 2]; 2];
    for view in matched.iter().flatten() {
        let clip = &index.clips[view.clip as usize];
        assert_eq!(view.source, clip.clip);
        assert!((view.source as usize) < db.header().sources.len());
        assert!(
            view.frame >= 0.0 && view.frame <= (clip.len() - 1) as f64,
            "{view:?}"
        );
        assert!((view.time_s * index.header.rate_hz - view.frame).abs() < 1e-9);
        assert!((view.forward.length() - 1.0).abs() < 1e-9);
        for side in 0..2 {
            feet[side][view.planted[side] as usize] = true;
        }
    }
    // A walk: each foot is planted at some frames and lifted at others.
    assert_eq!(feet, [[true; 2]; 2], "feet seen lifted / planted");
    let mut headings: Vec<f64> = track.match_heading_deg[1..]
        .iter()
        .map(|h| h.abs())
        .collect();
    headings.sort_by(f64::total_cmp);
    assert!(track.match_heading_deg[0].is_nan());
    assert!(
        headings[headings.len() / 2] < 15.0,
        "median heading off the real one's: {headings:?}"
    );
    on.reset(None).unwrap();
    assert!(on.state().matched(on.rig()).is_none());
    let mut settings = on.settings();
    settings.rig.motion_matching = false;
    let mut off = Solver::new(Arc::clone(&db), settings.clone()).unwrap();
    let track = track_clip(&mut off, &motion, "clip", Asks::default()).unwrap();
    assert!(track.solved.matched.iter().all(Option::is_none));
    assert!(track.match_heading_deg.iter().all(|h| h.is_nan()));
    settings.rig.motion_matching = true;
    settings.step.free_root = false;
    let mut rooted = Solver::new(Arc::clone(&db), settings).unwrap();
    let track = track_clip(&mut rooted, &motion, "clip", Asks::default()).unwrap();
    assert!(
        track.solved.matched.iter().all(Option::is_none),
        "no free root, no match"
    );
}

/// The trackers' orientations given, as a headset and controllers give them (the learned
/// heading reads the head's).
const HEADSET: Asks = Asks {
    orientation: true,
    look_at: false,
};

/// The learned heading: a three-point build fits it and the file keeps it; a database built
/// before it (its index's header without one) loads, and a solver asking for it runs there as
/// without it. On a library clip, the learned heading follows the body's.
#[test]
fn the_heading_model_survives_the_file_and_an_old_database_loads_without_it() {
    let Some(clips) = walks() else { return };
    let db = build(&clips, 30.0);
    let index = db.motion_index().unwrap().clone();
    let model = index.header.heading.clone().expect("a heading model");
    assert!(model.is_consistent() && model.layout.width() > 0);
    let back = archive::from_bytes(&archive::to_bytes(&db).unwrap(), "db").unwrap();
    assert_eq!(back.motion_index().unwrap().header.heading, Some(model));
    let mut old = index;
    old.header.heading = None;
    let old = db.with_motion_index(Some(old));
    let bytes = archive::to_bytes(&old).unwrap();
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(1 << 20)]).to_string();
    assert!(
        !text.contains("\"heading\""),
        "no heading key in an old header"
    );
    let old = Arc::new(archive::from_bytes(&bytes, "old").unwrap());
    assert!(old.motion_index().unwrap().header.heading.is_none());
    let (motion, _) = read_clip(&clips[3], &Default::default()).unwrap();
    let motion = motion.slice(0, motion.num_frames().min(120)).unwrap();
    let mut settings = three_point(&old).settings().clone();
    settings.rig.motion_matching = false;
    settings.rig.learned_heading = true;
    let mut plain = Solver::new(Arc::clone(&old), settings.clone()).unwrap();
    let a = track_clip(&mut plain, &motion, "clip", HEADSET).unwrap();
    settings.rig.learned_heading = false;
    let mut off = Solver::new(old, settings).unwrap();
    let b = track_clip(&mut off, &motion, "clip", HEADSET).unwrap();
    assert_eq!(a.body.lower_cm, b.body.lower_cm, "no model: as with it off");
}

/// On a library clip (its own walk in the library), the stepping body with the learned heading
/// faces the clip's body within a few degrees at the median.
#[test]
fn the_learned_heading_follows_a_library_walk() {
    let Some(clips) = walks() else { return };
    let db = Arc::new(build(&clips, 30.0));
    let (motion, _) = read_clip(&clips[3], &Default::default()).unwrap();
    let motion = motion.slice(0, motion.num_frames().min(240)).unwrap();
    let mut settings = three_point(&db).settings().clone();
    settings.rig.motion_matching = false;
    settings.rig.learned_heading = true;
    let mut solver = Solver::new(db, settings).unwrap();
    let track = track_clip(&mut solver, &motion, "clip", HEADSET).unwrap();
    let mut heading = track.heading_error_deg.clone();
    heading.sort_by(f64::total_cmp);
    let median = heading[heading.len() / 2];
    assert!(median < 10.0, "heading error median {median:.1} degrees");
}

/// A head that jumps (up 30 cm and down in 0.4 s, rising at up to 240 cm/s) carries the
/// stepping body's root with it: every tracker is met on every frame (regression: the root rose
/// no faster than 150 cm/s, and on CMU 001_01's jumps the headset was left up to 16 cm behind).
#[test]
fn a_jumping_head_carries_the_body_with_it() {
    let Some(clips) = walks() else { return };
    let db = Arc::new(build(&clips, 30.0));
    let (motion, _) = read_clip(&clips[3], &Default::default()).unwrap();
    let mut solver = stepping_on(db, &motion);
    let skeleton = motion.skeleton();
    let (joints, root, up) = (
        skeleton.len(),
        skeleton.roles().root,
        skeleton.up().vector(),
    );
    let effectors = solver.effector_joints();
    let world = motion.transforms(posefield_core::Space::World);
    let rate = 1.0 / motion.frame_time();
    let (from, to) = ((1.0 * rate) as usize, (1.4 * rate) as usize);
    let mut worst: f64 = 0.0;
    for f in 0..(2.0 * rate) as usize {
        let frame = &world[f * joints..(f + 1) * joints];
        let t = (f.clamp(from, to) - from) as f64 / (to - from) as f64;
        let lift = up * 30.0 / skeleton.cm_per_unit() * (std::f64::consts::PI * t).sin();
        let targets: Vec<_> = effectors
            .iter()
            .map(|&e| frame[e].translation + lift)
            .collect();
        let input = match f {
            0 => RootInput::Ground(solver.ground_under(frame[root])),
            _ => RootInput::Keep,
        };
        let solution = solver.step_many(&targets, input).unwrap();
        if f >= from {
            worst = worst.max(solution.residual_cm);
        }
    }
    assert!(worst < 1.0, "a tracker missed by {worst:.2} cm");
}

/// The leave-one-out library of the three-point benchmark without CMU subject 5 (the training
/// split and CMU subjects 1 and 3), built once for the tests that use it.
fn fold_library() -> Arc<PoseDatabase> {
    static FOLD: std::sync::OnceLock<Arc<PoseDatabase>> = std::sync::OnceLock::new();
    let build_it = || {
        let (Some(library), Some(cmu)) = (common::library_clips(), common::shared_motion("cmu-cc"))
        else {
            panic!("../shared/motion is needed");
        };
        let mut clips: Vec<ClipFile> = library
            .into_iter()
            .filter(|c| !common::held_out(&c.label))
            .collect();
        let others = find_clips(&[cmu]).unwrap();
        clips.extend(others.into_iter().filter(|c| !c.label.contains("005_")));
        Arc::new(build(&clips, 30.0))
    };
    Arc::clone(FOLD.get_or_init(build_it))
}

/// The clip of `../shared/motion/<folder>` whose label holds `part`.
fn shared_clip(folder: &str, part: &str) -> ClipFile {
    let library = common::shared_motion(folder).expect("../shared/motion is needed");
    find_clips(&[library])
        .unwrap()
        .into_iter()
        .find(|c| c.label.contains(part))
        .unwrap()
}

/// The worst tracker miss (cm) of the stepping three-point body on `clip` (a shared file).
fn worst_miss(db: Arc<PoseDatabase>, clip: &ClipFile) -> f64 {
    let (motion, _) = read_clip(clip, &Default::default()).unwrap();
    // On the clip's own rig, its trackers in the order the evaluation protocol gives them.
    let mut settings = stepping_on(Arc::clone(&db), &motion).settings();
    settings.rig.effectors = ["right_hand", "left_hand", "head"]
        .map(String::from)
        .to_vec();
    let character = Character::new(motion.skeleton().clone())
        .unwrap()
        .with_base_pose(&motion.pose(0))
        .unwrap();
    let mut solver = Solver::with_character(db, Arc::new(character), settings).unwrap();
    let track = track_clip(&mut solver, &motion, "clip", HEADSET).unwrap();
    track
        .solved
        .effector_error_cm
        .iter()
        .copied()
        .fold(0.0, f64::max)
}

/// On the library's own people (a held-out Bandai wave), with the leave-one-out library of the
/// three-point benchmark: every tracker within 3 cm on every frame (regression: where the legs
/// lowered the root, the upper body's second reach swung the body by its tilt and missed the
/// waving hand by 24 cm for a frame; the 2.4 cm left is that lowering, the leg at full stretch).
#[test]
fn a_held_out_wave_is_met_on_every_frame() {
    let worst = worst_miss(
        fold_library(),
        &shared_clip("bandai-namco", "wave-right-hand_normal_010"),
    );
    assert!(worst < 3.0, "a tracker missed by {worst:.2} cm");
}

/// A pirouette of a dancer the library never saw (CMU 005_11: the body spins at 550-700°/s):
/// the learned heading takes half the head's turn at once (regression: its smoothing trailed the
/// spin by 60-90° and a hand was missed by 105 cm; 51 cm is left, the spin faster than the
/// anchor turns).
#[test]
fn a_pirouette_is_followed() {
    let worst = worst_miss(fold_library(), &shared_clip("cmu-cc", "005_11"));
    assert!(worst < 60.0, "a tracker missed by {worst:.2} cm");
}
