//! The simulator (`comzmp simulate`): a session written to disk with its truth.

use crate::errors;
use comzmp_io::simulated::session::{
    Conditions, Effect, Protocol, SimParams, SimSessionError, SimulationSpec, write_session,
};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

fn protocol(label: &str) -> PyResult<Protocol> {
    Protocol::from_label(label).ok_or_else(|| {
        let names: Vec<&str> = Protocol::ALL.iter().map(|p| p.label()).collect();
        errors::setting(format!(
            "protocol={label:?}: use one of {}",
            names.join(", ")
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
