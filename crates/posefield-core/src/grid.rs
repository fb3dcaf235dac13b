//! Points bucketed in cubic cells, for "every point within r of here" queries: the paper's grid
//! of effector positions. A dense array over the occupied cells' bounding box (a few thousand
//! slots for a human reach volume) maps a cell to its points with one read instead of a hash
//! lookup, and each cell's points lie together in memory. A solver's retrieval walks them four
//! at a time in single precision ([`CellGrid::nearest_within`]).

use glam::{DVec3, IVec3};
use wide::f32x4;

use crate::format::CellKey;

/// A stored point found near a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Index of the point (the stored pose).
    pub pose: u32,
    /// Its distance from the query.
    pub distance: f64,
}

/// Points grouped by cell.
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    cell: f64,
    min: IVec3,
    dims: IVec3,
    /// Cell index per dense slot, `u32::MAX` where empty.
    slots: Vec<u32>,
    /// Where each cell's points start in `points`, and the total at the end.
    starts: Vec<u32>,
    /// The points, cell by cell.
    points: Vec<DVec3>,
    /// The index of each point in the caller's numbering.
    ids: Vec<u32>,
    /// Each cell's points' bounding box (lowest, highest corner): a query skips a cell whose box
    /// lies beyond its radius without reading the points.
    bounds: Vec<(DVec3, DVec3)>,
    /// The points again, four at a time in single precision.
    blocks: Blocks,
}

/// The cell of `p` for cells of edge `cell`.
pub fn cell_of(p: DVec3, cell: f64) -> CellKey {
    let k = (p / cell).floor();
    [k.x as i32, k.y as i32, k.z as i32]
}

impl CellGrid {
    /// A grid of points already grouped by cell: `keys` sorted, cell `c` holding
    /// `points[starts[c]..starts[c + 1]]`, numbered in that order.
    pub fn grouped(keys: &[CellKey], starts: &[u32], points: Vec<DVec3>, cell: f64) -> CellGrid {
        let ids = (0..points.len() as u32).collect();
        let mut grid = CellGrid {
            cell,
            starts: starts.to_vec(),
            points,
            ids,
            ..Default::default()
        };
        grid.index_cells(keys);
        grid
    }

    /// A grid of `points` in cells of edge `cell`.
    pub fn of_points(points: &[DVec3], cell: f64) -> CellGrid {
        let mut order: Vec<(CellKey, u32)> = points
            .iter()
            .enumerate()
            .map(|(i, &p)| (cell_of(p, cell), i as u32))
            .collect();
        order.sort_unstable();
        let mut keys: Vec<CellKey> = Vec::new();
        let mut starts = Vec::new();
        for (at, (key, _)) in order.iter().enumerate() {
            if keys.last() != Some(key) {
                keys.push(*key);
                starts.push(at as u32);
            }
        }
        starts.push(order.len() as u32);
        let mut grid = CellGrid {
            cell,
            starts,
            points: order.iter().map(|&(_, i)| points[i as usize]).collect(),
            ids: order.iter().map(|&(_, i)| i).collect(),
            ..Default::default()
        };
        grid.index_cells(&keys);
        grid
    }

    fn index_cells(&mut self, keys: &[CellKey]) {
        let (mut min, mut max) = (IVec3::MAX, IVec3::MIN);
        for k in keys {
            min = min.min(IVec3::from_array(*k));
            max = max.max(IVec3::from_array(*k));
        }
        if keys.is_empty() {
            return;
        }
        let dims = max - min + IVec3::ONE;
        let mut slots = vec![u32::MAX; (dims.x * dims.y * dims.z) as usize];
        for (c, k) in keys.iter().enumerate() {
            let k = IVec3::from_array(*k) - min;
            slots[((k.z * dims.y + k.y) * dims.x + k.x) as usize] = c as u32;
        }
        (self.min, self.dims, self.slots) = (min, dims, slots);
        self.bounds = self
            .starts
            .windows(2)
            .map(|w| {
                let points = &self.points[w[0] as usize..w[1] as usize];
                let lo = points.iter().fold(DVec3::INFINITY, |a, &p| a.min(p));
                let hi = points.iter().fold(DVec3::NEG_INFINITY, |a, &p| a.max(p));
                (lo, hi)
            })
            .collect();
        self.blocks = Blocks::new(&self.points, &self.ids, &self.starts);
    }

