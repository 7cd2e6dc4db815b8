//! `comzmp identify`: process a session and identify the controller of each condition, with bootstrap
//! intervals, diagnostics, and a table like the paper's Tables II and III (or `--json`).

use crate::process_cmd::{processed_trials, progress_bar};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use comzmp_core::identify::{
    Assessment, Diagnostics, Fit, IdTrial, Method, OmegaMode, Options, Param, Warning, assess,
    bootstrap, diagnose, identify, interval, leave_one_trial_out, stratum_size,
};
use comzmp_core::model::{ClosedLoop, Controller, Gains, Mode, Support};
use comzmp_io::atomic::write_atomic;
use comzmp_io::process::ProcessedTrial;
use comzmp_io::session::Session;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const EXAMPLES: &str = "\
Examples:
  # The default fit (structured, omega fitted) of a simulated session, as a table
  comzmp simulate --out session/ && comzmp identify session/session.toml
  # The paper's method with 95 % intervals from 1000 trial-level bootstrap replicates, as JSON
  comzmp identify session/session.toml --method paper --bootstrap 1000 --seed 7 --json
  # Per-trial references and a feedback delay, physical omega; results and switch times to a folder
  comzmp identify session/session.toml --method robust --omega physical --out results/";

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// The paper's design: omega from (a)(c)(d)(e), limits from (c)(e), gains from (a)(d)
    Paper,
    /// Active-set fit: samples labelled by the partition until the labels settle (default)
    Structured,
    /// Structured with one reference per trial and a feedback delay chosen by trajectory error
    Robust,
    /// Clustering by the best-predicting mode (journal successor)
    Kmeans,
    /// Mixture of regressions by expectation maximisation (journal successor)
    Em,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OmegaArg {
    /// The plates' physical omega where the session has it, else fitted (default)
    Auto,
    /// Regress the acceleration on x - xZ
    Fit,
    /// Fz/(m z) per sample from the plates and the COM height
    Physical,
    /// (zdd + g)/z per sample (varying COM height)
    Varying,
}

/// The identification settings shared by `identify`, `report` and `run`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Identification method.
    #[arg(long, value_enum, default_value_t = MethodArg::Structured)]
    pub method: MethodArg,
    /// Where omega comes from.
    #[arg(long, value_enum, default_value_t = OmegaArg::Auto)]
    pub omega: OmegaArg,
    /// Bootstrap replicates for the 95 % intervals (0 = none); whole trials are resampled within
    /// (motion type, side) strata and the whole fit rerun.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Random seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Samples this long after each valid start are not used (s): the zero-phase filter still mixes
    /// in the preparatory phase there (its ringing after the ZMP's jump at a reference change biases
    /// k1 by 0.6 % at 0.5 s). Default 0.5, and 0 with --method paper (the paper's pipeline uses the
    /// whole locus from the valid start).
    #[arg(long)]
    pub start_guard_s: Option<f64>,
    /// Samples this much longer after a valid start where the ZMP jumps by over 2 cm (a reference
    /// change: k1 within 0.05 % at 0.8 s). Default 0.3, and 0 with --method paper.
    #[arg(long)]
    pub jump_guard_s: Option<f64>,
    /// Samples this long before each trial's end or trim are not used (s): the filter's padding
    /// bends the derivatives of a fall there. Default 0.5, and 0 with --method paper.
    #[arg(long)]
    pub end_guard_s: Option<f64>,
    /// Largest feedback delay --method robust looks for (s; its lag scan runs in steps of 10 ms; 0:
    /// no delay). Human delays plus the ZMP's lag reach about 0.25 s.
    #[arg(long, default_value_t = 0.3)]
    pub max_delay_s: f64,
    /// Samples this close to a mode switch are not fitted (s): the filter rounds the corners of the
    /// saturation.
    #[arg(long, default_value_t = 0.1)]
    pub switch_guard_s: f64,
}

/// The most bootstrap replicates accepted (each keeps a fit in memory).
pub const MAX_BOOTSTRAP: usize = 100_000;

/// Validated identification settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    pub opts: Options,
    pub guards: Guards,
    pub bootstrap: usize,
    pub seed: u64,
}

impl Settings {
    /// The defaults (the structured method) with `bootstrap` replicates and `seed`.
    pub fn defaults(bootstrap: usize, seed: u64) -> Self {
        Self {
            opts: Options::default(),
            guards: Guards::for_method(Method::Structured),
            bootstrap,
            seed,
        }
    }
}

