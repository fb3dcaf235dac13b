//! Nearest-neighbour retrieval over several effectors at once, instead of the paper's Cartesian
//! product of grids (which grows as cells^effectors).
//!
//! A k-d tree (kiddo) indexes the stored poses by their concatenated root-space effector
//! positions. Beyond two effectors (6 dimensions) a tree's queries degrade, so it indexes the six
//! coordinates that vary most across the stored poses: a coordinate projection never lengthens a
//! distance, so a ball query in the projection returns a superset of the exact ball, which exact
//! distances then filter. Results are exact either way.

use glam::DVec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::database::Candidate;

/// Dimensions the tree indexes at most.
const TREE_DIMS: usize = 6;

/// Projected nearest neighbours whose exact distances bound the true nearest one's.
const NEAR_FEW: usize = 1;

/// Stored poses indexed by their effectors' positions.
pub struct EffectorIndex {
    tree: Tree,
    /// Which coordinates of a query the tree sees.
    projection: Vec<usize>,
    /// Every pose's coordinates, pose-major.
    points: Vec<f64>,
    dims: usize,
}

enum Tree {
    D3(ImmutableKdTree<f64, 3>),
    D6(ImmutableKdTree<f64, 6>),
    Empty,
}

impl std::fmt::Debug for EffectorIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "EffectorIndex({} dimensions, tree on {:?})",
            self.dims, self.projection
        )
    }
}

impl EffectorIndex {
    /// An index over `positions`, `poses × effectors` (root space).
    pub fn new(positions: &[DVec3], effectors: usize) -> EffectorIndex {
        let dims = 3 * effectors.max(1);
        let points: Vec<f64> = positions.iter().flat_map(|p| p.to_array()).collect();
        let projection = most_varied(&points, dims, TREE_DIMS);
        let project = |k: usize| -> Vec<[f64; TREE_DIMS]> {
            points
                .chunks_exact(dims)
                .map(|p| std::array::from_fn(|i| if i < k { p[projection[i]] } else { 0.0 }))
                .collect()
        };
        let tree = match projection.len() {
            0 => Tree::Empty,
            3 => {
                let p3: Vec<[f64; 3]> = project(3).iter().map(|p| [p[0], p[1], p[2]]).collect();
                ImmutableKdTree::new_from_slice(&p3).map_or(Tree::Empty, Tree::D3)
            }
            _ => ImmutableKdTree::new_from_slice(&project(TREE_DIMS)).map_or(Tree::Empty, Tree::D6),
        };
        EffectorIndex {
            tree,
            projection,
            points,
            dims,
        }
    }

    fn point(&self, p: usize) -> &[f64] {
        &self.points[p * self.dims..(p + 1) * self.dims]
    }

    fn exact(&self, p: usize, q: &[f64]) -> f64 {
        self.point(p)
            .iter()
            .zip(q)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }

    /// Poses whose projection lies within `radius` of the query's (a superset of the exact ball).
    fn projected_ball(&self, q: &[f64], radius: f64, out: &mut Vec<u32>) {
        out.clear();
        let pick = |i: usize| self.projection.get(i).map_or(0.0, |&k| q[k]);
        let r2 = radius * radius;
        match &self.tree {
            Tree::D3(t) => out.extend(
                t.query(&[pick(0), pick(1), pick(2)])
                    .within::<SquaredEuclidean<f64>>(r2)
                    .unsorted()
                    .execute()
                    .into_iter()
                    .map(|r| r.item),
            ),
            Tree::D6(t) => {
                let point: [f64; TREE_DIMS] = std::array::from_fn(pick);
                out.extend(
                    t.query(&point)
                        .within::<SquaredEuclidean<f64>>(r2)
                        .unsorted()
                        .execute()
                        .into_iter()
                        .map(|r| r.item),
                );
            }
            Tree::Empty => {}
        }
    }

    /// A pose near the query, fast: the best, by exact distance, of the few nearest in the
    /// projection (an upper bound on the true nearest distance, and usually the nearest itself).
    fn near(&self, q: &[f64]) -> Option<Candidate> {
        let pick = |i: usize| self.projection.get(i).map_or(0.0, |&k| q[k]);
        let few = std::num::NonZeroUsize::new(NEAR_FEW).unwrap_or(std::num::NonZeroUsize::MIN);
        let items: Vec<u32> = match &self.tree {
            Tree::D3(t) => t
                .query(&[pick(0), pick(1), pick(2)])
                .nearest_n::<SquaredEuclidean<f64>>(few)
                .execute()
                .into_iter()
                .map(|r| r.item)
                .collect(),
            Tree::D6(t) => {
                let point: [f64; TREE_DIMS] = std::array::from_fn(pick);
                t.query(&point)
                    .nearest_n::<SquaredEuclidean<f64>>(few)
                    .execute()
                    .into_iter()
                    .map(|r| r.item)
                    .collect()
            }
            Tree::Empty => return None,
        };
        items
            .into_iter()
            .map(|p| Candidate {
                pose: p,
                distance: self.exact(p as usize, q),
            })
            .min_by(|a, b| a.distance.total_cmp(&b.distance))
    }

