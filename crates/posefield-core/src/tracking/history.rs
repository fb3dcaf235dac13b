//! What the trackers showed over the last seconds: a ring of [`Trackers`] with their times,
//! read at any past time by linear interpolation (positions) and normalised interpolation
//! (rotations). The same ring serves the build (a library clip's frames) and the runtime (a
//! character's steps), so both read the trackers' past alike.

use glam::{DQuat, DVec3};

use super::Trackers;

/// The trackers' recent past, oldest first, at most `capacity` samples.
#[derive(Clone, Debug, Default)]
pub struct TrackerHistory {
    times: Vec<f64>,
    samples: Vec<Trackers>,
    /// Index of the oldest sample (the ring's start).
    start: usize,
    capacity: usize,
}

impl TrackerHistory {
    /// A history keeping `capacity` samples (at least 2).
    pub fn new(capacity: usize) -> TrackerHistory {
        let capacity = capacity.max(2);
        TrackerHistory {
            times: Vec::with_capacity(capacity),
            samples: Vec::with_capacity(capacity),
            start: 0,
            capacity,
        }
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.times.clear();
        self.samples.clear();
        self.start = 0;
    }

    /// How many samples it holds.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// How many samples it keeps at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Adds the trackers at time `t` (seconds, later than the newest), dropping the oldest when
    /// full.
    pub fn push(&mut self, t: f64, trackers: Trackers) {
        if self.samples.len() < self.capacity {
            self.times.push(t);
            self.samples.push(trackers);
            return;
        }
        self.times[self.start] = t;
        self.samples[self.start] = trackers;
        self.start = (self.start + 1) % self.capacity;
    }

    /// The `k`-th sample from the oldest, with its time.
    fn nth(&self, k: usize) -> (f64, &Trackers) {
        let i = (self.start + k) % self.samples.len();
        (self.times[i], &self.samples[i])
    }

    /// The newest sample's time (None when empty).
    pub fn newest_time(&self) -> Option<f64> {
        (!self.is_empty()).then(|| self.nth(self.len() - 1).0)
    }

    /// The trackers at time `t`: interpolated between the two samples around it, the oldest
    /// before the history starts, the newest after it ends (None when empty).
    pub fn at(&self, t: f64) -> Option<Trackers> {
        let n = self.len();
        if n == 0 {
            return None;
        }
        let (t0, first) = self.nth(0);
        if t <= t0 || n == 1 {
            return Some(*first);
        }
        // The newest sample at or before `t` (searched from the newest: lags are recent).
        let mut k = n - 1;
        while k > 0 && self.nth(k).0 > t {
            k -= 1;
        }
        let (ta, a) = self.nth(k);
        if k == n - 1 {
            return Some(*a);
        }
        let (tb, b) = self.nth(k + 1);
        let s = ((t - ta) / (tb - ta).max(1e-12)).clamp(0.0, 1.0);
        Some(a.lerp(b, s))
    }
}

impl Trackers {
    /// Between `self` (`s` = 0) and `other` (`s` = 1).
    pub fn lerp(&self, other: &Trackers, s: f64) -> Trackers {
        let pos = |a: DVec3, b: DVec3| a + (b - a) * s;
        let rot = |a: DQuat, b: DQuat| {
            let b = if a.dot(b) < 0.0 { -b } else { b };
            (a + (b - a) * s).normalize()
        };
        Trackers {
            head: (
                pos(self.head.0, other.head.0),
                rot(self.head.1, other.head.1),
            ),
            hands: std::array::from_fn(|k| {
                let (a, b) = (self.hands[k], other.hands[k]);
                (pos(a.0, b.0), rot(a.1, b.1))
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_x(x: f64) -> Trackers {
        Trackers {
            head: (DVec3::new(x, 160.0, 0.0), DQuat::IDENTITY),
            hands: [(DVec3::X * x, DQuat::IDENTITY); 2],
        }
    }

    #[test]
    fn reads_between_samples_and_clamps_outside() {
        let mut h = TrackerHistory::new(3);
        assert!(h.at(0.0).is_none());
        for k in 0..5 {
            h.push(k as f64, at_x(10.0 * k as f64));
        }
        // Samples at t = 2, 3, 4 remain.
        assert_eq!(h.len(), 3);
        assert_eq!(h.at(2.5).unwrap().head.0.x, 25.0);
        assert_eq!(h.at(0.0).unwrap().head.0.x, 20.0);
        assert_eq!(h.at(9.0).unwrap().head.0.x, 40.0);
        assert_eq!(h.newest_time(), Some(4.0));
        h.clear();
        assert!(h.is_empty());
    }
}
