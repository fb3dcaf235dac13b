//! Nearest-neighbour retrieval over several effectors at once, instead of the paper's Cartesian
//! product of grids (which grows as cells^effectors).
//!
//! A k-d tree (`kdtree.rs`) indexes the stored poses by their concatenated root-space effector
//! positions. Beyond two effectors (6 dimensions) a tree's queries degrade, so it indexes the
//! poses' six principal components: a projection onto orthonormal axes never lengthens a
//! distance, so a ball query in the projection returns a superset of the exact ball, which exact
//! distances then filter. Results are exact either way. (Principal axes rather than the six most
//! varied coordinates: effectors move together, so a few axes hold most of the spread, and the
//! superset, and the part of the tree a ball visits, are smaller.)

use glam::DVec3;

use crate::database::Candidate;
use crate::kdtree::KdTree;

/// Dimensions the tree indexes at most.
const TREE_DIMS: usize = 6;

/// Effectors a query holds on the stack (more take a heap buffer).
const STACK_EFFECTORS: usize = 16;

/// Stored poses indexed by their effectors' positions.
pub struct EffectorIndex {
    tree: Tree,
    /// The axes the tree sees, `tree dimensions × dims`, orthonormal rows (unit rows of the
    /// identity where the tree takes every coordinate).
    axes: Vec<f64>,
    /// Tree dimensions: 0 (empty), 3 or 6.
    tree_dims: usize,
    /// Every pose's coordinates, pose-major.
    points: Vec<f64>,
    dims: usize,
}

enum Tree {
    D3(KdTree<3>),
    D6(KdTree<6>),
    Empty,
}

impl std::fmt::Debug for EffectorIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "EffectorIndex({} dimensions, tree on {} axes)",
            self.dims, self.tree_dims
        )
    }
}

impl EffectorIndex {
    /// An index over `positions`, `poses × effectors` (root space).
    pub fn new(positions: &[DVec3], effectors: usize) -> EffectorIndex {
        let dims = 3 * effectors.max(1);
        let points: Vec<f64> = positions.iter().flat_map(|p| p.to_array()).collect();
        let axes = tree_axes(&points, dims, TREE_DIMS);
        let tree_dims = axes.len() / dims;
        let project = |k: usize| -> Vec<[f64; TREE_DIMS]> {
            points
                .chunks_exact(dims)
                .map(|p| {
                    std::array::from_fn(|i| if i < k { along(&axes, dims, i, p) } else { 0.0 })
                })
                .collect()
        };
        let tree = match tree_dims {
            _ if points.is_empty() => Tree::Empty,
            0 => Tree::Empty,
            3 => {
                let p3: Vec<[f64; 3]> = project(3).iter().map(|p| [p[0], p[1], p[2]]).collect();
                Tree::D3(KdTree::new(&p3))
            }
            _ => Tree::D6(KdTree::new(&project(TREE_DIMS))),
        };
        EffectorIndex {
            tree,
            axes,
            tree_dims,
            points,
            dims,
        }
    }

