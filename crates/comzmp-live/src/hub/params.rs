//! The controller the live display draws: from `--params` (a results.json or a flat object) or
//! from the running estimate.

use super::*;

/// A flat controller object: numbers, or objects with a `value` (lab limits).
#[derive(Debug, Deserialize)]
pub(super) struct FlatParams {
    omega: Number,
    zmp_min_m: Number,
    zmp_max_m: Number,
    k1: Number,
    k2: Number,
    reference_m: Number,
}

/// A number, or an object with a `value`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum Number {
    Plain(f64),
    Wrapped { value: f64 },
}

impl Number {
    fn get(&self) -> f64 {
        match self {
            Number::Plain(v) | Number::Wrapped { value: v } => *v,
        }
    }
}

/// The controller of one condition of a `results.json` (from `comzmp identify --out` or
/// `comzmp run`) in the lab frame: its lab limits `zmp_limits_lab_m`, not the limits relative
/// to the reference. `condition` picks one of several.
pub fn params_from_results(
    r: &Results,
    condition: Option<&str>,
) -> Result<ControllerParams, String> {
    let names: Vec<&str> = r.conditions.keys().map(String::as_str).collect();
    let c = match condition {
        Some(n) => r
            .conditions
            .get(n)
            .ok_or_else(|| format!("no condition {n:?}; the file has {}", names.join(", ")))?,
        None if r.conditions.len() == 1 => r.conditions.values().next().ok_or("no condition")?,
        None => {
            return Err(format!(
                "{} conditions ({}): choose one with --condition",
                names.len(),
                names.join(", ")
            ));
        }
    };
    checked(ControllerParams {
        omega: c.omega.value,
        zmp_min_m: c.zmp_limits_lab_m[0],
        zmp_max_m: c.zmp_limits_lab_m[1],
        k1: c.k1.value,
        k2: c.k2.value,
        reference_m: c.reference_m.value,
    })
}

/// The controller of a `--params` file: a `results.json` ([`params_from_results`]) or a flat
/// object with the keys `omega`, `zmp_min_m`, `zmp_max_m` (lab), `k1`, `k2`, `reference_m`
/// (numbers, or objects with a `value`).
pub fn params_from_json_text(
    text: &str,
    condition: Option<&str>,
) -> Result<ControllerParams, String> {
    let results = Results::parse(text, "");
    if let Ok(r) = &results {
        return params_from_results(r, condition);
    }
    match serde_json::from_str::<FlatParams>(text) {
        Ok(f) => checked(ControllerParams {
            omega: f.omega.get(),
            zmp_min_m: f.zmp_min_m.get(),
            zmp_max_m: f.zmp_max_m.get(),
            k1: f.k1.get(),
            k2: f.k2.get(),
            reference_m: f.reference_m.get(),
        }),
        Err(flat) => {
            let whole = results.err().map(|e| match e {
                ResultsError::Parse { source, .. } => source.to_string(),
                other => other.to_string(),
            });
            Err(format!(
                "neither a results.json of comzmp identify ({}) nor an object of omega, zmp_min_m, zmp_max_m, k1, k2, reference_m ({flat})",
                whole.unwrap_or_default()
            ))
        }
    }
}

/// `p` if its numbers are finite and make a controller.
fn checked(p: ControllerParams) -> Result<ControllerParams, String> {
    let all = [p.omega, p.zmp_min_m, p.zmp_max_m, p.k1, p.k2, p.reference_m];
    if !all.iter().all(|v| v.is_finite()) {
        return Err("the controller has numbers that are not finite".into());
    }
    p.closed_loop().map_err(|_| {
        "the controller is not valid (omega > 0 and zmp_min_m < zmp_max_m are needed)".to_string()
    })?;
    Ok(p)
}

/// The closed loop of a running estimate, once all of its parameters are usable.
pub fn estimate_closed_loop(e: &RecursiveEstimate) -> Option<ClosedLoop> {
    let c = e.controller;
    if e.linear_samples < 50 || !(c.k1 > 1.0 && c.k2 > 0.0) {
        return None;
    }
    c.closed_loop().ok()
}
