//! The motion index's map step: one library clip as a headset and two controllers would have
//! seen it, and the body below them ([`ClipTrack`]), at the index's rate. What the trackers see
//! is read through the same tracker space and calibration the runtime uses on a user.

use glam::{DQuat, DVec3};

use super::plan::ClipRig;
use super::sample::floor_height;
use crate::character::{canonical_from_world, Slot};
use crate::error::{Error, Result};
use crate::format::{pack_rotation, PACKED_BYTES};
use crate::motion::Motion;
use crate::pose::{Space, Transform};
use crate::roles::{LimbPart, Side};
use crate::tracking::{
    default_heading_layout, entries, Calibration, ClipTrack, FeatureKind, FeatureLayout,
    HeadingModel, IndexHeader, MatchWeights, MotionIndex, Predictor, TrackerSpace, Trackers,
    HEADING_RIDGE, LEFT_FOOT, LEG_SLOTS, OUTPUTS, RIGHT_FOOT,
};

/// A foot stands planted where its ankle or toe is this close to the floor (cm at the library's
/// body size)...
const PLANTED_HEIGHT_CM: f64 = 12.0;
/// ... and moves along the floor slower than this (cm/s).
const PLANTED_SPEED_CM_S: f64 = 30.0;

/// The joints a clip's track reads.
struct TrackJoints {
    head: usize,
    hands: [usize; 2],
    /// Per side (left, right), the ankle and the toe (the ankle where there is no toe).
    feet: [[usize; 2]; 2],
}

impl TrackJoints {
    fn of(rig: &ClipRig) -> Option<TrackJoints> {
        let c = &rig.character;
        let limb = |part, side| c.slot(Slot::Limb(part, side));
        let foot = |side| {
            let ankle = limb(LimbPart::Foot, side)?;
            Some([ankle, limb(LimbPart::Toe, side).unwrap_or(ankle)])
        };
        Some(TrackJoints {
            head: c.slot(Slot::Head)?,
            hands: [
                limb(LimbPart::Hand, Side::Right)?,
                limb(LimbPart::Hand, Side::Left)?,
            ],
            feet: [foot(Side::Left)?, foot(Side::Right)?],
        })
    }
}

/// The clip's track at `rate_hz` (None when its rig has no head, hands or feet, or it has no
/// frames).
pub fn clip_track(motion: &Motion, rig: &ClipRig, clip: u32, rate_hz: f64) -> Option<ClipTrack> {
    let joints = TrackJoints::of(rig)?;
    let skeleton = motion.skeleton();
    let n = skeleton.len();
    if motion.num_frames() == 0 || n == 0 {
        return None;
    }
    let world = motion.transforms(Space::World);
    let positions: Vec<DVec3> = world.iter().map(|t| t.translation).collect();
    let up = skeleton.up().vector();
    let floor = floor_height(&positions, n, &rig.feet, up);
    let space = TrackerSpace::scaled(skeleton.up(), floor, rig.scale);
    let frames = index_frames(motion, rate_hz);
    let root = skeleton.roles().root;
    let first = &world[frames[0] * n..(frames[0] + 1) * n];
    let heading = Calibration::heading(&rig.character, first[root].rotation);
    let calibration = Calibration::of(space.rotation(first[joints.head].rotation), heading);
    let mut track = ClipTrack {
        clip,
        ..ClipTrack::default()
    };
    let canonical = canonical_from_world(skeleton.up());
    let frame_rot = rig.character.frame().conjugate();
    for &f in &frames {
        let at = &world[f * n..(f + 1) * n];
        let hands = joints.hands.map(|j| at[j]);
        track.trackers.push(as_stored(space.trackers(
            at[joints.head],
            hands,
            &calibration,
        )));
        let body = (canonical * at[root].rotation * frame_rot).normalize();
        track
            .roots
            .push((f32ed(space.point(at[root].translation)), f32ed_unit(body)));
        let slots = rig.character.canonical(motion.frame_rotations(f));
        track
            .legs
            .push(LEG_SLOTS.map(|s| pack_rotation(slots[s.index()])));
    }
    track.contacts = contacts(&world, n, &frames, &joints, &space, motion.frame_time());
    Some(track)
}

