//! Nearest-neighbour retrieval over several effectors at once: a k-d tree (kiddo) over the
//! concatenated root-space effector positions of the stored poses, instead of the paper's
//! Cartesian product of grids, which grows as cells^effectors.

use std::num::NonZeroUsize;

use glam::DVec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::database::Candidate;

/// Stored poses indexed by their effectors' positions (1 to 5 effectors; brute force beyond).
pub struct EffectorIndex {
    tree: Tree,
    effectors: usize,
}

enum Tree {
    E1(ImmutableKdTree<f64, 3>),
    E2(ImmutableKdTree<f64, 6>),
    E3(ImmutableKdTree<f64, 9>),
    E4(ImmutableKdTree<f64, 12>),
    E5(ImmutableKdTree<f64, 15>),
    Brute(Vec<f64>),
}

impl std::fmt::Debug for EffectorIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "EffectorIndex({} effectors)", self.effectors)
    }
}

fn points<const K: usize>(flat: &[f64]) -> Vec<[f64; K]> {
    flat.chunks_exact(K)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect()
}

/// Runs `$body` with `$t` bound to the tree of whatever dimension it has.
macro_rules! with_tree {
    ($tree:expr, $t:ident, $k:ident, $body:expr, $brute:expr) => {
        match $tree {
            Tree::E1($t) => {
                const $k: usize = 3;
                $body
            }
            Tree::E2($t) => {
                const $k: usize = 6;
                $body
            }
            Tree::E3($t) => {
                const $k: usize = 9;
                $body
            }
            Tree::E4($t) => {
                const $k: usize = 12;
                $body
            }
            Tree::E5($t) => {
                const $k: usize = 15;
                $body
            }
            Tree::Brute(flat) => $brute(flat),
        }
    };
}

impl EffectorIndex {
    /// An index over `positions`, `poses × effectors` (root space).
    pub fn new(positions: &[DVec3], effectors: usize) -> EffectorIndex {
        let flat: Vec<f64> = positions.iter().flat_map(|p| p.to_array()).collect();
        let build = |f: &[f64]| -> Option<Tree> {
            Some(match effectors {
                1 => Tree::E1(ImmutableKdTree::new_from_slice(&points::<3>(f)).ok()?),
                2 => Tree::E2(ImmutableKdTree::new_from_slice(&points::<6>(f)).ok()?),
                3 => Tree::E3(ImmutableKdTree::new_from_slice(&points::<9>(f)).ok()?),
                4 => Tree::E4(ImmutableKdTree::new_from_slice(&points::<12>(f)).ok()?),
                5 => Tree::E5(ImmutableKdTree::new_from_slice(&points::<15>(f)).ok()?),
                _ => return None,
            })
        };
        let tree = build(&flat).unwrap_or(Tree::Brute(flat));
        EffectorIndex { tree, effectors }
    }

    /// Effectors per entry.
    pub fn effectors(&self) -> usize {
        self.effectors
    }

    /// The stored pose nearest `query` (`effectors` positions concatenated), with its distance.
    pub fn nearest(&self, query: &[DVec3]) -> Option<Candidate> {
        let q: Vec<f64> = query.iter().flat_map(|p| p.to_array()).collect();
        with_tree!(
            &self.tree,
            t,
            K,
            {
                let point: [f64; K] = std::array::from_fn(|i| q[i]);
                let n = t
                    .query(&point)
                    .nearest_one::<SquaredEuclidean<f64>>()
                    .execute();
                Some(Candidate {
                    pose: n.item as u32,
                    distance: n.distance.sqrt(),
                })
            },
            |flat: &Vec<f64>| brute(flat, &q, f64::INFINITY, 1).into_iter().next()
        )
    }

    /// Every stored pose within `radius` of `query`, nearest first, at most `cap` of them.
    pub fn within(&self, query: &[DVec3], radius: f64, cap: usize, out: &mut Vec<Candidate>) {
        out.clear();
        let Some(cap) = NonZeroUsize::new(cap) else {
            return;
        };
        let q: Vec<f64> = query.iter().flat_map(|p| p.to_array()).collect();
        let found: Vec<Candidate> = with_tree!(
            &self.tree,
            t,
            K,
            {
                let point: [f64; K] = std::array::from_fn(|i| q[i]);
                t.query(&point)
                    .nearest_n::<SquaredEuclidean<f64>>(cap)
                    .within::<SquaredEuclidean<f64>>(radius * radius)
                    .execute()
                    .into_iter()
                    .map(|r| Candidate {
                        pose: r.item,
                        distance: r.distance.sqrt(),
                    })
                    .collect()
            },
            |flat: &Vec<f64>| brute(flat, &q, radius, cap.get())
        );
        out.extend(found);
    }
}

fn brute(flat: &[f64], q: &[f64], radius: f64, cap: usize) -> Vec<Candidate> {
    let mut all: Vec<Candidate> = flat
        .chunks_exact(q.len().max(1))
        .enumerate()
        .map(|(p, c)| Candidate {
            pose: p as u32,
            distance: c
                .iter()
                .zip(q)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt(),
        })
        .filter(|c| c.distance <= radius)
        .collect();
    all.sort_by(|a, b| a.distance.total_cmp(&b.distance));
    all.truncate(cap);
    all
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_and_brute_force_agree() {
        let mut state = 3u64;
        let mut r = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 100.0
        };
        for effectors in [1usize, 2, 5, 6] {
            let positions: Vec<DVec3> = (0..500 * effectors)
                .map(|_| DVec3::new(r(), r(), r()))
                .collect();
            let index = EffectorIndex::new(&positions, effectors);
            let flat: Vec<f64> = positions.iter().flat_map(|p| p.to_array()).collect();
            for _ in 0..20 {
                let q: Vec<DVec3> = (0..effectors).map(|_| DVec3::new(r(), r(), r())).collect();
                let qf: Vec<f64> = q.iter().flat_map(|p| p.to_array()).collect();
                let mut got = Vec::new();
                index.within(&q, 40.0 * effectors as f64, 30, &mut got);
                let want = brute(&flat, &qf, 40.0 * effectors as f64, 30);
                assert_eq!(
                    got.iter().map(|c| c.pose).collect::<Vec<_>>(),
                    want.iter().map(|c| c.pose).collect::<Vec<_>>()
                );
                assert_eq!(
                    index.nearest(&q).unwrap().pose,
                    brute(&flat, &qf, f64::INFINITY, 1)[0].pose
                );
            }
        }
    }
}
