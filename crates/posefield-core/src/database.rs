//! The pose database: representative library poses bucketed in a sparse 3D grid of cells by
//! effector position in the character frame. Read-only at runtime.
//!
//! Poses are stored rig-independently (see [`character`](crate::character)): each body slot's
//! canonical orientation, and positions in the character frame in centimetres, normalised to one
//! body size ([`Header::body_size_cm`]) so that a cell means the same reach for a tall and a
//! short character. A solver retargets them onto its character once, when it is made.
//!
//! ```no_run
//! # use posefield_core::{PoseDatabase, archive};
//! # use glam::DVec3;
//! let db = archive::load("poses.pfdb".as_ref()).unwrap();
//! let mut found = Vec::new();
//! // 20 cm to the character's right, 10 up, 25 forward of its hips.
//! db.candidates(DVec3::new(-20.0, 10.0, 25.0), 15.0, &mut found);
//! for c in &found {
//!     println!("pose {} at {:.1} cm", c.pose, c.distance);
//! }
//! ```

use std::sync::Arc;

use glam::{DQuat, DVec3};

use crate::character::{Character, Slot, SLOTS};
use crate::format::{CellKey, Header};
use crate::grid::CellGrid;
use crate::limits::SeenRanges;
use crate::pose::{world_from_joints, Pose, Transform};
use crate::skeleton::Skeleton;
use crate::tracking::{MatchIndex, MotionIndex};

pub use crate::grid::Candidate;

/// Pose arrays, one entry per stored pose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoseArrays {
    /// Canonical orientation of every slot (character frame), `poses × SLOTS`: as the file
    /// holds them, [`packed`](PoseArrays::packed) unpacked.
    pub rotations: Vec<DQuat>,
    /// The same rotations packed as the file holds them
    /// ([`pack_rotation`](crate::format::pack_rotation)): written as they are, so that saving
    /// what was read gives the same bytes (unpacking and packing again need not).
    pub packed: Vec<[u8; crate::format::PACKED_BYTES]>,
    /// Effector positions in the character frame (origin at the root), cm at the database's
    /// body size, `poses × effectors`.
    pub effectors: Vec<DVec3>,
    /// Where each effector was `history_s` seconds earlier, seen from the pose's root, in the
    /// same space, `poses × effectors × lags`.
    pub history: Vec<DVec3>,
    /// Root height above the floor, cm at the database's body size.
    pub root_heights: Vec<f64>,
    /// The character frame's rotation relative to the body's heading, in canonical world axes
    /// (`y` up): its tilt and roll.
    pub root_tilts: Vec<DQuat>,
    /// Source `(clip, frame)` of each pose.
    pub origins: Vec<[u32; 2]>,
    /// Cell keys, sorted; poses are grouped by cell in this order.
    pub cell_keys: Vec<CellKey>,
    /// Start of each cell's poses, plus the total at the end (`cells + 1` entries).
    pub cell_starts: Vec<u32>,
    /// Each slot's rotations relative to its parent slot that the stored poses show: what the
    /// solver's joint limits are learned from.
    pub seen: SeenRanges,
}

/// A read-only pose database.
#[derive(Clone, Debug)]
pub struct PoseDatabase {
    header: Header,
    arrays: PoseArrays,
    /// The default character (the header's skeleton).
    character: Character,
    effectors: Vec<Slot>,
    grid: CellGrid,
    /// The library's clips as three trackers saw them (three-point databases).
    motion_index: Option<Arc<MotionIndex>>,
    /// The index as the runtime searches it, built on first use.
    match_index: std::sync::OnceLock<Arc<MatchIndex>>,
}

