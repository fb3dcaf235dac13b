//! Settings across the bindings: keyword arguments merged into the core's defaults (unknown names
//! rejected with the list of valid ones), and each settings struct's own description for the CLI,
//! the stubs and the docs.

use posefield_core::format::BuildSettings;
use posefield_core::settings::Settings;
use posefield_core::solver::{RigSettings, SolverSettings};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyDict, PyList};

use crate::errors::{IntoPy, InvalidInputError};

/// `T`'s defaults with `kwargs` (names as in the struct) merged in, validated.
pub fn from_kwargs<T: Settings>(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<T> {
    T::merged(&kwargs_json::<T>(kwargs)?).py_err()
}

/// Keyword arguments as a JSON object, for [`Settings::merged`] and its kin. A value JSON cannot
/// hold (an object, an infinity, a NaN) is refused with its setting's name.
pub fn kwargs_json<T: Settings>(
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<serde_json::Map<String, serde_json::Value>> {
    let mut out = serde_json::Map::new();
    let Some(kwargs) = kwargs else {
        return Ok(out);
    };
    let dumps = kwargs.py().import("json")?.getattr("dumps")?;
    let strict = [("allow_nan", false)].into_py_dict(kwargs.py())?;
    for (key, value) in kwargs.iter() {
        let name: String = key.extract()?;
        let refused = |why: String| {
            InvalidInputError::new_err(format!(
                "{} setting {name} must be a finite number, a string, a boolean or a list of them, got {value}{why}",
                T::KIND
            ))
        };
        let text: String = dumps
            .call((&value,), Some(&strict))
            .map_err(|_| refused(String::new()))?
            .extract()?;
        let parsed = serde_json::from_str(&text).map_err(|e| refused(format!(" ({e})")))?;
        out.insert(name, parsed);
    }
    Ok(out)
}

/// `settings` as a dict.
pub fn to_dict<'py, T: Settings>(py: Python<'py>, settings: &T) -> PyResult<Bound<'py, PyAny>> {
    let text =
        serde_json::to_string(settings).map_err(|e| InvalidInputError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// `T`'s settings as a list of {name, default, unit, doc, range, owner}, `owner(name)` saying
/// who owns each.
fn describe<'py, T: Settings>(
    py: Python<'py>,
    owner: impl Fn(&str) -> &'static str,
) -> PyResult<Bound<'py, PyList>> {
    let json = py.import("json")?;
    let out = PyList::empty(py);
    for (info, default) in T::defaults() {
        let d = PyDict::new(py);
        d.set_item("name", info.name)?;
        d.set_item(
            "default",
            json.call_method1("loads", (default.to_string(),))?,
        )?;
        d.set_item("unit", info.unit)?;
        d.set_item("doc", info.doc)?;
        d.set_item("range", info.range.describe())?;
        d.set_item("owner", owner(info.name))?;
        out.append(d)?;
    }
    Ok(out)
}

/// The build settings: a list of {name, default, unit, doc, range, owner ("build")}, in
/// declaration order.
#[pyfunction]
pub fn build_settings_info(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    describe::<BuildSettings>(py, |_| "build")
}

/// The solver settings: a list of {name, default, unit, doc, range, owner}, the rig's (`owner`
/// "rig": every character of a rig shares them) then each character's own ("character").
#[pyfunction]
pub fn solver_settings_info(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let owner = |name: &str| match RigSettings::shares(name) {
        true => "rig",
        false => "character",
    };
    describe::<SolverSettings>(py, owner)
}
