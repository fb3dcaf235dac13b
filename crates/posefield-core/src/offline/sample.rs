//! The map step: one clip's frames as aligned, cell-assigned pose samples, in the rig-independent
//! form the database stores (canonical orientations, the character frame, one body size).

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use super::plan::ClipRig;
use crate::character::canonical_from_world;
use crate::error::{Error, Result};
use crate::format::CellKey;
use crate::grid::cell_of;
use crate::motion::Motion;
use crate::pose::{transforms_into, Space, Transform};

/// One library frame, aligned in the character frame and normalised to the build's body size.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSample {
    /// Order-independent sampling key, from the clip's content and the frame.
    pub priority: u64,
    /// Index of the clip in the build's sorted source list.
    pub clip: u32,
    /// Frame in the clip.
    pub frame: u32,
    /// Its clip's rig ([`ClipRig::group`](super::ClipRig)): a cell samples and clusters each
    /// rig's frames apart, so that another rig's poses join a library's rather than crowd them
    /// out of the cell.
    pub group: u64,
    /// Cell of the first effector.
    pub cell: CellKey,
    /// Height of the root above the clip's floor, cm at the build's body size.
    pub root_height: f32,
    /// The character frame's rotation relative to its heading (canonical world axes): tilt and
    /// roll, `x, y, z, w`.
    pub root_tilt: [f32; 4],
    /// Canonical orientation of every slot, `x, y, z, w`.
    pub rotations: Vec<[f32; 4]>,
    /// Effector positions in the character frame, cm at the build's body size.
    pub effectors: Vec<[f32; 3]>,
    /// Where each effector was `history_s` seconds ago, seen from this frame's root, in the same
    /// space (`effectors × lags`, effector-major; clamped at the clip's start).
    pub history: Vec<[f32; 3]>,
    /// Pose feature: the feature slots' positions in the character frame (cm at the body size),
    /// then the first effector's recent path relative to where it is.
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
    pub accept: Option<&'a (dyn Fn(CellKey, u64, Order) -> bool + Sync)>,
}

/// The map step: samples of the frames `spec` picks from `motion` (a clip of `rig`).
pub fn clip_samples(
    motion: &Motion,
    rig: &ClipRig,
    clip: u32,
    clip_hash: &[u8; 32],
    spec: &SampleSpec,
) -> Vec<PoseSample> {
    let clip_frames = ClipFrames::new(motion, rig, spec.history_s);
    let hash64 = u64::from_le_bytes(clip_hash[..8].try_into().unwrap_or([0; 8]));
    let frames = motion.num_frames();
    let picked: Vec<usize> = match spec.frames {
        Some(list) => list
            .iter()
            .map(|&f| f as usize)
            .filter(|&f| f < frames)
            .collect(),
        None => (0..frames).step_by(spec.stride.max(1)).collect(),
    };
    let mut samples = Vec::with_capacity(picked.len());
    for f in picked {
        let priority = splitmix64(hash64 ^ splitmix64(f as u64));
        let first = clip_frames.character_space(f, f, rig.effectors[0]);
        let cell = cell_of(first, spec.cell_size_cm);
        if spec
            .accept
            .is_some_and(|accept| !accept(cell, rig.group, (priority, clip, f as u32)))
        {
            continue;
        }
        let mut sample = clip_frames.sample(f, spec.detail);
        (
            sample.priority,
            sample.clip,
            sample.frame,
            sample.group,
            sample.cell,
        ) = (priority, clip, f as u32, rig.group, cell);
        samples.push(sample);
    }
    samples
}

/// A clip's frames as the map step reads them: world joint positions and root transforms of
/// every frame (what sampling reads of other frames: history, floor), at under half the memory
/// of whole transforms, which for a long clip is what sets a build's peak.
struct ClipFrames<'a> {
    motion: &'a Motion,
    rig: &'a ClipRig,
    positions: Vec<DVec3>,
    roots: Vec<Transform>,
    /// The clip's floor height along up, rig units.
    floor: f64,
    /// History lags, frames.
    lags: Vec<usize>,
}

