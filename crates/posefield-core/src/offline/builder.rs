//! The local, streaming build: clips in, pose database out. Clips may arrive in batches and in
//! any order; memory is bounded by the cell reservoirs, not by the library.

use std::collections::BTreeMap;

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use super::kmeans::representatives;
use super::motion_index::{clip_track, fit_index};
use super::plan::{feature_slots, BuildPlan, ClipRig};
use super::reservoir::CellReservoir;
use super::sample::{clip_samples, splitmix64, Detail, PoseSample, SampleSpec};
use crate::character::{Slot, SLOTS};
use crate::database::{PoseArrays, PoseDatabase};
use crate::error::{Error, Result};
use crate::format::{
    pack_rotation, unpack_rotation, BuildSettings, CellKey, Header, RigSummary, SourceClip,
    FORMAT_VERSION,
};
use crate::motion::Motion;
use crate::settings::Settings;
use crate::skeleton::Skeleton;
use crate::tracking::{ClipTrack, MotionIndex};

/// Streams clips into cell reservoirs and reduces them to a database.
///
/// ```
/// # use posefield_core::{io::bvh, offline::{Builder, BuildSettings, SourceClip}};
/// # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh");
/// let motion = bvh::read(path, &Default::default()).unwrap();
/// let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
/// let source = SourceClip::of("arm_yup_cm.bvh", "00".repeat(32), &motion);
/// builder.add(0, &motion, source).unwrap();
/// let db = builder.finish().unwrap();
/// assert_eq!(db.len(), 3);
/// ```
pub struct Builder {
    settings: BuildSettings,
    /// The reference rig (the library's main rig): its median becomes the default character.
    skeleton: Skeleton,
    plan: BuildPlan,
    detail: Detail,
    reservoir: CellReservoir,
    sources: BTreeMap<u32, SourceClip>,
    offsets: ClipOffsets,
    frames: u64,
    /// Each clip as three trackers saw it (a three-point build's motion index), by clip.
    tracks: BTreeMap<u32, ClipTrack>,
}

/// Rest offsets of a bounded, content-chosen sample of the clips (the ones whose content hashes
/// are smallest): the median skeleton is taken over them, so memory does not grow with the
/// library and the choice does not depend on the order clips arrive in.
#[derive(Clone, Debug, Default)]
pub struct ClipOffsets {
    kept: BTreeMap<(u64, u32), Vec<DVec3>>,
}

/// Clips whose rest offsets the median skeleton is taken over, at most.
pub const OFFSET_CLIPS: usize = 255;

impl ClipOffsets {
    /// Offers clip `clip` (content hash `blake3`, hex) with its rest offsets.
    pub fn offer(&mut self, clip: u32, blake3: &str, offsets: Vec<DVec3>) {
        let key = splitmix64(u64::from_le_bytes(
            hash_bytes(blake3)[..8].try_into().unwrap_or([0; 8]),
        ));
        self.kept.insert((key, clip), offsets);
        while self.kept.len() > OFFSET_CLIPS {
            self.kept.pop_last();
        }
    }

    /// The kept offsets, in key order.
    pub fn offsets(&self) -> Vec<Vec<DVec3>> {
        self.kept.values().cloned().collect()
    }
}

impl Builder {
    /// A builder for clips of any human rig; `skeleton` is the library's main rig (the default
    /// character, and the body size every pose is normalised to).
    pub fn new(settings: BuildSettings, skeleton: &Skeleton) -> Result<Builder> {
        settings.validate()?;
        let plan = BuildPlan::new(skeleton, &settings.effectors)?;
        Ok(Builder {
            reservoir: CellReservoir::new(settings.samples_per_cell),
            settings,
            skeleton: skeleton.clone(),
            plan,
            detail: Detail::Full,
            sources: BTreeMap::new(),
            offsets: ClipOffsets::default(),
            frames: 0,
            tracks: BTreeMap::new(),
        })
    }

