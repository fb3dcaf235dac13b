//! A static k-d tree over points of `K` coordinates whose queries allocate nothing: the points
//! are sorted once into an implicit balanced tree (each range's middle point splits it on the
//! axis of the range's widest spread), and a query walks it recursively, visiting only the
//! ranges its ball reaches. Small ranges are scanned whole.

/// Ranges of at most this many points are scanned rather than split.
const LEAF: usize = 12;

/// A k-d tree over `points`, answering ball and nearest-neighbour queries by item index.
#[derive(Clone, Debug)]
pub struct KdTree<const K: usize> {
    /// The points in tree order.
    points: Vec<[f64; K]>,
    /// Each point's item (its index in the points the tree was built from).
    items: Vec<u32>,
    /// Each split's axis, by the index of the range's middle point (unused in leaves).
    axes: Vec<u8>,
}

impl<const K: usize> KdTree<K> {
    /// The tree of `points` (item `i` is `points[i]`).
    pub fn new(points: &[[f64; K]]) -> KdTree<K> {
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let mut axes = vec![0u8; points.len()];
        split(points, &mut order, 0, &mut axes);
        KdTree {
            points: order.iter().map(|&i| points[i as usize]).collect(),
            items: order,
            axes,
        }
    }

    /// Calls `found(item)` for every point within squared distance `r2` of `q` (in no order).
    pub fn within(&self, q: &[f64; K], r2: f64, found: &mut impl FnMut(u32)) {
        self.within_range(0, self.points.len(), q, r2, found);
    }

