//! The reduce step: k-means per cell, keeping real poses.
//!
//! k-means++ seeding from a seeded SplitMix64 stream, then Lloyd iterations in a fixed order, so a
//! cell's result depends only on its samples, `k` and the seed (what byte-identical builds need).
//! Each cluster is represented by the library pose nearest its centre, never by the centre
//! itself: an average of poses can be a pose nobody makes.

use super::sample::{splitmix64, PoseSample};
use crate::format::CellKey;

/// Runs k-means on a cell's samples and returns at most `k` representatives: for each cluster
/// the member nearest its centre, larger clusters first.
pub fn representatives(
    cell: CellKey,
    samples: Vec<PoseSample>,
    k: usize,
    iterations: usize,
    seed: u64,
) -> Vec<PoseSample> {
    if samples.len() <= k {
        return samples;
    }
    let points: Vec<&[f32]> = samples.iter().map(|s| s.feature.as_slice()).collect();
    let clusters = kmeans(&points, k, iterations, cell_seed(seed, cell));
    let mut order: Vec<(usize, usize)> = clusters
        .iter()
        .filter(|c| !c.members.is_empty())
        .map(|c| (c.members.len(), c.medoid))
        .collect();
    // Larger clusters first; ties by sample order (which is the reservoir's key order).
    order.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut slots: Vec<Option<PoseSample>> = samples.into_iter().map(Some).collect();
    order
        .into_iter()
        .filter_map(|(_, i)| slots[i].take())
        .collect()
}

fn cell_seed(seed: u64, cell: CellKey) -> u64 {
    let mut h = splitmix64(seed);
    for c in cell {
        h = splitmix64(h ^ (c as u32 as u64));
    }
    h
}

struct Cluster {
    members: Vec<usize>,
    /// Index of the member nearest the centre.
    medoid: usize,
}

fn dist2(a: &[f32], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(&x, &y)| (x as f64 - y).powi(2)).sum()
}

fn to_f64(p: &[f32]) -> Vec<f64> {
    p.iter().map(|&x| x as f64).collect()
}

/// Lloyd's k-means with k-means++ seeding; deterministic for a given seed.
fn kmeans(points: &[&[f32]], k: usize, iterations: usize, seed: u64) -> Vec<Cluster> {
    let mut centres = seed_centres(points, k, seed);
    let mut assignment = vec![usize::MAX; points.len()];
    for _ in 0..iterations.max(1) {
        let changed = assign(points, &centres, &mut assignment);
        update_centres(points, &assignment, &mut centres);
        if !changed {
            break;
        }
    }
    assign(points, &centres, &mut assignment);
    (0..centres.len())
        .map(|c| {
            let members: Vec<usize> = (0..points.len()).filter(|&i| assignment[i] == c).collect();
            let medoid = members
                .iter()
                .copied()
                .min_by(|&a, &b| {
                    dist2(points[a], &centres[c]).total_cmp(&dist2(points[b], &centres[c]))
                })
                .unwrap_or(0);
            Cluster { members, medoid }
        })
        .collect()
}

