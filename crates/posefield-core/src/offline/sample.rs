//! The map step: one clip's frames as aligned, cell-assigned pose samples.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::character::heading::{heading_of, heading_pair};
use crate::error::{Error, Result};
use crate::format::CellKey;
use crate::motion::Motion;
use crate::pose::{transforms_into, Space, Transform};
use crate::skeleton::Skeleton;

/// What the build needs to know about the rig, resolved once from the skeleton.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigPlan {
    /// Effector joints; the first picks the cell.
    pub effectors: Vec<usize>,
    /// Joints whose root-space positions make the pose feature (body joints but the root).
    pub feature_joints: Vec<usize>,
    /// Joints that play left and right thighs (or shoulders on legless rigs), for the heading.
    pub heading_pair: Option<(usize, usize)>,
    /// Foot and toe joints, for the floor height.
    pub feet: Vec<usize>,
}

impl RigPlan {
    /// Resolves effector names (joint names or role names such as `right_hand`).
    pub fn new(skeleton: &Skeleton, effectors: &[String]) -> Result<RigPlan> {
        let roles = skeleton.roles();
        let effectors = effectors
            .iter()
            .map(|name| skeleton.effector(name))
            .collect::<Result<Vec<_>>>()?;
        let feature_joints: Vec<usize> = roles
            .body_joints()
            .into_iter()
            .filter(|&j| j != roles.root)
            .collect();
        let heading_pair = heading_pair(skeleton);
        let feet = roles
            .limbs
            .iter()
            .flat_map(|l| [l.foot, l.toe])
            .flatten()
            .collect();
        Ok(RigPlan {
            effectors,
            feature_joints,
            heading_pair,
            feet,
        })
    }
}

/// One library frame, aligned in the root's space.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSample {
    /// Order-independent sampling key, from the clip's content and the frame.
    pub priority: u64,
    /// Index of the clip in the build's sorted source list.
    pub clip: u32,
    /// Frame in the clip.
    pub frame: u32,
    /// Cell of the first effector.
    pub cell: CellKey,
    /// Height of the root above the clip's floor, rig units.
    pub root_height: f32,
    /// Root rotation relative to its heading (yaw removed): tilt and roll, `x, y, z, w`.
    pub root_tilt: [f32; 4],
    /// Local rotations of every joint, `x, y, z, w` (the root's and those above it: identity).
    pub rotations: Vec<[f32; 4]>,
    /// Effector positions in root space, rig units.
    pub effectors: Vec<[f32; 3]>,
    /// Where each effector was `history_s` seconds ago, in this frame's root space, rig units
    /// (`effectors × lags`, effector-major; clamped at the clip's start).
    pub history: Vec<[f32; 3]>,
    /// Pose feature: root-space positions of the feature joints, cm.
    pub feature: Vec<f32>,
}

/// `x` rounded to half precision (11 significant bits: under 0.07 cm for a feature within 2 m of
/// the root). The feature only ranks poses for k-means, and held in halves a cell's reservoir of
/// a large library takes half the memory; rounded here, every build path clusters the same values.
pub(crate) fn half_precision(x: f32) -> f32 {
    half::f16::from_f32(x).to_f32()
}

/// SplitMix64: a tiny, well-studied mixer; enough for sampling keys and k-means seeding.
pub(crate) fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// How much of a frame a sample keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Detail {
    /// Everything the database stores.
    Full,
    /// Only what the shuffle and the k-means need (key, cell, feature): a streaming build keeps
    /// these, and reads back the few frames k-means chooses.
    Light,
}

/// Which frames of a clip to sample, and how.
#[derive(Clone, Copy)]
pub struct SampleSpec<'a> {
    /// Cell edge, cm.
    pub cell_size_cm: f64,
    /// Every `stride`-th frame (ignored when `frames` is given).
    pub stride: usize,
    /// History lags, seconds.
    pub history_s: &'a [f64],
    /// What each sample keeps.
    pub detail: Detail,
    /// These frames only (those out of range are skipped).
    pub frames: Option<&'a [u32]>,
    /// Skips, before any allocation, the frames a reservoir would turn away (by cell and key):
    /// a streaming build of a large library then churns through few allocations.
    pub accept: Option<&'a (dyn Fn(CellKey, u64, u32, u32) -> bool + Sync)>,
}

