//! The result files of an identified session: `results.json` (docs/identification.md gives its
//! keys), `table.txt` (like the paper's Tables II and III) and `switches.csv`.

use super::{ConditionResult, SessionResults, TrialWarnings};
use crate::atomic::{WriteError, write_atomic};
use comzmp_core::identify::{
    Assessment, Fit, IdTrial, Method, Param, Warning, interval, stratum_size,
};
use comzmp_core::model::{ClosedLoop, Controller, Gains, Mode, Support};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// A parameter's object: value, honest interval (or null), status and, when not identified, the
/// reason.
fn param_json(a: &Assessment, p: Param) -> Value {
    let v = a.verdict(p);
    let mut o = json!({
        "value": v.value,
        "ci95": v.ci95.map(|c| json!([c.lo, c.hi])).unwrap_or(Value::Null),
        "status": v.status.label(),
    });
    if let Some(r) = &v.reason {
        o["reason"] = json!(r);
    }
    o
}

/// A warning's object.
fn warning_json(w: &Warning) -> Value {
    json!({
        "code": w.code,
        "parameters": w.parameters.iter().map(|p| p.key()).collect::<Vec<_>>(),
        "status": w.status.label(),
        "message": w.message,
    })
}

fn motions_used(method: Method) -> [&'static str; 3] {
    if method == Method::Paper {
        ["(a)(c)(d)(e)", "(c)(e)", "(a)(d)"]
    } else {
        ["all", "all", "all"]
    }
}