impl PoseDatabase {
    /// A database from its parts; checks them and derives the lookup grid.
    pub fn new(header: Header, arrays: PoseArrays) -> crate::Result<Self> {
        let character = Character::new(header.skeleton.clone())
            .map_err(|e| crate::Error::database("pose database", e.to_string()))?;
        let effectors = header
            .effectors
            .iter()
            .map(|name| Slot::parse(name))
            .collect::<crate::Result<Vec<_>>>()
            .map_err(|e| crate::Error::database("pose database", e.to_string()))?;
        validate(&header, &arrays)?;
        let e = effectors.len();
        let first: Vec<DVec3> = arrays.effectors.iter().step_by(e).copied().collect();
        let grid = CellGrid::grouped(
            &arrays.cell_keys,
            &arrays.cell_starts,
            first,
            header.settings.cell_size_cm,
        );
        Ok(PoseDatabase {
            header,
            arrays,
            character,
            effectors,
            grid,
            motion_index: None,
            match_index: std::sync::OnceLock::new(),
        })
    }

    /// The same database with `index` as its motion index (its header recorded in the
    /// database's header).
    pub fn with_motion_index(mut self, index: Option<MotionIndex>) -> Self {
        self.header.motion_index = index.as_ref().map(|i| i.header.clone());
        self.motion_index = index.map(Arc::new);
        self.match_index = std::sync::OnceLock::new();
        self
    }

    /// The motion index as the runtime searches it (built once, on first use; None without an
    /// index).
    pub fn match_index(&self) -> Option<Arc<MatchIndex>> {
        let index = self.motion_index.as_ref()?;
        Some(Arc::clone(self.match_index.get_or_init(|| {
            Arc::new(MatchIndex::new(Arc::clone(index)))
        })))
    }

    /// The motion index (None: the database has none; a three-point body then steps as it did
    /// before there was one).
    pub fn motion_index(&self) -> Option<&MotionIndex> {
        self.motion_index.as_deref()
    }