    /// Cell edge.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Every point within `radius` of `target`, cell by cell. `out` is cleared first.
    pub fn within(&self, target: DVec3, radius: f64, out: &mut Vec<Candidate>) {
        out.clear();
        if !(target.is_finite() && radius.is_finite() && radius >= 0.0) {
            return;
        }
        let r2 = radius * radius;
        self.cells_near(target, radius, |c| {
            // The box's nearest point is no farther in any coordinate than a point inside it, so
            // (floating point being monotonic) a box beyond the radius holds no point within it.
            let (lo, hi) = self.bounds[c];
            if (target - target.max(lo).min(hi)).length_squared() > r2 {
                return;
            }
            let (start, end) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            for (p, id) in self.points[start..end].iter().zip(&self.ids[start..end]) {
                let d2 = p.distance_squared(target);
                if d2 <= r2 {
                    out.push(Candidate {
                        pose: *id,
                        distance: d2.sqrt(),
                    });
                }
            }
        });
    }

    /// The `cap` points nearest `target` within `radius` (every one within it where there are
    /// no more), into `out` (cleared first) with their distances; returns the distance of the
    /// nearest one left out, or `radius` where none was (a kernel shrunk to it meets `radius` as
    /// the count meets the cap). What a solver's step retrieves with: each cell's points four at
    /// a time in single precision (within metres of the origin, distances to about 1e-5 of a
    /// unit). The cells are walked nearest first, and once more than `cap` points are found the
    /// ball shrinks to the farthest one that still matters: a denser library fills the cap
    /// sooner and the walk stops sooner, so its cost does not grow with the poses stored.
    pub fn nearest_within(
        &self,
        target: DVec3,
        radius: f64,
        cap: usize,
        out: &mut Vec<Candidate>,
    ) -> f64 {
        out.clear();
        if !(target.is_finite() && radius.is_finite() && radius >= 0.0) {
            return radius;
        }
        let at = target.to_array().map(|c| f32x4::splat(c as f32));
        let mut r2 = radius * radius;
        let box_d2 = |c: usize| {
            let (lo, hi) = self.bounds[c];
            (target - target.max(lo).min(hi)).length_squared()
        };
        let mut visit = |c: usize, r2: &mut f64| {
            self.blocks.within(c, at, f32x4::splat(*r2 as f32), out);
            // The (cap + 1)-th nearest so far bounds every point that can still matter.
            if out.len() >= 2 * (cap + 1) {
                *r2 = r2.min(keep_nearest(out, cap + 1));
            }
        };
        let mut walk = NearFirst::default();
        self.cells_near(target, radius, |c| walk.add(c, box_d2(c), r2));
        if walk.overflow {
            self.cells_near(target, radius, |c| {
                if box_d2(c) <= r2 {
                    visit(c, &mut r2);
                }
            });
        } else {
            for &(d2, c) in walk.sorted() {
                if d2 > r2 {
                    break;
                }
                visit(c as usize, &mut r2);
            }
        }
        // The distances are squared until here.
        let mut cut = radius;
        if out.len() > cap {
            out.select_nth_unstable_by(cap, |a, b| a.distance.total_cmp(&b.distance));
            cut = out[cap].distance.sqrt().min(radius);
            out.truncate(cap);
        }
        out.iter_mut().for_each(|c| c.distance = c.distance.sqrt());
        cut
    }

    /// The `k` points nearest `target`, nearest first (every point looked at: for targets
    /// beyond the cells). `out` is cleared first.
    pub fn nearest_k(&self, target: DVec3, k: usize, out: &mut Vec<Candidate>) {
        out.clear();
        out.extend(self.points.iter().zip(&self.ids).map(|(p, &id)| Candidate {
            pose: id,
            distance: p.distance(target),
        }));
        let k = k.min(out.len());
        if k == 0 {
            out.clear();
            return;
        }
        if k < out.len() {
            out.select_nth_unstable_by(k - 1, |a, b| a.distance.total_cmp(&b.distance));
            out.truncate(k);
        }
        out.sort_by(|a, b| a.distance.total_cmp(&b.distance).then(a.pose.cmp(&b.pose)));
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        4 * (self.slots.len() + self.starts.len() + self.ids.len())
            + 24 * self.points.len()
            + 48 * self.bounds.len()
            + 64 * self.blocks.xyz.len()
    }

