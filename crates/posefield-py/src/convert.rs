//! numpy <-> glam conversions. Arrays are float64, quaternions `x, y, z, w`.

use glam::{DQuat, DVec3};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::InvalidInputError;

/// A float64 numpy array handed to Python, or the error that kept it from being made.
pub type NdArray<'py> = PyResult<Bound<'py, PyArrayDyn<f64>>>;

/// `(n, 4)` or `(frames, joints, 4)` array of quaternions.
pub fn quats<'py>(py: Python<'py>, q: &[DQuat], shape: &[usize]) -> NdArray<'py> {
    let flat: Vec<f64> = q.iter().flat_map(|q| [q.x, q.y, q.z, q.w]).collect();
    PyArray1::from_vec(py, flat).reshape(shape.to_vec())
}

/// `(n, 3)` or `(frames, joints, 3)` array of vectors.
pub fn vecs<'py>(py: Python<'py>, v: &[DVec3], shape: &[usize]) -> NdArray<'py> {
    let flat: Vec<f64> = v.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
    PyArray1::from_vec(py, flat).reshape(shape.to_vec())
}

/// Reads an array whose last axis has `width` entries into flat rows; returns the rows and the
/// leading shape.
fn rows(
    array: &PyReadonlyArrayDyn<'_, f64>,
    width: usize,
    what: &str,
) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let shape = array.shape().to_vec();
    if shape.last() != Some(&width) {
        return Err(InvalidInputError::new_err(format!(
            "{what} must have shape (..., {width}), got {shape:?}"
        )));
    }
    let values: Vec<f64> = array.as_array().iter().copied().collect();
    if values.iter().any(|v| !v.is_finite()) {
        return Err(InvalidInputError::new_err(format!(
            "{what} contains NaN or infinite values"
        )));
    }
    Ok((values, shape[..shape.len() - 1].to_vec()))
}

/// Quaternions (`x, y, z, w`) from an array of shape `(..., 4)`, normalised.
pub fn to_quats(
    array: &PyReadonlyArrayDyn<'_, f64>,
    what: &str,
) -> PyResult<(Vec<DQuat>, Vec<usize>)> {
    let (values, lead) = rows(array, 4, what)?;
    let mut out = Vec::with_capacity(values.len() / 4);
    for c in values.chunks_exact(4) {
        let q = DQuat::from_xyzw(c[0], c[1], c[2], c[3]);
        let n = q.length();
        if n.is_nan() || n <= 1e-9 {
            return Err(InvalidInputError::new_err(format!(
                "{what} contains a zero quaternion"
            )));
        }
        out.push(q / n);
    }
    Ok((out, lead))
}

/// Vectors from an array of shape `(..., 3)`.
pub fn to_vecs(
    array: &PyReadonlyArrayDyn<'_, f64>,
    what: &str,
) -> PyResult<(Vec<DVec3>, Vec<usize>)> {
    let (values, lead) = rows(array, 3, what)?;
    Ok((points(&values), lead))
}

/// Points from flat x, y, z triples (a trailing partial triple ignored).
pub fn points(values: &[f64]) -> Vec<DVec3> {
    values
        .chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect()
}

/// Rows of integers as an int64 array of shape (rows, N).
pub fn int_rows<'py, T: Copy + Into<i64>, const N: usize>(
    py: Python<'py>,
    rows: &[[T; N]],
) -> PyResult<Bound<'py, PyArrayDyn<i64>>> {
    let flat: Vec<i64> = rows.iter().flatten().map(|&k| k.into()).collect();
    PyArray1::from_vec(py, flat).reshape(vec![rows.len(), N])
}
