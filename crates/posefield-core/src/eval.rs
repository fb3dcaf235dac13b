//! The evaluation protocol's inner loop (../shared/docs/evaluation-protocol.md): track a clip's
//! own effector with a solver, frame by frame, and measure against the clip.
//!
//! Per clip and frame: the root is set to the clip's root, the target is the clip's effector
//! position, the solver carries its state over from the previous frame (starting from the
//! neutral pose). Poses are compared in the root's space. Pooling over clips is the caller's.

use std::time::Instant;

use glam::{DQuat, DVec3};

use crate::error::{Error, Result};
use crate::math::angle_between;
use crate::motion::Motion;
use crate::pose::{world_from_joints, Space, Transform};
use crate::skeleton::Skeleton;
use crate::solver::Solver;

/// A joint rotating faster than this pops (20° per frame at 30 fps).
pub const POP_DEG_PER_S: f64 = 600.0;

/// Per-frame measurements of one method on one clip.
#[derive(Clone, Debug, Default)]
pub struct ClipTrack {
    /// Effector to target after the frame's solve, cm.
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
    /// The solved local rotations (root space), `frames × joints`.
    pub rotations: Vec<DQuat>,
}

/// Joints whose rotation speed is measured: the body joints below the root (the root's motion
/// is given, not solved).
pub fn speed_joints(skeleton: &Skeleton) -> Vec<usize> {
    let root = skeleton.roles().root;
    skeleton
        .roles()
        .body_joints()
        .into_iter()
        .filter(|&j| j != root)
        .collect()
}

/// Runs the protocol on `motion` for the solver's effector.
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
    let effector = solver.chain().effector;
    let root = skeleton.roles().root;
    let joints = skeleton.len();
    let world = motion.transforms(Space::World);
    solver.reset(None)?;
    let mut track = ClipTrack::default();
    for f in 0..motion.num_frames() {
        let frame = &world[f * joints..(f + 1) * joints];
        let target = frame[effector].translation;
        let start = Instant::now();
        solver.step(target, Some(frame[root]))?;
        track.step_us.push(start.elapsed().as_secs_f64() * 1e6);
        track
            .rotations
            .extend_from_slice(solver.root_space_rotations());
    }
    measure(&mut track, motion, skeleton, effector);
    Ok(track)
}

fn measure(track: &mut ClipTrack, motion: &Motion, skeleton: &Skeleton, effector: usize) {
    let joints = skeleton.len();
    let cm = skeleton.cm_per_unit();
    let body = skeleton.roles().body_joints();
    let upper = skeleton.roles().upper_body_joints();
    let speed = speed_joints(skeleton);
    let truth = motion.transforms(Space::Model);
    let root = skeleton.roles().root;
    let mut translations = skeleton.offsets().to_vec();
    translations[root] = DVec3::ZERO;
    let mut solved = vec![Transform::IDENTITY; joints];
    let pop = POP_DEG_PER_S * motion.frame_time();
    for f in 0..motion.num_frames() {
        let rotations = &track.rotations[f * joints..(f + 1) * joints];
        world_from_joints(skeleton.parents(), rotations, &translations, &mut solved);
        let true_frame = &truth[f * joints..(f + 1) * joints];
        let err = |j: usize| (solved[j].translation - true_frame[j].translation).length() * cm;
        track.effector_error_cm.push(err(effector));
        track
            .mpjpe_cm
            .push(body.iter().map(|&j| err(j)).sum::<f64>() / body.len().max(1) as f64);
        track
            .mpjpe_upper_cm
            .push(upper.iter().map(|&j| err(j)).sum::<f64>() / upper.len().max(1) as f64);
        let (ours, theirs) = if f == 0 {
            (0.0, 0.0)
        } else {
            let prev = &track.rotations[(f - 1) * joints..f * joints];
            let max_change = |a: &[DQuat], b: &[DQuat]| {
                speed
                    .iter()
                    .map(|&j| angle_between(a[j], b[j]).to_degrees())
                    .fold(0.0, f64::max)
            };
            (
                max_change(prev, rotations),
                max_change(motion.frame_rotations(f - 1), motion.frame_rotations(f)),
            )
        };
        track.rot_speed_deg.push(ours);
        track.pops.push(ours > pop);
        track.reference_rot_speed_deg.push(theirs);
        track.reference_pops.push(theirs > pop);
    }
}
