//! What every evaluation records of a solver's frames (a clip tracked, a path followed), and
//! the motion figures a solved body and a clip's own frames share.

use std::time::Instant;

use glam::DQuat;

use crate::math::angle_between;
use crate::pose::Transform;
use crate::solver::{MatchView, Solver};

/// A motion's own figures, frame by frame: how fast and how smoothly it turns, and how far it
/// leaves the learned limits.
#[derive(Clone, Debug, Default)]
pub struct MotionFigures {
    /// Largest rotation change of any joint since the previous frame, degrees (0 at frame 0).
    pub rot_speed_deg: Vec<f64>,
    /// Frames where some joint rotated faster than [`POP_DEG_PER_S`](super::POP_DEG_PER_S).
    pub pops: Vec<bool>,
    /// Largest upper-body joint angular acceleration (the angle between consecutive frame-to-frame
    /// local rotation changes), degrees per frame² (0 for the first two frames).
    pub accel_deg: Vec<f64>,
    /// How far the worst joint lies outside the learned limits, degrees (0 inside).
    pub limit_excess_deg: Vec<f64>,
}

impl MotionFigures {
    /// Appends a frame's rotation speed (a pop beyond `pop` degrees) and acceleration.
    pub(super) fn push_motion(&mut self, speed: f64, accel: f64, pop: f64) {
        self.rot_speed_deg.push(speed);
        self.pops.push(speed > pop);
        self.accel_deg.push(accel);
    }
}

/// Per-frame record of one method's solve: the solved poses and what they show.
#[derive(Clone, Debug, Default)]
pub struct Track {
    /// Wall time of each step, microseconds.
    pub step_us: Vec<f64>,
    /// The solved body local rotations (root space), `frames × body joints`.
    pub rotations: Vec<DQuat>,
    /// The solved roots (world).
    pub roots: Vec<Transform>,
    /// Effector to target after each step, cm: `frames × effectors`.
    pub effector_error_cm: Vec<f64>,
    /// The solved motion's figures.
    pub figures: MotionFigures,
    /// Frames where the solved root turned more than [`ROOT_FLIP_DEG`](super::ROOT_FLIP_DEG)
    /// (and, against a clip, the true root did not).
    pub root_flips: Vec<bool>,
    /// Per frame and foot, how far it slid along the floor since the previous frame, cm, where
    /// it should stand (against a clip: where the true foot is planted; on a path: where it was
    /// planted at both frames); NaN elsewhere.
    pub foot_skate_cm: Vec<f64>,
    /// What the match stage played after each step (None where it did not: see
    /// [`State::matched`](crate::solver::State::matched)).
    pub matched: Vec<Option<MatchView>>,
}

impl Track {
    /// Records the step that began at `started`: its time, the solver's pose and root.
    pub(super) fn record(&mut self, solver: &Solver, started: Instant) {
        self.step_us.push(started.elapsed().as_secs_f64() * 1e6);
        self.rotations
            .extend_from_slice(solver.root_space_rotations());
        self.roots.push(solver.root());
        self.matched.push(solver.state().matched(solver.rig()));
    }

    /// Frame `f`'s solved body rotations.
    pub(super) fn pose(&self, f: usize) -> &[DQuat] {
        let b = self.rotations.len() / self.roots.len().max(1);
        &self.rotations[f * b..(f + 1) * b]
    }
}

/// The largest rotation of any of `joints` from frame `a` to frame `b`, degrees.
fn largest_turn_deg(a: &[DQuat], b: &[DQuat], joints: impl Iterator<Item = usize>) -> f64 {
    joints
        .map(|j| angle_between(a[j], b[j]).to_degrees())
        .fold(0.0, f64::max)
}

/// The largest angular acceleration of `joints` over three consecutive frames' local rotations:
/// the angle between the two frame-to-frame changes, degrees.
pub(super) fn acceleration(
    a: &[DQuat],
    b: &[DQuat],
    c: &[DQuat],
    joints: impl Iterator<Item = usize>,
) -> f64 {
    joints
        .map(|j| {
            let first = a[j].conjugate() * b[j];
            let second = b[j].conjugate() * c[j];
            angle_between(first, second).to_degrees()
        })
        .fold(0.0, f64::max)
}

/// Frame `f`'s motion figures of a sequence of poses (`pose(g)`: frame `g`'s local rotations):
/// the largest turn of the `speed` joints since the previous frame (0 at the first) and the
/// largest acceleration of the `upper` joints (0 for the first two frames), degrees.
pub(super) fn motion_at<'a>(
    pose: impl Fn(usize) -> &'a [DQuat],
    f: usize,
    speed: impl Iterator<Item = usize>,
    upper: impl Iterator<Item = usize>,
) -> (f64, f64) {
    let turn = match f {
        0 => 0.0,
        _ => largest_turn_deg(pose(f - 1), pose(f), speed),
    };
    let accel = match f {
        0 | 1 => 0.0,
        _ => acceleration(pose(f - 2), pose(f - 1), pose(f), upper),
    };
    (turn, accel)
}

/// How far a root turned into frame `f` (`root(g)`: frame `g`'s), degrees (0 at the first).
pub(super) fn root_turn_deg(root: impl Fn(usize) -> DQuat, f: usize) -> f64 {
    match f {
        0 => 0.0,
        _ => angle_between(root(f - 1), root(f)).to_degrees(),
    }
}
