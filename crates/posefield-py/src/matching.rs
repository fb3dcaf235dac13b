//! What the match stage of a three-point body played (`motion_matching`): one step's view for
//! `Solver.matched`, every frame's as arrays for `track_clip(..., keep_matches=True)`.

use numpy::{PyArray1, PyArrayMethods};
use posefield_core::solver::MatchView;
use posefield_core::PoseDatabase;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// What the match stage played at a step: the library clip, where in it, its planted feet and
/// the heading it gave the body.
#[pyclass(name = "MatchView", module = "posefield._core", frozen, get_all)]
#[derive(Clone)]
pub struct PyMatchView {
    /// The clip's place in the database's motion index.
    clip: u32,
    /// The clip's index in the database's sources (`db.header["sources"]`).
    source: u32,
    /// That source's file (its path in the library).
    name: String,
    /// The index frame playing (fractional).
    frame: f64,
    /// Seconds into the clip.
    time_s: f64,
    /// Whether the clip plants the left and the right foot there (locked where it landed).
    planted: (bool, bool),
    /// The body's heading (world, a rotation about up: x, y, z, w).
    heading: [f64; 4],
    /// That heading's forward direction along the floor (world, unit).
    forward: [f64; 3],
}

impl PyMatchView {
    /// The view of `v` on database `db` (which names its clip).
    pub fn of(v: &MatchView, db: &PoseDatabase) -> PyMatchView {
        let (h, f) = (v.heading, v.forward);
        PyMatchView {
            clip: v.clip,
            source: v.source,
            name: source_name(db, v.source),
            frame: v.frame,
            time_s: v.time_s,
            planted: (v.planted[0], v.planted[1]),
            heading: [h.x, h.y, h.z, h.w],
            forward: [f.x, f.y, f.z],
        }
    }
}

#[pymethods]
impl PyMatchView {
    fn __repr__(&self) -> String {
        let foot = |p: bool| if p { "planted" } else { "free" };
        format!(
            "MatchView(name={:?}, frame={:.2}, time_s={:.3}, left {}, right {}, forward={:?})",
            self.name,
            self.frame,
            self.time_s,
            foot(self.planted.0),
            foot(self.planted.1),
            self.forward
        )
    }
}

/// The file of the database's source `k` ("" where it has none: an index of another build).
fn source_name(db: &PoseDatabase, k: u32) -> String {
    let sources = &db.header().sources;
    sources
        .get(k as usize)
        .map_or_else(String::new, |s| s.path.clone())
}

/// Every frame's match into `d` (`match_*` keys): the clip's index place and source (-1 where
/// none), its frame and time (NaN), the planted feet (frames × 2), the forward direction
/// (frames × 3, NaN) and the heading against the true root's (`match_heading_deg`, degrees
/// about up, NaN). `match_source` indexes `db.header["sources"]`, which names the files.
pub fn match_items(
    d: &Bound<'_, PyDict>,
    matched: &[Option<MatchView>],
    heading_deg: Vec<f64>,
) -> PyResult<()> {
    let py = d.py();
    let frames = matched.len();
    let each = |f: fn(&MatchView) -> f64| -> Vec<f64> {
        matched
            .iter()
            .map(|v| v.as_ref().map_or(f64::NAN, f))
            .collect()
    };
    let index = |f: fn(&MatchView) -> u32| -> Vec<i64> {
        matched
            .iter()
            .map(|v| v.as_ref().map_or(-1, |v| f(v) as i64))
            .collect()
    };
    let planted: Vec<bool> = (matched.iter())
        .flat_map(|v| v.map_or([false; 2], |v| v.planted))
        .collect();
    let forward: Vec<f64> = (matched.iter())
        .flat_map(|v| v.map_or([f64::NAN; 3], |v| v.forward.to_array()))
        .collect();
    d.set_item("match_clip", PyArray1::from_vec(py, index(|v| v.clip)))?;
    d.set_item("match_source", PyArray1::from_vec(py, index(|v| v.source)))?;
    d.set_item("match_frame", PyArray1::from_vec(py, each(|v| v.frame)))?;
    d.set_item("match_time_s", PyArray1::from_vec(py, each(|v| v.time_s)))?;
    let planted = PyArray1::from_vec(py, planted).reshape(vec![frames, 2])?;
    d.set_item("match_planted", planted)?;
    let forward = PyArray1::from_vec(py, forward).reshape(vec![frames, 3])?;
    d.set_item("match_forward", forward)?;
    d.set_item("match_heading_deg", PyArray1::from_vec(py, heading_deg))?;
    Ok(())
}
