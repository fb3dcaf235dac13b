//! A motion index's entries: every index frame's features (what the trackers showed over the
//! past window, read as the runtime reads a user's) and what lay below them (the body's root and
//! heading in the head's frame). Derived from the clips' tracks by the build (to fit the weights
//! and the predictor) and by the runtime (to search), with the same code.

use glam::{DQuat, DVec3};

use super::features::wrapped;
use super::{ClipTrack, FeatureLayout, Features, TrackerHistory, UP};

/// Outputs of the body per entry: the root's place relative to the head's point on the floor
/// (sideways, up, forward, in the head's frame), and the body's heading relative to the head's
/// yaw (its cosine and sine).
pub const OUTPUTS: usize = 5;

/// Every index frame of `clips`: its features (`layout.width()` each, frame-major) into
/// `features` and its outputs ([`OUTPUTS`] each) into `outputs`, clip after clip.
pub fn entries(clips: &[ClipTrack], layout: &FeatureLayout, rate_hz: f64) -> (Vec<f32>, Vec<f32>) {
    let d = layout.width();
    let frames: usize = clips.iter().map(ClipTrack::len).sum();
    let (mut features, mut outputs) = (vec![0.0; frames * d], vec![0.0; frames * OUTPUTS]);
    let window = (layout.window_s() * rate_hz).ceil() as usize + 2;
    let mut at = 0;
    for clip in clips {
        let mut history = TrackerHistory::new(window);
        let mut yaw = 0.0;
        for (f, trackers) in clip.trackers.iter().enumerate() {
            let now = f as f64 / rate_hz;
            history.push(now, *trackers);
            let frame = Features::at(trackers, yaw);
            yaw = frame.yaw;
            frame.write(layout, &history, now, &mut features[at * d..(at + 1) * d]);
            let (root, body) = clip.roots[f];
            outputs[at * OUTPUTS..(at + 1) * OUTPUTS]
                .copy_from_slice(&body_outputs(&frame, root, body));
            at += 1;
        }
    }
    (features, outputs)
}

/// The body's outputs (see [`OUTPUTS`]) for its root at `root` turned `body` (the character
/// frame), seen from the head's `frame`.
pub fn body_outputs(frame: &Features, root: DVec3, body: DQuat) -> [f32; OUTPUTS] {
    let p = frame.place(root);
    let heading = body_yaw(body).unwrap_or(frame.yaw);
    let relative = wrapped(heading - frame.yaw);
    [p.x, p.y, p.z, relative.cos(), relative.sin()].map(|v| v as f32)
}

/// The yaw (radians about up, 0 facing +z) a body faces with the character frame turned `body`:
/// square to its left axis (a bent body's forward axis points at the floor; its left stays
/// level). None where the left axis stands along up.
pub fn body_yaw(body: DQuat) -> Option<f64> {
    let f = (body * DVec3::X).cross(UP);
    (f.x.hypot(f.z) > 1e-6).then(|| f.x.atan2(f.z))
}
