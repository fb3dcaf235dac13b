//! The shuffle step: per cell and rig, the `capacity` poses with the smallest sampling keys (a
//! bottom-k sample, order-independent; see ARCHITECTURE.md for why that makes every build path
//! agree). A rig's sample of a cell is the one a library of that rig alone would give: another
//! rig's clips add to a cell, never take a library's frames out of it.

use std::collections::BTreeMap;

use half::f16;

use super::sample::{Order, PoseSample};
use crate::format::CellKey;

/// Per-cell bounded samples.
#[derive(Clone, Debug, Default)]
pub struct CellReservoir {
    capacity: usize,
    /// Per cell and rig group, the smallest samples so far by sampling key: never more than
    /// `capacity` each.
    cells: BTreeMap<(CellKey, u64), Cell>,
}

/// One cell's samples. Keys are kept sorted beside the slot that holds each sample's feature;
/// features live in one slab of halves per cell (a slot freed by an evicted sample is reused),
/// so a light sample costs its feature and a key, with no allocation of its own: that is what
/// sets a streaming build's memory.
#[derive(Clone, Debug, Default)]
struct Cell {
    /// (key, slot), sorted by key.
    keys: Vec<(Order, u32)>,
    /// Feature length; set by the first sample (all samples of a build share it).
    dim: usize,
    /// `dim` halves per slot. Exact: features are already rounded to half precision.
    features: Vec<f16>,
    /// What light samples lack, by slot; and the feature of a sample whose length is not `dim`.
    rests: BTreeMap<u32, Box<Rest>>,
    free: Vec<u32>,
}

#[derive(Clone, Debug, PartialEq)]
struct Rest {
    root_height: f32,
    root_tilt: [f32; 4],
    rotations: Vec<[f32; 4]>,
    effectors: Vec<[f32; 3]>,
    history: Vec<[f32; 3]>,
    odd_feature: Option<Vec<f32>>,
}

impl Cell {
    fn len(&self) -> usize {
        self.keys.len()
    }

    fn largest(&self) -> Option<Order> {
        self.keys.last().map(|&(key, _)| key)
    }

    /// Stores `s` under `key` unless that key is held already.
    fn insert(&mut self, key: Order, s: PoseSample) {
        let Err(at) = self.keys.binary_search_by_key(&key, |&(k, _)| k) else {
            return;
        };
        if self.keys.is_empty() && self.features.is_empty() {
            self.dim = s.feature.len();
        }
        let slot = self.free.pop().unwrap_or_else(|| self.new_slot());
        let light = s.rotations.is_empty() && s.effectors.is_empty() && s.history.is_empty();
        let identity = s.root_height == 0.0 && s.root_tilt == [0.0, 0.0, 0.0, 1.0];
        let odd = s.feature.len() != self.dim;
        if odd || !light || !identity {
            let rest = Rest {
                root_height: s.root_height,
                root_tilt: s.root_tilt,
                rotations: s.rotations,
                effectors: s.effectors,
                history: s.history,
                odd_feature: odd.then(|| s.feature.clone()),
            };
            self.rests.insert(slot, Box::new(rest));
        }
        if !odd {
            let range = slot as usize * self.dim..(slot as usize + 1) * self.dim;
            for (out, &x) in self.features[range].iter_mut().zip(&s.feature) {
                *out = f16::from_f32(x);
            }
        }
        grow_exact(&mut self.keys, 1);
        self.keys.insert(at, (key, slot));
    }

    /// A slot at the slab's end, growing it by an eighth at a time (not doubling: a cell's slab
    /// is most of a streaming build's memory).
    fn new_slot(&mut self) -> u32 {
        let slot = self.features.len() / self.dim.max(1);
        let slot = if self.dim == 0 {
            self.keys.len() + self.free.len()
        } else {
            slot
        };
        grow_exact(&mut self.features, self.dim);
        self.features
            .resize(self.features.len() + self.dim, f16::ZERO);
        slot as u32
    }

    /// Drops the sample with the largest key.
    fn pop_last(&mut self) {
        if let Some((_, slot)) = self.keys.pop() {
            self.rests.remove(&slot);
            self.free.push(slot);
        }
    }

    fn into_samples(mut self, (cell, group): (CellKey, u64)) -> Vec<PoseSample> {
        let keys = std::mem::take(&mut self.keys);
        keys.into_iter()
            .map(|(key, slot)| self.take_sample(key, slot, (cell, group)))
            .collect()
    }

    fn take_sample(
        &mut self,
        (priority, clip, frame): Order,
        slot: u32,
        (cell, group): (CellKey, u64),
    ) -> PoseSample {
        let rest = self.rests.remove(&slot).map_or(
            Rest {
                root_height: 0.0,
                root_tilt: [0.0, 0.0, 0.0, 1.0],
                rotations: Vec::new(),
                effectors: Vec::new(),
                history: Vec::new(),
                odd_feature: None,
            },
            |r| *r,
        );
        let at = slot as usize * self.dim;
        let feature = rest.odd_feature.unwrap_or_else(|| {
            self.features[at..at + self.dim]
                .iter()
                .map(|x| x.to_f32())
                .collect()
        });
        PoseSample {
            priority,
            clip,
            frame,
            group,
            cell,
            root_height: rest.root_height,
            root_tilt: rest.root_tilt,
            rotations: rest.rotations,
            effectors: rest.effectors,
            history: rest.history,
            feature,
        }
    }
}

