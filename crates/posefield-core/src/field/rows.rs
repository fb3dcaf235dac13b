//! A table with one row per stored pose, kept in one flat buffer with its width, so a row is
//! found by its pose alone and no caller restates how wide the rows are.

use glam::DVec3;
use wide::f32x4;

/// `width` entries per stored pose, pose-major.
#[derive(Clone, Debug)]
pub struct PoseRows<T> {
    flat: Vec<T>,
    width: usize,
}

impl<T> PoseRows<T> {
    /// Rows of `width` entries from `flat` (whose length is a multiple of `width`).
    pub fn new(flat: Vec<T>, width: usize) -> PoseRows<T> {
        debug_assert!(flat.len() % width.max(1) == 0, "rows of {width}");
        PoseRows { flat, width }
    }

    /// The entries of stored pose `p`.
    #[inline]
    pub fn row(&self, p: usize) -> &[T] {
        &self.flat[p * self.width..(p + 1) * self.width]
    }

    /// Every entry, pose-major.
    #[inline]
    pub fn flat(&self) -> &[T] {
        &self.flat
    }
}

/// Rows of single-precision lanes, one per stored pose, each in whole vectors of four: what a
/// step walks with SIMD a row at a time (a candidate's features, its chart coordinates).
#[derive(Clone, Debug, Default)]
pub struct LaneRows {
    flat: Vec<f32x4>,
    width: usize,
}

impl LaneRows {
    /// Rows from `rows`, each a row's values in parts (see [`lanes`]): every row must have the
    /// parts' lengths of the first.
    pub fn new<'a>(rows: impl Iterator<Item = Vec<&'a [DVec3]>>) -> LaneRows {
        let mut out = LaneRows::default();
        let mut row = Vec::new();
        for (p, parts) in rows.enumerate() {
            row.clear();
            for part in &parts {
                lanes(part, &mut row);
            }
            if p == 0 {
                out.width = row.len();
            }
            debug_assert_eq!(row.len(), out.width, "rows of one width");
            out.flat.extend_from_slice(&row);
        }
        out
    }

    /// The vectors of stored pose `p`.
    #[inline]
    pub fn row(&self, p: usize) -> &[f32x4] {
        &self.flat[p * self.width..(p + 1) * self.width]
    }

    /// Vectors per row.
    pub fn width(&self) -> usize {
        self.width
    }
}

/// `points`' coordinates (x, y, z, one point after another) in single precision appended to
/// `out` as vectors of four, the last one padded with zeros (which add nothing to a distance).
pub fn lanes(points: &[DVec3], out: &mut Vec<f32x4>) {
    let floats = points.iter().flat_map(|p| p.to_array());
    let mut vector = [0.0f32; 4];
    for (i, v) in floats.enumerate() {
        vector[i % 4] = v as f32;
        if i % 4 == 3 {
            out.push(f32x4::from_array(vector));
            vector = [0.0; 4];
        }
    }
    if 3 * points.len() % 4 != 0 {
        out.push(f32x4::from_array(vector));
    }
}

/// How many vectors [`lanes`] makes of `points` points.
pub fn lanes_of(points: usize) -> usize {
    (3 * points).div_ceil(4)
}
