//! A learned predictor of the body's heading below the trackers ([`HeadingModel`]): ridge
//! regression, fitted at build time from the library's clips, of the body's heading relative to
//! the head's yaw (its cosine and sine) on a window of the trackers' features (the head's way
//! and velocity, how it turned, where it went, both hands). The database stores it with the
//! motion index; the runtime reads the same features of a user's trackers and needs no more
//! than a dot product per output.
//!
//! The head's yaw alone misses the body's by 14° median and 80° at p95 on people outside the
//! library (a head looks around; the body heads where it walks and faces what the hands do): the
//! path over the last second tells them apart.

use serde::{Deserialize, Serialize};

use super::entries::body_yaw;
use super::features::wrapped;
use super::{ClipTrack, FeatureKind, FeatureLayout, Features, TrackerHistory};

/// The ridge penalty, relative to the features' unit variance.
pub const HEADING_RIDGE: f64 = 1e-2;

/// The default window of the heading's features, seconds.
pub const HEADING_WINDOW_S: f64 = 1.0;

/// Lags per kind over the window (now and evenly back to its end).
const LAGS: usize = 6;

/// The body's heading relative to the head's yaw from the trackers' features:
/// `(cos, sin) = W ((x - mean) * scale) + bias`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeadingModel {
    /// The features it reads.
    pub layout: FeatureLayout,
    /// Per feature number: its mean over the library...
    pub mean: Vec<f32>,
    /// ... and the inverse of its spread.
    pub scale: Vec<f32>,
    /// 2 × features, row-major: the cosine's row, then the sine's.
    pub weights: Vec<f32>,
    /// The cosine's and the sine's.
    pub bias: [f32; 2],
}

/// The heading model's features over the past `window_s` seconds: the head's way and velocity
/// along the floor, how far its yaw turned and where it went, its height, and both hands
/// relative to it, each at `LAGS` times from now back to the window's end; the head's tilt
/// now.
pub fn heading_layout(window_s: f64, kinds: &[FeatureKind]) -> FeatureLayout {
    let lags = (0..LAGS).map(|k| window_s * k as f64 / (LAGS - 1) as f64);
    let mut features = Vec::new();
    for &kind in kinds {
        let now_only = matches!(kind, FeatureKind::HeadForward | FeatureKind::HeadUp);
        let from_now = matches!(kind, FeatureKind::HeadTurn | FeatureKind::HeadPlace);
        for lag in lags.clone() {
            if (now_only && lag > 0.0) || (from_now && lag == 0.0) {
                continue;
            }
            features.push((kind, lag));
        }
    }
    FeatureLayout { features }
}

/// The kinds [`default_heading_layout`] reads: the head's velocity along the floor and both
/// hands relative to it. Chosen leave-one-subject-out (the shared CMU subjects 1, 3, 5 out of a
/// library of the Bandai training split and the other two; `examples/heading_ablation.rs`): the
/// per-frame heading's error pooled, median / p95, 10.0 / 58.8 degrees raw, 9.8 / 58.5 smoothed,
/// against 11.5 / 69.8 for the head's level yaw alone (13.3 / 76.4 for its forward axis' yaw)
/// and 11.0 / 66.1 with every kind (the head's way, turn, place, height, rise, tilt, the hands'
/// velocity too); adding one kind moves it within 1 degree but for the head's forward axis (with
/// it 64.1) and without the hands it is 66.9; windows of 0.5 to 2 s within 2 degrees. The head's
/// turn (its yaw a while ago, in radians) ties with it and is left out: a turn faster than the
/// library's extrapolates (a body turned in place lagged 22 degrees a second after the turn).
pub const HEADING_KINDS: [FeatureKind; 2] = [FeatureKind::HeadVelocity, FeatureKind::Hands];

/// Kinds the ablation also tries.
pub const HEADING_EXTRA_KINDS: [FeatureKind; 7] = [
    FeatureKind::HeadTurn,
    FeatureKind::HeadWay,
    FeatureKind::HeadPlace,
    FeatureKind::HeadHeight,
    FeatureKind::HeadForward,
    FeatureKind::HeadUp,
    FeatureKind::HandVelocity,
];

