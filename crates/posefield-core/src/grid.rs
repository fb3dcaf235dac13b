//! Points bucketed in cubic cells, for "every point within r of here" queries: the paper's grid
//! of effector positions. A dense array over the occupied cells' bounding box (a few thousand
//! slots for a human reach volume) maps a cell to its points with one read instead of a hash
//! lookup, and each cell's points lie together in memory.

use glam::{DVec3, IVec3};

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
}