/// Reserves room for `more` items, an eighth of the length ahead, exactly.
fn grow_exact<T>(v: &mut Vec<T>, more: usize) {
    if v.len() + more > v.capacity() {
        v.reserve_exact(more.max(v.len() / 8).max(8));
    }
}

fn order(s: &PoseSample) -> Order {
    (s.priority, s.clip, s.frame)
}

/// One cell's bottom-k: per rig group (in the groups' order), the `capacity` samples with the
/// smallest (priority, clip, frame), in that order, duplicates dropped. What
/// [`CellReservoir::into_cells`] gives for a cell, whatever way its samples were split and
/// merged: `bottom_k(a ++ bottom_k(b ++ c))` equals `bottom_k(a ++ b ++ c)`. The merge of a
/// distributed build's shuffle.
pub fn bottom_k(mut samples: Vec<PoseSample>, capacity: usize) -> Vec<PoseSample> {
    samples.sort_unstable_by_key(|s| (s.group, order(s)));
    samples.dedup_by_key(|s| (s.group, order(s)));
    let mut kept = 0;
    let mut last = None;
    samples.retain(|s| {
        if last != Some(s.group) {
            (last, kept) = (Some(s.group), 0);
        }
        kept += 1;
        kept <= capacity.max(1)
    });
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
            let cell = self.cells.entry((s.cell, s.group)).or_default();
            let key = order(&s);
            if cell.len() >= self.capacity && cell.largest().is_some_and(|last| key >= last) {
                continue;
            }
            cell.insert(key, s);
            if cell.len() > self.capacity {
                cell.pop_last();
            }
        }
    }

    /// Whether a sample of `cell` and rig `group` with this key would be kept now (a sample
    /// turned away now is turned away for good: a cell's largest key only decreases).
    pub fn would_accept(&self, cell: CellKey, group: u64, key: Order) -> bool {
        self.cells.get(&(cell, group)).is_none_or(|held| {
            held.len() < self.capacity || held.largest().is_some_and(|last| key < last)
        })
    }

    /// Adds everything another reservoir holds.
    pub fn merge(&mut self, other: CellReservoir) {
        for (at, samples) in other.cells {
            self.add(samples.into_samples(at));
        }
    }

    /// Number of cells with at least one pose.
    pub fn cells(&self) -> usize {
        let mut keys = self.cells.keys().map(|(cell, _)| cell).peekable();
        let mut n = 0;
        while let Some(cell) = keys.next() {
            n += usize::from(keys.peek() != Some(&cell));
        }
        n
    }

    /// Poses currently held (at most the capacity per cell).
    pub fn len(&self) -> usize {
        self.cells.values().map(Cell::len).sum()
    }

    /// True when nothing was added.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The final per-cell samples, cells in key order, samples in key order.
    pub fn into_cells(self) -> BTreeMap<CellKey, Vec<PoseSample>> {
        self.drain().collect()
    }

    /// The same cells one at a time (in key order; a cell's rig groups one after the other, in
    /// theirs), each converted only when it is reached: a reduce that consumes them as they come
    /// never holds a second copy of the reservoir.
    pub fn drain(self) -> impl Iterator<Item = (CellKey, Vec<PoseSample>)> + Send {
        let mut groups = self.cells.into_iter().peekable();
        std::iter::from_fn(move || {
            let (at, first) = groups.next()?;
            let mut samples = first.into_samples(at);
            while let Some((next, cell)) = groups.next_if(|((c, _), _)| *c == at.0) {
                samples.extend(cell.into_samples(next));
            }
            Some((at.0, samples))
        })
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
            group: 0,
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
    fn reused_slots_keep_each_sample_its_own_feature() {
        let with_feature = |i: u64| PoseSample {
            feature: vec![i as f32, -(i as f32), 0.5],
            ..sample(super::super::sample::splitmix64(i), 0)
        };
        let mut r = CellReservoir::new(7);
        r.add((0..200u64).map(with_feature));
        let mut odd = with_feature(1000);
        odd.feature.push(1.0); // another length: held aside, still returned whole
        odd.priority = 0;
        r.add([odd.clone()]);
        let kept = &r.into_cells()[&[0, 0, 0]];
        let mut expected = bottom_k((0..200u64).map(with_feature).collect(), 7);
        expected.insert(0, odd);
        expected.truncate(7);
        assert_eq!(kept, &expected);
    }

    #[test]
    fn each_rig_keeps_the_sample_it_would_have_alone() {
        let of = |group: u64, i: u64| PoseSample {
            group,
            ..sample(super::super::sample::splitmix64(i), 0)
        };
        let main: Vec<PoseSample> = (0..300u64).map(|i| of(7, i)).collect();
        let other: Vec<PoseSample> = (300..1200u64).map(|i| of(3, i)).collect();
        let mut alone = CellReservoir::new(20);
        alone.add(main.iter().cloned());
        let mut mixed = CellReservoir::new(20);
        mixed.add(other.iter().chain(&main).cloned());
        let kept = &mixed.clone().into_cells()[&[0, 0, 0]];
        assert_eq!(kept.len(), 40);
        assert_eq!(mixed.cells(), 1);
        // The groups in order, each its own bottom-k: the main rig's as without the other.
        assert_eq!(kept[20..], alone.into_cells()[&[0, 0, 0]][..]);
        assert!(kept[..20].iter().all(|s| s.group == 3));
        let all: Vec<PoseSample> = main.iter().chain(&other).cloned().collect();
        let (a, b) = all.split_at(500);
        let mut merged = bottom_k(b.to_vec(), 20);
        merged.extend(bottom_k(a.to_vec(), 20));
        assert_eq!(&bottom_k(merged, 20), kept);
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
