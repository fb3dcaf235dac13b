//! The rig for Python: a database retargeted onto a character once, under the settings every
//! character of it shares; `Solver` and `SolverBatch` made on it share it (see `Rig` in
//! `posefield._core.pyi`).

use std::sync::Arc;

use posefield_core::solver::{Method, Rig, RigSettings, StepSettings};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::database::PyPoseDatabase;
use crate::errors::{IntoPy, InvalidInputError};
use crate::motion::PySkeleton;
use crate::settings::{kwargs_json, to_dict};

/// A database retargeted onto a character once: read only, shared by every `Solver` and
/// `SolverBatch` made on it (and by threads).
#[pyclass(name = "Rig", module = "posefield._core", frozen)]
pub struct PyRig {
    pub(crate) inner: Arc<Rig>,
}

/// The rig's effector joints' names (of its character), in target order.
pub(crate) fn effector_names(rig: &Rig) -> Vec<String> {
    let skeleton = rig.character().skeleton();
    let names = rig.effector_joints().into_iter();
    names.map(|j| skeleton.name(j).to_owned()).collect()
}

/// A rig's settings from keyword arguments: a character's own setting given here is refused,
/// naming it and where it goes.
fn rig_settings(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<RigSettings> {
    let given = kwargs_json::<RigSettings>(kwargs)?;
    let goes = ": give it to the Solver or SolverBatch made on the rig";
    RigSettings::merged_refusing_own(&given, goes).py_err()
}

/// One character's own settings on `rig` from keyword arguments and `method`: a rig's setting
/// given here is the core's "cannot change per character".
pub(crate) fn step_settings_on(
    rig: &Rig,
    method: &str,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<StepSettings> {
    let given = kwargs_json::<StepSettings>(kwargs)?;
    let mut settings = StepSettings::default()
        .merged_for(rig.settings(), &given)
        .py_err()?;
    settings.method = Method::parse(method).py_err()?;
    Ok(settings)
}

#[pymethods]
impl PyRig {
    /// The rig of `db` on `character` (a `Skeleton`, a `Motion` or a path to a BVH or glTF
    /// file; default the database's own): the database is retargeted onto it here, once.
    /// Keyword settings: the rig's, those every character of it shares (`effectors`,
    /// `full_body`, ...; `posefield settings` lists them); each character's own go to the
    /// `Solver` or `SolverBatch` made on it.
    #[new]
    #[pyo3(signature = (db, character = None, **kwargs))]
    fn new(
        py: Python<'_>,
        db: &PyPoseDatabase,
        character: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let settings = rig_settings(kwargs)?;
        let character = crate::character::character_from(py, &db.inner, character)?;
        let db = Arc::clone(&db.inner);
        let rig = py.detach(|| Rig::new(db, character, &settings)).py_err()?;
        Ok(PyRig {
            inner: Arc::new(rig),
        })
    }

    /// The settings every character of the rig shares, by name.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_dict(py, self.inner.settings())
    }

    /// The character the rig animates.
    #[getter]
    fn character(&self) -> PySkeleton {
        PySkeleton::of(self.inner.character().skeleton())
    }

    /// The effectors' joint names, in target order.
    #[getter]
    fn effectors(&self) -> Vec<String> {
        effector_names(&self.inner)
    }

    fn __repr__(&self) -> String {
        format!(
            "Rig({} joints, effectors {:?})",
            self.inner.character().skeleton().len(),
            self.effectors()
        )
    }
}

/// What a `Solver` or a `SolverBatch` is made on: a database (retargeted there, onto its
/// `character`) or a rig (shared, no retargeting; its character is the rig's).
pub(crate) enum DatabaseOrRig {
    Database(Arc<posefield_core::PoseDatabase>),
    Rig(Arc<Rig>),
}

impl DatabaseOrRig {
    pub(crate) fn of(
        value: &Bound<'_, PyAny>,
        character: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        if let Ok(rig) = value.cast::<PyRig>() {
            if character.is_some_and(|c| !c.is_none()) {
                return Err(InvalidInputError::new_err(
                    "a rig animates its own character: give character to the Rig, not here",
                ));
            }
            return Ok(DatabaseOrRig::Rig(Arc::clone(&rig.get().inner)));
        }
        if let Ok(db) = value.cast::<PyPoseDatabase>() {
            return Ok(DatabaseOrRig::Database(Arc::clone(&db.get().inner)));
        }
        Err(InvalidInputError::new_err(format!(
            "db must be a PoseDatabase or a Rig, got {}",
            value.get_type().name()?
        )))
    }
}
