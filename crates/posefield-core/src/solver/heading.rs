//! The learned heading of a three-point body (`learned_heading`): each step the trackers' recent
//! path is read into the features of the database's heading model (`tracking/heading.rs`), the
//! model predicts which way the body faces relative to the head, and that heading, smoothed, is
//! the root's: the stepping path turns its anchor to it, and the match stage aligns its clip to
//! it (instead of the clip's head to the user's).

use glam::{DQuat, DVec3};

use super::frame::StepFrame;
use super::match_rig::tracker_places;
use super::matching::trackers_now;
use super::rig::Rig;
use super::settings::RigSettings;
use super::state::State;
use crate::character::Character;
use crate::database::PoseDatabase;
use crate::pose::Transform;
use crate::tracking::{
    body_yaw, wrapped, Calibration, Features, HeadingModel, TrackerHistory, TrackerSpace,
};

/// Time constant of the heading's pull toward the prediction, seconds: the per-frame
/// prediction's p95 error pooled leave-one-subject-out 59.6 degrees at 0.1 s, 74.1 at 0.2 s
/// with the pull weighed by how sure it is (a lag costs more than the jitter it saves).
const HEADING_TIME_S: f64 = 0.1;

/// What a rig's learned heading reads.
#[derive(Debug)]
pub struct HeadingRig {
    model: HeadingModel,
    rate_hz: f64,
    pub(super) space: TrackerSpace,
    /// The head's, the right hand's and the left hand's effector places.
    pub(super) trackers: [usize; 3],
}

impl HeadingRig {
    /// None unless `learned_heading` is on, the body is full, the database's motion index has a
    /// heading model and the head and both hands are effectors.
    pub(super) fn of(
        settings: &RigSettings,
        db: &PoseDatabase,
        character: &Character,
        effectors: &[usize],
    ) -> Option<HeadingRig> {
        if !(settings.full_body && settings.learned_heading) {
            return None;
        }
        let header = &db.motion_index()?.header;
        let model = header.heading.clone()?;
        let floor = settings.floor_cm / character.skeleton().cm_per_unit();
        Some(HeadingRig {
            model,
            rate_hz: header.rate_hz,
            space: TrackerSpace::of(character, db.body_size_cm(), floor),
            trackers: tracker_places(character, effectors)?,
        })
    }
}

/// A character's learned heading: its trackers' past and the heading it gives.
#[derive(Clone, Debug, Default)]
pub struct HeadingState {
    history: TrackerHistory,
    calibration: Option<Calibration>,
    now_s: f64,
    yaw: f64,
    raw: Vec<f32>,
    /// The body's heading (radians about up in the tracker space), smoothed; None before the
    /// first step.
    pub(super) body_yaw: Option<f64>,
}

impl HeadingState {
    /// As if no step had been taken.
    pub(super) fn clear(&mut self) {
        self.history.clear();
        self.calibration = None;
        self.body_yaw = None;
        self.now_s = 0.0;
    }
}

/// Reads this step's trackers and updates the predicted heading.
pub(super) fn observe(
    rig: &Rig,
    h: &HeadingRig,
    state: &mut State,
    targets: &[DVec3],
    goals: &[Option<(DQuat, f64)>],
) {
    let dt = rig.settings.frame_time_s;
    let (head, hands) = trackers_now(rig, h.trackers, state, targets, goals);
    let mut hs = std::mem::take(&mut state.heading);
    let calibration = *hs.calibration.get_or_insert_with(|| {
        let heading = Calibration::heading(&rig.character, state.world_from_root().rotation);
        Calibration::of(h.space.rotation(head.rotation), heading)
    });
    let trackers = h.space.trackers(head, hands, &calibration);
    if hs.history.is_empty() {
        let window = (h.model.layout.window_s() * h.rate_hz).ceil() as usize + 4;
        if hs.history.capacity() != window {
            hs.history = TrackerHistory::new(window);
        }
        hs.now_s = 0.0;
    } else {
        hs.now_s += dt;
    }
    if hs
        .history
        .newest_time()
        .is_none_or(|t| hs.now_s - t >= 1.0 / h.rate_hz - 1e-9)
    {
        hs.history.push(hs.now_s, trackers);
    }
    let frame = Features::level(&trackers, hs.yaw);
    hs.yaw = frame.yaw;
    let (predicted, _) = h.model.body_yaw(&frame, &hs.history, hs.now_s, &mut hs.raw);
    let pull = 1.0 - (-dt / HEADING_TIME_S).exp();
    hs.body_yaw = Some(match hs.body_yaw {
        None => predicted,
        Some(y) => wrapped(y + wrapped(predicted - y) * pull),
    });
    state.heading = hs;
}

/// The body's heading now (radians about up, tracker space).
fn current_yaw(rig: &Rig, h: &HeadingRig, state: &State) -> Option<f64> {
    let world = state.world_from_root().rotation;
    let frame = h.space.rotation(world * rig.character.frame().conjugate());
    body_yaw(frame)
}

/// Turns the free anchor (about its own point, along with the step's anchor-space targets) so
/// that the body faces the learned heading.
pub(super) fn turn_anchor(rig: &Rig, state: &mut State, frame: &mut StepFrame) {
    let Some(h) = &rig.heading else { return };
    let (Some(wanted), Some(now)) = (state.heading.body_yaw, current_yaw(rig, h, state)) else {
        return;
    };
    let turn = wrapped(wanted - now);
    let moved = Transform::new(DQuat::from_axis_angle(rig.up(), turn), DVec3::ZERO);
    state.anchor = state.anchor.mul(&moved);
    let back = moved.inverse();
    for t in &mut frame.targets {
        *t = back.point(*t);
    }
}