/// The JSON object of one condition.
fn condition_json(r: &ConditionResult) -> Value {
    let f = &r.fit;
    let d = &r.diagnostics;
    let a = &r.assessment;
    let b = &r.replicates;
    let n_strat = stratum_size(&r.trials);
    let ci = |g: &dyn Fn(&Fit) -> f64| interval(b, g(f), n_strat, g);
    let q = Gains { k1: f.k1, k2: f.k2 }.to_poles(f.omega);
    let damping = Support::new(f.zmp_min_m, f.zmp_max_m)
        .ok()
        .and_then(|s| Controller::new(s, Gains { k1: f.k1, k2: f.k2 }, f.reference_m).ok())
        .and_then(|c| ClosedLoop::new(f.omega, c).ok())
        .and_then(|cl| cl.natural_frequency_and_damping());
    let [n1, n2, n3] = f.samples_per_mode(&r.trials);
    let fitted = |t: &IdTrial| t.samples.iter().filter(|s| s.fit_weight > 0.0).count();
    // Trials with fitted samples in each mode.
    let mut tpm = [0usize; 3];
    for (t, labels) in r.trials.iter().zip(&f.labels) {
        for (k, m) in [Mode::S1, Mode::S2, Mode::S3].iter().enumerate() {
            if t.samples
                .iter()
                .zip(labels)
                .any(|(s, l)| s.fit_weight > 0.0 && *l == Some(*m))
            {
                tpm[k] += 1;
            }
        }
    }
    let trials_per_mode = json!({"S1": tpm[0], "S2": tpm[1], "S3": tpm[2]});
    let mut per_motion = serde_json::Map::new();
    for t in &r.trials {
        let e = per_motion
            .entry(t.motion.label().to_string())
            .or_insert(json!(0));
        *e = json!(e.as_u64().unwrap_or(0) + 1);
    }
    let trials: Vec<Value> = r
        .trials
        .iter()
        .zip(&d.switches)
        .enumerate()
        .map(|(j, (t, sw))| {
            json!({
                "file": t.name,
                "motion": t.motion.label(),
                "samples": t.samples.len(),
                "samples_fitted": fitted(t),
                "reference_m": f.trial_reference_m(j),
                "region": d.trial_region.get(j).copied().unwrap_or("none"),
                "switches": sw.iter().map(|(time, a, b)| json!({"t_s": time, "from": a.label(), "to": b.label()})).collect::<Vec<_>>(),
            })
        })
        .collect();
    let direction = f.omega_by_direction.map(|(o, i)| {
        json!({
            "outward": o,
            "inward": i,
            "difference_ci95": ci(&|g: &Fit| g.omega_by_direction.map_or(f64::NAN, |(a, b)| a - b))
                .map(|c| json!([c.lo, c.hi]))
                .unwrap_or(Value::Null),
        })
    });
    let refs: Vec<f64> = (0..r.trials.len())
        .map(|j| f.trial_reference_m(j))
        .collect();
    let mean_ref = refs.iter().sum::<f64>() / refs.len().max(1) as f64;
    let reference_sd = (refs.iter().map(|v| (v - mean_ref).powi(2)).sum::<f64>()
        / refs.len().max(1) as f64)
        .sqrt();
    json!({
        "method": f.method.label(),
        "omega_mode": f.omega_mode.label(),
        "omega": param_json(a, Param::Omega),
        "zmp_min_m": param_json(a, Param::ZmpMin),
        "zmp_max_m": param_json(a, Param::ZmpMax),
        "k1": param_json(a, Param::K1),
        "k2": param_json(a, Param::K2),
        "reference_m": param_json(a, Param::Reference),
        "delay_s": param_json(a, Param::Delay),
        "zmp_limits_lab_m": [f.zmp_min_m, f.zmp_max_m],
        "trial_reference_sd_m": reference_sd,
        "q1": {"re": q.q1.re, "im": q.q1.im},
        "q2": {"re": q.q2.re, "im": q.q2.im},
        "natural_frequency_rad_s": damping.map(|d| d.0),
        "damping_ratio": damping.map(|d| d.1),
        "omega_by_direction": direction,
        "region": {"kind": d.region_kind, "strip_share": d.strip_share},
        "loci": {"left_region": d.crossings.left, "reentered_region": d.crossings.reentered},
        "n_samples": r.trials.iter().map(fitted).sum::<usize>(),
        "n_trials": r.trials.len(),
        "trials_per_motion": per_motion,
        "samples_per_mode": {"S1": n1, "S2": n2, "S3": n3},
        "trials_per_mode": trials_per_mode,
        "residuals": {
            "rms_accel_m_s2": d.rms_accel_m_s2,
            "rms_zmp_mm": d.rms_zmp_m * 1e3,
            "one_minus_r2": d.one_minus_r2,
            "table1_corr": d.table1_corr,
            "physical_corr": {
                "plant": d.phys_corr[0],
                "xd": d.phys_corr[1],
                "xdd": d.phys_corr[2],
                "zmp_rate": d.phys_corr[3],
            },
            "loto_rms_zmp_mm": r.loto_m.map(|v| v * 1e3),
        },
        "excitation_corr_x_xd": d.excitation_corr,
        "delay_lag_split_gain_spread": f.lag_split_spread,
        "lag_scan_rms_zmp_mm": d.lag_scan.iter().map(|(l, e)| json!([l, e * 1e3])).collect::<Vec<_>>(),
        "bootstrap": {"replicates": b.len(), "failed": r.failed_replicates},
        "iterations": f.iterations,
        "converged": f.converged,
        "applied_motion_types": {
            "omega": motions_used(f.method)[0],
            "limits": motions_used(f.method)[1],
            "gains": motions_used(f.method)[2],
        },
        "trials": trials,
        "warnings": a.warnings.iter().map(warning_json).collect::<Vec<_>>(),
    })
}

fn processing_warnings_json(w: &[TrialWarnings]) -> Value {
    Value::Array(
        w.iter()
            .map(|t| json!({"file": t.file, "condition": t.condition, "warnings": t.warnings}))
            .collect(),
    )
}

