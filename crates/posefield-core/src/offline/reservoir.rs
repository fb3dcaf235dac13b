//! The shuffle step: per cell, the `capacity` poses with the smallest sampling keys (a bottom-k
//! sample). Keys come from clip content and frame index, so the result is the same whatever order
//! clips arrive in or however reservoirs are merged: the property that makes local, streaming and
//! distributed builds byte-identical. Memory is bounded by cells times capacity, not by library
//! size.

use std::collections::BTreeMap;

use super::sample::{CellKey, PoseSample};

/// Per-cell bounded samples.
#[derive(Clone, Debug, Default)]
pub struct CellReservoir {
    capacity: usize,
    cells: BTreeMap<CellKey, Vec<PoseSample>>,
}

fn order(s: &PoseSample) -> (u64, u32, u32) {
    (s.priority, s.clip, s.frame)
}

fn keep_smallest(samples: &mut Vec<PoseSample>, capacity: usize) {
    samples.sort_unstable_by_key(order);
    samples.dedup_by_key(|s| order(s));
    samples.truncate(capacity);
}

impl CellReservoir {
    /// An empty reservoir keeping at most `capacity` poses per cell.
    pub fn new(capacity: usize) -> Self {
        CellReservoir {
            capacity: capacity.max(1),
            cells: BTreeMap::new(),
        }
    }

    /// Adds samples (any order).
    pub fn add(&mut self, samples: impl IntoIterator<Item = PoseSample>) {
        for s in samples {
            let cell = self.cells.entry(s.cell).or_default();
            cell.push(s);
            // Trim lazily: amortised O(1) per sample, never more than twice the capacity held.
            if cell.len() >= 2 * self.capacity {
                keep_smallest(cell, self.capacity);
            }
        }
    }

    /// Adds everything another reservoir holds.
    pub fn merge(&mut self, other: CellReservoir) {
        for (_, samples) in other.cells {
            self.add(samples);
        }
    }

    /// Number of cells with at least one pose.
    pub fn cells(&self) -> usize {
        self.cells.len()
    }

    /// Poses currently held (at most twice the capacity per cell).
    pub fn len(&self) -> usize {
        self.cells.values().map(Vec::len).sum()
    }

    /// True when nothing was added.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The final per-cell samples, cells in key order, samples in key order.
    pub fn into_cells(self) -> BTreeMap<CellKey, Vec<PoseSample>> {
        let capacity = self.capacity;
        let mut cells = self.cells;
        for samples in cells.values_mut() {
            keep_smallest(samples, capacity);
        }
        cells
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(priority: u64, cell: i32) -> PoseSample {
        PoseSample {
            priority,
            clip: (priority % 7) as u32,
            frame: priority as u32,
            cell: [cell, 0, 0],
            root_height: 0.0,
            root_tilt: [0.0, 0.0, 0.0, 1.0],
            rotations: vec![],
            effectors: vec![],
            history: vec![],
            feature: vec![],
        }
    }

    #[test]
    fn order_of_arrival_does_not_matter() {
        let all: Vec<PoseSample> = (0..500u64)
            .map(|i| sample(super::super::sample::splitmix64(i), (i % 3) as i32))
            .collect();
        let mut a = CellReservoir::new(10);
        a.add(all.iter().cloned());
        let mut b = CellReservoir::new(10);
        let mut c = CellReservoir::new(10);
        b.add(all.iter().rev().skip(100).cloned());
        c.add(all.iter().rev().take(100).cloned());
        b.merge(c);
        assert_eq!(a.into_cells(), b.into_cells());
    }

    #[test]
    fn keeps_the_smallest_keys() {
        let mut r = CellReservoir::new(3);
        r.add([5, 1, 9, 3, 7].map(|p| sample(p, 0)));
        let cells = r.into_cells();
        let kept: Vec<u64> = cells[&[0, 0, 0]].iter().map(|s| s.priority).collect();
        assert_eq!(kept, [1, 3, 5]);
    }
}
