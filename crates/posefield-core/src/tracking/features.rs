//! The features of the trackers' recent past a motion index is searched by: what a headset and
//! two controllers showed over the last second or two, seen from where the head is now (its
//! point on the floor, turned to its yaw), so that walking north and walking east read alike.
//!
//! A [`FeatureLayout`] lists the features (a kind at a past time); the database stores it with
//! its index, so the runtime computes exactly the features the index was built with.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::{yaw_of, yaw_rotation, TrackerHistory, Trackers};

/// Velocities are the change over this long before the time they are read at, seconds.
const VELOCITY_S: f64 = 1.0 / 15.0;

/// One kind of feature, read at a past time (its lag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureKind {
    /// The head's height above the floor (1 number).
    HeadHeight,
    /// The head's velocity along the floor (2: sideways, forward).
    HeadVelocity,
    /// The head's velocity along up (1).
    HeadRise,
    /// Where the head was along the floor (2): the path and its curvature.
    HeadPlace,
    /// How far the head's yaw was from now, radians (1): the turn.
    HeadTurn,
    /// The head's forward axis (3): pitch and roll.
    HeadForward,
    /// The head's up axis (3).
    HeadUp,
    /// Both hands relative to the head (6: right, left).
    Hands,
    /// Both hands' velocities (6): the swing that keeps a gait's phase.
    HandVelocity,
    /// The way the head moves along the floor (2: sideways, forward): its velocity over the
    /// larger of its speed and `WAY_SPEED_CM_S`, a direction where it walks, small where it
    /// stands (a walk's heading is its way, whatever its speed).
    HeadWay,
}

/// Below this speed (cm/s) the head's way shrinks with its speed.
pub const WAY_SPEED_CM_S: f64 = 40.0;

impl FeatureKind {
    /// How many numbers the feature is.
    pub fn width(self) -> usize {
        match self {
            FeatureKind::HeadHeight | FeatureKind::HeadRise | FeatureKind::HeadTurn => 1,
            FeatureKind::HeadVelocity | FeatureKind::HeadPlace | FeatureKind::HeadWay => 2,
            FeatureKind::HeadForward | FeatureKind::HeadUp => 3,
            FeatureKind::Hands | FeatureKind::HandVelocity => 6,
        }
    }
}

/// Which features, each a kind at a lag (seconds before now), in order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FeatureLayout {
    /// The features in the order their numbers come.
    pub features: Vec<(FeatureKind, f64)>,
}

impl FeatureLayout {
    /// How many numbers a feature vector holds.
    pub fn width(&self) -> usize {
        self.features.iter().map(|(k, _)| k.width()).sum()
    }

    /// How far back the features read, seconds (velocities a little further).
    pub fn window_s(&self) -> f64 {
        let lag = self.features.iter().map(|&(_, l)| l).fold(0.0, f64::max);
        lag + VELOCITY_S
    }

    /// Each number's feature kind, in order (for weights per kind).
    pub fn kinds(&self) -> impl Iterator<Item = FeatureKind> + '_ {
        self.features
            .iter()
            .flat_map(|&(k, _)| std::iter::repeat_n(k, k.width()))
    }
}

/// Where the head is now, as the features see everything: its point on the floor, turned to its
/// yaw.
#[derive(Clone, Copy, Debug)]
pub struct Features {
    /// The head's point on the floor now (tracker space).
    pub ground: DVec3,
    /// The head's yaw now, radians.
    pub yaw: f64,
    /// Tracker space into the head's frame (the inverse turn by `yaw`).
    frame_from_tracker: DQuat,
}

impl Features {
    /// The frame of the trackers `now`. A head looking straight up or down keeps `last_yaw`.
    pub fn at(now: &Trackers, last_yaw: f64) -> Features {
        let yaw = yaw_of(now.head.1).unwrap_or(last_yaw);
        Features {
            ground: DVec3::new(now.head.0.x, 0.0, now.head.0.z),
            yaw,
            frame_from_tracker: yaw_rotation(-yaw),
        }
    }

    /// The frame of the trackers `now`, its yaw the head's level one: square to the head's left
    /// axis, as a body's heading is read (a head bent to the floor still faces the body's way;
    /// its forward axis points down). A head whose left axis stands along up keeps `last_yaw`.
    pub fn level(now: &Trackers, last_yaw: f64) -> Features {
        let yaw = super::body_yaw(now.head.1).unwrap_or(last_yaw);
        Features {
            ground: DVec3::new(now.head.0.x, 0.0, now.head.0.z),
            yaw,
            frame_from_tracker: yaw_rotation(-yaw),
        }
    }

    /// A tracker-space direction in the head's frame.
    pub fn direction(&self, v: DVec3) -> DVec3 {
        self.frame_from_tracker * v
    }

    /// A tracker-space point in the head's frame.
    pub fn place(&self, p: DVec3) -> DVec3 {
        self.frame_from_tracker * (p - self.ground)
    }