    fn within_range(
        &self,
        lo: usize,
        hi: usize,
        q: &[f64; K],
        r2: f64,
        found: &mut impl FnMut(u32),
    ) {
        if hi - lo <= LEAF {
            for k in lo..hi {
                if squared(&self.points[k], q) <= r2 {
                    found(self.items[k]);
                }
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let axis = self.axes[mid] as usize;
        let d = q[axis] - self.points[mid][axis];
        if squared(&self.points[mid], q) <= r2 {
            found(self.items[mid]);
        }
        let (near, far) = if d < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.within_range(near.0, near.1, q, r2, found);
        if d * d <= r2 {
            self.within_range(far.0, far.1, q, r2, found);
        }
    }

    /// The item nearest `q` and its squared distance (None for an empty tree). Of points at the
    /// same distance, the one first in tree order.
    pub fn nearest(&self, q: &[f64; K]) -> Option<(u32, f64)> {
        let mut best = None;
        self.nearest_range(0, self.points.len(), q, &mut best);
        best.map(|(k, d2)| (self.items[k], d2))
    }

    fn nearest_range(&self, lo: usize, hi: usize, q: &[f64; K], best: &mut Option<(usize, f64)>) {
        let consider = |k: usize, best: &mut Option<(usize, f64)>| {
            let d2 = squared(&self.points[k], q);
            if best.is_none_or(|(_, b)| d2 < b) {
                *best = Some((k, d2));
            }
        };
        if hi - lo <= LEAF {
            (lo..hi).for_each(|k| consider(k, best));
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let axis = self.axes[mid] as usize;
        let d = q[axis] - self.points[mid][axis];
        consider(mid, best);
        let (near, far) = if d < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.nearest_range(near.0, near.1, q, best);
        if best.is_none_or(|(_, b)| d * d < b) {
            self.nearest_range(far.0, far.1, q, best);
        }
    }
}

impl<const K: usize> KdTree<K> {
    /// The `k` items nearest `q` with their squared distances, nearest first, into `out` (its
    /// buffer reused: no allocation once grown).
    pub fn nearest_k(&self, q: &[f64; K], k: usize, out: &mut Vec<(f64, u32)>) {
        out.clear();
        if k > 0 {
            self.nearest_k_range(0, self.points.len(), q, k, out);
        }
    }

    fn nearest_k_range(
        &self,
        lo: usize,
        hi: usize,
        q: &[f64; K],
        k: usize,
        out: &mut Vec<(f64, u32)>,
    ) {
        let consider = |i: usize, out: &mut Vec<(f64, u32)>| {
            let d2 = squared(&self.points[i], q);
            if out.len() == k && out.last().is_some_and(|&(worst, _)| d2 >= worst) {
                return;
            }
            let at = out.partition_point(|&(d, _)| d <= d2);
            if out.len() == k {
                out.pop();
            }
            out.insert(at, (d2, self.items[i]));
        };
        if hi - lo <= LEAF {
            (lo..hi).for_each(|i| consider(i, out));
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let axis = self.axes[mid] as usize;
        let d = q[axis] - self.points[mid][axis];
        consider(mid, out);
        let (near, far) = if d < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.nearest_k_range(near.0, near.1, q, k, out);
        if out.len() < k || out.last().is_some_and(|&(worst, _)| d * d < worst) {
            self.nearest_k_range(far.0, far.1, q, k, out);
        }
    }
}

/// Sorts `order` (items of `points`) into tree order for the range starting at `offset` of the
/// whole, recording each split's axis in `axes` (indexed over the whole).
fn split<const K: usize>(points: &[[f64; K]], order: &mut [u32], offset: usize, axes: &mut [u8]) {
    if order.len() <= LEAF {
        return;
    }
    let axis = widest_axis(points, order);
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        let (a, b) = (points[a as usize][axis], points[b as usize][axis]);
        a.total_cmp(&b)
    });
    axes[offset + mid] = axis as u8;
    let (left, rest) = order.split_at_mut(mid);
    split(points, left, offset, axes);
    split(points, &mut rest[1..], offset + mid + 1, axes);
}

/// The axis along which `order`'s points spread most.
fn widest_axis<const K: usize>(points: &[[f64; K]], order: &[u32]) -> usize {
    let mut low = [f64::INFINITY; K];
    let mut high = [f64::NEG_INFINITY; K];
    for &i in order {
        for (a, &v) in points[i as usize].iter().enumerate() {
            low[a] = low[a].min(v);
            high[a] = high[a].max(v);
        }
    }
    (0..K)
        .max_by(|&a, &b| (high[a] - low[a]).total_cmp(&(high[b] - low[b])))
        .unwrap_or(0)
}

fn squared<const K: usize>(a: &[f64; K], b: &[f64; K]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded cloud of `n` points.
    fn cloud<const K: usize>(n: usize, seed: u64) -> Vec<[f64; K]> {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        (0..n).map(|_| std::array::from_fn(|_| next())).collect()
    }

    #[test]
    fn queries_agree_with_a_scan() {
        let points: Vec<[f64; 6]> = cloud(2000, 7);
        let tree = KdTree::new(&points);
        for q in cloud::<6>(50, 11) {
            let mut got = Vec::new();
            tree.within(&q, 0.3, &mut |i| got.push(i));
            got.sort_unstable();
            let want: Vec<u32> = (0..points.len() as u32)
                .filter(|&i| squared(&points[i as usize], &q) <= 0.3)
                .collect();
            assert_eq!(got, want);
            let (near, d2) = tree.nearest(&q).unwrap();
            let best = points
                .iter()
                .map(|p| squared(p, &q))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(d2, best);
            assert_eq!(squared(&points[near as usize], &q), best);
        }
    }

    #[test]
    fn the_k_nearest_agree_with_a_sort() {
        let points: Vec<[f64; 8]> = cloud(3000, 3);
        let tree = KdTree::new(&points);
        let mut out = Vec::new();
        for q in cloud::<8>(20, 5) {
            tree.nearest_k(&q, 16, &mut out);
            let mut all: Vec<(f64, u32)> = (0..points.len() as u32)
                .map(|i| (squared(&points[i as usize], &q), i))
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0));
            let want: Vec<f64> = all[..16].iter().map(|p| p.0).collect();
            let got: Vec<f64> = out.iter().map(|p| p.0).collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn empty_and_tiny_trees_answer() {
        let empty = KdTree::<3>::new(&[]);
        assert!(empty.nearest(&[0.0; 3]).is_none());
        let one = KdTree::new(&[[1.0, 2.0, 3.0]]);
        assert_eq!(one.nearest(&[0.0; 3]), Some((0, 14.0)));
        let mut n = 0;
        one.within(&[1.0, 2.0, 3.0], 0.0, &mut |_| n += 1);
        assert_eq!(n, 1);
    }
}