    /// Calls `visit(cell index)` for each occupied cell overlapping the ball.
    fn cells_near(&self, target: DVec3, radius: f64, mut visit: impl FnMut(usize)) {
        if self.slots.is_empty() {
            return;
        }
        let lo = ((target - radius) / self.cell).floor();
        let hi = ((target + radius) / self.cell).floor();
        // In i64: a query far from the cells must not overflow, whatever the cells' keys.
        let range = |lo: f64, hi: f64, min: i32, dim: i32| {
            let at = |v: f64| {
                let v = v.clamp(i32::MIN as f64, i32::MAX as f64) as i64 - i64::from(min);
                v.clamp(-1, i64::from(dim)) as i32
            };
            (at(lo).max(0), at(hi).min(dim - 1))
        };
        let (x0, x1) = range(lo.x, hi.x, self.min.x, self.dims.x);
        let (y0, y1) = range(lo.y, hi.y, self.min.y, self.dims.y);
        let (z0, z1) = range(lo.z, hi.z, self.min.z, self.dims.z);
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

/// Keeps the `keep` nearest of `out` (squared distances) and returns the farthest kept one's.
fn keep_nearest(out: &mut Vec<Candidate>, keep: usize) -> f64 {
    out.select_nth_unstable_by(keep - 1, |a, b| a.distance.total_cmp(&b.distance));
    out.truncate(keep);
    out[keep - 1].distance
}

/// The cells a query's ball overlaps, by their boxes' squared distance, on the stack (a
/// kernel's ball overlaps a few dozen cells; with more than [`NEAR_FIRST_CELLS`] the walk is
/// the grid's order instead: the same points, the ball shrinking later).
struct NearFirst {
    cells: [(f64, u32); NEAR_FIRST_CELLS],
    len: usize,
    overflow: bool,
}

/// See [`NearFirst`].
const NEAR_FIRST_CELLS: usize = 256;

impl Default for NearFirst {
    fn default() -> NearFirst {
        NearFirst {
            cells: [(0.0, 0); NEAR_FIRST_CELLS],
            len: 0,
            overflow: false,
        }
    }
}

impl NearFirst {
    /// Cell `c` whose box lies `box_d2` (squared) from the query, if within `r2`.
    fn add(&mut self, c: usize, box_d2: f64, r2: f64) {
        if box_d2 > r2 {
            return;
        }
        match self.cells.get_mut(self.len) {
            Some(slot) => *slot = (box_d2, c as u32),
            None => self.overflow = true,
        }
        self.len += 1;
    }

    /// The cells added, nearest first.
    fn sorted(&mut self) -> &[(f64, u32)] {
        let cells = &mut self.cells[..self.len.min(NEAR_FIRST_CELLS)];
        cells.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        cells
    }
}

/// A grid's points four at a time in single precision, coordinate-major within a block (what a
/// query walks with SIMD: one block's four squared distances in a few instructions), each cell's
/// points in whole blocks, the last one padded with points at infinity.
#[derive(Clone, Debug, Default)]
struct Blocks {
    /// Per block: its points' x, y and z.
    xyz: Vec<[f32x4; 3]>,
    /// Per block: its points' indices (the caller's numbering; `u32::MAX` for padding).
    ids: Vec<[u32; 4]>,
    /// Where each cell's blocks start, and the total at the end.
    starts: Vec<u32>,
}

impl Blocks {
    /// The blocks of `points` grouped by cell as `starts` says, numbered by `ids`.
    fn new(points: &[DVec3], ids: &[u32], starts: &[u32]) -> Blocks {
        let mut blocks = Blocks::default();
        for w in starts.windows(2) {
            blocks.starts.push(blocks.xyz.len() as u32);
            let (points, ids) = (
                &points[w[0] as usize..w[1] as usize],
                &ids[w[0] as usize..w[1] as usize],
            );
            for (chunk, id) in points.chunks(4).zip(ids.chunks(4)) {
                let lane = |k: usize, c: usize| chunk.get(k).map_or(f32::INFINITY, |p| p[c] as f32);
                let axis = |c: usize| f32x4::from_array(std::array::from_fn(|k| lane(k, c)));
                blocks.xyz.push([axis(0), axis(1), axis(2)]);
                blocks.ids.push(std::array::from_fn(|k| {
                    id.get(k).copied().unwrap_or(u32::MAX)
                }));
            }
        }
        blocks.starts.push(blocks.xyz.len() as u32);
        blocks
    }

    /// Every point of cell `c` within squared distance `r2` of `target` into `out`, its squared
    /// distance (single precision) as its distance.
    #[inline]
    fn within(&self, c: usize, target: [f32x4; 3], r2: f32x4, out: &mut Vec<Candidate>) {
        let (start, end) = (self.starts[c] as usize, self.starts[c + 1] as usize);
        for (xyz, ids) in self.xyz[start..end].iter().zip(&self.ids[start..end]) {
            let (dx, dy, dz) = (xyz[0] - target[0], xyz[1] - target[1], xyz[2] - target[2]);
            let d2 = dx * dx + dy * dy + dz * dz;
            let mut inside = d2.simd_le(r2).to_bitmask();
            if inside == 0 {
                continue;
            }
            let d2 = d2.to_array();
            while inside != 0 {
                let k = inside.trailing_zeros() as usize;
                inside &= inside - 1;
                out.push(Candidate {
                    pose: ids[k],
                    distance: f64::from(d2[k]),
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_points_within_the_radius() {
        let mut state = 11u64;
        let mut r = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 100.0 - 50.0
        };
        let points: Vec<DVec3> = (0..500).map(|_| DVec3::new(r(), r(), r())).collect();
        let grid = CellGrid::of_points(&points, 10.0);
        let mut out = Vec::new();
        for _ in 0..50 {
            let q = DVec3::new(r(), r(), r());
            grid.within(q, 17.0, &mut out);
            let mut found: Vec<u32> = out.iter().map(|c| c.pose).collect();
            found.sort_unstable();
            let brute: Vec<u32> = (0..points.len() as u32)
                .filter(|&i| points[i as usize].distance(q) <= 17.0)
                .collect();
            assert_eq!(found, brute);
        }
        grid.nearest_k(DVec3::splat(500.0), 3, &mut out);
        assert_eq!(out.len(), 3);
        assert!(out[0].distance <= out[2].distance);
    }

    #[test]
    fn the_nearest_within_are_the_nearest_and_the_cut_the_first_left_out() {
        let mut state = 5u64;
        let mut r = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 60.0 - 30.0
        };
        let points: Vec<DVec3> = (0..20_000).map(|_| DVec3::new(r(), r(), r())).collect();
        // Cells of 10 are walked nearest first; of 1, a ball overlaps more than the walk sorts
        // on the stack (about 670 occupied cells).
        for cell in [10.0, 1.0] {
            let grid = CellGrid::of_points(&points, cell);
            check_nearest_within(&grid, &points, &mut r);
        }
    }

    fn check_nearest_within(grid: &CellGrid, points: &[DVec3], r: &mut impl FnMut() -> f64) {
        let mut out = Vec::new();
        for cap in [1, 10, 1000] {
            for _ in 0..40 {
                let q = DVec3::new(r(), r(), r());
                let cut = grid.nearest_within(q, 12.0, cap, &mut out);
                let mut brute: Vec<(f64, u32)> = (0..points.len() as u32)
                    .map(|i| (points[i as usize].distance(q), i))
                    .filter(|&(d, _)| d <= 12.0)
                    .collect();
                brute.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut found: Vec<(f64, u32)> = out.iter().map(|c| (c.distance, c.pose)).collect();
                found.sort_by(|a, b| a.0.total_cmp(&b.0));
                let kept = brute.len().min(cap);
                assert_eq!(found.len(), kept);
                for (f, b) in found.iter().zip(&brute) {
                    assert_eq!(f.1, b.1);
                    assert!((f.0 - b.0).abs() < 1e-5, "{f:?} {b:?}");
                }
                let want = brute.get(cap).map_or(12.0, |b| b.0);
                assert!((cut - want).abs() < 1e-5, "{cut} {want}");
            }
        }
    }
}