/// The map step: samples of the frames `spec` picks from `motion`.
pub fn clip_samples(
    motion: &Motion,
    plan: &RigPlan,
    clip: u32,
    clip_hash: &[u8; 32],
    spec: &SampleSpec,
) -> Vec<PoseSample> {
    let SampleSpec {
        cell_size_cm,
        stride,
        history_s,
        detail,
        frames: only,
        accept,
    } = *spec;
    let light = detail == Detail::Light;
    let skeleton = motion.skeleton();
    let joints = skeleton.len();
    let root = skeleton.roles().root;
    let cm = skeleton.cm_per_unit();
    let up = skeleton.up().vector();
    let below_root: Vec<bool> = (0..joints)
        .map(|j| j != root && skeleton.is_ancestor(root, j))
        .collect();
    let hash64 = u64::from_le_bytes(clip_hash[..8].try_into().unwrap_or([0; 8]));
    let (positions, roots) = world_positions(motion, root);
    let floor = floor_height(&positions, joints, plan, up);
    let frames = motion.num_frames();
    let dt = motion.frame_time();
    let lags: Vec<usize> = history_s
        .iter()
        .map(|&s| ((s / dt).round() as usize).max(1))
        .collect();
    let all_frames = &positions;
    let picked: Vec<usize> = match only {
        Some(list) => list
            .iter()
            .map(|&f| f as usize)
            .filter(|&f| f < frames)
            .collect(),
        None => (0..frames).step_by(stride.max(1)).collect(),
    };
    let mut samples = Vec::with_capacity(picked.len());
    for f in picked {
        let world = &positions[f * joints..(f + 1) * joints];
        let rot = motion.frame_rotations(f);
        let world_from_root = roots[f];
        let root_from_world = world_from_root.inverse();
        let model = |j: usize| root_from_world.point(world[j]);
        let priority = splitmix64(hash64 ^ splitmix64(f as u64));
        let first = model(plan.effectors[0]) * cm / cell_size_cm;
        let cell = [
            first.x.floor() as i32,
            first.y.floor() as i32,
            first.z.floor() as i32,
        ];
        if accept.is_some_and(|accept| !accept(cell, priority, clip, f as u32)) {
            continue;
        }
        let effectors: Vec<[f32; 3]> = if light {
            Vec::new()
        } else {
            plan.effectors
                .iter()
                .map(|&e| model(e).as_vec3().to_array())
                .collect()
        };
        // Past effector positions seen from this frame's root: the path a solver has followed.
        let history: Vec<[f32; 3]> = plan
            .effectors
            .iter()
            .flat_map(|&e| {
                lags.iter().map(move |&lag| {
                    let past = &all_frames[f.saturating_sub(lag) * joints..];
                    root_from_world.point(past[e]).as_vec3().to_array()
                })
            })
            .collect();
        // The feature k-means clusters on: the body's shape, and the first effector's recent path
        // relative to where it is (so that a cell keeps poses reached from different directions).
        let here = model(plan.effectors[0]);
        let path = history[..lags.len()]
            .iter()
            .map(|p| (DVec3::from_array(p.map(f64::from)) - here) * cm);
        let feature = plan
            .feature_joints
            .iter()
            .map(|&j| model(j) * cm)
            .chain(path)
            .flat_map(|v| v.as_vec3().to_array())
            .map(half_precision)
            .collect();
        let rotations = if light {
            Vec::new()
        } else {
            (0..joints)
                .map(|j| {
                    if below_root[j] {
                        rot[j].as_quat().to_array()
                    } else {
                        [0.0, 0.0, 0.0, 1.0]
                    }
                })
                .collect()
        };
        let history = if light { Vec::new() } else { history };
        // Light samples leave the root's height and tilt at rest: only the full read-back needs them.
        let (root_height, root_tilt) = if light {
            (0.0, [0.0, 0.0, 0.0, 1.0])
        } else {
            let sides = plan.heading_pair.map(|(l, r)| (world[l], world[r]));
            let heading = heading_of(world_from_root.rotation, sides, up);
            let tilt = (heading.conjugate() * world_from_root.rotation).normalize();
            let height = world_from_root.translation.dot(up) - floor;
            (height as f32, tilt.as_quat().to_array())
        };
        samples.push(PoseSample {
            priority,
            clip,
            frame: f as u32,
            cell,
            root_height,
            root_tilt,
            rotations,
            effectors,
            history,
            feature,
        });
    }
    samples
}

/// World joint positions of every frame (frame-major) and the root's world transform per frame:
/// all that sampling reads of other frames (history, floor), at under half the memory of whole
/// transforms, which for a long clip is what sets a build's peak.
fn world_positions(motion: &Motion, root: usize) -> (Vec<DVec3>, Vec<Transform>) {
    let skeleton = motion.skeleton();
    let joints = skeleton.len();
    let mut positions = vec![DVec3::ZERO; motion.rotations().len()];
    let mut roots = vec![Transform::IDENTITY; motion.num_frames()];
    positions
        .par_chunks_mut(joints)
        .zip(roots.par_iter_mut())
        .zip(motion.rotations().par_chunks(joints))
        .zip(motion.translations().par_chunks(joints))
        .for_each_init(
            || vec![Transform::IDENTITY; joints],
            |scratch, (((out, root_out), rotations), translations)| {
                transforms_into(skeleton, rotations, translations, Space::World, scratch);
                for (p, t) in out.iter_mut().zip(scratch.iter()) {
                    *p = t.translation;
                }
                *root_out = scratch[root];
            },
        );
    (positions, roots)
}