/// The layout a build fits its heading model with.
pub fn default_heading_layout() -> FeatureLayout {
    heading_layout(HEADING_WINDOW_S, &HEADING_KINDS)
}

impl HeadingModel {
    /// The model of `clips` (tracks at `rate_hz`) on `layout`, ridge penalty `ridge`.
    pub fn fit(clips: &[ClipTrack], layout: FeatureLayout, rate_hz: f64, ridge: f64) -> Self {
        let (features, outputs) = level_entries(clips, &layout, rate_hz);
        let d = layout.width();
        let n = features.len() / d.max(1);
        let (mean, scale) = spread(&features, d);
        let mut gram = nalgebra::DMatrix::<f64>::zeros(d, d);
        let mut cross = nalgebra::DMatrix::<f64>::zeros(d, 2);
        let mut ybar = [0.0f64; 2];
        for y in outputs.chunks_exact(2) {
            for o in 0..2 {
                ybar[o] += f64::from(y[o]) / n.max(1) as f64;
            }
        }
        let mut row = nalgebra::DVector::<f64>::zeros(d);
        for (x, y) in features.chunks_exact(d).zip(outputs.chunks_exact(2)) {
            for k in 0..d {
                row[k] = f64::from((x[k] - mean[k]) * scale[k]);
            }
            gram.ger(1.0, &row, &row, 1.0);
            for o in 0..2 {
                let dy = f64::from(y[o]) - ybar[o];
                for k in 0..d {
                    cross[(k, o)] += row[k] * dy;
                }
            }
        }
        for k in 0..d {
            gram[(k, k)] += ridge * n as f64;
        }
        let solved = gram
            .cholesky()
            .map(|c| c.solve(&cross))
            .unwrap_or_else(|| nalgebra::DMatrix::zeros(d, 2));
        HeadingModel {
            layout,
            mean,
            scale,
            weights: (0..2)
                .flat_map(|o| (0..d).map(move |k| (o, k)))
                .map(|(o, k)| solved[(k, o)] as f32)
                .collect(),
            bias: ybar.map(|v| v as f32),
        }
    }

    /// Whether its parts agree with its layout and are finite.
    pub fn is_consistent(&self) -> bool {
        let d = self.layout.width();
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        self.mean.len() == d
            && self.scale.len() == d
            && self.weights.len() == 2 * d
            && finite(&self.mean)
            && finite(&self.scale)
            && finite(&self.weights)
            && finite(&self.bias)
    }

    /// The predicted (cosine, sine) of the body's heading relative to the head's yaw from raw
    /// features `x` (the layout's width). Their length says how sure it is (near 1: sure).
    pub fn predict(&self, x: &[f32]) -> [f64; 2] {
        let d = self.mean.len();
        let mut out = [0.0f64; 2];
        for (o, v) in out.iter_mut().enumerate() {
            let row = &self.weights[o * d..(o + 1) * d];
            let dot: f32 = (0..d)
                .map(|k| row[k] * (x[k] - self.mean[k]) * self.scale[k])
                .sum();
            *v = f64::from(self.bias[o] + dot);
        }
        out
    }

    /// The body's predicted yaw (radians, tracker space) and how sure (the prediction's length)
    /// for the head's level `frame` ([`Features::level`]) and the trackers' `history` at `now_s`, `raw` the scratch of the
    /// layout's width.
    pub fn body_yaw(
        &self,
        frame: &Features,
        history: &TrackerHistory,
        now_s: f64,
        raw: &mut Vec<f32>,
    ) -> (f64, f64) {
        raw.resize(self.layout.width(), 0.0);
        frame.write(&self.layout, history, now_s, raw);
        let [c, s] = self.predict(raw);
        (wrapped(frame.yaw + s.atan2(c)), c.hypot(s))
    }
}