    /// The stored pose nearest `query` (effector positions concatenated), exactly.
    pub fn nearest(&self, query: &[DVec3]) -> Option<Candidate> {
        let mut out = Vec::new();
        self.neighbourhood(query, 0.0, 1, &mut out);
        out.first().copied()
    }

    /// Every stored pose within `extra` of the nearest one's distance to `query`, nearest first,
    /// at most `cap` of them (the support of the importance kernel, which is relative to the
    /// nearest candidate).
    pub fn neighbourhood(&self, query: &[DVec3], extra: f64, cap: usize, out: &mut Vec<Candidate>) {
        out.clear();
        let q: Vec<f64> = query.iter().flat_map(|p| p.to_array()).collect();
        let Some(near) = self.near(&q) else { return };
        // The true nearest is no farther than `near`, so this ball holds it and all we want.
        let mut items = Vec::new();
        // A hair wider: the tree sums the squares in its own order.
        let ball = (near.distance + extra) * (1.0 + 1e-9) + 1e-12;
        self.projected_ball(&q, ball, &mut items);
        if !items.contains(&near.pose) {
            items.push(near.pose);
        }
        out.extend(items.into_iter().map(|p| Candidate {
            pose: p,
            distance: self.exact(p as usize, &q),
        }));
        let nearest = out.iter().map(|c| c.distance).fold(near.distance, f64::min);
        out.retain(|c| c.distance <= nearest + extra);
        if out.len() > cap {
            out.select_nth_unstable_by(cap, |a, b| a.distance.total_cmp(&b.distance));
            out.truncate(cap);
        }
        out.sort_by(|a, b| a.distance.total_cmp(&b.distance).then(a.pose.cmp(&b.pose)));
    }
}

/// The `k` coordinates (of `dims`) with the largest variance over the points, in index order;
/// all of them when there are no more than `k` (or 3 when there are 3).
fn most_varied(points: &[f64], dims: usize, k: usize) -> Vec<usize> {
    let n = points.len() / dims.max(1);
    if n == 0 {
        return Vec::new();
    }
    if dims <= k {
        return (0..dims).collect();
    }
    let variance = |c: usize| {
        let values = points.iter().skip(c).step_by(dims);
        let mean = values.clone().sum::<f64>() / n as f64;
        values.map(|v| (v - mean) * (v - mean)).sum::<f64>()
    };
    let mut order: Vec<usize> = (0..dims).collect();
    order.sort_by(|&a, &b| variance(b).total_cmp(&variance(a)).then(a.cmp(&b)));
    let mut chosen = order[..k].to_vec();
    chosen.sort_unstable();
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(flat: &[f64], q: &[f64], radius: f64) -> Vec<u32> {
        let mut all: Vec<(f64, u32)> = flat
            .chunks_exact(q.len())
            .enumerate()
            .map(|(p, c)| {
                (
                    c.iter()
                        .zip(q)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                        .sqrt(),
                    p as u32,
                )
            })
            .collect();
        let nearest = all.iter().map(|a| a.0).fold(f64::INFINITY, f64::min);
        all.retain(|a| a.0 <= nearest + radius);
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.into_iter().map(|a| a.1).collect()
    }

    #[test]
    fn exact_whatever_the_number_of_effectors() {
        let mut state = 3u64;
        let mut r = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 100.0
        };
        for effectors in [1usize, 2, 3, 5] {
            let positions: Vec<DVec3> = (0..400 * effectors)
                .map(|_| DVec3::new(r(), r() * 0.3, r()))
                .collect();
            let index = EffectorIndex::new(&positions, effectors);
            let flat: Vec<f64> = positions.iter().flat_map(|p| p.to_array()).collect();
            for _ in 0..30 {
                let q: Vec<DVec3> = (0..effectors)
                    .map(|_| DVec3::new(r(), r() * 0.3, r()))
                    .collect();
                let qf: Vec<f64> = q.iter().flat_map(|p| p.to_array()).collect();
                let mut got = Vec::new();
                index.neighbourhood(&q, 15.0, usize::MAX, &mut got);
                let got: Vec<u32> = got.iter().map(|c| c.pose).collect();
                assert_eq!(got, brute(&flat, &qf, 15.0), "{effectors} effectors");
                assert_eq!(index.nearest(&q).unwrap().pose, brute(&flat, &qf, 0.0)[0]);
            }
        }
    }
}