/// The trackers as the file keeps them: numbers in f32, the hands' rotations left out (no
/// feature reads them), so that a track just built and one read back are the same.
fn as_stored(t: Trackers) -> Trackers {
    Trackers {
        head: (f32ed(t.head.0), f32ed_unit(t.head.1)),
        hands: t.hands.map(|(p, _)| (f32ed(p), DQuat::IDENTITY)),
    }
}

fn f32ed(v: DVec3) -> DVec3 {
    v.as_vec3().as_dvec3()
}

fn f32ed_unit(q: DQuat) -> DQuat {
    q.normalize().as_quat().as_dquat()
}

/// The clip's frames nearest each index time (`rate_hz` a second, from the first).
fn index_frames(motion: &Motion, rate_hz: f64) -> Vec<usize> {
    let duration = (motion.num_frames() - 1) as f64 * motion.frame_time();
    let count = (duration * rate_hz).floor() as usize + 1;
    (0..count)
        .map(|k| ((k as f64 / rate_hz) / motion.frame_time()).round() as usize)
        .map(|f| f.min(motion.num_frames() - 1))
        .collect()
}

/// Which feet stand planted at each index frame: the ankle or the toe near the floor and slow
/// along it (its speed over the clip's own frames around it).
fn contacts(
    world: &[Transform],
    n: usize,
    frames: &[usize],
    joints: &TrackJoints,
    space: &TrackerSpace,
    frame_time: f64,
) -> Vec<u8> {
    let last = world.len() / n - 1;
    let at = |f: usize, j: usize| space.point(world[f * n + j].translation);
    let planted = |f: usize, j: usize| {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(last));
        let d = at(b, j) - at(a, j);
        let speed = DVec3::new(d.x, 0.0, d.z).length() / (((b - a).max(1)) as f64 * frame_time);
        at(f, j).y < PLANTED_HEIGHT_CM && speed < PLANTED_SPEED_CM_S
    };
    frames
        .iter()
        .map(|&f| {
            let side = |k: usize| joints.feet[k].iter().any(|&j| planted(f, j));
            (u8::from(side(0)) * LEFT_FOOT) | (u8::from(side(1)) * RIGHT_FOOT)
        })
        .collect()
}

/// The features a motion index is built with (kind, seconds back): the head's height, its
/// velocity and rise, how it turned and where it went (the path's curve), how it is tilted, and
/// both hands where they are and how they swing (a gait's phase).
pub fn default_layout() -> FeatureLayout {
    use FeatureKind::*;
    fn at(kind: FeatureKind, lags: &[f64]) -> impl Iterator<Item = (FeatureKind, f64)> + '_ {
        lags.iter().map(move |&l| (kind, l))
    }
    let features = at(HeadHeight, &[0.0, 0.25, 0.5, 1.0])
        .chain(at(HeadVelocity, &[0.0, 1.0 / 6.0, 1.0 / 3.0, 2.0 / 3.0]))
        .chain(at(HeadRise, &[0.0, 1.0 / 6.0, 1.0 / 3.0]))
        .chain(at(HeadTurn, &[1.0 / 3.0, 2.0 / 3.0, 1.0]))
        .chain(at(HeadPlace, &[1.0, 2.0]))
        .chain(at(HeadForward, &[0.0]))
        .chain(at(HeadUp, &[0.0]))
        .chain(at(Hands, &[0.0, 1.0 / 3.0]))
        .chain(at(HandVelocity, &[0.0, 1.0 / 6.0]))
        .collect();
    FeatureLayout { features }
}

/// How much each kind of feature weighs in the match, as a whole (spread over its numbers).
fn kind_weight(kind: FeatureKind) -> f64 {
    match kind {
        FeatureKind::HeadHeight | FeatureKind::HeadVelocity | FeatureKind::HeadTurn => 2.0,
        FeatureKind::Hands => 2.0,
        FeatureKind::HeadRise | FeatureKind::HeadPlace => 1.0,
        FeatureKind::HeadForward | FeatureKind::HeadUp | FeatureKind::HandVelocity => 0.5,
        FeatureKind::HeadWay => 1.0,
    }
}

