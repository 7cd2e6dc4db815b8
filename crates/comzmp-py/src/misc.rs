//! The simulator (`comzmp simulate`) and the zero-phase Butterworth filter.

use crate::errors;
use comzmp_core::signal::{Padding, butter_filtfilt as core_filtfilt};
use comzmp_io::simulated::session::{
    Conditions, Effect, Protocol, SimParams, SimSessionError, SimulationSpec, write_session,
};
use numpy::ndarray::{ArrayD, Axis};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

fn protocol(label: &str) -> PyResult<Protocol> {
    [
        Protocol::Paper,
        Protocol::Push,
        Protocol::Full,
        Protocol::Quiet,
    ]
    .into_iter()
    .find(|p| p.label() == label)
    .ok_or_else(|| {
        errors::setting(format!(
            "protocol={label:?}: use \"paper\", \"push\", \"full\" or \"quiet\""
        ))
    })
}

fn conditions(label: &str) -> PyResult<Conditions> {
    Ok(match label {
        "both" => Conditions::Both,
        "controlled" => Conditions::Controlled,
        "uncontrolled" => Conditions::Uncontrolled,
        _ => {
            return Err(errors::setting(format!(
                "conditions={label:?}: use \"both\", \"controlled\" or \"uncontrolled\""
            )));
        }
    })
}

fn effect(label: &str) -> PyResult<Effect> {
    Ok(match label.to_ascii_lowercase().as_str() {
        "p1" => Effect::P1,
        "p2" => Effect::P2,
        "p3" => Effect::P3,
        "p4" => Effect::P4,
        _ => {
            return Err(errors::setting(format!(
                "effects: {label:?} is not an effect; use \"p1\" (torque about the COM), \"p2\" (height varying with x), \"p3\" (per-trial references) or \"p4\" (delay and ZMP lag)"
            )));
        }
    })
}

fn simulation_error(e: SimSessionError) -> PyErr {
    let message = errors::chain(&e);
    match e {
        SimSessionError::Setting(_) => errors::setting(message),
        SimSessionError::ForeignFolder(_) | SimSessionError::Folder { .. } => errors::file(message),
        SimSessionError::Write(w) => errors::write(w),
        _ => errors::data(message),
    }
}

/// Simulate a session and write it into `out`: C3D trials, session.toml and truth.json (see
/// `comzmp.simulate`). Returns `(trials written, truth.json text)`.
#[pyfunction]
#[pyo3(signature = (out, protocol = "paper", seed = 1, trials_per_type = 16, conditions = "both", effects = Vec::new(), params = None, force = false))]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    out: PathBuf,
    protocol: &str,
    seed: u64,
    trials_per_type: usize,
    conditions: &str,
    effects: Vec<String>,
    params: Option<&Bound<'_, PyAny>>,
    force: bool,
) -> PyResult<(usize, String)> {
    if !(1..=1000).contains(&trials_per_type) {
        return Err(errors::setting(format!(
            "trials_per_type={trials_per_type}: give 1 to 1000 trials per motion type and condition"
        )));
    }
    let params = match params {
        None => SimParams::default(),
        Some(p) => {
            let text = match p.extract::<String>() {
                Ok(text) => text,
                Err(_) => crate::session::toml_text(p, "params")?,
            };
            SimParams::parse(&text, Path::new("params")).map_err(simulation_error)?
        }
    };
    let spec = SimulationSpec {
        protocol: self::protocol(protocol)?,
        seed,
        trials_per_type,
        conditions: self::conditions(conditions)?,
        effects: effects.iter().map(|e| effect(e)).collect::<PyResult<_>>()?,
        params,
    };
    let written = py
        .detach(|| write_session(&out, &spec, force))
        .map_err(simulation_error)?;
    let truth = serde_json::to_string(&written.truth)
        .map_err(|e| errors::data(format!("truth.json: {e}")))?;
    Ok((written.trials, truth))
}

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
