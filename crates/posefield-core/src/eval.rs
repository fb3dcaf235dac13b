//! The evaluation protocol's inner loop (../shared/docs/evaluation-protocol.md): track a clip's
//! own effectors with a solver, frame by frame, and measure against the clip.
//!
//! Per clip and frame: the root is set to the clip's root (or, in full-body mode, only its point
//! on the floor and its heading are given), the targets are the clip's effector positions, the
//! solver carries its state over from the previous frame (starting from the neutral pose). Poses
//! are compared in the root's space. Pooling over clips is the caller's.

use std::time::Instant;

use glam::{DQuat, DVec3};

use crate::character::heading::{heading_pair, heading_rotation};
use crate::error::{Error, Result};
use crate::math::angle_between;
use crate::motion::Motion;
use crate::pose::{world_from_joints, Space, Transform};
use crate::roles::{Role, Side};
use crate::skeleton::Skeleton;
use crate::solver::{RootInput, Solver};

/// A joint rotating faster than this pops (20° per frame at 30 fps).
pub const POP_DEG_PER_S: f64 = 600.0;

/// A root turning more than this in one frame has flipped, degrees.
pub const ROOT_FLIP_DEG: f64 = 45.0;

/// A true foot moving slower than this along the floor (cm/s) and this close to the floor (cm)
/// is planted.
pub const PLANTED_SPEED_CM_S: f64 = 30.0;
/// See [`PLANTED_SPEED_CM_S`].
pub const PLANTED_HEIGHT_CM: f64 = 12.0;

/// Per-frame measurements of one method on one clip.
#[derive(Clone, Debug, Default)]
pub struct ClipTrack {
    /// Effector to target after the frame's solve, cm: `frames × effectors`.
    pub effector_error_cm: Vec<f64>,
    /// Mean per-joint position error over the body joints, root space, cm.
    pub mpjpe_cm: Vec<f64>,
    /// The same over the upper body.
    pub mpjpe_upper_cm: Vec<f64>,
    /// Largest rotation change of any joint since the previous frame, degrees (0 at frame 0).
    pub rot_speed_deg: Vec<f64>,
    /// Frames where some joint rotated faster than [`POP_DEG_PER_S`].
    pub pops: Vec<bool>,
    /// The clip's own rotation speed per frame, degrees.
    pub reference_rot_speed_deg: Vec<f64>,
    /// The clip's own pops.
    pub reference_pops: Vec<bool>,
    /// Wall time of each frame's solve, microseconds.
    pub step_us: Vec<f64>,
    /// Distance between the solved and the true root, cm (0 when the root is given).
    pub root_error_cm: Vec<f64>,
    /// Frames where the solved root turned more than [`ROOT_FLIP_DEG`] and the true one did not.
    pub root_flips: Vec<bool>,
    /// Per frame and foot (left, right): how far our foot slid along the floor since the
    /// previous frame, cm, where the true foot is planted; NaN where it is not.
    pub foot_skate_cm: Vec<f64>,
    /// The solved local rotations (root space), `frames × joints`.
    pub rotations: Vec<DQuat>,
    /// The solved roots (world).
    pub roots: Vec<Transform>,
}

/// Joints whose rotation speed is measured: the body joints below the root (and the root itself
/// when it is solved).
pub fn speed_joints(skeleton: &Skeleton, with_root: bool) -> Vec<usize> {
    let root = skeleton.roles().root;
    skeleton
        .roles()
        .body_joints()
        .into_iter()
        .filter(|&j| with_root || j != root)
        .collect()
}