/// How much each predicted output weighs in the match, per unit of its spread: the root's place
/// (3), the heading's cosine and sine (2). Three times the first cut's (1, 1.5): the largest
/// scale of 0, 1, 3, 6, 12 that keeps the Bandai validation clips' three-point MPJPE within
/// 4 cm, and on CMU subjects left out (library: Bandai + the other two) the lower body pooled
/// 36.5 / 34.3 / 33.3 / 33.0 / 32.3 cm over that range.
const OUTPUT_WEIGHTS: [f64; OUTPUTS] = [3.0, 3.0, 3.0, 4.5, 4.5];

/// The ridge penalty, relative to the features' unit variance.
const RIDGE: f64 = 1e-2;

/// The motion index of `clips` at `rate_hz`: their features, the weights that make a match's
/// distance fair between them, a ridge predictor of the body from them, and one of the body's
/// heading on its own window ([`HeadingModel`]).
pub fn fit_index(rate_hz: f64, clips: Vec<ClipTrack>) -> MotionIndex {
    let layout = default_layout();
    let (features, outputs) = entries(&clips, &layout, rate_hz);
    let weights = match_weights(&layout, &features);
    let d = layout.width();
    let normalized: Vec<f64> = features
        .chunks_exact(d)
        .flat_map(|x| (0..d).map(|k| f64::from((x[k] - weights.mean[k]) * weights.scale[k])))
        .collect();
    let predictor = ridge(&normalized, &outputs, d);
    let heading = HeadingModel::fit(&clips, default_heading_layout(), rate_hz, HEADING_RIDGE);
    MotionIndex {
        header: IndexHeader {
            rate_hz,
            layout,
            weights,
            predictor,
            heading: Some(heading),
        },
        clips,
    }
}

/// Per feature number its mean and scale: each kind's weight spread over its numbers, each
/// number in units of its spread over the library.
fn match_weights(layout: &FeatureLayout, features: &[f32]) -> MatchWeights {
    let d = layout.width();
    let n = (features.len() / d.max(1)).max(1) as f64;
    let kinds: Vec<FeatureKind> = layout.kinds().collect();
    let count = |k: FeatureKind| kinds.iter().filter(|&&x| x == k).count() as f64;
    let mut mean = vec![0.0f64; d];
    let mut square = vec![0.0f64; d];
    for x in features.chunks_exact(d) {
        for k in 0..d {
            mean[k] += f64::from(x[k]) / n;
            square[k] += f64::from(x[k]) * f64::from(x[k]) / n;
        }
    }
    let scale = (0..d).map(|k| {
        let spread = (square[k] - mean[k] * mean[k]).max(0.0).sqrt().max(1e-3);
        (kind_weight(kinds[k]) / count(kinds[k]).sqrt() / spread) as f32
    });
    MatchWeights {
        scale: scale.collect(),
        mean: mean.into_iter().map(|m| m as f32).collect(),
    }
}

/// Ridge regression of `outputs` ([`OUTPUTS`] per entry) on the normalised features `x` (`d`
/// per entry): `(XᵀX + λ n I) W = Xᵀ(Y - ȳ)`, the bias the outputs' mean (the features are
/// centred); each output then weighs by its spread.
fn ridge(x: &[f64], outputs: &[f32], d: usize) -> Predictor {
    let n = x.len() / d.max(1);
    let m = OUTPUTS;
    let mut ybar = [0.0f64; OUTPUTS];
    for y in outputs.chunks_exact(m) {
        for o in 0..m {
            ybar[o] += f64::from(y[o]) / n.max(1) as f64;
        }
    }
    let mut gram = nalgebra::DMatrix::<f64>::zeros(d, d);
    let mut cross = nalgebra::DMatrix::<f64>::zeros(d, m);
    let mut spread = [0.0f64; OUTPUTS];
    for (row, y) in x.chunks_exact(d).zip(outputs.chunks_exact(m)) {
        let r = nalgebra::DVector::from_column_slice(row);
        gram.ger(1.0, &r, &r, 1.0);
        for o in 0..m {
            let dy = f64::from(y[o]) - ybar[o];
            spread[o] += dy * dy / n.max(1) as f64;
            for k in 0..d {
                cross[(k, o)] += row[k] * dy;
            }
        }
    }
    for k in 0..d {
        gram[(k, k)] += RIDGE * n as f64;
    }
    let solved = gram
        .cholesky()
        .map(|c| c.solve(&cross))
        .unwrap_or_else(|| nalgebra::DMatrix::zeros(d, m));
    Predictor {
        weights: (0..m)
            .flat_map(|o| (0..d).map(move |k| (o, k)))
            .map(|(o, k)| solved[(k, o)] as f32)
            .collect(),
        bias: ybar.map(|v| v as f32).to_vec(),
        scale: (0..m)
            .map(|o| (OUTPUT_WEIGHTS[o] / spread[o].sqrt().max(1e-3)) as f32)
            .collect(),
    }
}

