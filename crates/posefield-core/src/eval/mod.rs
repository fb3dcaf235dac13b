//! The evaluation protocol's inner loop (docs/evaluation.md): track a clip's own effectors with a
//! solver, frame by frame, and measure against the clip.
//!
//! Per clip and frame: the root is set to the clip's root (or, in full-body mode, only its point
//! on the floor and its heading are given), the targets are the clip's effector positions, the
//! solver carries its state over from the previous frame (starting from the neutral pose). The
//! clip's own rig is the character (the database retargeted onto it). Poses are compared in the
//! root's space. Pooling over clips is the caller's.

mod body;
mod measure;
mod natural;
mod path;
mod track;

use std::time::Instant;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::motion::Motion;
use crate::pose::{Space, Transform};
use crate::roles::{LimbPart, Side};
use crate::solver::{Aims, RootInput, Solver};

pub use body::{BodyFigures, TrackedJoint};
pub use natural::{PoseReference, UpperBody, FLOOR_GROUPS};
pub use path::track_path;
pub use track::{MotionFigures, Track};

/// A joint rotating faster than this pops (20° per frame at 30 fps).
pub const POP_DEG_PER_S: f64 = 600.0;

/// A root turning more than this in one frame has flipped, degrees.
pub const ROOT_FLIP_DEG: f64 = 45.0;

/// A true foot moving slower than this along the floor (cm/s) and this close to the floor (cm)
/// is planted.
pub const PLANTED_SPEED_CM_S: f64 = 30.0;
/// See [`PLANTED_SPEED_CM_S`].
pub const PLANTED_HEIGHT_CM: f64 = 12.0;

/// Frames at a clip's start left out of the acceleration figures (the solver's first steps
/// leave the neutral pose).
pub const ACCEL_SKIP_FRAMES: usize = 10;

/// Per-frame measurements of one method on one clip.
#[derive(Clone, Debug, Default)]
pub struct ClipTrack {
    /// The solve: its poses, effector errors (against the clip's own effectors) and motion.
    pub solved: Track,
    /// The clip's own motion figures.
    pub reference: MotionFigures,
    /// Mean per-joint position error over the body joints, root space, cm.
    pub mpjpe_cm: Vec<f64>,
    /// The same over the upper body.
    pub mpjpe_upper_cm: Vec<f64>,
    /// Distance between the solved and the true root, cm (0 when the root is given).
    pub root_error_cm: Vec<f64>,
    /// Angle between the solved and the true root's heading, degrees (0 when it is given).
    pub heading_error_deg: Vec<f64>,
    /// Per frame, the lowest point of the solved body (any joint) below the clip's floor, cm
    /// (0 when nothing is below it).
    pub below_floor_cm: Vec<f64>,
    /// With [`Asks::orientation`]: the largest angle between an effector and the clip's own
    /// orientation of it, degrees, per frame.
    pub orientation_error_deg: Vec<f64>,
    /// With [`Asks::look_at`]: the angle between the gaze and the direction to the look-at
    /// point, degrees, per frame.
    pub look_at_error_deg: Vec<f64>,
    /// The learned trackers' figures of the body in the world (the three-point protocol's).
    pub body: BodyFigures,
    /// The heading the match stage gave the body against the true root's, degrees about up
    /// (positive: turned the way up's right-hand rule turns); NaN at a frame without a match.
    pub match_heading_deg: Vec<f64>,
}

/// What the protocol asks of the solver beyond the effectors' positions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Asks {
    /// The targets carry the clip's own effector orientations.
    pub orientation: bool,
    /// The head looks at a point 1 m along the clip's own head's forward axis.
    pub look_at: bool,
}

/// How far along the true gaze the protocol's look-at point lies, cm.
pub const LOOK_AT_DISTANCE_CM: f64 = 100.0;

