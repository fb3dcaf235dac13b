//! Files: the only place that knows paths and formats. Core math never sees a path.

pub mod atomic;
pub mod bvh;
pub mod library;