    /// Whether the build makes a motion index: its effectors include the head and both hands,
    /// and `index_hz` is not 0.
    pub fn indexes(&self) -> bool {
        self.settings.index_hz > 0.0 && tracked_effectors(&self.plan.effectors)
    }

    /// The motion index's map step for one clip (no state touched: call it in parallel): None
    /// where the build makes no index or the clip's rig has no head, hands or feet.
    pub fn track(
        &self,
        clip: u32,
        motion: &Motion,
        source: &SourceClip,
    ) -> Result<Option<ClipTrack>> {
        if !self.indexes() {
            return Ok(None);
        }
        let rig = self.clip_rig(motion, &source.path)?;
        Ok(clip_track(motion, &rig, clip, self.settings.index_hz))
    }

    /// Adds clip `clip`'s track (from [`Builder::track`]).
    pub fn add_track(&mut self, clip: u32, track: Option<ClipTrack>) {
        if let Some(track) = track {
            self.tracks.insert(clip, track);
        }
    }

    /// A builder that holds only light samples (key, cell, feature) while streaming and reads the
    /// chosen frames back at the end ([`Builder::finish_with`]): memory bounded by the pose
    /// features of the cells, whatever the library. The database is the same, bit for bit.
    pub fn streaming(settings: BuildSettings, skeleton: &Skeleton) -> Result<Builder> {
        let mut builder = Builder::new(settings, skeleton)?;
        builder.detail = Detail::Light;
        Ok(builder)
    }

    fn spec<'a>(&'a self, detail: Detail, frames: Option<&'a [u32]>) -> SampleSpec<'a> {
        SampleSpec {
            cell_size_cm: self.settings.cell_size_cm,
            stride: self.settings.stride,
            history_s: &self.settings.history_s,
            detail,
            frames,
            accept: None,
        }
    }

    /// The build settings.
    pub fn settings(&self) -> &BuildSettings {
        &self.settings
    }

    /// The build's plan (effector slots, body size).
    pub fn plan(&self) -> &BuildPlan {
        &self.plan
    }

    /// The plan of a clip of `motion`'s rig; `label` names the clip in errors.
    fn clip_rig(&self, motion: &Motion, label: &str) -> Result<ClipRig> {
        ClipRig::new(motion.skeleton(), &self.plan).map_err(|e| Error::Rig(format!("{label}: {e}")))
    }

    /// The map step for one clip (no state touched: call it in parallel).
    pub fn samples(
        &self,
        clip: u32,
        motion: &Motion,
        source: &SourceClip,
    ) -> Result<Vec<PoseSample>> {
        let rig = self.clip_rig(motion, &source.path)?;
        let hash = hash_bytes(&source.blake3);
        let reservoir = &self.reservoir;
        let accept = move |cell: CellKey, group: u64, key| reservoir.would_accept(cell, group, key);
        let spec = SampleSpec {
            accept: Some(&accept),
            ..self.spec(self.detail, None)
        };
        Ok(clip_samples(motion, &rig, clip, &hash, &spec))
    }

    /// Full samples of the given frames of one clip: the read-back of a streaming build.
    pub fn complete_samples(
        &self,
        clip: u32,
        motion: &Motion,
        source: &SourceClip,
        frames: &[u32],
    ) -> Result<Vec<PoseSample>> {
        let rig = self.clip_rig(motion, &source.path)?;
        let hash = hash_bytes(&source.blake3);
        Ok(clip_samples(
            motion,
            &rig,
            clip,
            &hash,
            &self.spec(Detail::Full, Some(frames)),
        ))
    }

    /// Adds the samples of clip `clip` (its index in the sorted source list).
    /// `offsets` are the clip's rest offsets where it is of the main rig (see
    /// [`Builder::offsets_of`]): the default character's bones are their median.
    pub fn add_samples(
        &mut self,
        clip: u32,
        source: SourceClip,
        offsets: Option<Vec<DVec3>>,
        samples: Vec<PoseSample>,
    ) {
        self.frames += source.frames;
        if let Some(offsets) = offsets {
            self.offsets.offer(clip, &source.blake3, offsets);
        }
        self.sources.insert(clip, source);
        self.reservoir.add(samples);
    }

