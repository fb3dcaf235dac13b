//! The evaluation's inner loops for Python: a clip tracked by the protocol, a target path
//! followed (the drags), and the real poses naturalness is measured against.

use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods};
use posefield_core::character::Character;
use posefield_core::eval;
use posefield_core::pose::Transform;
use posefield_core::solver::Solver;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::character::given_character;
use crate::convert::quats;
use crate::database::PyPoseDatabase;
use crate::errors::{IntoPy, InvalidInputError};
use crate::motion::PyMotion;
use crate::solver::{flat, settings, seven, transform7};

/// The evaluation protocol on one clip: per-frame arrays (see `posefield.evaluate`). The clip's
/// own rig is the character (the database retargeted onto it), its feet's low point the floor.
/// `keep_matches` adds what the match stage played every frame (`match_*`: see
/// `matching::match_items`).
#[pyfunction]
#[pyo3(signature = (db, motion, method = "apf", label = "clip", keep_rotations = false, orientation = false, look_at = false, keep_matches = false, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn track_clip<'py>(
    py: Python<'py>,
    db: &PyPoseDatabase,
    motion: &PyMotion,
    method: &str,
    label: &str,
    keep_rotations: bool,
    orientation: bool,
    look_at: bool,
    keep_matches: bool,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let asks = eval::Asks {
        orientation,
        look_at,
    };
    let mut s = settings(method, kwargs)?;
    let m = &motion.inner;
    s.rig.frame_time_s = m.frame_time();
    s.rig.floor_cm = eval::clip_floor(m) * m.skeleton().cm_per_unit();
    let db = Arc::clone(&db.inner);
    let track = py
        .detach(|| {
            let character = Character::new(m.skeleton().clone())?;
            let character = match m.num_frames() {
                0 => character,
                _ => character.with_base_pose(&m.pose(0))?,
            };
            let mut solver = Solver::with_character(db, Arc::new(character), s)?;
            let track = eval::track_clip(&mut solver, m, label, asks)?;
            let limits = (solver.limits_on(), solver.field().limits_learned);
            Ok::<_, posefield_core::Error>((track, solver.skeleton().len(), limits))
        })
        .map_err(|e| prefixed(label, e))?;
    let (mut track, joints, (limits_on, limits_learned)) = track;
    let matched = std::mem::take(&mut track.solved.matched);
    let headings = std::mem::take(&mut track.match_heading_deg);
    let d = track_dict(
        py,
        std::mem::take(&mut track.solved),
        joints,
        keep_rotations,
    )?;
    d.set_item("limits_on", limits_on)?;
    d.set_item("limits_learned", limits_learned)?;
    if keep_matches {
        crate::matching::match_items(&d, &matched, headings)?;
    }
    clip_items(&d, track)?;
    Ok(d)
}

/// A core error about a clip, named by the clip (once).
fn prefixed(label: &str, e: posefield_core::Error) -> PyErr {
    let text = e.to_string();
    if text.starts_with(label) {
        crate::errors::to_py(e)
    } else {
        crate::errors::to_py(match e {
            posefield_core::Error::Rig(m) => posefield_core::Error::Rig(format!("{label}: {m}")),
            other => other,
        })
    }
}

/// A clip's figures beyond its solve's record into `d`.
fn clip_items(d: &Bound<'_, PyDict>, track: eval::ClipTrack) -> PyResult<()> {
    let py = d.py();
    figures_items(d, "reference_", track.reference)?;
    // Per-frame figures, one value a frame (the asked-for ones only when the run asked).
    let body = track.body;
    let figures = [
        ("mpjpe_cm", track.mpjpe_cm),
        ("mpjpe_upper_cm", track.mpjpe_upper_cm),
        ("root_error_cm", track.root_error_cm),
        ("heading_error_deg", track.heading_error_deg),
        ("below_floor_cm", track.below_floor_cm),
        // The body in the world, the learned trackers' figures.
        ("body_mpjpe_cm", body.mpjpe_cm),
        ("body_hand_cm", body.hand_cm),
        ("body_upper_cm", body.upper_cm),
        ("body_lower_cm", body.lower_cm),
        ("body_root_cm", body.root_cm),
        ("body_velocity_cm_s", body.velocity_cm_s),
        ("body_jitter_m_s3", body.jitter_m_s3),
        ("reference_body_jitter_m_s3", body.reference_jitter_m_s3),
    ];
    let asked = [
        ("orientation_error_deg", track.orientation_error_deg),
        ("look_at_error_deg", track.look_at_error_deg),
    ];
    let asked = asked.into_iter().filter(|(_, v)| !v.is_empty());
    for (name, values) in figures.into_iter().chain(asked) {
        d.set_item(name, PyArray1::from_vec(py, values))?;
    }
    Ok(())
}

/// A solve's record as a dict of per-frame arrays (`keep_rotations` adds the solved body
/// rotations, `frames × joints × 4`, and roots, `frames × 7`).
fn track_dict(
    py: Python<'_>,
    track: eval::Track,
    joints: usize,
    keep_rotations: bool,
) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    let frames = track.step_us.len();
    let per_frame = |values: Vec<f64>| {
        let width = values.len() / frames.max(1);
        PyArray1::from_vec(py, values).reshape(vec![frames, width])
    };
    d.set_item("step_us", PyArray1::from_vec(py, track.step_us))?;
    d.set_item("effector_error_cm", per_frame(track.effector_error_cm)?)?;
    d.set_item("foot_skate_cm", per_frame(track.foot_skate_cm)?)?;
    d.set_item("root_flips", PyArray1::from_vec(py, track.root_flips))?;
    figures_items(&d, "", track.figures)?;
    if keep_rotations {
        d.set_item(
            "rotations",
            quats(py, &track.rotations, &[frames, joints, 4])?,
        )?;
        let roots: Vec<f64> = track.roots.iter().flat_map(|&t| seven(t)).collect();
        d.set_item("roots", per_frame(roots)?)?;
    }
    Ok(d)
}