impl<'a> ClipFrames<'a> {
    fn new(motion: &'a Motion, rig: &'a ClipRig, history_s: &[f64]) -> ClipFrames<'a> {
        let root = motion.skeleton().roles().root;
        let (positions, roots) = world_positions(motion, root);
        let up = motion.skeleton().up().vector();
        let floor = floor_height(&positions, motion.skeleton().len(), &rig.feet, up);
        let dt = motion.frame_time();
        let lags = history_s
            .iter()
            .map(|&s| ((s / dt).round() as usize).max(1))
            .collect();
        ClipFrames {
            motion,
            rig,
            positions,
            roots,
            floor,
            lags,
        }
    }

    /// Where joint `j` was at frame `at`, seen from frame `f`'s root in the character frame, cm
    /// at the build's body size.
    fn character_space(&self, f: usize, at: usize, j: usize) -> DVec3 {
        let joints = self.motion.skeleton().len();
        let p = self.roots[f]
            .inverse()
            .point(self.positions[at * joints + j]);
        self.rig.character.frame() * p * self.rig.scale
    }

    /// Frame `f` as a sample (its key, clip and cell left for the caller).
    fn sample(&self, f: usize, detail: Detail) -> PoseSample {
        let light = detail == Detail::Light;
        let effector = |e: usize| self.character_space(f, f, self.rig.effectors[e]);
        // Past effector positions seen from this frame's root: the path a solver has followed.
        let history: Vec<DVec3> = (0..self.rig.effectors.len())
            .flat_map(|e| {
                let j = self.rig.effectors[e];
                self.lags
                    .iter()
                    .map(move |&lag| self.character_space(f, f.saturating_sub(lag), j))
            })
            .collect();
        // The feature k-means clusters on: the body's shape, and the first effector's recent path
        // relative to where it is (so that a cell keeps poses reached from different directions).
        let here = effector(0);
        let feature = self
            .rig
            .feature
            .iter()
            .map(|&j| self.character_space(f, f, j))
            .chain(history[..self.lags.len()].iter().map(|&p| p - here))
            .flat_map(|v| v.as_vec3().to_array())
            .map(half_precision)
            .collect();
        let mut sample = PoseSample {
            priority: 0,
            clip: 0,
            frame: 0,
            group: 0,
            cell: [0; 3],
            root_height: 0.0,
            root_tilt: [0.0, 0.0, 0.0, 1.0],
            rotations: Vec::new(),
            effectors: Vec::new(),
            history: Vec::new(),
            feature,
        };
        // Light samples keep only what k-means needs: the full read-back fills in the rest.
        if !light {
            let c = &self.rig.character;
            sample.rotations = c
                .canonical(self.motion.frame_rotations(f))
                .iter()
                .map(|q| q.as_quat().to_array())
                .collect();
            sample.effectors = (0..self.rig.effectors.len())
                .map(|e| effector(e).as_vec3().to_array())
                .collect();
            sample.history = history.iter().map(|p| p.as_vec3().to_array()).collect();
            let (height, tilt) = self.root_placement(f);
            (sample.root_height, sample.root_tilt) = (height as f32, tilt.as_quat().to_array());
        }
        sample
    }

    /// The root's height above the floor (cm at the body size) and the character frame's tilt
    /// relative to the body's heading (canonical world axes).
    fn root_placement(&self, f: usize) -> (f64, DQuat) {
        let c = &self.rig.character;
        let skeleton = self.motion.skeleton();
        let world_from_root = self.roots[f];
        let heading = c.heading(world_from_root.rotation);
        let canonical = canonical_from_world(skeleton.up());
        let tilt =
            canonical * heading.conjugate() * world_from_root.rotation * c.frame().conjugate();
        let up = skeleton.up().vector();
        let height = (world_from_root.translation.dot(up) - self.floor) * self.rig.scale;
        (height, tilt.normalize())
    }
}

/// World joint positions of every frame (frame-major) and the root's world transform per frame.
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
pub(super) fn floor_height(world: &[DVec3], joints: usize, feet: &[usize], up: DVec3) -> f64 {
    if feet.is_empty() || world.is_empty() {
        return 0.0;
    }
    let mut lows: Vec<f64> = world
        .chunks(joints)
        .map(|frame| {
            feet.iter()
                .map(|&j| frame[j].dot(up))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    lows.sort_by(f64::total_cmp);
    lows[lows.len() / 20]
}

/// What [`PoseSample::encode`] writes first.
const MAGIC: &[u8; 4] = b"PFS3";
/// Bytes of a record before its numbers: priority, clip, frame, group, cell.
const RECORD_HEAD: usize = 8 + 4 + 4 + 8 + 12;

/// A sample's reservoir key: its priority, ties broken by clip and frame.
pub type Order = (u64, u32, u32);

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
        out.extend_from_slice(MAGIC);
        for n in dims.into_iter().chain([samples.len()]) {
            out.extend_from_slice(&(n as u64).to_le_bytes());
        }
        for s in samples {
            out.extend_from_slice(&s.priority.to_le_bytes());
            out.extend_from_slice(&s.clip.to_le_bytes());
            out.extend_from_slice(&s.frame.to_le_bytes());
            out.extend_from_slice(&s.group.to_le_bytes());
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
        if r.take(4).ok_or_else(bad)? != MAGIC {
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
            .and_then(|x| x.checked_add(RECORD_HEAD))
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
            let group = r.u64().ok_or_else(bad)?;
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
                group,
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
