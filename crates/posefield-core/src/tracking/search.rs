//! The motion index as the runtime searches it ([`MatchIndex`]): every index frame an *entry*,
//! its features normalised and weighted (so a query's cost is a plain squared distance) and its
//! body's true outputs (the root's place and heading below the head) beside them, which the
//! query fills with the build's prediction from the trackers.
//!
//! Search is a k-d tree over the entries' first principal components, the nearest few re-ranked
//! on the whole vector: what it costs no longer grows with the library as a scan would.

use glam::{DQuat, DVec3};

use super::entries::{entries, OUTPUTS};
use super::{yaw_of, ClipTrack, MotionIndex};
use crate::kdtree::KdTree;

/// Principal components the tree is built over.
const AXES: usize = 8;
/// Entries the tree offers for re-ranking.
const OFFERED: usize = 48;
/// The last index frames of a clip are not matched into: a match plays on from where it lands.
const PLAY_ON_FRAMES: usize = 6;

/// An entry: a clip (its place in the index) and an index frame of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The clip's place in [`MotionIndex::clips`].
    pub clip: u32,
    /// Its index frame.
    pub frame: u32,
}

/// The searchable index (see the module's doc), built once per database.
#[derive(Debug)]
pub struct MatchIndex {
    index: std::sync::Arc<MotionIndex>,
    /// Numbers per entry: the features, then the outputs.
    width: usize,
    rows: Vec<f32>,
    /// Entry of each row.
    entries: Vec<Entry>,
    /// Row of each clip's first frame.
    starts: Vec<usize>,
    /// The head's yaw at each row's frame (the frame its outputs are measured in).
    yaws: Vec<f64>,
    mean: Vec<f32>,
    axes: Vec<[f32; AXES]>,
    tree: KdTree<AXES>,
    /// The tree's points' rows.
    tree_rows: Vec<u32>,
}

impl MatchIndex {
    /// The searchable form of `index`.
    pub fn new(index: std::sync::Arc<MotionIndex>) -> MatchIndex {
        let header = &index.header;
        let (features, outputs) = entries(&index.clips, &header.layout, header.rate_hz);
        let d = header.layout.width();
        let width = d + OUTPUTS;
        let (w, p) = (&header.weights, &header.predictor);
        let mut rows = Vec::with_capacity(features.len() / d.max(1) * width);
        for (x, y) in features.chunks_exact(d).zip(outputs.chunks_exact(OUTPUTS)) {
            rows.extend((0..d).map(|k| (x[k] - w.mean[k]) * w.scale[k]));
            rows.extend((0..OUTPUTS).map(|o| y[o] * output_scale(p, o)));
        }
        let mut entries_of = Vec::new();
        let mut starts = Vec::new();
        let mut yaws = Vec::new();
        for (c, clip) in index.clips.iter().enumerate() {
            starts.push(entries_of.len());
            let mut yaw = 0.0;
            for (f, t) in clip.trackers.iter().enumerate() {
                yaw = yaw_of(t.head.1).unwrap_or(yaw);
                yaws.push(yaw);
                entries_of.push(Entry {
                    clip: c as u32,
                    frame: f as u32,
                });
            }
        }
        let (mean, axes) = principal_axes(&rows, width);
        let tree_rows: Vec<u32> = (0..entries_of.len())
            .filter(|&r| {
                let e = entries_of[r];
                (e.frame as usize) + PLAY_ON_FRAMES < index.clips[e.clip as usize].len()
            })
            .map(|r| r as u32)
            .collect();
        let points: Vec<[f64; AXES]> = tree_rows
            .iter()
            .map(|&r| {
                project(
                    &rows[r as usize * width..(r as usize + 1) * width],
                    &mean,
                    &axes,
                )
            })
            .collect();
        MatchIndex {
            tree: KdTree::new(&points),
            tree_rows,
            index,
            width,
            rows,
            entries: entries_of,
            starts,
            yaws,
            mean,
            axes,
        }
    }

    /// The motion index searched.
    pub fn index(&self) -> &MotionIndex {
        &self.index
    }

    /// Numbers in a query.
    pub fn width(&self) -> usize {
        self.width
    }

    /// A query from raw features (the layout's width): normalised, the predicted outputs after.
    pub fn query(&self, features: &[f32], out: &mut [f32]) {
        let h = &self.index.header;
        let d = h.layout.width();
        let (w, p) = (&h.weights, &h.predictor);
        for k in 0..d {
            out[k] = (features[k] - w.mean[k]) * w.scale[k];
        }
        let (x, y) = out.split_at_mut(d);
        if p.outputs() == OUTPUTS {
            p.predict(x, y);
            for (o, v) in y.iter_mut().enumerate() {
                *v *= output_scale(p, o);
            }
        } else {
            y.fill(0.0);
        }
    }