impl FitArgs {
    /// The settings, every interval checked.
    pub fn settings(&self) -> Result<Settings> {
        let method = self.method.method();
        let d = Guards::for_method(method);
        let guards = Guards {
            start_s: self.start_guard_s.unwrap_or(d.start_s),
            jump_s: self.jump_guard_s.unwrap_or(d.jump_s),
            end_s: self.end_guard_s.unwrap_or(d.end_s),
        };
        if self.bootstrap > MAX_BOOTSTRAP {
            bail!(
                "--bootstrap {}: give at most {MAX_BOOTSTRAP} replicates (1000 already fix a 95 % interval to a few percent of its width)",
                self.bootstrap
            );
        }
        for (name, v) in [
            ("--start-guard-s", guards.start_s),
            ("--jump-guard-s", guards.jump_s),
            ("--end-guard-s", guards.end_s),
            ("--switch-guard-s", self.switch_guard_s),
            ("--max-delay-s", self.max_delay_s),
        ] {
            if !(v.is_finite() && (0.0..=2.0).contains(&v)) {
                bail!("{name} {v}: give seconds between 0 and 2");
            }
        }
        Ok(Settings {
            opts: Options {
                method,
                omega: self.omega.mode(),
                guard_s: self.switch_guard_s,
                delays_s: (0..=(self.max_delay_s / 0.01).round() as usize)
                    .map(|k| k as f64 * 0.01)
                    .collect(),
                ..Options::default()
            },
            guards,
            bootstrap: self.bootstrap,
            seed: self.seed,
        })
    }
}

/// Arguments of `comzmp identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The session manifest (docs/session.md).
    pub session: PathBuf,
    #[command(flatten)]
    pub fit: FitArgs,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Also write results.json, table.txt and switches.csv into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Skip the leave-one-trial-out prediction error (one refit per trial).
    #[arg(long)]
    pub no_loto: bool,
    /// Exit with code 3 (after writing every output) when any parameter is not `identified`, for
    /// batch pipelines.
    #[arg(long)]
    pub strict: bool,
}

/// `--strict` found parameters that are not identified (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("--strict: {0} parameter(s) are not identified (see the warnings above)")]
pub struct StrictFailure(pub usize);

impl MethodArg {
    pub fn method(self) -> Method {
        match self {
            MethodArg::Paper => Method::Paper,
            MethodArg::Structured => Method::Structured,
            MethodArg::Robust => Method::Robust,
            MethodArg::Kmeans => Method::KMeans,
            MethodArg::Em => Method::Em,
        }
    }
}

impl OmegaArg {
    pub fn mode(self) -> OmegaMode {
        match self {
            OmegaArg::Auto => OmegaMode::Auto,
            OmegaArg::Fit => OmegaMode::Fit,
            OmegaArg::Physical => OmegaMode::Physical,
            OmegaArg::Varying => OmegaMode::Varying,
        }
    }
}

/// One condition's identification.
pub struct ConditionResult {
    pub label: String,
    pub trials: Vec<IdTrial>,
    pub fit: Fit,
    pub diagnostics: Diagnostics,
    pub loto_m: Option<f64>,
    pub replicates: Vec<Fit>,
    pub failed_replicates: usize,
    /// Statuses and warnings of every parameter.
    pub assessment: Assessment,
}

impl ConditionResult {
    /// Parameters that are not `identified`.
    pub fn not_identified(&self) -> usize {
        self.assessment.not_identified().count()
    }
}

/// Print a condition's warnings on stderr, each with the parameters it concerns.
pub fn print_warnings(label: &str, warnings: &[Warning]) {
    for w in warnings {
        let params: Vec<&str> = w.parameters.iter().map(|p| p.key()).collect();
        let on = if params.is_empty() {
            String::new()
        } else {
            format!(" [{}: {}]", params.join(", "), w.status.label())
        };
        eprintln!("comzmp: warning: {label}: {}{on}: {}", w.code, w.message);
    }
}

/// The guard intervals of [`comzmp_io::process::ProcessedTrial::to_id_trial`] (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guards {
    pub start_s: f64,
    pub jump_s: f64,
    pub end_s: f64,
}

impl Guards {
    /// The defaults of a method: none for the paper's (its pipeline uses the whole locus from the
    /// valid start), else 0.5 s, 0.3 s more after a ZMP jump, and 0.5 s before the end.
    pub fn for_method(method: Method) -> Self {
        if method == Method::Paper {
            Self {
                start_s: 0.0,
                jump_s: 0.0,
                end_s: 0.0,
            }
        } else {
            Self {
                start_s: 0.5,
                jump_s: 0.3,
                end_s: 0.5,
            }
        }
    }
}

/// The processed trials of a session grouped by condition (manifest order), with the guards of
/// [`comzmp_io::process::ProcessedTrial::to_id_trial`].
pub fn session_trials(
    session: &Session,
    processed: &[ProcessedTrial],
    guards: &Guards,
) -> Vec<(String, Vec<IdTrial>)> {
    let mut groups: Vec<(String, Vec<IdTrial>)> = Vec::new();
    for (trial, p) in session.trials.iter().zip(processed) {
        let t = p.to_id_trial(
            &trial.file_text,
            trial.motion,
            session.mass_kg,
            guards.start_s,
            guards.jump_s,
            guards.end_s,
        );
        match groups.iter_mut().find(|(c, _)| *c == trial.condition) {
            Some((_, v)) => v.push(t),
            None => groups.push((trial.condition.clone(), vec![t])),
        }
    }
    groups
}

