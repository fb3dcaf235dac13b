//! A table with one row per stored pose, kept in one flat buffer with its width, so a row is
//! found by its pose alone and no caller restates how wide the rows are.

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
