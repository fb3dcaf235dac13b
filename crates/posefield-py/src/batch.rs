//! The batch solver for Python: arrays in, arrays out, no Python object per character.

use glam::{DQuat, DVec3};
use numpy::{PyArray1, PyArrayMethods};
use posefield_core::pose::Transform;
use posefield_core::solver::{
    FlatBatch, FlatRoot, RigSettings, SolverBatch, SolverSettings, MAX_CHARACTERS, MAX_THREADS,
};
use posefield_core::Space;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{quats, vecs, NdArray};
use crate::errors::{IntoPy, InvalidInputError};
use crate::motion::PySkeleton;
use crate::rig::{step_settings_on, DatabaseOrRig};
use crate::settings::{kwargs_json, to_dict};
use crate::solver::{settings, seven, shaped};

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
    /// per core, shared). Keyword settings as for `Solver`; `db` may be a `Rig`, as for
    /// `Solver`.
    #[new]
    #[pyo3(signature = (db, count, method = "apf", character = None, threads = None, **kwargs))]
    fn new(
        py: Python<'_>,
        db: &Bound<'_, PyAny>,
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
        let inner = match DatabaseOrRig::of(db, character)? {
            DatabaseOrRig::Rig(rig) => {
                let s = step_settings_on(&rig, method, kwargs)?;
                SolverBatch::on_rig(rig, s, count, threads).py_err()?
            }
            DatabaseOrRig::Database(db) => {
                let s = settings(method, kwargs)?;
                let character = crate::character::character_from(py, &db, character)?;
                py.detach(|| SolverBatch::new(db, character, s, count, threads))
                    .py_err()?
            }
        };
        Ok(PySolverBatch { inner })
    }

    /// The settings every character of a batch shares (`set_settings` cannot change them).
    #[classattr]
    #[allow(non_snake_case)]
    fn SHARED_SETTINGS() -> Vec<&'static str> {
        RigSettings::INFO.iter().map(|f| f.name).collect()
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
        crate::rig::effector_names(self.inner.rig())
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
        let (targets, roots) = (self.targets_from(targets)?, self.roots_from(roots)?);
        let (orientations, look_at) = (
            self.orientations_from(orientation)?,
            self.look_at_from(look_at)?,
        );
        let step = FlatBatch {
            targets: &targets,
            orientations: &orientations,
            orientation_weight,
            look_at: &look_at,
            root: match roots.is_empty() {
                true => FlatRoot::Keep,
                false => FlatRoot::Given(&roots),
            },
        };
        let inner = &mut self.inner;
        py.detach(|| inner.step_flat(&step)).py_err()
    }

    /// Every character (`index` None) or one back to the neutral pose and the default root.
    #[pyo3(signature = (index = None))]
    fn reset(&mut self, index: Option<i64>) -> PyResult<()> {
        let index = index.map(|i| self.index(i)).transpose()?;
        self.inner.reset(index).py_err()
    }

    /// Character `index`'s settings as a dict.
    fn settings<'py>(&self, py: Python<'py>, index: i64) -> PyResult<Bound<'py, PyAny>> {
        let step = self.inner.settings(self.index(index)?).py_err()?.clone();
        let rig = self.inner.rig().settings().clone();
        to_dict(py, &SolverSettings { rig, step })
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

    /// `value`'s numbers if its shape is one of `shapes` (numpy's layout), else an error naming
    /// `what`, the shapes and what it means (`meaning`).
    fn numbers(
        &self,
        value: &Bound<'_, PyAny>,
        what: &str,
        shapes: &[Vec<usize>],
        meaning: &str,
    ) -> PyResult<Vec<f64>> {
        let (values, shape) = shaped(value, what)?;
        if shapes.contains(&shape) {
            return Ok(values);
        }
        let allowed: Vec<String> = shapes.iter().map(|s| shape_text(s)).collect();
        Err(InvalidInputError::new_err(format!(
            "{what} must have shape {} ({meaning}), got {}",
            allowed.join(" or "),
            shape_text(&shape)
        )))
    }

    /// Targets of shape (count, effectors, 3), or (count, 3) for one effector.
    fn targets_from(&self, targets: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let (n, e) = (self.inner.len(), self.inner.effectors());
        let mut shapes = vec![vec![n, e, 3]];
        if e == 1 {
            shapes.insert(0, vec![n, 3]);
        }
        self.numbers(targets, "targets", &shapes, "characters, effectors, xyz")
    }

    /// Orientations of shape (count, effectors, 4), or (count, 4) for one effector.
    fn orientations_from(&self, orientation: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
        let Some(o) = orientation.filter(|v| !v.is_none()) else {
            return Ok(Vec::new());
        };
        let (n, e) = (self.inner.len(), self.inner.effectors());
        let mut shapes = vec![vec![n, e, 4]];
        if e == 1 {
            shapes.push(vec![n, 4]);
        }
        self.numbers(o, "orientation", &shapes, "characters, effectors, xyzw")
    }

    /// Look-at points of shape (count, 3), or one (3,) for all.
    fn look_at_from(&self, look_at: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
        let Some(p) = look_at.filter(|v| !v.is_none()) else {
            return Ok(Vec::new());
        };
        let shapes = [vec![self.inner.len(), 3], vec![3]];
        self.numbers(p, "look_at", &shapes, "characters, xyz")
    }

    /// Roots of shape (count, 7).
    fn roots_from(&self, roots: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<f64>> {
        let Some(r) = roots.filter(|v| !v.is_none()) else {
            return Ok(Vec::new());
        };
        let shapes = [vec![self.inner.len(), 7]];
        self.numbers(r, "roots", &shapes, "x, y, z, qx, qy, qz, qw per character")
    }
}
