//! The local, streaming build: clips in, pose database out. Clips may arrive in batches and in
//! any order; memory is bounded by the cell reservoirs, not by the library.

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::kmeans::representatives;
use super::reservoir::CellReservoir;
use super::sample::{clip_samples, CellKey, PoseSample, RigPlan};
use super::BuildSettings;
use crate::database::{Header, PoseArrays, PoseDatabase};
use crate::error::{Error, Result};
use crate::motion::Motion;
use crate::skeleton::Skeleton;

/// Database file format version written by this build.
pub const FORMAT_VERSION: u32 = 1;

/// One library clip as the database records it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SourceClip {
    /// Path relative to the library folder it was found in (or the file name).
    pub path: String,
    /// blake3 of the file's bytes, hex.
    pub blake3: String,
    /// Frames in the clip.
    pub frames: u64,
}

/// Streams clips into cell reservoirs and reduces them to a database.
///
/// ```
/// # use posefield_core::{io::bvh, offline::{Builder, BuildSettings, SourceClip}};
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh");
/// let motion = bvh::read(path, &Default::default()).unwrap();
/// let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
/// let source = SourceClip { path: "arm_yup_cm.bvh".into(), blake3: "00".repeat(32), frames: 3 };
/// builder.add(0, &motion, source).unwrap();
/// let db = builder.finish().unwrap();
/// assert_eq!(db.len(), 3);
/// ```
pub struct Builder {
    settings: BuildSettings,
    skeleton: Skeleton,
    plan: RigPlan,
    reservoir: CellReservoir,
    sources: BTreeMap<u32, SourceClip>,
    offsets: Vec<Vec<DVec3>>,
    frames: u64,
}

impl Builder {
    /// A builder for clips of `skeleton`'s rig.
    pub fn new(settings: BuildSettings, skeleton: &Skeleton) -> Result<Builder> {
        settings.validate()?;
        let plan = RigPlan::new(skeleton, &settings.effectors)?;
        Ok(Builder {
            reservoir: CellReservoir::new(settings.samples_per_cell),
            settings,
            skeleton: skeleton.clone(),
            plan,
            sources: BTreeMap::new(),
            offsets: Vec::new(),
            frames: 0,
        })
    }

    /// The resolved rig plan (effector and feature joints).
    pub fn plan(&self) -> &RigPlan {
        &self.plan
    }

    /// Checks that `motion` is of this builder's rig.
    pub fn check_rig(&self, motion: &Motion, label: &str) -> Result<()> {
        let s = motion.skeleton();
        if s.same_rig(&self.skeleton) {
            return Ok(());
        }
        Err(Error::Mismatch(format!(
            "{label}: another rig ({} joints, rig {}) than the library's first clip ({} joints, rig {}); \
             a pose database holds one rig: build one per rig, or pass --skip-bad",
            s.len(),
            s.rig_id(),
            self.skeleton.len(),
            self.skeleton.rig_id()
        )))
    }

    /// The map step for one clip (no state touched: call it in parallel).
    pub fn samples(
        &self,
        clip: u32,
        motion: &Motion,
        source: &SourceClip,
    ) -> Result<Vec<PoseSample>> {
        self.check_rig(motion, &source.path)?;
        let hash = hash_bytes(&source.blake3);
        Ok(clip_samples(
            motion,
            &self.plan,
            clip,
            &hash,
            self.settings.cell_size_cm,
            self.settings.stride,
            &self.settings.history_s,
        ))
    }

    /// Adds the samples of clip `clip` (its index in the sorted source list).
    pub fn add_samples(
        &mut self,
        clip: u32,
        source: SourceClip,
        offsets: Vec<DVec3>,
        samples: Vec<PoseSample>,
    ) {
        self.frames += source.frames;
        self.sources.insert(clip, source);
        self.offsets.push(offsets);
        self.reservoir.add(samples);
    }

