//! The batch solver for Python: arrays in, arrays out, no Python object per character.

use glam::{DQuat, DVec3};
use numpy::{PyArray1, PyArrayMethods};
use posefield_core::pose::Transform;
use posefield_core::solver::{
    Aims, SolverBatch, SolverSettings, MAX_CHARACTERS, MAX_THREADS, SHARED_SETTINGS,
};
use posefield_core::Space;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{quats, vecs, NdArray};
use crate::database::PyPoseDatabase;
use crate::errors::{IntoPy, InvalidInputError};
use crate::motion::PySkeleton;
use crate::settings::{kwargs_json, to_dict};
use crate::solver::{settings, seven, shaped, transform7};

/// Many characters on one database, stepped together on several threads (see `SolverBatch` in
/// `posefield._core.pyi`).
#[pyclass(name = "SolverBatch", module = "posefield._core")]
pub struct PySolverBatch {
    inner: SolverBatch,
}

/// A count of something as a `usize` within `1..=max`, else an error naming `what`.
fn count_of(value: i64, max: usize, what: &str) -> PyResult<usize> {
    match usize::try_from(value) {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(InvalidInputError::new_err(format!(
            "{what} must be 1 to {max}, got {value}"
        ))),
    }
}

/// A shape as Python writes it: `(4, 3)`, `(3,)`, `()`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

#[pymethods]
impl PySolverBatch {
    /// `count` characters on `db`, each its own solver state; the database and its retargeted
    /// field data are shared. `threads`: a thread pool of the batch's own (default: one thread
    /// per core, shared). Keyword settings as for `Solver`.
    #[new]
    #[pyo3(signature = (db, count, method = "apf", character = None, threads = None, **kwargs))]
    fn new(
        py: Python<'_>,
        db: &PyPoseDatabase,
        count: i64,
        method: &str,
        character: Option<&Bound<'_, PyAny>>,
        threads: Option<i64>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let count = count_of(count, MAX_CHARACTERS, "count")?;
        let threads = threads
            .map(|t| count_of(t, MAX_THREADS, "threads"))
            .transpose()?;
        let s = settings(method, kwargs)?;
        let character = crate::character::character_from(py, &db.inner, character)?;
        let db = db.inner.clone();
        let inner = py
            .detach(|| SolverBatch::new(db, character, s, count, threads))
            .py_err()?;
        Ok(PySolverBatch { inner })
    }