/// A motion's figures into `d`, each name after `prefix`.
fn figures_items(d: &Bound<'_, PyDict>, prefix: &str, f: eval::MotionFigures) -> PyResult<()> {
    let py = d.py();
    d.set_item(
        format!("{prefix}rot_speed_deg"),
        PyArray1::from_vec(py, f.rot_speed_deg),
    )?;
    d.set_item(format!("{prefix}pops"), PyArray1::from_vec(py, f.pops))?;
    d.set_item(
        format!("{prefix}accel_deg"),
        PyArray1::from_vec(py, f.accel_deg),
    )?;
    d.set_item(
        format!("{prefix}limit_excess_deg"),
        PyArray1::from_vec(py, f.limit_excess_deg),
    )?;
    Ok(())
}

/// Real poses naturalness is measured against (`posefield.evaluate`'s drags): every frame of
/// `motions` (any rigs), measured on `character` (a `Skeleton`, a `Motion` or a path: usually the
/// database's default character, `db.skeleton`): each pose's bone directions on that body, its
/// upper body's joint positions in model space, cm.
#[pyclass(name = "PoseReference", module = "posefield._core", frozen)]
pub struct PyPoseReference {
    inner: Arc<eval::PoseReference>,
}

#[pymethods]
impl PyPoseReference {
    #[new]
    fn new(
        py: Python<'_>,
        motions: Vec<PyRef<'_, PyMotion>>,
        character: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let motions: Vec<posefield_core::Motion> =
            motions.iter().map(|m| m.inner.clone()).collect();
        let measure = (*given_character(py, character)?).clone();
        let inner = py
            .detach(|| eval::PoseReference::new(&motions, measure))
            .py_err()?;
        Ok(PyPoseReference {
            inner: Arc::new(inner),
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The measuring character's body size, cm.
    #[getter]
    fn body_size_cm(&self) -> f64 {
        self.inner.body_size_cm()
    }

    /// The reference's own floor: each pose's distance (cm) to the nearest pose of the other
    /// clips (leaving out one of up to `FLOOR_GROUPS` groups of clips at a time).
    fn floor_cm<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let floor = py.detach(|| self.inner.floor_cm()).py_err()?;
        Ok(PyArray1::from_vec(py, floor))
    }

    /// Each motion frame's distance (cm) to the nearest reference pose: `motion` is seen on its
    /// own rig, normalised to the reference's body size.
    fn distances<'py>(
        &self,
        py: Python<'py>,
        motion: &PyMotion,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let d = py
            .detach(|| self.inner.distances_of_motion(&motion.inner))
            .py_err()?;
        Ok(PyArray1::from_vec(py, d))
    }

    fn __repr__(&self) -> String {
        format!("{:?}", self.inner)
    }
}

/// The dragged-target evaluation on one path: `targets` (frames, effectors, 3) world, the root
/// at `roots`: one (x, y, z, qx, qy, qz, qw) for every frame, or (frames, 7). Per-frame arrays
/// (see `posefield.drag`); `keep_rotations` adds the solved body rotations and roots.
#[pyfunction]
#[pyo3(signature = (db, targets, roots, method = "apf", keep_rotations = false, reference = None, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn track_path<'py>(
    py: Python<'py>,
    db: &PyPoseDatabase,
    targets: &Bound<'py, PyAny>,
    roots: &Bound<'py, PyAny>,
    method: &str,
    keep_rotations: bool,
    reference: Option<&PyPoseReference>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = settings(method, kwargs)?;
    let db = Arc::clone(&db.inner);
    let mut solver = py.detach(|| Solver::new(db, s)).py_err()?;
    let values = flat(targets, "targets")?;
    let e = solver.effectors().len();
    if values.len() % (3 * e) != 0 || values.iter().any(|v| !v.is_finite()) {
        return Err(InvalidInputError::new_err(format!(
            "targets must have shape (frames, {e}, 3) and be finite"
        )));
    }
    let targets = crate::convert::points(&values);
    let roots = flat(roots, "roots")?;
    if roots.is_empty() || roots.len() % 7 != 0 {
        return Err(InvalidInputError::new_err(
            "roots must be 7 numbers (x, y, z, qx, qy, qz, qw) or (frames, 7)",
        ));
    }
    let roots: Vec<Transform> = roots.chunks_exact(7).map(transform7).collect();
    let (track, naturalness) = py
        .detach(|| {
            let track = eval::track_path(&mut solver, &targets, &roots)?;
            let natural = reference.map(|r| {
                r.inner
                    .distances_of_body(solver.character(), &track.rotations)
            });
            Ok::<_, posefield_core::Error>((track, natural))
        })
        .py_err()?;
    let d = track_dict(py, track, solver.skeleton().len(), keep_rotations)?;
    d.set_item("limits_on", solver.limits_on())?;
    d.set_item("limits_learned", solver.field().limits_learned)?;
    if let Some(n) = naturalness {
        d.set_item("naturalness_cm", PyArray1::from_vec(py, n))?;
    }
    Ok(d)
}
