//! The dragged-target evaluation's inner loop: a solver follows a target path with no reference
//! motion, the root held (or followed from a real clip's roots).

use std::time::Instant;

use glam::{DQuat, DVec3};

use super::measure::acceleration;
use super::{POP_DEG_PER_S, ROOT_FLIP_DEG};
use crate::error::{Error, Result};
use crate::math::angle_between;
use crate::pose::Transform;
use crate::solver::{RootInput, Solver};

/// Per-frame measurements of one method following a target path.
#[derive(Clone, Debug, Default)]
pub struct PathTrack {
    /// Effector to target after each step, cm: `frames × effectors`.
    pub effector_error_cm: Vec<f64>,
    /// Largest joint rotation change since the previous frame, degrees (0 at frame 0).
    pub rot_speed_deg: Vec<f64>,
    /// Frames where some joint rotated faster than [`POP_DEG_PER_S`].
    pub pops: Vec<bool>,
    /// Largest upper-body joint angular acceleration, degrees per frame² (0 for the first two).
    pub accel_deg: Vec<f64>,
    /// Wall time of each step, microseconds.
    pub step_us: Vec<f64>,
    /// The solved body local rotations (root space), `frames × body joints`.
    pub rotations: Vec<DQuat>,
    /// The solved roots (world).
    pub roots: Vec<Transform>,
    /// How far the solved body's worst joint lies outside the learned limits, degrees.
    pub limit_excess_deg: Vec<f64>,
    /// Frames where the root turned more than [`ROOT_FLIP_DEG`] since the previous one.
    pub root_flips: Vec<bool>,
    /// Per frame and free foot, how far it slid along the floor since the previous frame while
    /// planted at both, cm (NaN where it was not planted at both; none without free feet).
    pub foot_skate_cm: Vec<f64>,
}

/// Follows `targets` (`frames × effectors`, world) with the root at `roots[f]` each frame (one
/// root for all frames, or one per frame). In full-body mode only the roots' ground points and
/// headings are given; with `free_root`, only the first frame's (the character placed there).
pub fn track_path(
    solver: &mut Solver,
    targets: &[DVec3],
    roots: &[Transform],
) -> Result<PathTrack> {
    let e = solver.effectors().len().max(1);
    let frames = targets.len() / e;
    if roots.is_empty() || (roots.len() != 1 && roots.len() != frames) {
        return Err(Error::invalid(format!(
            "{} roots given for {frames} frames: give one, or one per frame",
            roots.len()
        )));
    }
    let skeleton = solver.skeleton().clone();
    let roles = skeleton.roles();
    let speed: Vec<usize> = roles
        .body_joints()
        .into_iter()
        .filter(|&j| j != roles.root)
        .collect();
    let upper = roles.upper_body_joints();
    let pop = POP_DEG_PER_S * solver.settings().frame_time_s;
    solver.reset(None)?;
    let mut track = PathTrack::default();
    let b = skeleton.len();
    let mut feet_before: Vec<(DVec3, bool)> = Vec::new();
    for (f, frame) in targets.chunks_exact(e).enumerate() {
        let input = root_input(solver, roots[f.min(roots.len() - 1)], f);
        let start = Instant::now();
        solver.step_many(frame, input)?;
        track.step_us.push(start.elapsed().as_secs_f64() * 1e6);
        feet_before = skate(solver, &feet_before, &mut track.foot_skate_cm);
        track
            .effector_error_cm
            .extend_from_slice(solver.residuals_cm());
        track
            .rotations
            .extend_from_slice(solver.root_space_rotations());
        track.roots.push(solver.root());
        track.limit_excess_deg.push(solver.limit_excess_deg());
        let at = |g: usize| &track.rotations[g * b..(g + 1) * b];
        let change = if f == 0 {
            0.0
        } else {
            speed
                .iter()
                .map(|&j| angle_between(at(f - 1)[j], at(f)[j]).to_degrees())
                .fold(0.0, f64::max)
        };
        let accel = if f >= 2 {
            acceleration(at(f - 2), at(f - 1), at(f), upper.iter().copied())
        } else {
            0.0
        };
        let turn = match f {
            0 => 0.0,
            _ => angle_between(track.roots[f - 1].rotation, track.roots[f].rotation).to_degrees(),
        };
        track.root_flips.push(turn > ROOT_FLIP_DEG);
        track.rot_speed_deg.push(change);
        track.pops.push(change > pop);
        track.accel_deg.push(accel);
    }
    Ok(track)
}

/// The step's root input for path root `root` at frame `f`: the whole root, its ground point and
/// heading (full body), or, with a free root, those on the first frame only.
fn root_input(solver: &Solver, root: Transform, f: usize) -> RootInput {
    let settings = solver.settings();
    if !settings.full_body {
        return RootInput::Given(root);
    }
    if settings.free_root && f > 0 {
        return RootInput::Keep;
    }
    let skeleton = solver.skeleton();
    let up = skeleton.up().vector();
    let floor = settings.floor_cm / skeleton.cm_per_unit();
    let p = root.translation;
    let heading = solver.character().heading(root.rotation);
    RootInput::Ground(Transform::new(heading, p - up * (p.dot(up) - floor)))
}

/// Appends each free foot's slide along the floor since `before` where it was planted at both
/// frames (NaN elsewhere); returns the feet now.
fn skate(solver: &mut Solver, before: &[(DVec3, bool)], out: &mut Vec<f64>) -> Vec<(DVec3, bool)> {
    let now = solver.feet_now();
    let up = solver.skeleton().up().vector();
    let cm = solver.skeleton().cm_per_unit();
    for (k, &(at, planted)) in now.iter().enumerate() {
        let slide = before
            .get(k)
            .filter(|&&(_, was)| was && planted)
            .map(|&(from, _)| {
                let d = at - from;
                (d - up * d.dot(up)).length() * cm
            });
        out.push(slide.unwrap_or(f64::NAN));
    }
    now
}
