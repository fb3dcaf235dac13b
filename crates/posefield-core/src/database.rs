//! The pose database: representative library poses bucketed in a sparse 3D grid of cells by
//! effector position in the character root's space. Read-only at runtime.
//!
//! ```no_run
//! # use posefield_core::{PoseDatabase, archive};
//! # use glam::DVec3;
//! let db = archive::load("poses.pfdb".as_ref()).unwrap();
//! let mut found = Vec::new();
//! db.candidates(DVec3::new(-20.0, 10.0, 25.0), 15.0 / db.skeleton().cm_per_unit(), &mut found);
//! for c in &found {
//!     println!("pose {} at {:.1} cm", c.pose, c.distance * db.skeleton().cm_per_unit());
//! }
//! ```

use glam::{DQuat, DVec3, IVec3};

use crate::format::{CellKey, Header};
use crate::pose::{transforms_into, Pose, Space, Transform};
use crate::skeleton::Skeleton;

/// A stored pose retrieved for a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Index of the stored pose.
    pub pose: u32,
    /// Distance from the query to the pose's (first) effector, rig units.
    pub distance: f64,
}

/// Pose arrays, one entry per stored pose (joint-major within a pose).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoseArrays {
    /// Local rotations, `poses × joints`.
    pub rotations: Vec<DQuat>,
    /// Effector positions in root space, `poses × effectors`, rig units.
    pub effectors: Vec<DVec3>,
    /// Past effector positions in each pose's root space, `poses × effectors × lags`, rig units
    /// (lags in seconds: `settings.history_s`).
    pub history: Vec<DVec3>,
    /// Root height above the floor, rig units.
    pub root_heights: Vec<f64>,
    /// Root rotation relative to its heading.
    pub root_tilts: Vec<DQuat>,
    /// Source `(clip, frame)` of each pose.
    pub origins: Vec<[u32; 2]>,
    /// Cell keys, sorted; poses are grouped by cell in this order.
    pub cell_keys: Vec<CellKey>,
    /// Start of each cell's poses, plus the total at the end (`cells + 1` entries).
    pub cell_starts: Vec<u32>,
}

/// A read-only pose database.
#[derive(Clone, Debug)]
pub struct PoseDatabase {
    header: Header,
    arrays: PoseArrays,
    /// Root-space joint positions of every stored pose (derived at load).
    model: Vec<DVec3>,
    grid: Grid,
}

impl PoseDatabase {
    /// A database from its parts; derives the lookup grid and root-space positions.
    pub fn new(header: Header, arrays: PoseArrays) -> crate::Result<Self> {
        validate(&header, &arrays)?;
        let model = model_positions(&header.skeleton, &arrays.rotations);
        let cell = header.settings.cell_size_cm / header.skeleton.cm_per_unit();
        let grid = Grid::new(&arrays.cell_keys, cell);
        Ok(PoseDatabase {
            header,
            arrays,
            model,
            grid,
        })
    }

    /// The header (rig, settings, sources).
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The pose arrays.
    pub fn arrays(&self) -> &PoseArrays {
        &self.arrays
    }

