//! The figures the learned trackers' papers give for a body solved from a headset and two
//! controllers (the three-point protocol), as AGRoL's `utils/metrics.py` defines them: on the
//! world positions of the 22 body joints ([`Roles::tracked_body`](crate::roles::Roles)), the
//! mean position error over all of them (MPJPE), the hands (H-PE), the upper and lower body
//! (U-PE, L-PE) and the root, the velocity error from frame differences times the frame rate
//! (MPJVE), and the jitter: the third difference times the frame rate cubed, solved and true.
//! Per frame here; a clip's figure is the mean over its frames (over the frames that have the
//! differences), the protocol's the mean over clips (`python/posefield/figures.py`).

use glam::DVec3;

/// One tracked joint: whether it counts for the upper body, and whether it is a hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrackedJoint {
    /// Of the upper body (spine and above); else of the lower body (the root and the legs).
    pub upper: bool,
    /// A hand (wrist): what H-PE measures.
    pub hand: bool,
}

/// Per-frame body figures of one clip (NaN where a frame has no such figure: the velocity at the
/// first frame, the jitter before the fourth).
#[derive(Clone, Debug, Default)]
pub struct BodyFigures {
    /// Mean position error over the tracked joints, world, cm.
    pub mpjpe_cm: Vec<f64>,
    /// The same over the hands.
    pub hand_cm: Vec<f64>,
    /// The same over the upper body.
    pub upper_cm: Vec<f64>,
    /// The same over the lower body.
    pub lower_cm: Vec<f64>,
    /// The root's position error, cm.
    pub root_cm: Vec<f64>,
    /// Mean velocity error (frame differences times the frame rate), cm/s.
    pub velocity_cm_s: Vec<f64>,
    /// Mean norm of the positions' third difference times the frame rate cubed, solved and true,
    /// m/s³.
    pub jitter_m_s3: Vec<f64>,
    /// The same of the true motion.
    pub reference_jitter_m_s3: Vec<f64>,
}

impl BodyFigures {
    /// The figures of solved positions `ours` and true ones `truth` (world, rig units,
    /// `frames × joints`, the root first), `fps` frames per second.
    pub fn of(
        ours: &[DVec3],
        truth: &[DVec3],
        joints: &[TrackedJoint],
        fps: f64,
        cm_per_unit: f64,
    ) -> BodyFigures {
        let n = joints.len().max(1);
        let frames = ours.len() / n;
        let mut out = BodyFigures::default();
        for f in 0..frames {
            let frame = f * n..(f + 1) * n;
            let error: Vec<f64> = ours[frame.clone()]
                .iter()
                .zip(&truth[frame])
                .map(|(a, b)| (*a - *b).length() * cm_per_unit)
                .collect();
            let mean = |keep: &dyn Fn(&TrackedJoint) -> bool| mean_of(&error, joints, keep);
            out.mpjpe_cm.push(mean(&|_| true));
            out.hand_cm.push(mean(&|j| j.hand));
            out.upper_cm.push(mean(&|j| j.upper));
            out.lower_cm.push(mean(&|j| !j.upper));
            out.root_cm.push(error[0]);
            out.velocity_cm_s
                .push(velocity_error(ours, truth, n, f) * fps * cm_per_unit);
            let m_per_unit = cm_per_unit / 100.0;
            let cubed = fps * fps * fps * m_per_unit;
            out.jitter_m_s3.push(jerk(ours, n, f) * cubed);
            out.reference_jitter_m_s3.push(jerk(truth, n, f) * cubed);
        }
        out
    }
}

/// The mean of `values` over the joints `keep` selects (NaN for none).
fn mean_of(values: &[f64], joints: &[TrackedJoint], keep: &dyn Fn(&TrackedJoint) -> bool) -> f64 {
    let (sum, count) = values
        .iter()
        .zip(joints)
        .filter(|(_, j)| keep(j))
        .fold((0.0, 0usize), |(s, c), (v, _)| (s + v, c + 1));
    if count == 0 {
        return f64::NAN;
    }
    sum / count as f64
}

/// Frame `f`'s mean velocity difference per frame (rig units; NaN at the first frame).
fn velocity_error(ours: &[DVec3], truth: &[DVec3], n: usize, f: usize) -> f64 {
    if f == 0 {
        return f64::NAN;
    }
    let total: f64 = (0..n)
        .map(|j| {
            let v = ours[f * n + j] - ours[(f - 1) * n + j];
            let w = truth[f * n + j] - truth[(f - 1) * n + j];
            (v - w).length()
        })
        .sum();
    total / n as f64
}

/// Frame `f`'s mean third difference of `p` (rig units per frame³; NaN before the fourth frame):
/// `p[f] - 3 p[f-1] + 3 p[f-2] - p[f-3]`, AGRoL's jitter.
fn jerk(p: &[DVec3], n: usize, f: usize) -> f64 {
    if f < 3 {
        return f64::NAN;
    }
    let total: f64 = (0..n)
        .map(|j| {
            let at = |g: usize| p[g * n + j];
            (at(f) - 3.0 * at(f - 1) + 3.0 * at(f - 2) - at(f - 3)).length()
        })
        .sum();
    total / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two joints (a root, a hand), four frames, hand-worked: the solved body sits 3 cm beside
    /// the true one, and its hand moves on a cubic while the true hand stands.
    #[test]
    fn each_figure_is_as_a_hand_computation_gives() {
        let joints = [
            TrackedJoint {
                upper: false,
                hand: false,
            },
            TrackedJoint {
                upper: true,
                hand: true,
            },
        ];
        let x = |v: f64| DVec3::new(v, 0.0, 0.0);
        let truth: Vec<DVec3> = (0..4).flat_map(|_| [x(0.0), x(10.0)]).collect();
        // Our hand at 10 + 3 + t³ (t = frame): positions 13, 14, 21, 40.
        let ours: Vec<DVec3> = (0..4)
            .flat_map(|t| [x(3.0), x(13.0 + f64::powi(t as f64, 3))])
            .collect();
        let fig = BodyFigures::of(&ours, &truth, &joints, 10.0, 1.0);
        assert_eq!(fig.root_cm, vec![3.0; 4]);
        assert_eq!(fig.hand_cm, vec![3.0, 4.0, 11.0, 30.0]);
        assert_eq!(fig.mpjpe_cm, vec![3.0, 3.5, 7.0, 16.5]);
        assert_eq!(fig.upper_cm, fig.hand_cm);
        assert_eq!(fig.lower_cm, fig.root_cm);
        // Velocities: the hand moves 1, 7, 19 cm a frame, the root none; at 10 fps, the mean over
        // the two joints: 5, 35, 95 cm/s.
        assert!(fig.velocity_cm_s[0].is_nan());
        assert_eq!(fig.velocity_cm_s[1..], [5.0, 35.0, 95.0]);
        // The third difference of t³ is 6 (cm per frame³): at 10 fps 6000 cm/s³ = 60 m/s³ for
        // the hand, 0 for the root: 30 on average; the true motion stands still.
        assert!(fig.jitter_m_s3[..3].iter().all(|v| v.is_nan()));
        assert!(
            (fig.jitter_m_s3[3] - 30.0).abs() < 1e-9,
            "{:?}",
            fig.jitter_m_s3
        );
        assert_eq!(fig.reference_jitter_m_s3[3], 0.0);
    }
}
