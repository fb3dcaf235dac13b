//! Animation samplers (LINEAR, STEP, CUBICSPLINE) evaluated at any time.

use glam::{DQuat, DVec3, DVec4};

/// How a sampler interpolates between keys.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Interpolation {
    Linear,
    Step,
    CubicSpline,
}

impl Interpolation {
    pub fn parse(name: Option<&str>) -> Option<Interpolation> {
        match name.unwrap_or("LINEAR") {
            "LINEAR" => Some(Interpolation::Linear),
            "STEP" => Some(Interpolation::Step),
            "CUBICSPLINE" => Some(Interpolation::CubicSpline),
            _ => None,
        }
    }
}

/// One animated property: key times and values (`width` numbers per key; for CUBICSPLINE, in
/// tangent, value, out tangent per key).
pub(crate) struct Track {
    pub times: Vec<f64>,
    pub values: Vec<f64>,
    pub width: usize,
    pub interpolation: Interpolation,
    /// Quaternions: slerp between keys, normalise splines.
    pub rotation: bool,
}

/// A time within this fraction of a frame of a key takes the key's value exactly: resampling a
/// file whose keys lie on the frame grid then loses nothing.
const SNAP: f64 = 1e-3;

impl Track {
    /// The value of key `k` (the value itself, not a tangent).
    fn key(&self, k: usize) -> DVec4 {
        let per_key = if self.interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        let at = (k * per_key + per_key / 2) * self.width;
        self.vector(at)
    }

    fn vector(&self, at: usize) -> DVec4 {
        let v = |i: usize| {
            if i < self.width {
                self.values[at + i]
            } else {
                0.0
            }
        };
        DVec4::new(v(0), v(1), v(2), v(3))
    }

    /// The value at time `t`; `frame` is the frame time (for snapping to keys).
    pub fn at(&self, t: f64, frame: f64) -> DVec4 {
        let n = self.times.len();
        let snap = SNAP * frame;
        // The last key at or before t (allowing for the snap).
        let after = self.times.partition_point(|&k| k <= t + snap);
        if after == 0 {
            return self.key(0);
        }
        let k = after - 1;
        if k + 1 == n
            || (t - self.times[k]).abs() <= snap
            || self.interpolation == Interpolation::Step
        {
            return self.key(k);
        }
        let span = self.times[k + 1] - self.times[k];
        if span <= 0.0 {
            return self.key(k + 1);
        }
        let s = ((t - self.times[k]) / span).clamp(0.0, 1.0);
        match self.interpolation {
            Interpolation::CubicSpline => self.hermite(k, s, span),
            _ if self.rotation => {
                let (a, b) = (quat(self.key(k)), quat(self.key(k + 1)));
                DVec4::from(a.slerp(b, s).to_array())
            }
            _ => self.key(k).lerp(self.key(k + 1), s),
        }
    }

    /// The cubic Hermite spline of glTF's CUBICSPLINE between keys `k` and `k + 1`.
    fn hermite(&self, k: usize, s: f64, span: f64) -> DVec4 {
        let w = self.width;
        let (out_tangent, in_tangent) =
            (self.vector((3 * k + 2) * w), self.vector((3 * (k + 1)) * w));
        let (s2, s3) = (s * s, s * s * s);
        let v = self.key(k) * (2.0 * s3 - 3.0 * s2 + 1.0)
            + out_tangent * (span * (s3 - 2.0 * s2 + s))
            + self.key(k + 1) * (-2.0 * s3 + 3.0 * s2)
            + in_tangent * (span * (s3 - s2));
        if self.rotation && v.length() > 1e-12 {
            v.normalize()
        } else if self.rotation {
            self.key(k)
        } else {
            v
        }
    }
}

/// `[x, y, z, w]` as a unit quaternion (identity where it has no length).
pub(crate) fn quat(v: DVec4) -> DQuat {
    let q = DQuat::from_xyzw(v.x, v.y, v.z, v.w);
    let length = q.length();
    if length.is_finite() && length > 1e-12 {
        q / length
    } else {
        DQuat::IDENTITY
    }
}

/// The first three components.
pub(crate) fn vec3(v: DVec4) -> DVec3 {
    v.truncate()
}

/// The frames an animation is resampled at.
pub(crate) struct Grid<'a> {
    pub start: f64,
    pub frame_time: f64,
    /// Frames less one: `(end - start) / frame_time`, not yet rounded or bounded.
    pub steps: f64,
    /// A track keyed at every frame of the grid: its own key times are the frame times, so that
    /// every track sharing them is read at its keys exactly (f32 key times are not exact
    /// multiples of the frame time).
    reference: Option<&'a Track>,
}

impl Grid<'_> {
    /// The time of frame `f`.
    pub fn time(&self, f: usize) -> f64 {
        match self.reference {
            Some(r) => r.times[f],
            None => self.start + f as f64 * self.frame_time,
        }
    }
}

