//! The dragged-target evaluation's inner loop: a solver follows a target path with no reference
//! motion, the root held (or followed from a real clip's roots).

use std::time::Instant;

use glam::DVec3;

use super::track::{motion_at, root_turn_deg, Track};
use super::{POP_DEG_PER_S, ROOT_FLIP_DEG};
use crate::error::{Error, Result};
use crate::pose::Transform;
use crate::solver::{RootInput, Solver};

/// Follows `targets` (`frames × effectors`, world) with the root at `roots[f]` each frame (one
/// root for all frames, or one per frame). In full-body mode only the roots' ground points and
/// headings are given; with `free_root`, only the first frame's (the character placed there).
pub fn track_path(solver: &mut Solver, targets: &[DVec3], roots: &[Transform]) -> Result<Track> {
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
    let pop = POP_DEG_PER_S * solver.rig().settings().frame_time_s;
    solver.reset(None)?;
    let mut track = Track::default();
    let mut feet_before: Vec<(DVec3, bool)> = Vec::new();
    for (f, frame) in targets.chunks_exact(e).enumerate() {
        let input = root_input(solver, roots[f.min(roots.len() - 1)], f);
        let start = Instant::now();
        solver.step_many(frame, input)?;
        track.record(solver, start);
        feet_before = skate(solver, &feet_before, &mut track.foot_skate_cm);
        track
            .effector_error_cm
            .extend_from_slice(solver.residuals_cm());
        track
            .figures
            .limit_excess_deg
            .push(solver.limit_excess_deg());
        let (change, accel) = motion_at(
            |g| track.pose(g),
            f,
            speed.iter().copied(),
            upper.iter().copied(),
        );
        let turn = root_turn_deg(|g| track.roots[g].rotation, f);
        track.root_flips.push(turn > ROOT_FLIP_DEG);
        track.figures.push_motion(change, accel, pop);
    }
    Ok(track)
}

/// The step's root input for path root `root` at frame `f`: the whole root, its ground point and
/// heading (full body), or, with a free root, those on the first frame only.
fn root_input(solver: &Solver, root: Transform, f: usize) -> RootInput {
    if !solver.rig().settings().full_body {
        return RootInput::Given(root);
    }
    if solver.step_settings().free_root && f > 0 {
        return RootInput::Keep;
    }
    RootInput::Ground(solver.ground_under(root))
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