    /// The rest offsets of `motion`'s rig where it is the main rig (the others' bones do not
    /// make the default character).
    pub fn offsets_of(&self, motion: &Motion) -> Option<Vec<DVec3>> {
        let s = motion.skeleton();
        s.same_rig(&self.skeleton).then(|| s.offsets().to_vec())
    }

    /// Adds one clip.
    pub fn add(&mut self, clip: u32, motion: &Motion, source: SourceClip) -> Result<()> {
        let samples = self.samples(clip, motion, &source)?;
        let track = self.track(clip, motion, &source)?;
        self.add_samples(clip, source, self.offsets_of(motion), samples);
        self.add_track(clip, track);
        Ok(())
    }

    /// Adds many clips, mapping them in parallel.
    pub fn add_many(&mut self, clips: Vec<(u32, Motion, SourceClip)>) -> Result<()> {
        type Mapped = Result<(Vec<PoseSample>, Option<ClipTrack>)>;
        let mapped: Vec<Mapped> = clips
            .par_iter()
            .map(|(i, m, s)| Ok((self.samples(*i, m, s)?, self.track(*i, m, s)?)))
            .collect();
        for ((clip, motion, source), mapped) in clips.into_iter().zip(mapped) {
            let offsets = self.offsets_of(&motion);
            let (samples, track) = mapped?;
            self.add_samples(clip, source, offsets, samples);
            self.add_track(clip, track);
        }
        Ok(())
    }

    /// Cells and poses held so far.
    pub fn progress(&self) -> (usize, usize, u64) {
        (self.reservoir.cells(), self.reservoir.len(), self.frames)
    }

    /// The reduce and assemble steps (a builder that kept full samples).
    pub fn finish(self) -> Result<PoseDatabase> {
        if self.detail == Detail::Light {
            return Err(Error::invalid(
                "a streaming build reads its chosen frames back: use finish_with",
            ));
        }
        self.finish_with(|_| Err(Error::invalid("nothing to read back")))
    }

    /// The reduce step, the read-back of the chosen frames (`reload` gives clip `i`'s motion and
    /// source again; its content hash must not have changed), and the assemble step.
    pub fn finish_with(
        self,
        reload: impl Fn(u32) -> Result<(Motion, SourceClip)> + Sync,
    ) -> Result<PoseDatabase> {
        self.reduce()?.complete(reload)
    }

    /// The reduce step alone: k-means per cell, each cell's reservoir freed as it is reduced.
    pub fn reduce(mut self) -> Result<Reduced> {
        if self.sources.is_empty() || self.reservoir.is_empty() {
            return Err(no_frames());
        }
        let s = &self.settings;
        // Cells are converted as the threads take them (the order is restored by the assembly).
        let mut cells: Vec<(CellKey, Vec<PoseSample>)> = std::mem::take(&mut self.reservoir)
            .drain()
            .par_bridge()
            .map(|(key, samples)| (key, reduce_cell(s, key, samples)))
            .collect();
        cells.sort_by_key(|(key, _)| *key);
        Ok(Reduced {
            builder: self,
            cells,
        })
    }
}

/// A build after its reduce step: the representatives of every cell, light ones in a streaming
/// build until [`Reduced::complete`] reads their frames back.
pub struct Reduced {
    builder: Builder,
    cells: Vec<(CellKey, Vec<PoseSample>)>,
}