    /// Adds one clip.
    pub fn add(&mut self, clip: u32, motion: &Motion, source: SourceClip) -> Result<()> {
        let samples = self.samples(clip, motion, &source)?;
        self.add_samples(clip, source, motion.skeleton().offsets().to_vec(), samples);
        Ok(())
    }

    /// Adds many clips, mapping them in parallel.
    pub fn add_many(&mut self, clips: Vec<(u32, Motion, SourceClip)>) -> Result<()> {
        let mapped: Vec<Result<Vec<PoseSample>>> = clips
            .par_iter()
            .map(|(i, m, s)| self.samples(*i, m, s))
            .collect();
        for ((clip, motion, source), samples) in clips.into_iter().zip(mapped) {
            self.add_samples(clip, source, motion.skeleton().offsets().to_vec(), samples?);
        }
        Ok(())
    }

    /// Cells and poses held so far.
    pub fn progress(&self) -> (usize, usize, u64) {
        (self.reservoir.cells(), self.reservoir.len(), self.frames)
    }

    /// The reduce and assemble steps.
    pub fn finish(self) -> Result<PoseDatabase> {
        if self.sources.is_empty() || self.reservoir.is_empty() {
            return Err(no_frames());
        }
        let s = &self.settings;
        let cells: Vec<(CellKey, Vec<PoseSample>)> =
            self.reservoir.into_cells().into_iter().collect();
        let reduced: Vec<(CellKey, Vec<PoseSample>)> = cells
            .into_par_iter()
            .map(|(key, samples)| (key, reduce_cell(s, key, samples)))
            .collect();
        assemble_build(
            &self.skeleton,
            self.settings,
            self.sources,
            &self.offsets,
            reduced,
        )
    }
}

fn no_frames() -> Error {
    Error::invalid("the library holds no frames to build a pose database from")
}

/// The reduce step for one cell: k-means over its bottom-k samples (in key order, as
/// [`CellReservoir::into_cells`](super::CellReservoir::into_cells) or
/// [`bottom_k`](super::bottom_k) give them), the representatives larger clusters first.
pub fn reduce_cell(
    settings: &BuildSettings,
    cell: CellKey,
    samples: Vec<PoseSample>,
) -> Vec<PoseSample> {
    representatives(
        cell,
        samples,
        settings.poses_per_cell,
        settings.kmeans_iterations,
        settings.seed,
    )
}

/// Everything after the reduce, shared by the local and the distributed build so that both
/// write the same bytes: the median skeleton of the clips' offsets (`first` gives names, roles
/// and end sites), clip indices renumbered densely (clips that failed and were skipped leave
/// holes), cells in key order, then [`assemble`]. `sources` are keyed by the clip indices the
/// samples carry; the frame count is theirs.
pub fn assemble_build(
    first: &Skeleton,
    settings: BuildSettings,
    sources: BTreeMap<u32, SourceClip>,
    offsets: &[Vec<DVec3>],
    mut reduced: Vec<(CellKey, Vec<PoseSample>)>,
) -> Result<PoseDatabase> {
    if sources.is_empty() || reduced.iter().all(|(_, s)| s.is_empty()) {
        return Err(no_frames());
    }
    let plan = RigPlan::new(first, &settings.effectors)?;
    let skeleton = median_skeleton(first, offsets)?;
    let renumber: BTreeMap<u32, u32> = sources
        .keys()
        .enumerate()
        .map(|(new, &old)| (old, new as u32))
        .collect();
    for (_, samples) in &mut reduced {
        samples
            .iter_mut()
            .for_each(|s| s.clip = renumber.get(&s.clip).copied().unwrap_or(s.clip));
    }
    reduced.sort_by_key(|(key, _)| *key);
    let frames = sources.values().map(|s| s.frames).sum();
    let sources: Vec<SourceClip> = sources.into_values().collect();
    assemble(skeleton, &plan, settings, sources, frames, reduced)
}