/// k-means++: each next centre drawn with probability proportional to squared distance.
fn seed_centres(points: &[&[f32]], k: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut state = seed;
    let mut next_unit = || {
        state = splitmix64(state);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = points.len();
    let first = ((next_unit() * n as f64) as usize).min(n - 1);
    let mut centres = vec![to_f64(points[first])];
    let mut nearest: Vec<f64> = points.iter().map(|p| dist2(p, &centres[0])).collect();
    while centres.len() < k {
        let total: f64 = nearest.iter().sum();
        if total <= 0.0 {
            break; // every point sits on a centre already: fewer distinct poses than k
        }
        let mut threshold = next_unit() * total;
        let mut pick = n - 1;
        for (i, &d) in nearest.iter().enumerate() {
            threshold -= d;
            if threshold < 0.0 {
                pick = i;
                break;
            }
        }
        let centre = to_f64(points[pick]);
        for (i, p) in points.iter().enumerate() {
            nearest[i] = nearest[i].min(dist2(p, &centre));
        }
        centres.push(centre);
    }
    centres
}

fn assign(points: &[&[f32]], centres: &[Vec<f64>], assignment: &mut [usize]) -> bool {
    let mut changed = false;
    for (i, p) in points.iter().enumerate() {
        let mut best = (f64::INFINITY, 0);
        for (c, centre) in centres.iter().enumerate() {
            let d = dist2(p, centre);
            if d < best.0 {
                best = (d, c);
            }
        }
        if assignment[i] != best.1 {
            assignment[i] = best.1;
            changed = true;
        }
    }
    changed
}

fn update_centres(points: &[&[f32]], assignment: &[usize], centres: &mut [Vec<f64>]) {
    let dim = centres.first().map_or(0, Vec::len);
    let mut sums = vec![vec![0.0f64; dim]; centres.len()];
    let mut counts = vec![0usize; centres.len()];
    for (p, &c) in points.iter().zip(assignment) {
        counts[c] += 1;
        for (s, &x) in sums[c].iter_mut().zip(p.iter()) {
            *s += x as f64;
        }
    }
    for (c, centre) in centres.iter_mut().enumerate() {
        if counts[c] > 0 {
            for (x, s) in centre.iter_mut().zip(&sums[c]) {
                *x = s / counts[c] as f64;
            }
        }
        // An empty cluster keeps its centre; it is dropped from the result if still empty.
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(i: usize, feature: Vec<f32>) -> PoseSample {
        PoseSample {
            priority: i as u64,
            clip: 0,
            frame: i as u32,
            group: 0,
            cell: [0, 0, 0],
            root_height: 0.0,
            root_tilt: [0.0, 0.0, 0.0, 1.0],
            rotations: vec![],
            effectors: vec![],
            history: vec![],
            feature,
        }
    }

    #[test]
    fn finds_separated_clusters_and_keeps_real_members() {
        // Three tight blobs far apart: one representative from each, each a real sample.
        let blobs = [[0.0f32, 0.0], [100.0, 0.0], [0.0, 100.0]];
        let samples: Vec<PoseSample> = (0..90)
            .map(|i| {
                let b = blobs[i % 3];
                let jitter = (i / 3) as f32 * 0.01;
                sample(i, vec![b[0] + jitter, b[1] - jitter])
            })
            .collect();
        let reps = representatives([0, 0, 0], samples.clone(), 3, 30, 7);
        assert_eq!(reps.len(), 3);
        let mut corners: Vec<usize> = reps.iter().map(|r| r.frame as usize % 3).collect();
        corners.sort();
        assert_eq!(corners, [0, 1, 2]);
        for r in &reps {
            assert!(samples.contains(r));
        }
    }

    #[test]
    fn same_seed_same_result_other_seed_still_valid() {
        let samples: Vec<PoseSample> = (0..200)
            .map(|i| {
                sample(
                    i,
                    vec![(splitmix64(i as u64) % 1000) as f32, (i % 17) as f32],
                )
            })
            .collect();
        let a = representatives([1, 2, 3], samples.clone(), 8, 30, 1);
        let b = representatives([1, 2, 3], samples.clone(), 8, 30, 1);
        assert_eq!(a, b);
        let c = representatives([1, 2, 3], samples, 8, 30, 2);
        assert_eq!(c.len(), 8);
    }

    #[test]
    fn fewer_samples_than_k_keeps_them_all() {
        let samples: Vec<PoseSample> = (0..3).map(|i| sample(i, vec![i as f32])).collect();
        assert_eq!(
            representatives([0, 0, 0], samples.clone(), 8, 30, 0),
            samples
        );
    }

    #[test]
    fn identical_samples_give_one_representative() {
        let samples: Vec<PoseSample> = (0..20).map(|i| sample(i, vec![1.0, 2.0])).collect();
        assert_eq!(representatives([0, 0, 0], samples, 8, 30, 0).len(), 1);
    }
}