impl Reduced {
    /// The read-back (a streaming build's) and the assemble step.
    pub fn complete(
        self,
        reload: impl Fn(u32) -> Result<(Motion, SourceClip)> + Sync,
    ) -> Result<PoseDatabase> {
        let Reduced { builder, cells } = self;
        let cells = if builder.detail == Detail::Light {
            let full = chosen_frames(&cells)
                .par_iter()
                .map(|(&clip, frames)| {
                    let (motion, source) = reload(clip)?;
                    let recorded = builder.sources.get(&clip).map(|s| s.blake3.as_str());
                    if recorded != Some(source.blake3.as_str()) {
                        return Err(Error::invalid(format!(
                            "{}: the file changed during the build",
                            source.path
                        )));
                    }
                    builder.complete_samples(clip, &motion, &source, frames)
                })
                .collect::<Result<Vec<_>>>()?;
            fill_in(cells, full.into_iter().flatten().collect())?
        } else {
            cells
        };
        assemble_build(
            &builder.skeleton,
            builder.settings,
            builder.sources,
            &builder.offsets.offsets(),
            (cells, builder.tracks),
        )
    }
}

/// The frames k-means chose, by clip (what a streaming build reads back).
pub fn chosen_frames(reduced: &[(CellKey, Vec<PoseSample>)]) -> BTreeMap<u32, Vec<u32>> {
    let mut chosen: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    for s in reduced.iter().flat_map(|(_, samples)| samples) {
        chosen.entry(s.clip).or_default().push(s.frame);
    }
    chosen.values_mut().for_each(|frames| {
        frames.sort_unstable();
        frames.dedup();
    });
    chosen
}

/// The reduced cells with each light sample replaced by the full one of the same clip and frame.
pub fn fill_in(
    mut reduced: Vec<(CellKey, Vec<PoseSample>)>,
    full: Vec<PoseSample>,
) -> Result<Vec<(CellKey, Vec<PoseSample>)>> {
    let mut by_frame: BTreeMap<(u32, u32), PoseSample> =
        full.into_iter().map(|s| ((s.clip, s.frame), s)).collect();
    for (_, samples) in &mut reduced {
        for s in samples.iter_mut() {
            if !s.rotations.is_empty() {
                continue;
            }
            let complete = by_frame.remove(&(s.clip, s.frame)).ok_or_else(|| {
                Error::invalid(format!(
                    "clip {} frame {}: chosen by k-means but not read back",
                    s.clip, s.frame
                ))
            })?;
            *s = complete;
        }
    }
    Ok(reduced)
}

impl Builder {
    /// The clip indices held so far and their sources.
    pub fn sources(&self) -> &BTreeMap<u32, SourceClip> {
        &self.sources
    }
}

fn no_frames() -> Error {
    Error::invalid("the library holds no frames to build a pose database from")
}

/// The reduce step for one cell: per rig group, k-means over its bottom-k samples (in key
/// order, as [`CellReservoir::into_cells`](super::CellReservoir::into_cells) or
/// [`bottom_k`](super::bottom_k) give them), the representatives larger clusters first, the
/// groups in their order. Each rig keeps the representatives a library of its clips alone would
/// give the cell: a mix of rigs (other bodies, other proportions) adds poses to a library's and
/// never replaces them.
pub fn reduce_cell(
    settings: &BuildSettings,
    cell: CellKey,
    mut samples: Vec<PoseSample>,
) -> Vec<PoseSample> {
    // Stable: each group keeps its samples' key order.
    samples.sort_by_key(|s| s.group);
    let mut out = Vec::new();
    while !samples.is_empty() {
        let group = samples[0].group;
        let end = samples.partition_point(|s| s.group == group);
        let rest = samples.split_off(end);
        out.extend(representatives(
            cell,
            std::mem::replace(&mut samples, rest),
            settings.poses_per_cell,
            settings.kmeans_iterations,
            settings.seed,
        ));
    }
    out
}

/// What the build's map stage reduced: each cell's representatives, each clip's track.
pub type ReducedBuild = (Vec<(CellKey, Vec<PoseSample>)>, BTreeMap<u32, ClipTrack>);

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
    (mut reduced, tracks): ReducedBuild,
) -> Result<PoseDatabase> {
    if sources.is_empty() || reduced.iter().all(|(_, s)| s.is_empty()) {
        return Err(no_frames());
    }
    let plan = BuildPlan::new(first, &settings.effectors)?;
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
    let index = index_of(&settings, tracks, &renumber)?;
    Ok(assemble(skeleton, &plan, settings, sources, frames, reduced)?.with_motion_index(index))
}