    /// The rig.
    pub fn skeleton(&self) -> &Skeleton {
        &self.header.skeleton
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

    /// Effector joints.
    pub fn effectors(&self) -> &[usize] {
        &self.header.effectors
    }

    /// Cell edge in rig units.
    pub fn cell_size(&self) -> f64 {
        self.grid.cell
    }

    /// Local rotations of stored pose `i`.
    pub fn rotations(&self, i: usize) -> &[DQuat] {
        let j = self.skeleton().len();
        &self.arrays.rotations[i * j..(i + 1) * j]
    }

    /// Root-space joint positions of stored pose `i`.
    pub fn model_positions(&self, i: usize) -> &[DVec3] {
        let j = self.skeleton().len();
        &self.model[i * j..(i + 1) * j]
    }

    /// Root-space effector positions of stored pose `i`.
    pub fn effector_positions(&self, i: usize) -> &[DVec3] {
        let e = self.header.effectors.len();
        &self.arrays.effectors[i * e..(i + 1) * e]
    }

    /// Where effector `e` of stored pose `i` was at each history lag, in the pose's root space.
    pub fn effector_history(&self, i: usize, e: usize) -> &[DVec3] {
        let h = self.header.settings.history_s.len();
        let at = (i * self.header.effectors.len() + e) * h;
        &self.arrays.history[at..at + h]
    }

    /// Stored pose `i` as a pose of the database's skeleton.
    pub fn pose(&self, i: usize) -> Pose {
        Pose {
            rotations: self.rotations(i).to_vec(),
            translations: self.skeleton().offsets().to_vec(),
        }
    }

    /// The neutral pose's index.
    pub fn neutral(&self) -> usize {
        self.header.neutral
    }

    /// Every stored pose whose first effector lies within `radius` (rig units) of `target`
    /// (root space, rig units), in cell order. `out` is cleared first.
    pub fn candidates(&self, target: DVec3, radius: f64, out: &mut Vec<Candidate>) {
        out.clear();
        if !(target.is_finite() && radius.is_finite() && radius >= 0.0) {
            return;
        }
        let e = self.header.effectors.len();
        let r2 = radius * radius;
        let effectors = &self.arrays.effectors;
        self.grid.cells_near(target, radius, |c| {
            let (start, end) = (self.arrays.cell_starts[c], self.arrays.cell_starts[c + 1]);
            for p in start..end {
                let d2 = effectors[p as usize * e].distance_squared(target);
                if d2 <= r2 {
                    out.push(Candidate {
                        pose: p,
                        distance: d2.sqrt(),
                    });
                }
            }
        });
    }

    /// The stored pose whose first effector is nearest `target` (root space).
    pub fn nearest(&self, target: DVec3) -> Candidate {
        let e = self.header.effectors.len();
        let mut best = Candidate {
            pose: self.header.neutral as u32,
            distance: f64::INFINITY,
        };
        for (p, pos) in self.arrays.effectors.iter().step_by(e).enumerate() {
            let d = pos.distance_squared(target);
            if d < best.distance {
                best = Candidate {
                    pose: p as u32,
                    distance: d,
                };
            }
        }
        best.distance = best.distance.sqrt();
        best
    }

    /// The `k` stored poses whose first effector is nearest `target`, nearest first. `out` is
    /// cleared first.
    pub fn nearest_k(&self, target: DVec3, k: usize, out: &mut Vec<Candidate>) {
        out.clear();
        let e = self.header.effectors.len();
        out.extend(
            self.arrays
                .effectors
                .iter()
                .step_by(e)
                .enumerate()
                .map(|(p, pos)| Candidate {
                    pose: p as u32,
                    distance: pos.distance(target),
                }),
        );
        let k = k.min(out.len());
        if k == 0 {
            out.clear();
            return;
        }
        if k < out.len() {
            out.select_nth_unstable_by(k - 1, |a, b| a.distance.total_cmp(&b.distance));
            out.truncate(k);
        }
        out.sort_by(|a, b| a.distance.total_cmp(&b.distance));
    }

    /// Bytes the pose arrays take in memory (what the runtime holds, derived data included).
    pub fn memory_bytes(&self) -> usize {
        let a = &self.arrays;
        32 * a.rotations.len()
            + 24 * (a.effectors.len() + a.history.len() + self.model.len())
            + 40 * a.root_heights.len()
            + 8 * a.origins.len()
            + 16 * a.cell_keys.len()
            + 4 * self.grid.slots.len()
    }
}

fn validate(header: &Header, a: &PoseArrays) -> crate::Result<()> {
    let bad = |m: &str| Err(crate::Error::database("pose database", m));
    let poses = a.origins.len();
    let (j, e) = (header.skeleton.len(), header.effectors.len());
    if poses == 0 {
        return bad("it holds no poses");
    }
    if a.rotations.len() != poses * j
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
    if header.neutral >= poses || header.effectors.iter().any(|&x| x >= j) {
        return bad("an index points outside the arrays");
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

fn model_positions(skeleton: &Skeleton, rotations: &[DQuat]) -> Vec<DVec3> {
    let j = skeleton.len();
    let offsets = skeleton.offsets();
    let root = skeleton.roles().root;
    let mut out = Vec::with_capacity(rotations.len());
    let mut t = vec![Transform::IDENTITY; j];
    for pose in rotations.chunks(j) {
        transforms_into(skeleton, pose, offsets, Space::World, &mut t);
        let root_from_world = t[root].inverse();
        out.extend(t.iter().map(|x| root_from_world.point(x.translation)));
    }
    out
}

/// Dense lookup over the bounding box of the occupied cells (a few thousand slots for a human
/// reach volume): one array read per cell instead of a hash lookup.
#[derive(Clone, Debug)]
struct Grid {
    cell: f64,
    min: IVec3,
    dims: IVec3,
    /// Cell index per slot, `u32::MAX` where empty.
    slots: Vec<u32>,
}

impl Grid {
    fn new(keys: &[CellKey], cell: f64) -> Grid {
        let (mut min, mut max) = (IVec3::MAX, IVec3::MIN);
        for k in keys {
            let k = IVec3::from_array(*k);
            min = min.min(k);
            max = max.max(k);
        }
        if keys.is_empty() {
            return Grid {
                cell,
                min: IVec3::ZERO,
                dims: IVec3::ZERO,
                slots: vec![],
            };
        }
        let dims = max - min + IVec3::ONE;
        let mut slots = vec![u32::MAX; (dims.x * dims.y * dims.z) as usize];
        for (c, k) in keys.iter().enumerate() {
            let k = IVec3::from_array(*k) - min;
            slots[((k.z * dims.y + k.y) * dims.x + k.x) as usize] = c as u32;
        }
        Grid {
            cell,
            min,
            dims,
            slots,
        }
    }

    /// Calls `visit(cell index)` for each occupied cell overlapping the ball.
    fn cells_near(&self, target: DVec3, radius: f64, mut visit: impl FnMut(usize)) {
        if self.slots.is_empty() {
            return;
        }
        let lo = ((target - radius) / self.cell).floor();
        let hi = ((target + radius) / self.cell).floor();
        let clamp = |v: f64, min: i32, dim: i32| {
            (v.clamp(i32::MIN as f64 / 2.0, i32::MAX as f64 / 2.0) as i32 - min).clamp(-1, dim)
        };
        let (x0, x1) = (
            clamp(lo.x, self.min.x, self.dims.x).max(0),
            clamp(hi.x, self.min.x, self.dims.x).min(self.dims.x - 1),
        );
        let (y0, y1) = (
            clamp(lo.y, self.min.y, self.dims.y).max(0),
            clamp(hi.y, self.min.y, self.dims.y).min(self.dims.y - 1),
        );
        let (z0, z1) = (
            clamp(lo.z, self.min.z, self.dims.z).max(0),
            clamp(hi.z, self.min.z, self.dims.z).min(self.dims.z - 1),
        );
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = ((z * self.dims.y + y) * self.dims.x) as usize;
                for x in x0..=x1 {
                    let c = self.slots[row + x as usize];
                    if c != u32::MAX {
                        visit(c as usize);
                    }
                }
            }
        }
    }
}