    /// The cost of `entry` for `query` (a squared distance).
    pub fn cost(&self, entry: Entry, query: &[f32]) -> f32 {
        let r = self.row(entry);
        squared(&self.rows[r * self.width..(r + 1) * self.width], query)
    }

    /// The cheapest entry for `query` and its cost (None: an empty index).
    pub fn nearest(&self, query: &[f32], offered: &mut Vec<(f64, u32)>) -> Option<(Entry, f32)> {
        let q = project(query, &self.mean, &self.axes);
        self.tree.nearest_k(&q, OFFERED, offered);
        offered
            .iter()
            .map(|&(_, i)| self.tree_rows[i as usize] as usize)
            .map(|r| {
                (
                    r,
                    squared(&self.rows[r * self.width..(r + 1) * self.width], query),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(r, c)| (self.entries[r], c))
    }

    /// The clip of `entry`.
    pub fn clip(&self, entry: Entry) -> &ClipTrack {
        &self.index.clips[entry.clip as usize]
    }

    /// The head's yaw at `entry` (radians).
    pub fn yaw(&self, entry: Entry) -> f64 {
        self.yaws[self.row(entry)]
    }

    fn row(&self, entry: Entry) -> usize {
        self.starts[entry.clip as usize] + entry.frame as usize
    }
}

/// Output `o`'s weight in the match.
fn output_scale(p: &super::Predictor, o: usize) -> f32 {
    p.scale.get(o).copied().unwrap_or(0.0)
}

fn squared(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// `row` on the principal axes.
fn project(row: &[f32], mean: &[f32], axes: &[[f32; AXES]]) -> [f64; AXES] {
    let mut out = [0.0f64; AXES];
    for (k, (&v, a)) in row.iter().zip(axes).enumerate() {
        let c = f64::from(v - mean[k]);
        for (o, &ak) in out.iter_mut().zip(a) {
            *o += c * f64::from(ak);
        }
    }
    out
}

/// The rows' mean and their `AXES` leading principal axes (per number, its loading on each).
fn principal_axes(rows: &[f32], width: usize) -> (Vec<f32>, Vec<[f32; AXES]>) {
    let n = (rows.len() / width.max(1)).max(1);
    let mut mean = vec![0.0f64; width];
    for r in rows.chunks_exact(width) {
        for (m, &v) in mean.iter_mut().zip(r) {
            *m += f64::from(v) / n as f64;
        }
    }
    let mut cov = nalgebra::DMatrix::<f64>::zeros(width, width);
    let mut c = nalgebra::DVector::<f64>::zeros(width);
    for r in rows.chunks_exact(width) {
        for k in 0..width {
            c[k] = f64::from(r[k]) - mean[k];
        }
        cov.ger(1.0 / n as f64, &c, &c, 1.0);
    }
    let eigen = nalgebra::SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..width).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let axes = (0..width)
        .map(|k| {
            std::array::from_fn(|a| {
                order
                    .get(a)
                    .map_or(0.0, |&o| eigen.eigenvectors[(k, o)] as f32)
            })
        })
        .collect();
    (mean.into_iter().map(|m| m as f32).collect(), axes)
}

/// The index frames either side of fractional frame `at` (within the clip) and the share of the
/// later one.
fn between(clip: &ClipTrack, at: f64) -> (usize, usize, f64) {
    let last = clip.len().saturating_sub(1);
    let a = (at.floor().max(0.0) as usize).min(last);
    let b = (a + 1).min(last);
    let s = (at - a as f64).clamp(0.0, 1.0);
    (a, b, s)
}

/// The clip's head tracker (place and rotation) at fractional frame `at`, interpolated as
/// [`body_at`] interpolates the body.
pub fn head_at(clip: &ClipTrack, at: f64) -> (DVec3, DQuat) {
    let (a, b, s) = between(clip, at);
    let ((pa, qa), (pb, qb)) = (clip.trackers[a].head, clip.trackers[b].head);
    (pa.lerp(pb, s), qa.slerp(qb, s).normalize())
}

/// The body at `entry`'s clip, between its index frames (`at` an index frame, fractional): the
/// root's place and character frame, and the leg slots' canonical orientations.
pub fn body_at(clip: &ClipTrack, at: f64) -> (DVec3, DQuat, [DQuat; 8]) {
    let (a, b, s) = between(clip, at);
    let (pa, qa) = clip.roots[a];
    let (pb, qb) = clip.roots[b];
    let (la, lb) = (clip.legs_at(a), clip.legs_at(b));
    (
        pa.lerp(pb, s),
        qa.slerp(qb, s).normalize(),
        std::array::from_fn(|k| la[k].slerp(lb[k], s).normalize()),
    )
}