/// The motion index of `tracks` (clips renumbered as the sources are), fitted; None for no
/// tracks.
fn index_of(
    settings: &BuildSettings,
    tracks: BTreeMap<u32, ClipTrack>,
    renumber: &BTreeMap<u32, u32>,
) -> Result<Option<MotionIndex>> {
    if tracks.is_empty() {
        return Ok(None);
    }
    let clips: Vec<ClipTrack> = tracks
        .into_iter()
        .filter_map(|(old, mut t)| {
            t.clip = *renumber.get(&old)?;
            Some(t)
        })
        .collect();
    Ok(Some(fit_index(settings.index_hz, clips)))
}

/// Whether `effectors` include the head and both hands: the trackers a three-point body has.
pub fn tracked_effectors(effectors: &[Slot]) -> bool {
    use crate::roles::{LimbPart, Side};
    let has = |s: Slot| effectors.contains(&s);
    has(Slot::Head)
        && has(Slot::Limb(LimbPart::Hand, Side::Right))
        && has(Slot::Limb(LimbPart::Hand, Side::Left))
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
    plan: &BuildPlan,
    settings: BuildSettings,
    sources: Vec<SourceClip>,
    frames: u64,
    cells: Vec<(CellKey, Vec<PoseSample>)>,
) -> Result<PoseDatabase> {
    let mut arrays = PoseArrays::default();
    let mut features: Vec<Vec<f32>> = Vec::new();
    let main_rig = super::plan::rig_group(&skeleton);
    let mut of_main = Vec::new();
    arrays.cell_starts.push(0);
    for (key, samples) in cells {
        if samples.is_empty() {
            continue;
        }
        arrays.cell_keys.push(key);
        for s in samples {
            push_sample(&mut arrays, &s);
            of_main.push(s.group == main_rig);
            features.push(s.feature);
        }
        arrays.cell_starts.push(arrays.origins.len() as u32);
    }
    if features.is_empty() {
        return Err(no_frames());
    }
    // The rotations as the file holds them (packed), so that a database just built and one
    // read back are the same; the limits learned from those.
    arrays.packed = arrays.rotations.iter().map(|&q| pack_rotation(q)).collect();
    arrays.rotations = arrays.packed.iter().map(|&b| unpack_rotation(b)).collect();
    for pose in arrays.rotations.chunks_exact(SLOTS) {
        let canonical: [DQuat; SLOTS] = std::array::from_fn(|s| pose[s]);
        arrays.seen.observe(&canonical);
    }
    let header = Header {
        format_version: FORMAT_VERSION,
        rigs: rig_summary(&skeleton, &sources),
        skeleton,
        body_size_cm: plan.body_size_cm,
        effectors: plan.effectors.iter().map(|s| s.name()).collect(),
        settings,
        sources,
        neutral: nearest_to_mean(&features, 3 * feature_slots().count(), &of_main),
        frames,
        library: Vec::new(),
        motion_index: None,
    };
    PoseDatabase::new(header, arrays)
}

/// One sample's arrays, normalised and rounded to f32 as the file stores them: a database in
/// memory equals the one loaded back from its file, bit for bit.
fn push_sample(arrays: &mut PoseArrays, s: &PoseSample) {
    let quat = |q: [f32; 4]| {
        let unit = DQuat::from_array(q.map(f64::from)).normalize();
        DQuat::from_array(unit.to_array().map(|x| x as f32 as f64))
    };
    let vec3 = |v: &[f32; 3]| DVec3::from_array(v.map(f64::from));
    arrays
        .rotations
        .extend(s.rotations.iter().map(|&q| quat(q)));
    arrays.effectors.extend(s.effectors.iter().map(vec3));
    arrays.history.extend(s.history.iter().map(vec3));
    arrays.root_heights.push(s.root_height as f64);
    arrays.root_tilts.push(quat(s.root_tilt));
    arrays.origins.push([s.clip, s.frame]);
}

