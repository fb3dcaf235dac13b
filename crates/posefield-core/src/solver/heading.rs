//! The learned heading of a three-point body (`learned_heading`): each step the trackers' recent
//! path is read into the features of the database's heading model (`tracking/heading.rs`), the
//! model predicts which way the body faces relative to the head, and that heading, smoothed, is
//! the root's: the stepping path turns its anchor to it (`free_root::turn_anchor`), and the match
//! stage aligns its clip's body to it (instead of the clip's head to the user's).

use glam::{DQuat, DVec3};

use super::match_rig::HeadingRig;
use super::matching::trackers_now;
use super::rig::Rig;
use super::state::State;
use crate::tracking::{body_yaw, wrapped, Calibration, Features, TrackerHistory};

/// Time constant of the heading's pull toward the prediction, seconds: the per-frame
/// prediction's p95 error pooled leave-one-subject-out 59.6 degrees at 0.1 s, 74.1 at 0.2 s
/// with the pull weighed by how sure it is (a lag costs more than the jitter it saves).
const HEADING_TIME_S: f64 = 0.1;

/// Share of the head's turn since the last step that the smoothed heading takes at once, before
/// its pull toward the prediction: a body spinning with its head is followed without the
/// smoothing's lag (a first-order pull lags a turn by its rate times the time constant: 60° in a
/// 600°/s pirouette), a head looking round turns the body a little and the pull brings it back.
/// Leave-one-CMU-subject-out (`benchmarks/three_point_loso.py`, subjects 1 / 3 / 5), 0 -> 0.5:
/// the trackers' worst miss 7.5 / 1.0 / 104.6 -> 6.0 / 0.7 / 51.2 cm, MPJPE 18.42 / 9.75 / 15.98
/// -> 18.47 / 9.93 / 15.76, heading p95 43.4 / 22.8 / 65.8 -> 45.9 / 22.8 / 64.6 degrees; 1.0 was
/// worse than 0.5 on each fold's worst miss but subject 3's.
const HEAD_TURN_SHARE: f64 = 0.5;

/// Reads this step's trackers and updates the predicted heading; none where the head has no
/// orientation goal this step (the headset's rotation is what the heading is read from: the
/// solved head's own would only follow the body it is to turn).
pub(super) fn observe(
    rig: &Rig,
    h: &HeadingRig,
    state: &mut State,
    targets: &[DVec3],
    goals: &[Option<(DQuat, f64)>],
) {
    if goals.get(h.trackers[0]).copied().flatten().is_none() {
        state.heading.clear();
        return;
    }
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
    let head_turn = wrapped(frame.yaw - hs.yaw);
    hs.yaw = frame.yaw;
    let (predicted, _) = h.model.body_yaw(&frame, &hs.history, hs.now_s, &mut hs.raw);
    let pull = 1.0 - (-dt / HEADING_TIME_S).exp();
    hs.body_yaw = Some(match hs.body_yaw {
        None => predicted,
        Some(y) => {
            let y = y + head_turn * HEAD_TURN_SHARE;
            wrapped(y + wrapped(predicted - y) * pull)
        }
    });
    state.heading = hs;
}

/// The body's heading now (radians about up, tracker space).
pub(super) fn current_yaw(rig: &Rig, h: &HeadingRig, state: &State) -> Option<f64> {
    let world = state.world_from_root().rotation;
    let frame = h.space.rotation(world * rig.character.frame().conjugate());
    body_yaw(frame)
}