/// The clip's floor: a low percentile of its lowest foot point (robust to jumps).
fn floor_height(world: &[DVec3], joints: usize, plan: &RigPlan, up: DVec3) -> f64 {
    if plan.feet.is_empty() || world.is_empty() {
        return 0.0;
    }
    let mut lows: Vec<f64> = world
        .chunks(joints)
        .map(|frame| {
            plan.feet
                .iter()
                .map(|&j| frame[j].dot(up))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    lows.sort_by(f64::total_cmp);
    lows[lows.len() / 20]
}

impl PoseSample {
    /// Little-endian bytes, for shipping samples between processes (distributed builds).
    pub fn encode(samples: &[PoseSample], out: &mut Vec<u8>) {
        let dims = samples.first().map_or([0; 4], |s| {
            [
                s.rotations.len(),
                s.effectors.len(),
                s.history.len(),
                s.feature.len(),
            ]
        });
        out.extend_from_slice(b"PFS2");
        for n in dims.into_iter().chain([samples.len()]) {
            out.extend_from_slice(&(n as u64).to_le_bytes());
        }
        for s in samples {
            out.extend_from_slice(&s.priority.to_le_bytes());
            out.extend_from_slice(&s.clip.to_le_bytes());
            out.extend_from_slice(&s.frame.to_le_bytes());
            for c in s.cell {
                out.extend_from_slice(&c.to_le_bytes());
            }
            let floats = std::iter::once(s.root_height)
                .chain(s.root_tilt)
                .chain(s.rotations.iter().flatten().copied())
                .chain(s.effectors.iter().flatten().copied())
                .chain(s.history.iter().flatten().copied())
                .chain(s.feature.iter().copied());
            for v in floats {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }

    /// Reads what [`PoseSample::encode`] wrote.
    pub fn decode(bytes: &[u8]) -> Result<Vec<PoseSample>> {
        let bad = || Error::invalid("pose sample bytes are truncated or not from posefield");
        let mut r = Reader { bytes, pos: 0 };
        if r.take(4).ok_or_else(bad)? != b"PFS2" {
            return Err(bad());
        }
        let mut dims = [0usize; 5];
        for d in &mut dims {
            *d = usize::try_from(r.u64().ok_or_else(bad)?).map_err(|_| bad())?;
        }
        let [j, e, h, f, n] = dims;
        let floats = [5, 4 * j, 3 * e, 3 * h, f]
            .iter()
            .try_fold(0usize, |acc, &x| acc.checked_add(x))
            .ok_or_else(bad)?;
        let record = floats
            .checked_mul(4)
            .and_then(|x| x.checked_add(28))
            .ok_or_else(bad)?;
        if n.checked_mul(record)
            .is_none_or(|total| total != bytes.len() - r.pos)
        {
            return Err(bad());
        }
        let triples = |v: &[f32]| {
            v.chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect::<Vec<_>>()
        };
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            let priority = r.u64().ok_or_else(bad)?;
            let clip = r.u32().ok_or_else(bad)?;
            let frame = r.u32().ok_or_else(bad)?;
            let cell = [
                r.i32().ok_or_else(bad)?,
                r.i32().ok_or_else(bad)?,
                r.i32().ok_or_else(bad)?,
            ];
            let v: Vec<f32> = (0..floats)
                .map(|_| r.f32())
                .collect::<Option<_>>()
                .ok_or_else(bad)?;
            let four = |c: &[f32]| [c[0], c[1], c[2], c[3]];
            let (rot_end, eff_end, hist_end) =
                (5 + 4 * j, 5 + 4 * j + 3 * e, 5 + 4 * j + 3 * e + 3 * h);
            out.push(PoseSample {
                priority,
                clip,
                frame,
                cell,
                root_height: v[0],
                root_tilt: four(&v[1..5]),
                rotations: v[5..rot_end].chunks_exact(4).map(four).collect(),
                effectors: triples(&v[rot_end..eff_end]),
                history: triples(&v[eff_end..hist_end]),
                feature: v[hist_end..].to_vec(),
            });
        }
        Ok(out)
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let s = self.bytes.get(self.pos..self.pos + n)?;
        self.pos += n;
        Some(s)
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn i32(&mut self) -> Option<i32> {
        Some(i32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn f32(&mut self) -> Option<f32> {
        Some(f32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
}