impl SessionResults {
    /// The `results.json` object.
    pub fn to_json(&self) -> Value {
        let guards = &self.settings.guards;
        let mut conditions = serde_json::Map::new();
        for r in &self.conditions {
            conditions.insert(r.label.clone(), condition_json(r));
        }
        json!({
            "comzmp_version": env!("CARGO_PKG_VERSION"),
            "session": self.session_path.display().to_string(),
            "bootstrap": self.settings.bootstrap,
            "seed": self.settings.seed,
            "guards_s": {"start": guards.start_s, "jump": guards.jump_s, "end": guards.end_s},
            "conditions": conditions,
            "processing_warnings": processing_warnings_json(&self.processing_warnings),
        })
    }

    /// `results.json` as pretty-printed text.
    pub fn to_json_string(&self) -> String {
        // A Value of strings, numbers and nulls always serialises.
        serde_json::to_string_pretty(&self.to_json()).unwrap_or_default()
    }

    /// The tables like the paper's Tables II and III, one per condition (`table.txt`).
    pub fn table(&self) -> String {
        results_table(&self.to_json())
    }

    /// Write `results.json`, `table.txt` and `switches.csv` into `dir` (atomically, never over
    /// `inputs`).
    pub fn write(&self, dir: &Path, inputs: &[&Path]) -> Result<(), WriteError> {
        let value = self.to_json();
        write_atomic(
            &dir.join("results.json"),
            serde_json::to_string_pretty(&value)
                .unwrap_or_default()
                .as_bytes(),
            inputs,
        )?;
        write_atomic(
            &dir.join("table.txt"),
            results_table(&value).as_bytes(),
            inputs,
        )?;
        write_atomic(
            &dir.join("switches.csv"),
            switches_csv(&self.conditions).as_bytes(),
            inputs,
        )
    }
}

fn fmt_ci(v: &Value, digits: usize) -> String {
    match v["ci95"].as_array() {
        Some(a) if a.len() == 2 => format!(
            "[{:.*}, {:.*}]",
            digits,
            a[0].as_f64().unwrap_or(f64::NAN),
            digits,
            a[1].as_f64().unwrap_or(f64::NAN)
        ),
        _ => "-".into(),
    }
}