/// Every index frame of `clips`: its features on `layout`, seen from the head's level frame
/// ([`Features::level`]), and the body's heading relative to that frame's yaw (cosine, sine).
fn level_entries(
    clips: &[ClipTrack],
    layout: &FeatureLayout,
    rate_hz: f64,
) -> (Vec<f32>, Vec<f32>) {
    let d = layout.width();
    let frames: usize = clips.iter().map(ClipTrack::len).sum();
    let (mut features, mut outputs) = (vec![0.0; frames * d], Vec::with_capacity(frames * 2));
    let window = (layout.window_s() * rate_hz).ceil() as usize + 2;
    let mut at = 0;
    for clip in clips {
        let mut history = TrackerHistory::new(window);
        let mut yaw = 0.0;
        for (f, trackers) in clip.trackers.iter().enumerate() {
            let now = f as f64 / rate_hz;
            history.push(now, *trackers);
            let frame = Features::level(trackers, yaw);
            yaw = frame.yaw;
            frame.write(layout, &history, now, &mut features[at * d..(at + 1) * d]);
            let body = body_yaw(clip.roots[f].1).unwrap_or(frame.yaw);
            let offset = wrapped(body - frame.yaw);
            outputs.extend([offset.cos() as f32, offset.sin() as f32]);
            at += 1;
        }
    }
    (features, outputs)
}

/// Per feature number its mean and inverse spread over `features` (`d` a row).
fn spread(features: &[f32], d: usize) -> (Vec<f32>, Vec<f32>) {
    let n = (features.len() / d.max(1)).max(1) as f64;
    let mut mean = vec![0.0f64; d];
    let mut square = vec![0.0f64; d];
    for x in features.chunks_exact(d) {
        for k in 0..d {
            mean[k] += f64::from(x[k]) / n;
            square[k] += f64::from(x[k]) * f64::from(x[k]) / n;
        }
    }
    let scale =
        (0..d).map(|k| (1.0 / (square[k] - mean[k] * mean[k]).max(0.0).sqrt().max(1e-3)) as f32);
    (mean.iter().map(|&m| m as f32).collect(), scale.collect())
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::*;
    use crate::tracking::{yaw_rotation, Trackers};

    /// A walk heading `body` (radians) at 120 cm/s for 3 s at 30 Hz, the head turned `offset`
    /// away from it, the hands at the body's sides.
    fn walk(body: f64, offset: f64) -> ClipTrack {
        let (q, head) = (yaw_rotation(body), yaw_rotation(body + offset));
        let mut clip = ClipTrack::default();
        for f in 0..90 {
            let at = q * DVec3::new(0.0, 0.0, 120.0 * f as f64 / 30.0);
            let hand = |side: f64| (at + q * DVec3::new(side * 22.0, 95.0, 5.0), DQuat::IDENTITY);
            clip.trackers.push(Trackers {
                head: (at + DVec3::Y * 165.0, head),
                hands: [hand(-1.0), hand(1.0)],
            });
            clip.roots.push((at + DVec3::Y * 95.0, q));
        }
        clip
    }

    #[test]
    fn the_model_recovers_a_known_heading_offset() {
        let clips: Vec<ClipTrack> = (-4..=4)
            .flat_map(|k| [0.3, 2.0].map(|b| walk(b, 0.15 * k as f64)))
            .collect();
        let model = HeadingModel::fit(&clips, default_heading_layout(), 30.0, HEADING_RIDGE);
        assert!(model.is_consistent());
        // An offset and a heading it was not fitted on.
        let (body, offset) = (-1.1, 0.4);
        let test = walk(body, offset);
        let mut history = TrackerHistory::new(64);
        let mut raw = Vec::new();
        for (f, t) in test.trackers.iter().enumerate() {
            history.push(f as f64 / 30.0, *t);
        }
        let frame = Features::level(&test.trackers[89], 0.0);
        assert!((frame.yaw - (body + offset)).abs() < 1e-9, "{}", frame.yaw);
        let (yaw, sure) = model.body_yaw(&frame, &history, 89.0 / 30.0, &mut raw);
        let error = wrapped(yaw - body).abs().to_degrees();
        assert!(error < 3.0, "predicted {yaw}, true {body}: {error} degrees");
        assert!(sure > 0.8, "{sure}");
    }

    #[test]
    fn the_layout_reads_each_kind_over_its_window() {
        let layout = heading_layout(1.0, &HEADING_KINDS);
        assert_eq!(layout.features.len(), 6 + 6);
        assert!((layout.window_s() - (1.0 + 1.0 / 15.0)).abs() < 1e-12);
        assert_eq!(layout.width(), 6 * 2 + 6 * 6);
    }
}