/// Identify every condition of a session.
pub fn identify_conditions(
    groups: Vec<(String, Vec<IdTrial>)>,
    st: &Settings,
    loto: bool,
) -> Result<Vec<ConditionResult>> {
    let (opts, n_boot, seed) = (&st.opts, st.bootstrap, st.seed);
    let mut out = Vec::new();
    for (k, (label, trials)) in groups.into_iter().enumerate() {
        // Short trials (falls) matter only where a whole motion type is short, for the gains and
        // for the limits' plateaus alike: then that type adds nothing but labels to the fit.
        let is_short = |t: &IdTrial| {
            t.samples
                .iter()
                .filter(|s| s.fit_weight > 0.0 || s.level_weight > 0.0)
                .count()
                < 20
        };
        let mut types: Vec<&str> = trials.iter().map(|t| t.motion.label()).collect();
        types.sort_unstable();
        types.dedup();
        for m in types {
            let of: Vec<&IdTrial> = trials.iter().filter(|t| t.motion.label() == m).collect();
            if of.iter().all(|t| is_short(t)) {
                eprintln!(
                    "comzmp identify: note: every ({m}) trial of {label} keeps under 20 samples after the guard intervals (e.g. {}): that type adds only labels to the fit; shorter guards (--start-guard-s, --end-guard-s) keep more",
                    of[0].name
                );
            }
        }
        let fit = identify(&trials, opts).map_err(|e| anyhow::anyhow!("{label}: {e}"))?;
        let diagnostics = diagnose(&trials, &fit);
        let loto_m = if loto {
            leave_one_trial_out(&trials, opts, &fit).ok()
        } else {
            None
        };
        let (replicates, failed_replicates) = if n_boot > 0 {
            let bar = progress_bar(n_boot, &format!("bootstrap {label}"));
            let r = bootstrap(&trials, opts, n_boot, seed.wrapping_add(k as u64), &|| {
                bar.inc(1)
            })
            .map_err(|e| anyhow::anyhow!("{label}: {e}"))?;
            bar.finish_and_clear();
            r
        } else {
            (Vec::new(), 0)
        };
        let assessment = assess(&trials, &fit, &diagnostics, &replicates, failed_replicates);
        print_warnings(&label, &assessment.warnings);
        out.push(ConditionResult {
            label,
            trials,
            fit,
            diagnostics,
            loto_m,
            replicates,
            failed_replicates,
            assessment,
        });
    }
    Ok(out)
}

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
pub fn condition_json(r: &ConditionResult) -> Value {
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

/// The whole result object.
pub fn results_json(
    session: &Path,
    results: &[ConditionResult],
    st: &Settings,
    processing_warnings: Value,
) -> Value {
    let guards = &st.guards;
    let mut conditions = serde_json::Map::new();
    for r in results {
        conditions.insert(r.label.clone(), condition_json(r));
    }
    json!({
        "comzmp_version": env!("CARGO_PKG_VERSION"),
        "session": session.display().to_string(),
        "bootstrap": st.bootstrap,
        "seed": st.seed,
        "guards_s": {"start": guards.start_s, "jump": guards.jump_s, "end": guards.end_s},
        "conditions": conditions,
        "processing_warnings": processing_warnings,
    })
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
pub fn results_table(results: &Value) -> String {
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

/// Write results.json, table.txt and switches.csv into `dir` (atomically, never over `inputs`).
pub fn write_results(
    dir: &Path,
    value: &Value,
    table: &str,
    results: &[ConditionResult],
    inputs: &[&Path],
) -> Result<()> {
    write_atomic(
        &dir.join("results.json"),
        serde_json::to_string_pretty(value)?.as_bytes(),
        inputs,
    )?;
    write_atomic(&dir.join("table.txt"), table.as_bytes(), inputs)?;
    write_atomic(
        &dir.join("switches.csv"),
        switches_csv(results).as_bytes(),
        inputs,
    )?;
    Ok(())
}

/// Run `comzmp identify`.
pub fn run(a: &IdentifyArgs) -> Result<()> {
    let st = a.fit.settings()?;
    let session = Session::from_path(&a.session)?;
    let processed = processed_trials(&session)?;
    let groups = session_trials(&session, &processed, &st.guards);
    let results = identify_conditions(groups, &st, !a.no_loto)?;
    let value = results_json(
        &a.session,
        &results,
        &st,
        crate::process_cmd::processing_warnings_json(&session, &processed),
    );
    let table = results_table(&value);
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the output folder", dir.display()))?;
        let inputs: Vec<&Path> = session.trials.iter().map(|t| t.file.as_path()).collect();
        let mut all = inputs.clone();
        all.push(a.session.as_path());
        write_results(dir, &value, &table, &results, &all)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        print!("{table}");
    }
    strict_check(a.strict, &results)
}

/// With `--strict`, the [`StrictFailure`] of parameters that are not identified.
pub fn strict_check(strict: bool, results: &[ConditionResult]) -> Result<()> {
    let n: usize = results.iter().map(ConditionResult::not_identified).sum();
    if strict && n > 0 {
        return Err(StrictFailure(n).into());
    }
    Ok(())
}