/// The frame grid covering every key: the median key spacing (else 30 fps), adjusted so that
/// whole frames span the keys. Where one track has evenly spaced keys over the whole span (every
/// spacing within a quarter of the median), its mean spacing is the frame time: the median of
/// f32 spacings alone is off by up to an f32 step, which over a long clip adds up to frames.
pub(crate) fn frame_grid<'a>(tracks: &[&'a Track]) -> Grid<'a> {
    if tracks.is_empty() {
        return Grid {
            start: 0.0,
            frame_time: 1.0 / 30.0,
            steps: 0.0,
            reference: None,
        };
    }
    let start = tracks
        .iter()
        .map(|t| t.times[0])
        .fold(f64::INFINITY, f64::min);
    let end = tracks
        .iter()
        .map(|t| t.times[t.times.len() - 1])
        .fold(f64::NEG_INFINITY, f64::max);
    let mut spacings: Vec<f64> = tracks
        .iter()
        .flat_map(|t| t.times.windows(2).map(|w| w[1] - w[0]))
        .filter(|d| *d > 0.0)
        .collect();
    if spacings.is_empty() || end <= start {
        return Grid {
            start,
            frame_time: 1.0 / 30.0,
            steps: 0.0,
            reference: None,
        };
    }
    let mid = spacings.len() / 2;
    let median = *spacings.select_nth_unstable_by(mid, f64::total_cmp).1;
    let even = |t: &&&Track| {
        t.times.len() >= 2
            && t.times[0] == start
            && t.times[t.times.len() - 1] == end
            && t.times
                .windows(2)
                .all(|w| (w[1] - w[0] - median).abs() <= 0.25 * median)
    };
    if let Some(r) = tracks.iter().filter(even).max_by_key(|t| t.times.len()) {
        let steps = (r.times.len() - 1) as f64;
        return Grid {
            start,
            frame_time: (end - start) / steps,
            steps,
            reference: Some(r),
        };
    }
    let steps = ((end - start) / median).round().max(1.0);
    Grid {
        start,
        frame_time: (end - start) / steps,
        steps,
        reference: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(interpolation: Interpolation, values: Vec<f64>, rotation: bool) -> Track {
        let width = if rotation { 4 } else { 3 };
        Track {
            times: vec![0.0, 1.0],
            values,
            width,
            interpolation,
            rotation,
        }
    }

    #[test]
    fn linear_step_and_cubic_spline() {
        let linear = track(
            Interpolation::Linear,
            vec![0.0, 0.0, 0.0, 2.0, 4.0, 6.0],
            false,
        );
        assert_eq!(linear.at(0.25, 0.1), DVec4::new(0.5, 1.0, 1.5, 0.0));
        assert_eq!(
            linear.at(-1.0, 0.1),
            DVec4::ZERO,
            "before the first key: the first value"
        );
        assert_eq!(linear.at(9.0, 0.1), DVec4::new(2.0, 4.0, 6.0, 0.0));
        let step = track(
            Interpolation::Step,
            vec![0.0, 0.0, 0.0, 2.0, 4.0, 6.0],
            false,
        );
        assert_eq!(step.at(0.9, 0.1), DVec4::ZERO);
        // In tangent, value, out tangent per key: x goes 0 → 1 leaving with slope 3, arriving flat.
        let values = vec![
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
            0.0,
        ];
        let spline = track(Interpolation::CubicSpline, values, false);
        let s: f64 = 0.5;
        let expected = 3.0 * (s.powi(3) - 2.0 * s * s + s) + (-2.0 * s.powi(3) + 3.0 * s * s);
        assert!((spline.at(0.5, 0.1).x - expected).abs() < 1e-12);
        assert_eq!(spline.at(1.0, 0.1).x, 1.0);
    }

    #[test]
    fn rotations_slerp_and_keys_are_hit_exactly() {
        let half = DQuat::from_rotation_z(1.0);
        let values = [DQuat::IDENTITY.to_array(), half.to_array()].concat();
        let rotation = track(Interpolation::Linear, values, true);
        let mid = quat(rotation.at(0.5, 0.1));
        assert!(mid.angle_between(DQuat::from_rotation_z(0.5)) < 1e-12);
        // Within a thousandth of a frame of a key: the key itself.
        assert_eq!(quat(rotation.at(1.0 - 1e-5, 0.1)), half);
    }

    #[test]
    fn an_even_track_sets_the_grid() {
        let times: Vec<f64> = (0..100).map(|k| (k as f64 / 30.0) as f32 as f64).collect();
        let even = Track {
            times,
            values: vec![0.0; 300],
            width: 3,
            interpolation: Interpolation::Linear,
            rotation: false,
        };
        let grid = frame_grid(&[&even]);
        assert_eq!(grid.steps, 99.0);
        assert_eq!(grid.time(42), even.times[42]);
        assert!((grid.frame_time - 1.0 / 30.0).abs() < 1e-8);
    }
}