/// The rigs of the sources, the main one (`main`'s) first, then by clips.
fn rig_summary(main: &Skeleton, sources: &[SourceClip]) -> Vec<RigSummary> {
    let mut clips: BTreeMap<&str, u64> = BTreeMap::new();
    for s in sources {
        *clips.entry(s.rig.as_str()).or_default() += 1;
    }
    let main_id = main.rig_id();
    let mut rigs: Vec<RigSummary> = clips
        .into_iter()
        .map(|(rig, clips)| RigSummary {
            joints: if rig == main_id { main.len() } else { 0 },
            rig: rig.to_string(),
            clips,
        })
        .collect();
    rigs.sort_by(|a, b| {
        (b.rig == main_id)
            .cmp(&(a.rig == main_id))
            .then(b.clips.cmp(&a.clips))
            .then(a.rig.cmp(&b.rig))
    });
    rigs
}

/// Index of the pose whose body shape (the first `dim` feature values: the feature slots'
/// positions, without the effector path) is nearest the mean shape.
/// The neutral pose: of the poses `of_main` marks (the default character's rig's; all where it
/// has none), the one nearest their mean. Another rig's poses do not move it: a library mixed
/// with another rig's clips keeps the neutral pose it had alone (its bodies start from it, stand
/// as it does, and the field blends about it; a character of the other rig has its own, derived
/// when it is retargeted: `field::neutral_of`).
fn nearest_to_mean(features: &[Vec<f32>], dim: usize, of_main: &[bool]) -> usize {
    let dim = dim.min(features[0].len());
    let any_main = of_main.iter().any(|&m| m);
    let kept: Vec<usize> = (0..features.len())
        .filter(|&p| of_main.get(p).copied().unwrap_or(true) || !any_main)
        .collect();
    let mut mean = vec![0.0f64; dim];
    for &p in &kept {
        for (m, &x) in mean.iter_mut().zip(&features[p]) {
            *m += x as f64;
        }
    }
    mean.iter_mut().for_each(|m| *m /= kept.len().max(1) as f64);
    let d = |f: &Vec<f32>| {
        f[..dim]
            .iter()
            .zip(&mean)
            .map(|(&x, m)| (x as f64 - m).powi(2))
            .sum::<f64>()
    };
    kept.into_iter()
        .min_by(|&a, &b| d(&features[a]).total_cmp(&d(&features[b])))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(group: u64, i: u32) -> PoseSample {
        let x = (i % 17) as f32 * 0.3 + group as f32;
        PoseSample {
            priority: u64::from(i),
            clip: group as u32,
            frame: i,
            group,
            cell: [0; 3],
            root_height: 0.0,
            root_tilt: [0.0, 0.0, 0.0, 1.0],
            rotations: vec![],
            effectors: vec![],
            history: vec![],
            feature: vec![x, (i % 5) as f32, -x],
        }
    }

    #[test]
    fn a_cell_keeps_each_rigs_representatives_as_alone() {
        let settings = BuildSettings {
            poses_per_cell: 4,
            ..BuildSettings::default()
        };
        let main: Vec<PoseSample> = (0..60).map(|i| sample(9, i)).collect();
        let other: Vec<PoseSample> = (0..200).map(|i| sample(2, i)).collect();
        let alone = reduce_cell(&settings, [0; 3], main.clone());
        let mixed = reduce_cell(&settings, [0; 3], [main, other].concat());
        assert_eq!(alone.len(), 4);
        assert_eq!(mixed.len(), 8);
        assert!(mixed[..4].iter().all(|s| s.group == 2));
        assert_eq!(mixed[4..], alone[..]);
    }
}