    /// The settings every character of a batch shares (`set_settings` cannot change them).
    #[classattr]
    #[allow(non_snake_case)]
    fn SHARED_SETTINGS() -> Vec<&'static str> {
        SHARED_SETTINGS.to_vec()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        let method = self.inner.settings(0).map_or("?", |s| s.method.name());
        format!(
            "SolverBatch({} characters, {method}, {} effector(s), {} threads)",
            self.inner.len(),
            self.inner.effectors(),
            self.inner.threads()
        )
    }

    /// Threads a step runs on.
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    /// The character every solver animates.
    #[getter]
    fn character(&self) -> PySkeleton {
        PySkeleton::of(self.inner.character().skeleton())
    }

    /// The effector joints' names (of the character's rig), in target order.
    #[getter]
    fn effectors(&self) -> Vec<String> {
        let skeleton = self.inner.character().skeleton();
        self.inner
            .rig()
            .effector_joints()
            .iter()
            .map(|&j| skeleton.name(j).to_string())
            .collect()
    }

    /// One time step of every character: `targets` (count, 3) or (count, effectors, 3), world,
    /// rig units; `roots` (count, 7) as (x, y, z, qx, qy, qz, qw), or None: each root stays.
    /// Keywords: `orientation`, each effector's world rotation, (count, effectors, 4) or
    /// (count, 4) quaternions (x, y, z, w), met with `orientation_weight`; `look_at`, the point
    /// each head faces, (count, 3), or 3 numbers for all.
    #[pyo3(signature = (targets, roots = None, *, orientation = None, look_at = None, orientation_weight = 1.0))]
    fn step(
        &mut self,
        py: Python<'_>,
        targets: &Bound<'_, PyAny>,
        roots: Option<&Bound<'_, PyAny>>,
        orientation: Option<&Bound<'_, PyAny>>,
        look_at: Option<&Bound<'_, PyAny>>,
        orientation_weight: f64,
    ) -> PyResult<()> {
        let targets = self.targets_from(targets)?;
        let roots = roots
            .filter(|r| !r.is_none())
            .map(|r| self.roots_from(r))
            .transpose()?;
        let aims = self.aims_from(orientation, look_at, orientation_weight)?;
        let inner = &mut self.inner;
        py.detach(|| inner.step_aimed(&targets, &aims, roots.as_deref()))
            .py_err()
    }

    /// Every character (`index` None) or one back to the neutral pose and the default root.
    #[pyo3(signature = (index = None))]
    fn reset(&mut self, index: Option<i64>) -> PyResult<()> {
        let index = index.map(|i| self.index(i)).transpose()?;
        self.inner.reset(index).py_err()
    }

    /// Character `index`'s settings as a dict.
    fn settings<'py>(&self, py: Python<'py>, index: i64) -> PyResult<Bound<'py, PyAny>> {
        let settings = self.inner.settings(self.index(index)?).py_err()?;
        to_dict(py, settings)
    }

    /// Changes character `index`'s settings (keywords as for `Solver`), keeping its state; the
    /// settings every character shares (`SHARED_SETTINGS`) cannot change.
    #[pyo3(signature = (index, **kwargs))]
    fn set_settings(&mut self, index: i64, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let index = self.index(index)?;
        let given = kwargs_json::<SolverSettings>(kwargs)?;
        let settings = self.inner.with_settings(index, &given).py_err()?;
        self.inner.set_settings(index, settings).py_err()
    }

    /// Every character's local joint rotations (x, y, z, w), shape (count, joints, 4).
    #[getter]
    fn rotations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let (rotations, _) = self.poses(py)?;
        quats(py, &rotations, &self.shape(4))
    }

    /// Every character's local joint translations, shape (count, joints, 3).
    #[getter]
    fn translations<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let (_, translations) = self.poses(py)?;
        vecs(py, &translations, &self.shape(3))
    }

    /// Every character's joint positions in `space` ("world", "model" or "local"), shape
    /// (count, joints, 3).
    #[pyo3(signature = (space = "world"))]
    fn positions<'py>(&self, py: Python<'py>, space: &str) -> NdArray<'py> {
        let space = Space::parse(space).py_err()?;
        let mut out = vec![Transform::IDENTITY; self.inner.len() * self.inner.joints()];
        py.detach(|| self.inner.transforms_into(space, &mut out))
            .py_err()?;
        let positions: Vec<DVec3> = out.iter().map(|t| t.translation).collect();
        vecs(py, &positions, &self.shape(3))
    }

    /// Every character's root world transform, (count, 7): x, y, z, qx, qy, qz, qw.
    #[getter]
    fn roots<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let flat: Vec<f64> = self.inner.roots().into_iter().flat_map(seven).collect();
        PyArray1::from_vec(py, flat).reshape(vec![self.inner.len(), 7])
    }

    /// Every effector's distance to its target after the last step, cm, (count, effectors).
    #[getter]
    fn residuals_cm<'py>(&self, py: Python<'py>) -> NdArray<'py> {
        let shape = vec![self.inner.len(), self.inner.effectors()];
        PyArray1::from_vec(py, self.inner.residuals_cm()).reshape(shape)
    }

    /// Whether each character met all its targets in the last step (within 0.5 cm), (count,).
    #[getter]
    fn reached<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let reached = self.inner.solutions().iter().map(|s| s.reached).collect();
        PyArray1::from_vec(py, reached)
    }
}

impl PySolverBatch {
    fn shape(&self, width: usize) -> Vec<usize> {
        vec![self.inner.len(), self.inner.joints(), width]
    }