    /// The header (rig, settings, sources).
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The same database, recording that its library was read from `inputs` (see
    /// [`Header::library`]).
    pub fn with_library(mut self, inputs: Vec<String>) -> Self {
        self.header.library = inputs;
        self
    }

    /// The pose arrays.
    pub fn arrays(&self) -> &PoseArrays {
        &self.arrays
    }

    /// The default character's rig.
    pub fn skeleton(&self) -> &Skeleton {
        &self.header.skeleton
    }

    /// The default character.
    pub fn character(&self) -> &Character {
        &self.character
    }

    /// Number of stored poses.
    pub fn len(&self) -> usize {
        self.arrays.origins.len()
    }

    /// True when no pose is stored (never for a built database).
    pub fn is_empty(&self) -> bool {
        self.arrays.origins.is_empty()
    }

    /// Number of cells.
    pub fn num_cells(&self) -> usize {
        self.arrays.cell_keys.len()
    }

    /// The effector slots; the first picks the cell.
    pub fn effectors(&self) -> &[Slot] {
        &self.effectors
    }

    /// The body size positions are normalised to, cm.
    pub fn body_size_cm(&self) -> f64 {
        self.header.body_size_cm
    }

    /// Cell edge, cm.
    pub fn cell_size_cm(&self) -> f64 {
        self.header.settings.cell_size_cm
    }

    /// Canonical slot orientations of stored pose `i`.
    pub fn rotations(&self, i: usize) -> &[DQuat; SLOTS] {
        let at = i * SLOTS;
        self.arrays.rotations[at..at + SLOTS]
            .try_into()
            .expect("validated: SLOTS rotations per pose")
    }

    /// Effector positions of stored pose `i` (character frame, cm at the body size).
    pub fn effector_positions(&self, i: usize) -> &[DVec3] {
        let e = self.effectors.len();
        &self.arrays.effectors[i * e..(i + 1) * e]
    }

    /// Where effector `e` of stored pose `i` was at each history lag, seen from the pose's root.
    pub fn effector_history(&self, i: usize, e: usize) -> &[DVec3] {
        let h = self.header.settings.history_s.len();
        let at = (i * self.effectors.len() + e) * h;
        &self.arrays.history[at..at + h]
    }

    /// Stored pose `i` on the default character (its joints above the root at rest, the root at
    /// identity).
    pub fn pose(&self, i: usize) -> Pose {
        let c = &self.character;
        let mut body = vec![DQuat::IDENTITY; c.body().skeleton().len()];
        c.body_rotations(self.rotations(i), &mut body);
        let (rotations, translations) = c.full_pose(&body, Transform::IDENTITY);
        Pose {
            rotations,
            translations,
        }
    }

    /// Every joint's position in the character frame (origin at the root, rig units) for stored
    /// pose `i` on the default character.
    pub fn model_positions(&self, i: usize) -> Vec<DVec3> {
        let pose = self.pose(i);
        let s = self.skeleton();
        let mut t = vec![Transform::IDENTITY; s.len()];
        world_from_joints(s.parents(), &pose.rotations, &pose.translations, &mut t);
        let from_root = t[s.roles().root].inverse();
        t.iter()
            .map(|x| self.character.frame() * from_root.point(x.translation))
            .collect()
    }

    /// The neutral pose's index.
    pub fn neutral(&self) -> usize {
        self.header.neutral
    }

    /// Every stored pose whose first effector lies within `radius_cm` of `target_cm` (character
    /// frame, cm at the body size), cell by cell. `out` is cleared first.
    pub fn candidates(&self, target_cm: DVec3, radius_cm: f64, out: &mut Vec<Candidate>) {
        self.grid.within(target_cm, radius_cm, out);
    }

    /// The stored pose whose first effector is nearest `target_cm`.
    pub fn nearest(&self, target_cm: DVec3) -> Candidate {
        let mut out = Vec::new();
        self.grid.nearest_k(target_cm, 1, &mut out);
        out.first().copied().unwrap_or(Candidate {
            pose: self.header.neutral as u32,
            distance: f64::INFINITY,
        })
    }

    /// Bytes the pose arrays take in memory.
    pub fn memory_bytes(&self) -> usize {
        let a = &self.arrays;
        32 * (a.rotations.len() + a.root_tilts.len())
            + crate::format::PACKED_BYTES * a.packed.len()
            + 24 * (a.effectors.len() + a.history.len())
            + 8 * (a.root_heights.len() + a.origins.len())
            + 12 * a.cell_keys.len()
            + self.grid.memory_bytes()
    }
}

fn validate(header: &Header, a: &PoseArrays) -> crate::Result<()> {
    let bad = |m: &str| Err(crate::Error::database("pose database", m));
    let poses = a.origins.len();
    let e = header.effectors.len();
    if poses == 0 {
        return bad("it holds no poses");
    }
    if a.rotations.len() != poses * SLOTS
        || a.effectors.len() != poses * e
        || a.history.len() != poses * e * header.settings.history_s.len()
        || a.root_heights.len() != poses
        || a.root_tilts.len() != poses
    {
        return bad("pose arrays have inconsistent shapes");
    }
    if a.cell_starts.len() != a.cell_keys.len() + 1
        || a.cell_starts.first() != Some(&0)
        || a.cell_starts.last().map(|&n| n as usize) != Some(poses)
        || a.cell_starts.windows(2).any(|w| w[0] > w[1])
        || a.cell_keys.windows(2).any(|w| w[0] >= w[1])
    {
        return bad("cell index is inconsistent");
    }
    if header.neutral >= poses || e == 0 {
        return bad("an index points outside the arrays");
    }
    if !(header.body_size_cm.is_finite() && header.body_size_cm > 0.0) {
        return bad("the body size is not a positive length");
    }
    let unit = |q: &DQuat| q.is_finite() && (q.length() - 1.0).abs() < 1e-4;
    let finite = a.rotations.iter().all(unit)
        && a.effectors.iter().all(|v| v.is_finite())
        && a.history.iter().all(|v| v.is_finite())
        && a.root_heights.iter().all(|h| h.is_finite())
        && a.root_tilts.iter().all(unit);
    if !finite {
        return bad("it holds non-finite values or rotations that are not unit quaternions");
    }
    Ok(())
}