/// Runs the protocol on `motion` for the solver's effectors.
pub fn track_clip(solver: &mut Solver, motion: &Motion, label: &str) -> Result<ClipTrack> {
    let db = solver.database().clone();
    let skeleton = db.skeleton();
    if !motion.skeleton().same_rig(skeleton) {
        return Err(Error::Mismatch(format!(
            "{label}: another rig (rig {}) than the pose database's (rig {})",
            motion.skeleton().rig_id(),
            skeleton.rig_id()
        )));
    }
    let effectors = solver.effectors().to_vec();
    let full_body = solver.settings().full_body;
    let root = skeleton.roles().root;
    let joints = skeleton.len();
    let up = skeleton.up().vector();
    let pair = heading_pair(skeleton);
    let floor = solver.settings().floor_cm / skeleton.cm_per_unit();
    let world = motion.transforms(Space::World);
    solver.reset(None)?;
    let mut track = ClipTrack::default();
    let mut targets = vec![DVec3::ZERO; effectors.len()];
    for f in 0..motion.num_frames() {
        let frame = &world[f * joints..(f + 1) * joints];
        for (t, &e) in targets.iter_mut().zip(&effectors) {
            *t = frame[e].translation;
        }
        let input = if full_body {
            let p = frame[root].translation;
            let on_floor = p - up * (p.dot(up) - floor);
            RootInput::Ground(Transform::new(
                heading_rotation(frame, pair, root, up),
                on_floor,
            ))
        } else {
            RootInput::Given(frame[root])
        };
        let start = Instant::now();
        solver.step_many(&targets, input)?;
        track.step_us.push(start.elapsed().as_secs_f64() * 1e6);
        track
            .rotations
            .extend_from_slice(solver.root_space_rotations());
        track.roots.push(solver.root());
    }
    measure(&mut track, motion, &world, skeleton, &effectors, full_body);
    Ok(track)
}

fn measure(
    track: &mut ClipTrack,
    motion: &Motion,
    world: &[Transform],
    skeleton: &Skeleton,
    effectors: &[usize],
    full_body: bool,
) {
    let joints = skeleton.len();
    let cm = skeleton.cm_per_unit();
    let body = skeleton.roles().body_joints();
    let upper = skeleton.roles().upper_body_joints();
    let speed = speed_joints(skeleton, full_body);
    let truth = motion.transforms(Space::Model);
    let root = skeleton.roles().root;
    let up = skeleton.up().vector();
    let mut translations = skeleton.offsets().to_vec();
    translations[root] = DVec3::ZERO;
    let mut solved = vec![Transform::IDENTITY; joints];
    let pop = POP_DEG_PER_S * motion.frame_time();
    let feet: Vec<Option<usize>> = [Side::Left, Side::Right]
        .iter()
        .map(|&s| skeleton.roles().get(Role::Foot(s)))
        .collect();
    let mut previous_feet: Vec<Option<DVec3>> = vec![None; feet.len()];
    let lowest = lowest_foot(world, joints, &feet, up);
    for f in 0..motion.num_frames() {
        let rotations = &track.rotations[f * joints..(f + 1) * joints];
        world_from_joints(skeleton.parents(), rotations, &translations, &mut solved);
        let true_frame = &truth[f * joints..(f + 1) * joints];
        let err = |j: usize| (solved[j].translation - true_frame[j].translation).length() * cm;
        let world_frame = &world[f * joints..(f + 1) * joints];
        let ours_root = track.roots[f];
        for &e in effectors {
            let ours = ours_root.point(solved[e].translation);
            track
                .effector_error_cm
                .push((ours - world_frame[e].translation).length() * cm);
        }
        track
            .mpjpe_cm
            .push(body.iter().map(|&j| err(j)).sum::<f64>() / body.len().max(1) as f64);
        track
            .mpjpe_upper_cm
            .push(upper.iter().map(|&j| err(j)).sum::<f64>() / upper.len().max(1) as f64);
        track
            .root_error_cm
            .push((ours_root.translation - world_frame[root].translation).length() * cm);
        let (ours, theirs, flip) = if f == 0 {
            (0.0, 0.0, false)
        } else {
            let prev = &track.rotations[(f - 1) * joints..f * joints];
            let prev_world = &world[(f - 1) * joints..f * joints];
            let local = |a: &[DQuat], b: &[DQuat]| {
                speed
                    .iter()
                    .filter(|&&j| j != root)
                    .map(|&j| angle_between(a[j], b[j]).to_degrees())
                    .fold(0.0, f64::max)
            };
            let our_root_turn =
                angle_between(track.roots[f - 1].rotation, ours_root.rotation).to_degrees();
            let true_root_turn =
                angle_between(prev_world[root].rotation, world_frame[root].rotation).to_degrees();
            let (mut ours, mut theirs) = (
                local(prev, rotations),
                local(motion.frame_rotations(f - 1), motion.frame_rotations(f)),
            );
            if full_body {
                ours = ours.max(our_root_turn);
                theirs = theirs.max(true_root_turn);
            }
            (
                ours,
                theirs,
                our_root_turn > ROOT_FLIP_DEG && true_root_turn <= ROOT_FLIP_DEG,
            )
        };
        track.rot_speed_deg.push(ours);
        track.pops.push(ours > pop);
        track.reference_rot_speed_deg.push(theirs);
        track.reference_pops.push(theirs > pop);
        track.root_flips.push(flip);
        for (k, foot) in feet.iter().enumerate() {
            let Some(foot) = *foot else {
                track.foot_skate_cm.push(f64::NAN);
                continue;
            };
            let ours = ours_root.point(solved[foot].translation);
            let skate = previous_feet[k]
                .zip(f.checked_sub(1))
                .and_then(|(before, g)| {
                    let true_now = world_frame[foot].translation;
                    let true_before = world[g * joints + foot].translation;
                    let along = |d: DVec3| (d - up * d.dot(up)).length() * cm;
                    let planted = along(true_now - true_before)
                        <= PLANTED_SPEED_CM_S * motion.frame_time()
                        && (true_now.dot(up) - lowest) * cm <= PLANTED_HEIGHT_CM;
                    planted.then(|| along(ours - before))
                });
            track.foot_skate_cm.push(skate.unwrap_or(f64::NAN));
            previous_feet[k] = Some(ours);
        }
    }
}