/// The clip's floor along its up axis, rig units: its feet's low point (a low percentile,
/// robust to glitches); 0 for a rig without feet.
pub fn clip_floor(motion: &Motion) -> f64 {
    let s = motion.skeleton();
    let roles = s.roles();
    let feet: Vec<usize> = [Side::Left, Side::Right]
        .into_iter()
        .flat_map(|side| [LimbPart::Foot, LimbPart::Toe].map(|p| roles.limb(side).get(p)))
        .flatten()
        .collect();
    let up = s.up().vector();
    let world = motion.positions(Space::World);
    let mut lows: Vec<f64> = world
        .chunks(s.len())
        .filter_map(|frame| feet.iter().map(|&j| frame[j].dot(up)).reduce(f64::min))
        .collect();
    if lows.is_empty() {
        return 0.0;
    }
    lows.sort_by(f64::total_cmp);
    lows[lows.len() / 20]
}

/// Runs the protocol on `motion` (a clip of the solver's character) for the solver's
/// effectors, asking `asks` too. In full-body mode the root's point on the floor (at the
/// solver's `floor_cm`) and its heading are given (with `free_root`, on the first frame only);
/// otherwise the whole root.
pub fn track_clip(
    solver: &mut Solver,
    motion: &Motion,
    label: &str,
    asks: Asks,
) -> Result<ClipTrack> {
    let own = solver.character().skeleton();
    if !motion.skeleton().same_rig(own) {
        return Err(Error::Mismatch(format!(
            "{label}: another rig (rig {}) than the solver's character (rig {}); make the clip's \
             own rig the character",
            motion.skeleton().rig_id(),
            own.rig_id()
        )));
    }
    let skeleton = motion.skeleton();
    let effectors = solver.effector_joints();
    let full_body = solver.rig().settings().full_body;
    // A free root is placed where the clip starts (as a user places a character), then solved.
    let free_root = full_body && solver.step_settings().free_root;
    let (root, joints) = (skeleton.roles().root, skeleton.len());
    let floor = solver.rig().settings().floor_cm / skeleton.cm_per_unit();
    let world = motion.transforms(Space::World);
    solver.reset(None)?;
    let mut track = ClipTrack::default();
    let mut targets = vec![DVec3::ZERO; effectors.len()];
    let gaze = asked_gaze(solver, asks)?;
    let mut aims = Aims::default();
    for f in 0..motion.num_frames() {
        let frame = &world[f * joints..(f + 1) * joints];
        for (t, &e) in targets.iter_mut().zip(&effectors) {
            *t = frame[e].translation;
        }
        aim_at(
            &mut aims,
            asks,
            frame,
            &effectors,
            gaze,
            skeleton.cm_per_unit(),
        );
        let input = if free_root && f > 0 {
            RootInput::Keep
        } else if full_body {
            RootInput::Ground(solver.ground_under(frame[root]))
        } else {
            RootInput::Given(frame[root])
        };
        let start = Instant::now();
        let solution = solver.step_aimed(&targets, &aims, input)?;
        track.solved.record(solver, start);
        if asks.orientation {
            track
                .orientation_error_deg
                .push(solution.orientation_error_deg);
        }
        if asks.look_at {
            track.look_at_error_deg.push(solution.look_at_error_deg);
        }
    }
    measure::measure(&mut track, solver, motion, &world, floor);
    measure::match_headings(&mut track, solver, motion, &world);
    Ok(track)
}

/// The rig's look-at joint and its forward axis, when the protocol asks for a look-at.
fn asked_gaze(solver: &Solver, asks: Asks) -> Result<Option<(usize, DVec3)>> {
    if !asks.look_at {
        return Ok(None);
    }
    let gaze = solver.gaze().ok_or_else(crate::solver::no_gaze)?;
    let full = solver.character().body().full_joints();
    Ok(Some((full[gaze.joint], gaze.axis)))
}

/// The frame's aims: the clip's own effector orientations, a point along its own gaze.
fn aim_at(
    aims: &mut Aims,
    asks: Asks,
    frame: &[Transform],
    effectors: &[usize],
    gaze: Option<(usize, DVec3)>,
    cm_per_unit: f64,
) {
    if asks.orientation {
        aims.orientations.clear();
        aims.orientations
            .extend(effectors.iter().map(|&e| Some((frame[e].rotation, 1.0))));
    }
    aims.look_at = gaze.map(|(joint, axis)| {
        let head = frame[joint];
        head.translation + head.rotation * axis * (LOOK_AT_DISTANCE_CM / cm_per_unit)
    });
}