    fn index(&self, index: i64) -> PyResult<usize> {
        let n = self.inner.len();
        usize::try_from(index)
            .ok()
            .filter(|&i| i < n)
            .ok_or_else(|| {
                InvalidInputError::new_err(format!(
                    "character {index} out of range: the batch holds {n} (0 to {})",
                    n - 1
                ))
            })
    }

    fn poses(&self, py: Python<'_>) -> PyResult<(Vec<DQuat>, Vec<DVec3>)> {
        let joints = self.inner.len() * self.inner.joints();
        let mut rotations = vec![DQuat::IDENTITY; joints];
        let mut translations = vec![DVec3::ZERO; joints];
        py.detach(|| self.inner.poses_into(&mut rotations, &mut translations))
            .py_err()?;
        Ok((rotations, translations))
    }

    /// Targets of shape (count, effectors, 3), or (count, 3) for one effector.
    fn targets_from(&self, targets: &Bound<'_, PyAny>) -> PyResult<Vec<DVec3>> {
        let (n, e) = (self.inner.len(), self.inner.effectors());
        let (values, shape) = shaped(targets, "targets")?;
        let one = e == 1 && shape == [n, 3];
        if !(one || shape == [n, e, 3]) {
            let expected = if e == 1 {
                format!("({n}, 3) or ({n}, 1, 3)")
            } else {
                format!("({n}, {e}, 3)")
            };
            return Err(InvalidInputError::new_err(format!(
                "targets must have shape {expected} (characters, effectors, xyz), got {}",
                shape_text(&shape)
            )));
        }
        Ok(crate::convert::points(&values))
    }

    /// Each character's aims: orientations (count, effectors, 4) or (count, 4) for one
    /// effector, look-at points (count, 3) or one (3,) for all; none when neither is given.
    fn aims_from(
        &self,
        orientation: Option<&Bound<'_, PyAny>>,
        look_at: Option<&Bound<'_, PyAny>>,
        weight: f64,
    ) -> PyResult<Vec<Aims>> {
        let (n, e) = (self.inner.len(), self.inner.effectors());
        let orientation = orientation.filter(|v| !v.is_none());
        let look_at = look_at.filter(|v| !v.is_none());
        if orientation.is_none() && look_at.is_none() {
            return Ok(Vec::new());
        }
        let mut aims = vec![Aims::default(); n];
        if let Some(o) = orientation {
            let (values, shape) = shaped(o, "orientation")?;
            if !(shape == [n, e, 4] || (e == 1 && shape == [n, 4])) {
                return Err(InvalidInputError::new_err(format!(
                    "orientation must have shape ({n}, {e}, 4) (characters, effectors, xyzw), got {}",
                    shape_text(&shape)
                )));
            }
            for (a, q) in aims.iter_mut().zip(values.chunks_exact(4 * e)) {
                a.orientations = q
                    .chunks_exact(4)
                    .map(|q| Some((DQuat::from_xyzw(q[0], q[1], q[2], q[3]), weight)))
                    .collect();
            }
        }
        if let Some(p) = look_at {
            let (values, shape) = shaped(p, "look_at")?;
            if !(shape == [n, 3] || shape == [3]) {
                return Err(InvalidInputError::new_err(format!(
                    "look_at must have shape ({n}, 3) or (3,), got {}",
                    shape_text(&shape)
                )));
            }
            let points = crate::convert::points(&values);
            for (k, a) in aims.iter_mut().enumerate() {
                a.look_at = Some(points[k.min(points.len() - 1)]);
            }
        }
        Ok(aims)
    }

    /// Roots of shape (count, 7).
    fn roots_from(&self, roots: &Bound<'_, PyAny>) -> PyResult<Vec<Transform>> {
        let n = self.inner.len();
        let (values, shape) = shaped(roots, "roots")?;
        if shape != [n, 7] {
            return Err(InvalidInputError::new_err(format!(
                "roots must have shape ({n}, 7): x, y, z, qx, qy, qz, qw per character, got {}",
                shape_text(&shape)
            )));
        }
        Ok(values.chunks_exact(7).map(transform7).collect())
    }
}