    /// The query's coordinate along tree axis `i` (0 past the tree's axes).
    fn project(&self, i: usize, q: &[f64]) -> f64 {
        if i < self.tree_dims {
            along(&self.axes, self.dims, i, q)
        } else {
            0.0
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

    /// Calls `found` for every pose within squared distance `r2` of `q` in the projection (a
    /// superset of those within it exactly).
    fn projected_within(&self, q: &[f64], r2: f64, found: &mut impl FnMut(u32)) {
        let pick = |i: usize| self.project(i, q);
        match &self.tree {
            Tree::D3(t) => t.within(&std::array::from_fn(pick), r2, found),
            Tree::D6(t) => t.within(&std::array::from_fn(pick), r2, found),
            Tree::Empty => {}
        }
    }

    /// A pose near the query, fast: the nearest in the projection, with its exact distance (an
    /// upper bound on the true nearest distance, and usually the nearest itself).
    fn near(&self, q: &[f64]) -> Option<Candidate> {
        let pick = |i: usize| self.project(i, q);
        let (pose, _) = match &self.tree {
            Tree::D3(t) => t.nearest(&std::array::from_fn(pick)),
            Tree::D6(t) => t.nearest(&std::array::from_fn(pick)),
            Tree::Empty => None,
        }?;
        Some(Candidate {
            pose,
            distance: self.exact(pose as usize, q),
        })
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
        let mut stack = [0.0; 3 * STACK_EFFECTORS];
        let mut heap = Vec::new();
        let q = match query.len() <= STACK_EFFECTORS {
            true => &mut stack[..3 * query.len()],
            false => {
                heap.resize(3 * query.len(), 0.0);
                &mut heap[..]
            }
        };
        for (c, p) in q.chunks_exact_mut(3).zip(query) {
            c.copy_from_slice(&p.to_array());
        }
        let q = &*q;
        let Some(near) = self.near(q) else { return };
        // The true nearest is no farther than `near`, so this ball holds it and all we want.
        // A hair wider: the tree sums the squares in its own order.
        let ball = (near.distance + extra) * (1.0 + 1e-9) + 1e-12;
        // The projection's ball holds the exact one.
        self.projected_within(q, ball * ball, &mut |p| {
            out.push(Candidate {
                pose: p,
                distance: self.exact(p as usize, q),
            })
        });
        if !out.iter().any(|c| c.pose == near.pose) {
            out.push(near);
        }
        let nearest = out.iter().map(|c| c.distance).fold(near.distance, f64::min);
        out.retain(|c| c.distance <= nearest + extra);
        if out.len() > cap {
            out.select_nth_unstable_by(cap, |a, b| a.distance.total_cmp(&b.distance));
            out.truncate(cap);
        }
        out.sort_by(|a, b| a.distance.total_cmp(&b.distance).then(a.pose.cmp(&b.pose)));
    }
}

/// `p`'s coordinate along row `i` of `axes` (`rows × dims`).
fn along(axes: &[f64], dims: usize, i: usize, p: &[f64]) -> f64 {
    axes[i * dims..(i + 1) * dims]
        .iter()
        .zip(p)
        .map(|(a, x)| a * x)
        .sum()
}

/// The axes a tree of at most `k` dimensions indexes, as orthonormal rows: every coordinate
/// where there are no more than `k` (or 3 where there are 3), else the `k` principal axes of the
/// points (the top eigenvectors of their covariance).
fn tree_axes(points: &[f64], dims: usize, k: usize) -> Vec<f64> {
    let n = points.len() / dims.max(1);
    if n == 0 {
        return Vec::new();
    }
    if dims <= k {
        let mut identity = vec![0.0; dims * dims];
        (0..dims).for_each(|i| identity[i * dims + i] = 1.0);
        return identity;
    }
    let mut mean = vec![0.0; dims];
    for p in points.chunks_exact(dims) {
        mean.iter_mut().zip(p).for_each(|(m, x)| *m += x / n as f64);
    }
    let mut cov = vec![0.0; dims * dims];
    for p in points.chunks_exact(dims) {
        for i in 0..dims {
            for j in 0..dims {
                cov[i * dims + j] += (p[i] - mean[i]) * (p[j] - mean[j]);
            }
        }
    }
    let (values, vectors) = symmetric_eigen(cov, dims);
    let mut order: Vec<usize> = (0..dims).collect();
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]).then(a.cmp(&b)));
    // Eigenvectors are the columns of `vectors`; the tree's axes are its rows.
    order[..k]
        .iter()
        .flat_map(|&c| (0..dims).map(move |r| (r, c)))
        .map(|(r, c)| vectors[r * dims + c])
        .collect()
}

/// Eigenvalues and eigenvectors (columns, orthonormal, row-major `n × n`) of the symmetric
/// matrix `a` (row-major), by nalgebra's symmetric eigen-solver.
fn symmetric_eigen(a: Vec<f64>, n: usize) -> (Vec<f64>, Vec<f64>) {
    let eigen = nalgebra::DMatrix::from_row_slice(n, n, &a).symmetric_eigen();
    let vectors = (0..n * n)
        .map(|rc| eigen.eigenvectors[(rc / n, rc % n)])
        .collect();
    (eigen.eigenvalues.iter().copied().collect(), vectors)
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
    fn principal_axes_are_orthonormal_eigenvectors() {
        let n = 15;
        let mut state = 7u64;
        let mut r = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let b: Vec<f64> = (0..n * n).map(|_| r()).collect();
        // A symmetric matrix with spread-out eigenvalues: B Bᵀ.
        let a: Vec<f64> = (0..n * n)
            .map(|ij| (0..n).map(|k| b[ij / n * n + k] * b[ij % n * n + k]).sum())
            .collect();
        let (values, v) = symmetric_eigen(a.clone(), n);
        for i in 0..n {
            for j in 0..n {
                let dot: f64 = (0..n).map(|k| v[k * n + i] * v[k * n + j]).sum();
                assert!(
                    (dot - f64::from(u8::from(i == j))).abs() < 1e-12,
                    "V^T V at {i},{j}"
                );
                // (A V)_ij = λ_j V_ij
                let av: f64 = (0..n).map(|k| a[i * n + k] * v[k * n + j]).sum();
                assert!(
                    (av - values[j] * v[i * n + j]).abs() < 1e-10,
                    "A v = λ v at {i},{j}"
                );
            }
        }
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