/// The first 32 bytes of a hex digest (zeros where it is not hex).
fn hash_bytes(hex: &str) -> [u8; 32] {
    let mut out = [0u8; 32];
    for (i, byte) in out.iter_mut().enumerate() {
        *byte = hex
            .get(2 * i..2 * i + 2)
            .and_then(|h| u8::from_str_radix(h, 16).ok())
            .unwrap_or(0);
    }
    out
}

/// The skeleton with each rest offset the component-wise median over the clips (clips of one
/// rig differ slightly in bone lengths and start positions).
pub fn median_skeleton(skeleton: &Skeleton, offsets: &[Vec<DVec3>]) -> Result<Skeleton> {
    if offsets.is_empty() {
        return Ok(skeleton.clone());
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let joints = skeleton.len();
    let medians: Vec<DVec3> = (0..joints)
        .map(|j| {
            let axis = |a: usize| median(offsets.iter().map(|o| o[j][a]).collect());
            DVec3::new(axis(0), axis(1), axis(2))
        })
        .collect();
    skeleton.with_offsets(medians, skeleton.hierarchy().end_sites.clone())
}

/// Lays the per-cell representatives out as a database.
pub fn assemble(
    skeleton: Skeleton,
    plan: &RigPlan,
    settings: BuildSettings,
    sources: Vec<SourceClip>,
    frames: u64,
    cells: Vec<(CellKey, Vec<PoseSample>)>,
) -> Result<PoseDatabase> {
    let mut arrays = PoseArrays::default();
    let mut features: Vec<Vec<f32>> = Vec::new();
    arrays.cell_starts.push(0);
    for (key, samples) in cells {
        if samples.is_empty() {
            continue;
        }
        arrays.cell_keys.push(key);
        for s in samples {
            // Normalised, then rounded to f32 as the file stores it: a database in memory equals
            // the one loaded back from its file, bit for bit.
            let quat = |q: [f32; 4]| {
                let unit = DQuat::from_array(q.map(f64::from)).normalize();
                DQuat::from_array(unit.to_array().map(|x| x as f32 as f64))
            };
            arrays
                .rotations
                .extend(s.rotations.iter().map(|&q| quat(q)));
            let vec3 = |v: &[f32; 3]| DVec3::from_array(v.map(f64::from));
            arrays.effectors.extend(s.effectors.iter().map(vec3));
            arrays.history.extend(s.history.iter().map(vec3));
            arrays.root_heights.push(s.root_height as f64);
            arrays.root_tilts.push(quat(s.root_tilt));
            arrays.origins.push([s.clip, s.frame]);
            features.push(s.feature);
        }
        arrays.cell_starts.push(arrays.origins.len() as u32);
    }
    if features.is_empty() {
        return Err(Error::invalid(
            "the library holds no frames to build a pose database from",
        ));
    }
    let header = Header {
        format_version: FORMAT_VERSION,
        skeleton,
        effectors: plan.effectors.clone(),
        settings,
        sources,
        neutral: nearest_to_mean(&features, 3 * plan.feature_joints.len()),
        frames,
    };
    PoseDatabase::new(header, arrays)
}

/// Index of the pose whose body shape (the first `dim` feature values: root-space body joint
/// positions, without the effector path) is nearest the mean shape.
fn nearest_to_mean(features: &[Vec<f32>], dim: usize) -> usize {
    let dim = dim.min(features[0].len());
    let mut mean = vec![0.0f64; dim];
    for f in features {
        for (m, &x) in mean.iter_mut().zip(f) {
            *m += x as f64;
        }
    }
    mean.iter_mut().for_each(|m| *m /= features.len() as f64);
    let d = |f: &Vec<f32>| {
        f[..dim]
            .iter()
            .zip(&mean)
            .map(|(&x, m)| (x as f64 - m).powi(2))
            .sum::<f64>()
    };
    (0..features.len())
        .min_by(|&a, &b| d(&features[a]).total_cmp(&d(&features[b])))
        .unwrap_or(0)
}