/// The clip's floor: its lowest foot point (a low percentile, robust to glitches).
fn lowest_foot(world: &[Transform], joints: usize, feet: &[Option<usize>], up: DVec3) -> f64 {
    let mut lows: Vec<f64> = world
        .chunks(joints)
        .filter_map(|frame| {
            feet.iter()
                .flatten()
                .map(|&j| frame[j].translation.dot(up))
                .reduce(f64::min)
        })
        .collect();
    if lows.is_empty() {
        return 0.0;
    }
    lows.sort_by(f64::total_cmp);
    lows[lows.len() / 20]
}

/// Per-frame measurements of one method following a target path with no reference motion (the
/// dragged-target evaluation).
#[derive(Clone, Debug, Default)]
pub struct PathTrack {
    /// Effector to target after each step, cm: `frames × effectors`.
    pub effector_error_cm: Vec<f64>,
    /// Largest joint rotation change since the previous frame, degrees (0 at frame 0).
    pub rot_speed_deg: Vec<f64>,
    /// Frames where some joint rotated faster than [`POP_DEG_PER_S`].
    pub pops: Vec<bool>,
    /// Wall time of each step, microseconds.
    pub step_us: Vec<f64>,
}

/// Follows `targets` (`frames × effectors`, world) with the root held at `root`.
pub fn track_path(solver: &mut Solver, targets: &[DVec3], root: Transform) -> Result<PathTrack> {
    let e = solver.effectors().len();
    let skeleton = solver.database().skeleton().clone();
    let speed = speed_joints(&skeleton, false);
    let pop = POP_DEG_PER_S * solver.settings().frame_time_s;
    solver.reset(None)?;
    let mut track = PathTrack::default();
    let mut previous: Option<Vec<DQuat>> = None;
    for frame in targets.chunks_exact(e.max(1)) {
        let start = Instant::now();
        solver.step_many(frame, RootInput::Given(root))?;
        track.step_us.push(start.elapsed().as_secs_f64() * 1e6);
        track
            .effector_error_cm
            .extend_from_slice(solver.residuals_cm());
        let now = solver.root_space_rotations();
        let change = previous.as_ref().map_or(0.0, |p| {
            speed
                .iter()
                .map(|&j| angle_between(p[j], now[j]).to_degrees())
                .fold(0.0, f64::max)
        });
        track.rot_speed_deg.push(change);
        track.pops.push(change > pop);
        previous = Some(now.to_vec());
    }
    Ok(track)
}