    /// The features of `layout` for `history` at time `now_s` into `out` (`layout.width()`
    /// numbers).
    pub fn write(
        &self,
        layout: &FeatureLayout,
        history: &TrackerHistory,
        now_s: f64,
        out: &mut [f32],
    ) {
        let mut k = 0;
        for &(kind, lag) in &layout.features {
            let w = kind.width();
            self.one(kind, history, now_s - lag, &mut out[k..k + w]);
            k += w;
        }
    }

    /// One feature read at time `t` into `out` (its width).
    fn one(&self, kind: FeatureKind, history: &TrackerHistory, t: f64, out: &mut [f32]) {
        let at = |t: f64| history.at(t).unwrap_or_default();
        let now = at(t);
        let velocity = |p: fn(&Trackers) -> DVec3| (p(&now) - p(&at(t - VELOCITY_S))) / VELOCITY_S;
        let mut put = |values: &[f64]| {
            for (o, v) in out.iter_mut().zip(values) {
                *o = *v as f32;
            }
        };
        match kind {
            FeatureKind::HeadHeight => put(&[now.head.0.y]),
            FeatureKind::HeadVelocity => {
                let v = self.direction(velocity(|t| t.head.0));
                put(&[v.x, v.z]);
            }
            FeatureKind::HeadWay => {
                let v = self.direction(velocity(|t| t.head.0));
                let (x, z) = (v.x, v.z);
                let speed = x.hypot(z).max(WAY_SPEED_CM_S);
                put(&[x / speed, z / speed]);
            }
            FeatureKind::HeadRise => put(&[velocity(|t| t.head.0).y]),
            FeatureKind::HeadPlace => {
                let p = self.place(now.head.0);
                put(&[p.x, p.z]);
            }
            FeatureKind::HeadTurn => {
                let then = yaw_of(now.head.1).unwrap_or(self.yaw);
                put(&[wrapped(then - self.yaw)]);
            }
            FeatureKind::HeadForward => put(&self.direction(now.head.1 * DVec3::Z).to_array()),
            FeatureKind::HeadUp => put(&self.direction(now.head.1 * DVec3::Y).to_array()),
            FeatureKind::Hands => {
                let rel = |k: usize| self.direction(now.hands[k].0 - now.head.0);
                let (r, l) = (rel(0), rel(1));
                put(&[r.x, r.y, r.z, l.x, l.y, l.z]);
            }
            FeatureKind::HandVelocity => {
                let r = self.direction(velocity(|t| t.hands[0].0));
                let l = self.direction(velocity(|t| t.hands[1].0));
                put(&[r.x, r.y, r.z, l.x, l.y, l.z]);
            }
        }
    }
}

/// `a` in (-π, π].
pub fn wrapped(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let a = a.rem_euclid(TAU);
    if a > PI {
        a - TAU
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A head walking forward (+z) at `speed` cm/s, turned to `yaw`, hands at its sides.
    fn walk(yaw: f64, speed: f64) -> TrackerHistory {
        let mut h = TrackerHistory::new(64);
        let q = yaw_rotation(yaw);
        for k in 0..40 {
            let t = k as f64 / 30.0;
            let head = q * DVec3::new(0.0, 0.0, speed * t) + DVec3::Y * 160.0;
            let hand = |side: f64| (head + q * DVec3::new(side * 20.0, -70.0, 0.0), q);
            h.push(
                t,
                Trackers {
                    head: (head, q),
                    hands: [hand(-1.0), hand(1.0)],
                },
            );
        }
        h
    }

    #[test]
    fn a_walk_reads_alike_whichever_way_it_heads() {
        let layout = FeatureLayout {
            features: vec![
                (FeatureKind::HeadHeight, 0.0),
                (FeatureKind::HeadVelocity, 0.2),
                (FeatureKind::HeadPlace, 0.5),
                (FeatureKind::HeadTurn, 0.5),
                (FeatureKind::Hands, 0.0),
                (FeatureKind::HandVelocity, 0.1),
            ],
        };
        let read = |yaw: f64| {
            let h = walk(yaw, 130.0);
            let now = h.at(39.0 / 30.0).unwrap();
            let f = Features::at(&now, 0.0);
            let mut out = vec![0.0; layout.width()];
            f.write(&layout, &h, 39.0 / 30.0, &mut out);
            out
        };
        let (north, east) = (read(0.0), read(1.2));
        for (a, b) in north.iter().zip(&east) {
            assert!((a - b).abs() < 1e-3, "{north:?} vs {east:?}");
        }
        // 160 cm high, walking forward at 130 cm/s, 65 cm behind half a second ago.
        assert!((north[0] - 160.0).abs() < 1e-3);
        assert!(north[1].abs() < 1e-3 && (north[2] - 130.0).abs() < 1e-2);
        assert!((north[4] + 65.0).abs() < 1e-2);
        assert_eq!(layout.width(), north.len());
    }

    #[test]
    fn angles_wrap_into_a_half_turn_either_way() {
        use std::f64::consts::PI;
        assert!((wrapped(1.5 * PI) + 0.5 * PI).abs() < 1e-12);
        assert!((wrapped(-1.5 * PI) - 0.5 * PI).abs() < 1e-12);
        assert_eq!(wrapped(0.3), 0.3);
    }
}