/// Tables like the paper's Tables II and III, one per condition.
fn results_table(results: &Value) -> String {
    let mut o = String::new();
    let Some(conds) = results["conditions"].as_object() else {
        return o;
    };
    for (label, c) in conds {
        let _ = writeln!(
            o,
            "Condition {label}: method {}, omega {}; {} trials, {} samples; {} bootstrap replicates",
            c["method"].as_str().unwrap_or("?"),
            c["omega_mode"].as_str().unwrap_or("?"),
            c["n_trials"],
            c["n_samples"],
            c["bootstrap"]["replicates"]
        );
        let _ = writeln!(
            o,
            "  {:<16} {:>10}  {:<22} {:<18} Applied motion types",
            "Parameter", "Identified", "95 % interval", "Status"
        );
        let used = &c["applied_motion_types"];
        for (name, key, digits, u) in [
            ("omega (1/s)", "omega", 3, &used["omega"]),
            ("x_Zmin (m)", "zmp_min_m", 4, &used["limits"]),
            ("x_Zmax (m)", "zmp_max_m", 4, &used["limits"]),
            ("k1", "k1", 3, &used["gains"]),
            ("k2 (s)", "k2", 3, &used["gains"]),
            ("reference (m)", "reference_m", 4, &used["gains"]),
            ("delay (s)", "delay_s", 3, &used["gains"]),
        ] {
            let _ = writeln!(
                o,
                "  {:<16} {:>10.*}  {:<22} {:<18} {}",
                name,
                digits,
                c[key]["value"].as_f64().unwrap_or(f64::NAN),
                fmt_ci(&c[key], digits),
                c[key]["status"].as_str().unwrap_or("-"),
                u.as_str().unwrap_or("")
            );
        }
        let q = |k: &str| {
            let (re, im) = (
                c[k]["re"].as_f64().unwrap_or(f64::NAN),
                c[k]["im"].as_f64().unwrap_or(f64::NAN),
            );
            if im.abs() > 1e-12 {
                format!("{re:.3}{:+.3}i", im)
            } else {
                format!("{re:.3}")
            }
        };
        let _ = writeln!(
            o,
            "  poles -omega q: q1 = {}, q2 = {}; damping ratio {}, natural frequency {} rad/s",
            q("q1"),
            q("q2"),
            c["damping_ratio"]
                .as_f64()
                .map_or("-".into(), |v| format!("{v:.3}")),
            c["natural_frequency_rad_s"]
                .as_f64()
                .map_or("-".into(), |v| format!("{v:.3}"))
        );
        let _ = writeln!(
            o,
            "  stable region: {}, {} of the capture strip; samples S1/S2/S3: {}/{}/{}",
            c["region"]["kind"].as_str().unwrap_or("-"),
            c["region"]["strip_share"]
                .as_f64()
                .map_or("-".into(), |v| format!("{:.1} %", 100.0 * v)),
            c["samples_per_mode"]["S1"],
            c["samples_per_mode"]["S2"],
            c["samples_per_mode"]["S3"]
        );
        let r = &c["residuals"];
        let f = |v: &Value, d: usize| v.as_f64().map_or("-".into(), |x| format!("{x:.d$}"));
        let _ = writeln!(
            o,
            "  residuals: RMS acceleration {} m/s^2, RMS ZMP {} mm, 1 - R^2 {}, leave-one-trial-out ZMP {} mm",
            f(&r["rms_accel_m_s2"], 4),
            f(&r["rms_zmp_mm"], 2),
            f(&r["one_minus_r2"], 5),
            f(&r["loto_rms_zmp_mm"], 2)
        );
        let p = &r["physical_corr"];
        let _ = writeln!(
            o,
            "  Table I corr(eps, w^2 (x - xZ)) {}; with the physical omega: corr with w^2 (x - xZ) {}, xd {}, xdd {}, dxZ/dt {}",
            f(&r["table1_corr"], 3),
            f(&p["plant"], 3),
            f(&p["xd"], 3),
            f(&p["xdd"], 3),
            f(&p["zmp_rate"], 3)
        );
        if let Some(d) = c["omega_by_direction"].as_object() {
            let _ = writeln!(
                o,
                "  omega by direction: outward {}, inward {}; difference 95 % interval {}",
                f(&d["outward"], 3),
                f(&d["inward"], 3),
                d["difference_ci95"]
                    .as_array()
                    .map_or("-".into(), |a| format!(
                        "[{:.3}, {:.3}]",
                        a[0].as_f64().unwrap_or(f64::NAN),
                        a[1].as_f64().unwrap_or(f64::NAN)
                    ))
            );
        }
        if let Some(w) = c["warnings"].as_array() {
            for x in w {
                let _ = writeln!(o, "  warning: {}", warning_line(x));
            }
        }
        o.push('\n');
    }
    o
}

/// One warning object of the JSON as a line: code, the parameters with the status given, message.
pub fn warning_line(x: &Value) -> String {
    let params: Vec<&str> = x["parameters"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    let on = if params.is_empty() {
        String::new()
    } else {
        format!(
            " [{}: {}]",
            params.join(", "),
            x["status"].as_str().unwrap_or("")
        )
    };
    format!(
        "{}{on}: {}",
        x["code"].as_str().unwrap_or(""),
        x["message"].as_str().unwrap_or("")
    )
}

/// The switches of every trial as CSV.
pub fn switches_csv(results: &[ConditionResult]) -> String {
    let mut o = String::from("condition,file,motion,t_s,from,to\n");
    for r in results {
        for (t, sw) in r.trials.iter().zip(&r.diagnostics.switches) {
            for (time, a, b) in sw {
                let _ = writeln!(
                    o,
                    "{},{},{},{},{},{}",
                    r.label,
                    t.name,
                    t.motion.label(),
                    time,
                    a.label(),
                    b.label()
                );
            }
        }
    }
    o
}
