//! The zero-phase Butterworth filter of processing (scipy's `butter` + `filtfilt`) on numpy arrays.

use crate::errors;
use comzmp_core::signal::{Padding, butter_filtfilt as core_filtfilt};
use numpy::ndarray::{ArrayD, Axis};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// Zero-phase Butterworth low-pass (scipy's `butter` + `filtfilt`, odd padding) of `x` sampled at
/// `fs_hz`, along `axis` (see `comzmp.butter_filtfilt`).
#[pyfunction]
#[pyo3(signature = (x, fs_hz, cutoff_hz, order = 2, padding = None, axis = 0))]
pub fn butter_filtfilt<'py>(
    py: Python<'py>,
    x: PyReadonlyArrayDyn<'py, f64>,
    fs_hz: f64,
    cutoff_hz: f64,
    order: usize,
    padding: Option<f64>,
    axis: isize,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let padding = match padding {
        None => Padding::Scipy,
        Some(s) if s.is_finite() && s >= 0.0 => Padding::Seconds(s),
        Some(s) => {
            return Err(errors::setting(format!(
                "padding={s}: give seconds (0 or more) of odd padding, or None for scipy's 3 * (order + 1) samples"
            )));
        }
    };
    let ndim = x.ndim() as isize;
    if ndim == 0 {
        return Err(errors::setting(
            "butter_filtfilt: x must be an array, not a number",
        ));
    }
    let ax = if axis < 0 { axis + ndim } else { axis };
    if !(0..ndim).contains(&ax) {
        return Err(errors::setting(format!(
            "axis={axis}: x has {ndim} dimensions"
        )));
    }
    let view = x.as_array();
    let mut out: ArrayD<f64> = view.to_owned();
    py.detach(|| -> PyResult<()> {
        for mut lane in out.lanes_mut(Axis(ax as usize)) {
            let v: Vec<f64> = lane.iter().copied().collect();
            let y = core_filtfilt(&v, order, cutoff_hz, fs_hz, padding)
                .map_err(|e| errors::setting(errors::chain(&e)))?;
            for (o, yi) in lane.iter_mut().zip(y) {
                *o = yi;
            }
        }
        Ok(())
    })?;
    Ok(out.into_pyarray(py))
}