/// Little-endian bytes of `track`, for shipping between processes (a distributed build's map):
/// its numbers as the build keeps them (f32, the legs packed), so that the decoded track is
/// the local build's, bit for bit.
pub fn encode_track(track: &ClipTrack) -> Vec<u8> {
    let mut out = b"PFT1".to_vec();
    out.extend_from_slice(&track.clip.to_le_bytes());
    out.extend_from_slice(&(track.len() as u64).to_le_bytes());
    let mut put = |v: f64| out.extend_from_slice(&(v as f32).to_le_bytes());
    for f in 0..track.len() {
        let t = &track.trackers[f];
        let (p, q) = track.roots[f];
        let numbers = [
            t.head.0.to_array(),
            t.hands[0].0.to_array(),
            t.hands[1].0.to_array(),
            p.to_array(),
        ];
        numbers.iter().flatten().for_each(|&v| put(v));
        [t.head.1, q]
            .iter()
            .flat_map(|q| q.to_array())
            .for_each(&mut put);
    }
    for legs in &track.legs {
        out.extend(legs.iter().flatten());
    }
    out.extend_from_slice(&track.contacts);
    out
}

/// A track [`encode_track`] wrote.
pub fn decode_track(bytes: &[u8]) -> Result<ClipTrack> {
    let bad = || Error::invalid("corrupted motion-index track bytes");
    let head = bytes
        .get(..16)
        .filter(|h| h.starts_with(b"PFT1"))
        .ok_or_else(bad)?;
    let clip = u32::from_le_bytes(head[4..8].try_into().map_err(|_| bad())?);
    let n = u64::from_le_bytes(head[8..16].try_into().map_err(|_| bad())?) as usize;
    let (numbers, legs_at) = (20 * 4, 16 + n * 20 * 4);
    let legs_len = n * LEG_SLOTS.len() * PACKED_BYTES;
    if bytes.len() != legs_at + legs_len + n {
        return Err(bad());
    }
    let f = |k: usize| f32::from_le_bytes(bytes[k..k + 4].try_into().unwrap_or([0; 4])) as f64;
    let mut track = ClipTrack {
        clip,
        ..ClipTrack::default()
    };
    for i in 0..n {
        let at = 16 + i * numbers;
        let v = |k: usize| DVec3::new(f(at + 4 * k), f(at + 4 * k + 4), f(at + 4 * k + 8));
        let q = |k: usize| {
            DQuat::from_xyzw(
                f(at + 4 * k),
                f(at + 4 * k + 4),
                f(at + 4 * k + 8),
                f(at + 4 * k + 12),
            )
        };
        track.trackers.push(Trackers {
            head: (v(0), q(12)),
            hands: [(v(3), DQuat::IDENTITY), (v(6), DQuat::IDENTITY)],
        });
        track.roots.push((v(9), q(16)));
        let legs = &bytes[legs_at + i * LEG_SLOTS.len() * PACKED_BYTES..];
        track.legs.push(std::array::from_fn(|k| {
            std::array::from_fn(|b| legs[k * PACKED_BYTES + b])
        }));
    }
    track.contacts = bytes[legs_at + legs_len..].to_vec();
    Ok(track)
}
