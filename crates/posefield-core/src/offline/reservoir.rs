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
    /// Per cell, the smallest samples so far by sampling key: never more than `capacity`.
    cells: BTreeMap<CellKey, BTreeMap<Order, PoseSample>>,
}

/// The sampling key: priority, ties broken by clip and frame.
type Order = (u64, u32, u32);

fn order(s: &PoseSample) -> Order {
    (s.priority, s.clip, s.frame)
}

fn keep_smallest(samples: &mut Vec<PoseSample>, capacity: usize) {
    samples.sort_unstable_by_key(order);
    samples.dedup_by_key(|s| order(s));
    samples.truncate(capacity);
}

/// One cell's bottom-k: the `capacity` samples with the smallest (priority, clip, frame), in that
/// order, duplicates dropped. What [`CellReservoir::into_cells`] gives for a cell, whatever way
/// its samples were split and merged: `bottom_k(a ++ bottom_k(b ++ c))` equals `bottom_k(a ++ b
/// ++ c)`. The merge of a distributed build's shuffle.
pub fn bottom_k(mut samples: Vec<PoseSample>, capacity: usize) -> Vec<PoseSample> {
    keep_smallest(&mut samples, capacity.max(1));
    samples
}

impl CellReservoir {
    /// An empty reservoir keeping at most `capacity` poses per cell.
    pub fn new(capacity: usize) -> Self {
        CellReservoir {
            capacity: capacity.max(1),
            cells: BTreeMap::new(),
        }
    }

    /// Adds samples (any order). A full cell turns a sample away at once unless its key is
    /// smaller than the cell's largest, which it then replaces: O(log capacity) per sample and
    /// never more than `capacity` held, so that memory is set by the cells, not the library.
    pub fn add(&mut self, samples: impl IntoIterator<Item = PoseSample>) {
        for s in samples {
            let cell = self.cells.entry(s.cell).or_default();
            let key = order(&s);
            if cell.len() >= self.capacity
                && cell.last_key_value().is_some_and(|(last, _)| key >= *last)
            {
                continue;
            }
            cell.entry(key).or_insert(s);
            if cell.len() > self.capacity {
                cell.pop_last();
            }
        }
    }

    /// Adds everything another reservoir holds.
    pub fn merge(&mut self, other: CellReservoir) {
        for (_, samples) in other.cells {
            self.add(samples.into_values());
        }
    }

    /// Number of cells with at least one pose.
    pub fn cells(&self) -> usize {
        self.cells.len()
    }

    /// Poses currently held (at most the capacity per cell).
    pub fn len(&self) -> usize {
        self.cells.values().map(BTreeMap::len).sum()
    }

    /// True when nothing was added.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The final per-cell samples, cells in key order, samples in key order.
    pub fn into_cells(self) -> BTreeMap<CellKey, Vec<PoseSample>> {
        self.cells
            .into_iter()
            .map(|(key, samples)| (key, samples.into_values().collect()))
            .collect()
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
    fn bottom_k_of_parts_is_the_reservoir() {
        let all: Vec<PoseSample> = (0..300u64)
            .map(|i| sample(super::super::sample::splitmix64(i), 0))
            .collect();
        let mut r = CellReservoir::new(20);
        r.add(all.iter().cloned());
        let (a, b) = all.split_at(170);
        let mut merged = bottom_k(b.to_vec(), 20);
        merged.extend(bottom_k(a.to_vec(), 20));
        merged.extend(a[..5].iter().cloned()); // a retried task's duplicates
        assert_eq!(bottom_k(merged, 20), r.into_cells()[&[0, 0, 0]]);
    }

    #[test]
    fn holds_at_most_the_capacity_and_drops_duplicates() {
        let mut r = CellReservoir::new(10);
        r.add((0..300u64).map(|i| sample(super::super::sample::splitmix64(i), 0)));
        assert_eq!(r.len(), 10);
        let mut twice = r.clone();
        twice.merge(r.clone());
        assert_eq!(twice.len(), 10);
        assert_eq!(twice.into_cells(), r.into_cells());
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
