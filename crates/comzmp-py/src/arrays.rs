//! Rust vectors as numpy arrays, time first.

use numpy::ndarray::{Array, Array2, Array3, ShapeError};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// A shape that does not match the values is a bug of this crate, not of the data.
fn shape_bug(e: ShapeError) -> PyErr {
    PyRuntimeError::new_err(format!("comzmp: internal error building an array: {e}"))
}

/// A `(len, 3)` array of 3-vectors.
pub fn vec3<'py>(py: Python<'py>, v: &[[f64; 3]]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    matrix(py, v.as_flattened().to_vec(), v.len(), 3)
}

/// A `(rows, cols)` array of row-major values.
pub fn matrix(
    py: Python<'_>,
    values: Vec<f64>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'_, PyArray2<f64>>> {
    Ok(Array2::from_shape_vec((rows, cols), values)
        .map_err(shape_bug)?
        .into_pyarray(py))
}

/// A `(frames, n, 3)` array of frame-major 3-vectors.
pub fn frames3<'py>(
    py: Python<'py>,
    v: &[[f64; 3]],
    frames: usize,
    n: usize,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    Ok(
        Array3::from_shape_vec((frames, n, 3), v.as_flattened().to_vec())
            .map_err(shape_bug)?
            .into_pyarray(py),
    )
}

/// A 1-D array.
pub fn vector(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    Array::from_vec(v).into_pyarray(py)
}
