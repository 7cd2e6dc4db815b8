//! The result files of an identified session, each defined once with its reader and writer:
//! `results.json` ([`Results`]; docs/identification.md gives its keys), `table.txt` (like the
//! paper's Tables II and III, [`Results::table`]) and `switches.csv` ([`switches_csv`]).
//!
//! Frames: each parameter's `value` keeps the JSON keys of docs/identification.md, so `zmp_min_m`
//! and `zmp_max_m` are relative to the condition's reference; the lab-frame limits are
//! `zmp_limits_lab_m` ([`ConditionResults::zmp_limits_lab_m`]). Numbers that are not finite are
//! written as `null` and read back as NaN.

use super::{ConditionResult, SessionResults, TrialWarnings};
use crate::atomic::{WriteError, write_atomic};
use comzmp_core::identify::{
    Assessment, Fit, IdTrial, Method, Param, Warning, interval, stratum_size,
};
use comzmp_core::model::{ClosedLoop, Controller, Gains, Mode, Support};
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// A number that may have been written as `null` (NaN, infinities).
fn nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Two numbers, each possibly `null`.
fn nan2<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let [a, b] = <[Option<f64>; 2]>::deserialize(d)?;
    Ok([a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)])
}

/// An optional pair of numbers, each possibly `null`.
fn nan2opt<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let v = Option::<[Option<f64>; 2]>::deserialize(d)?;
    Ok(v.map(|[a, b]| [a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)]))
}

/// Pairs of numbers, each possibly `null`.
fn nan2s<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    let v = Vec::<[Option<f64>; 2]>::deserialize(d)?;
    Ok(v.into_iter()
        .map(|[a, b]| [a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)])
        .collect())
}

/// `results.json`. The fields are in key order, as the file has always been written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// Bootstrap replicates asked for.
    pub bootstrap: usize,
    /// The version of comzmp that wrote the file.
    pub comzmp_version: String,
    /// Each condition by its label.
    pub conditions: BTreeMap<String, ConditionResults>,
    /// The guard intervals used (s).
    pub guards_s: GuardsJson,
    /// The processing warnings of the trials that have any.
    pub processing_warnings: Vec<TrialWarningsJson>,
    /// The bootstrap's seed.
    pub seed: u64,
    /// The manifest's path.
    pub session: String,
}

/// The guard intervals (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GuardsJson {
    /// After each ZMP jump.
    pub end: f64,
    /// In addition after a ZMP jump.
    pub jump: f64,
    /// After each valid start.
    pub start: f64,
}

/// One trial's processing warnings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialWarningsJson {
    /// Its condition.
    pub condition: String,
    /// The trial's file as the manifest names it.
    pub file: String,
    /// The warnings.
    pub warnings: Vec<String>,
}

/// A parameter: value, honest 95 % interval (or none), status and, when not identified, why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamResult {
    /// The 95 % interval, `null` where no honest one exists.
    #[serde(deserialize_with = "nan2opt")]
    pub ci95: Option<[f64; 2]>,
    /// Why the parameter is not `identified`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// `identified`, `poorly_determined`, `effective` or `not_identifiable`.
    pub status: String,
    /// The value (limits relative to the reference).
    #[serde(deserialize_with = "nan")]
    pub value: f64,
}

/// A warning of a condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WarningJson {
    /// Its code (docs/identification.md lists them).
    pub code: String,
    /// What it says.
    pub message: String,
    /// The parameters it concerns, by their JSON keys.
    pub parameters: Vec<String>,
    /// The status it gives them.
    pub status: String,
}

impl WarningJson {
    /// One line: code, the parameters with the status given, message.
    pub fn line(&self) -> String {
        let on = if self.parameters.is_empty() {
            String::new()
        } else {
            format!(" [{}: {}]", self.parameters.join(", "), self.status)
        };
        format!("{}{on}: {}", self.code, self.message)
    }
}

/// Which motion types gave omega, the limits and the gains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionTypesUsed {
    /// For the gains.
    pub gains: String,
    /// For the limits.
    pub limits: String,
    /// For omega.
    pub omega: String,
}

/// Bootstrap replicates made and failed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BootstrapCount {
    /// Replicates that could not be fitted.
    pub failed: usize,
    /// Replicates fitted.
    pub replicates: usize,
}

/// The loci against the stable region.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LociJson {
    /// Trials whose locus starts inside the region and leaves it.
    pub left_region: usize,
    /// Trials whose locus is outside the region and inside later.
    pub reentered_region: usize,
}

/// Omega fitted on outward and inward motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OmegaByDirection {
    /// The bootstrap interval of outward minus inward.
    #[serde(deserialize_with = "nan2opt")]
    pub difference_ci95: Option<[f64; 2]>,
    /// Inward (1/s).
    #[serde(deserialize_with = "nan")]
    pub inward: f64,
    /// Outward (1/s).
    #[serde(deserialize_with = "nan")]
    pub outward: f64,
}

/// A pole factor q of the poles `-omega q`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoleJson {
    /// Imaginary part.
    #[serde(deserialize_with = "nan")]
    pub im: f64,
    /// Real part.
    #[serde(deserialize_with = "nan")]
    pub re: f64,
}

/// The stable region of the identified controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionJson {
    /// Its kind (bounded, ...), if it could be built.
    pub kind: Option<String>,
    /// Its share of the capture strip in the portrait's box.
    pub strip_share: Option<f64>,
}

/// Correlations of the physical-omega equation error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhysicalCorr {
    /// With `w^2 (x - xZ)`.
    #[serde(deserialize_with = "nan")]
    pub plant: f64,
    /// With xd.
    #[serde(deserialize_with = "nan")]
    pub xd: f64,
    /// With xdd.
    #[serde(deserialize_with = "nan")]
    pub xdd: f64,
    /// With dxZ/dt.
    #[serde(deserialize_with = "nan")]
    pub zmp_rate: f64,
}

/// The residual analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ResidualsJson {
    /// Leave-one-trial-out RMS ZMP prediction error (mm), when computed.
    pub loto_rms_zmp_mm: Option<f64>,
    /// 1 - R^2 of the ZMP model.
    #[serde(deserialize_with = "nan")]
    pub one_minus_r2: f64,
    /// The physical-omega correlations.
    pub physical_corr: PhysicalCorr,
    /// RMS acceleration residual (m/s^2).
    #[serde(deserialize_with = "nan")]
    pub rms_accel_m_s2: f64,
    /// RMS ZMP residual (mm).
    #[serde(deserialize_with = "nan")]
    pub rms_zmp_mm: f64,
    /// The paper's Table I correlation.
    #[serde(deserialize_with = "nan")]
    pub table1_corr: f64,
}

/// Counts per mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct PerMode {
    /// Saturated at the lower limit.
    pub S1: usize,
    /// Linear.
    pub S2: usize,
    /// Saturated at the upper limit.
    pub S3: usize,
}

/// A mode switch of a trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SwitchJson {
    /// The mode left.
    pub from: String,
    /// Time (s).
    pub t_s: f64,
    /// The mode entered.
    pub to: String,
}

/// One trial of a condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialJson {
    /// The file as the manifest names it.
    pub file: String,
    /// Its motion type.
    pub motion: String,
    /// Its reference (m, lab).
    #[serde(deserialize_with = "nan")]
    pub reference_m: f64,
    /// Where its locus lies against the stable region.
    pub region: String,
    /// Samples from the valid start.
    pub samples: usize,
    /// Samples fitted.
    pub samples_fitted: usize,
    /// Its mode switches.
    pub switches: Vec<SwitchJson>,
}

/// One condition of `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionResults {
    /// Which motion types gave which parameters.
    pub applied_motion_types: MotionTypesUsed,
    /// Bootstrap replicates.
    pub bootstrap: BootstrapCount,
    /// The fit's labels settled.
    pub converged: bool,
    /// Of the linear mode's complex poles, if any.
    pub damping_ratio: Option<f64>,
    /// How far the gains move with the split of a delay into delay and lag.
    #[serde(deserialize_with = "nan2")]
    pub delay_lag_split_gain_spread: [f64; 2],
    /// The feedback delay (s).
    pub delay_s: ParamResult,
    /// corr(x, xd) over the linear mode's samples.
    #[serde(deserialize_with = "nan")]
    pub excitation_corr_x_xd: f64,
    /// The fit's iterations.
    pub iterations: usize,
    /// The position gain.
    pub k1: ParamResult,
    /// The velocity gain (s).
    pub k2: ParamResult,
    /// The lag scan: (lag s, RMS ZMP residual mm).
    #[serde(deserialize_with = "nan2s")]
    pub lag_scan_rms_zmp_mm: Vec<[f64; 2]>,
    /// The loci against the region.
    pub loci: LociJson,
    /// The method.
    pub method: String,
    /// Samples fitted.
    pub n_samples: usize,
    /// Trials.
    pub n_trials: usize,
    /// Of the linear mode's complex poles, if any (rad/s).
    pub natural_frequency_rad_s: Option<f64>,
    /// omega (1/s).
    pub omega: ParamResult,
    /// Omega by direction of motion, where fitted.
    pub omega_by_direction: Option<OmegaByDirection>,
    /// Where omega came from.
    pub omega_mode: String,
    /// First pole factor.
    pub q1: PoleJson,
    /// Second pole factor.
    pub q2: PoleJson,
    /// The reference (m, lab).
    pub reference_m: ParamResult,
    /// The stable region.
    pub region: RegionJson,
    /// The residual analysis.
    pub residuals: ResidualsJson,
    /// Fitted samples per mode.
    pub samples_per_mode: PerMode,
    /// SD of the trials' references (m).
    #[serde(deserialize_with = "nan")]
    pub trial_reference_sd_m: f64,
    /// The trials.
    pub trials: Vec<TrialJson>,
    /// Trials with fitted samples in each mode.
    pub trials_per_mode: PerMode,
    /// Trials per motion type.
    pub trials_per_motion: BTreeMap<String, usize>,
    /// The warnings.
    pub warnings: Vec<WarningJson>,
    /// The support limits in the lab frame (m): what a live display or a simulation uses.
    #[serde(deserialize_with = "nan2")]
    pub zmp_limits_lab_m: [f64; 2],
    /// The upper limit relative to the reference (m).
    pub zmp_max_m: ParamResult,
    /// The lower limit relative to the reference (m).
    pub zmp_min_m: ParamResult,
}

impl ConditionResults {
    /// A parameter by its JSON key's [`Param`].
    pub fn param(&self, p: Param) -> &ParamResult {
        match p {
            Param::Omega => &self.omega,
            Param::ZmpMin => &self.zmp_min_m,
            Param::ZmpMax => &self.zmp_max_m,
            Param::K1 => &self.k1,
            Param::K2 => &self.k2,
            Param::Reference => &self.reference_m,
            Param::Delay => &self.delay_s,
        }
    }
}

fn param_result(a: &Assessment, p: Param) -> ParamResult {
    let v = a.verdict(p);
    ParamResult {
        ci95: v.ci95.map(|c| [c.lo, c.hi]),
        reason: v.reason.clone(),
        status: v.status.label().into(),
        value: v.value,
    }
}

fn warning_result(w: &Warning) -> WarningJson {
    WarningJson {
        code: w.code.into(),
        message: w.message.clone(),
        parameters: w.parameters.iter().map(|p| p.key().into()).collect(),
        status: w.status.label().into(),
    }
}

fn motions_used(method: Method) -> MotionTypesUsed {
    let (omega, limits, gains) = if method == Method::Paper {
        ("(a)(c)(d)(e)", "(c)(e)", "(a)(d)")
    } else {
        ("all", "all", "all")
    };
    MotionTypesUsed {
        gains: gains.into(),
        limits: limits.into(),
        omega: omega.into(),
    }
}

impl ConditionResults {
    /// The file's view of one identified condition.
    pub fn new(r: &ConditionResult) -> Self {
        let f = &r.fit;
        let d = &r.diagnostics;
        let a = &r.assessment;
        let b = &r.replicates;
        let n_strat = stratum_size(&r.trials);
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
        let mut trials_per_motion = BTreeMap::new();
        for t in &r.trials {
            *trials_per_motion
                .entry(t.motion.label().to_string())
                .or_insert(0) += 1;
        }
        let trials = r
            .trials
            .iter()
            .zip(&d.switches)
            .enumerate()
            .map(|(j, (t, sw))| TrialJson {
                file: t.name.clone(),
                motion: t.motion.label().into(),
                reference_m: f.trial_reference_m(j),
                region: d.trial_region.get(j).copied().unwrap_or("none").into(),
                samples: t.samples.len(),
                samples_fitted: fitted(t),
                switches: sw
                    .iter()
                    .map(|(time, a, b)| SwitchJson {
                        from: a.label().into(),
                        t_s: *time,
                        to: b.label().into(),
                    })
                    .collect(),
            })
            .collect();
        let difference = |g: &Fit| g.omega_by_direction.map_or(f64::NAN, |(a, b)| a - b);
        let omega_by_direction = f.omega_by_direction.map(|(o, i)| OmegaByDirection {
            difference_ci95: interval(b, difference(f), n_strat, difference).map(|c| [c.lo, c.hi]),
            inward: i,
            outward: o,
        });
        let refs: Vec<f64> = (0..r.trials.len())
            .map(|j| f.trial_reference_m(j))
            .collect();
        let mean_ref = refs.iter().sum::<f64>() / refs.len().max(1) as f64;
        let reference_sd = (refs.iter().map(|v| (v - mean_ref).powi(2)).sum::<f64>()
            / refs.len().max(1) as f64)
            .sqrt();
        let pole = |re: f64, im: f64| PoleJson { im, re };
        ConditionResults {
            applied_motion_types: motions_used(f.method),
            bootstrap: BootstrapCount {
                failed: r.failed_replicates,
                replicates: b.len(),
            },
            converged: f.converged,
            damping_ratio: damping.map(|d| d.1),
            delay_lag_split_gain_spread: f.lag_split_spread,
            delay_s: param_result(a, Param::Delay),
            excitation_corr_x_xd: d.excitation_corr,
            iterations: f.iterations,
            k1: param_result(a, Param::K1),
            k2: param_result(a, Param::K2),
            lag_scan_rms_zmp_mm: d.lag_scan.iter().map(|(l, e)| [*l, e * 1e3]).collect(),
            loci: LociJson {
                left_region: d.crossings.left,
                reentered_region: d.crossings.reentered,
            },
            method: f.method.label().into(),
            n_samples: r.trials.iter().map(fitted).sum(),
            n_trials: r.trials.len(),
            natural_frequency_rad_s: damping.map(|d| d.0),
            omega: param_result(a, Param::Omega),
            omega_by_direction,
            omega_mode: f.omega_mode.label().into(),
            q1: pole(q.q1.re, q.q1.im),
            q2: pole(q.q2.re, q.q2.im),
            reference_m: param_result(a, Param::Reference),
            region: RegionJson {
                kind: d.region_kind.clone(),
                strip_share: d.strip_share,
            },
            residuals: ResidualsJson {
                loto_rms_zmp_mm: r.loto_m.map(|v| v * 1e3),
                one_minus_r2: d.one_minus_r2,
                physical_corr: PhysicalCorr {
                    plant: d.phys_corr[0],
                    xd: d.phys_corr[1],
                    xdd: d.phys_corr[2],
                    zmp_rate: d.phys_corr[3],
                },
                rms_accel_m_s2: d.rms_accel_m_s2,
                rms_zmp_mm: d.rms_zmp_m * 1e3,
                table1_corr: d.table1_corr,
            },
            samples_per_mode: PerMode {
                S1: n1,
                S2: n2,
                S3: n3,
            },
            trial_reference_sd_m: reference_sd,
            trials,
            trials_per_mode: PerMode {
                S1: tpm[0],
                S2: tpm[1],
                S3: tpm[2],
            },
            trials_per_motion,
            warnings: a.warnings.iter().map(warning_result).collect(),
            zmp_limits_lab_m: [f.zmp_min_m, f.zmp_max_m],
            zmp_max_m: param_result(a, Param::ZmpMax),
            zmp_min_m: param_result(a, Param::ZmpMin),
        }
    }
}

/// Errors reading `results.json`.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// The file could not be read.
    #[error("{path}: cannot read the results ({source})")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a comzmp results.json.
    #[error(
        "{path}: not a comzmp results.json ({source}); write one with comzmp identify --out DIR"
    )]
    Parse {
        /// The file.
        path: String,
        /// Why.
        source: serde_json::Error,
    },
}

impl Results {
    /// The file's view of an identified session.
    pub fn new(s: &SessionResults) -> Self {
        let g = &s.settings.guards;
        Results {
            bootstrap: s.settings.bootstrap,
            comzmp_version: env!("CARGO_PKG_VERSION").into(),
            conditions: s
                .conditions
                .iter()
                .map(|r| (r.label.clone(), ConditionResults::new(r)))
                .collect(),
            guards_s: GuardsJson {
                end: g.end_s,
                jump: g.jump_s,
                start: g.start_s,
            },
            processing_warnings: s
                .processing_warnings
                .iter()
                .map(|t: &TrialWarnings| TrialWarningsJson {
                    condition: t.condition.clone(),
                    file: t.file.clone(),
                    warnings: t.warnings.clone(),
                })
                .collect(),
            seed: s.settings.seed,
            session: s.session_path.display().to_string(),
        }
    }

    /// Parse the text of a `results.json`; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Self, ResultsError> {
        serde_json::from_str(text).map_err(|source| ResultsError::Parse {
            path: path.into(),
            source,
        })
    }

    /// Read a `results.json`.
    pub fn read(path: &Path) -> Result<Self, ResultsError> {
        let name = path.display().to_string();
        let text = crate::read_input_text(path).map_err(|source| ResultsError::Read {
            path: name.clone(),
            source,
        })?;
        Self::parse(&text, &name)
    }

    /// The file's text (pretty-printed JSON).
    pub fn to_json_string(&self) -> String {
        // Strings, numbers (non-finite ones as null), booleans and arrays always serialise.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Tables like the paper's Tables II and III, one per condition (`table.txt`).
    pub fn table(&self) -> String {
        let mut o = String::new();
        let ci = |p: &ParamResult, digits: usize| match p.ci95 {
            Some([lo, hi]) => format!("[{lo:.digits$}, {hi:.digits$}]"),
            None => "-".into(),
        };
        let opt = |v: Option<f64>, d: usize| v.map_or("-".into(), |x| format!("{x:.d$}"));
        let num = |v: f64, d: usize| opt(v.is_finite().then_some(v), d);
        for (label, c) in &self.conditions {
            let _ = writeln!(
                o,
                "Condition {label}: method {}, omega {}; {} trials, {} samples; {} bootstrap replicates",
                c.method, c.omega_mode, c.n_trials, c.n_samples, c.bootstrap.replicates
            );
            let _ = writeln!(
                o,
                "  {:<16} {:>10}  {:<22} {:<18} Applied motion types",
                "Parameter", "Identified", "95 % interval", "Status"
            );
            let used = &c.applied_motion_types;
            for (name, p, digits, u) in [
                ("omega (1/s)", &c.omega, 3, &used.omega),
                ("x_Zmin (m)", &c.zmp_min_m, 4, &used.limits),
                ("x_Zmax (m)", &c.zmp_max_m, 4, &used.limits),
                ("k1", &c.k1, 3, &used.gains),
                ("k2 (s)", &c.k2, 3, &used.gains),
                ("reference (m)", &c.reference_m, 4, &used.gains),
                ("delay (s)", &c.delay_s, 3, &used.gains),
            ] {
                let _ = writeln!(
                    o,
                    "  {:<16} {:>10.*}  {:<22} {:<18} {}",
                    name,
                    digits,
                    p.value,
                    ci(p, digits),
                    p.status,
                    u
                );
            }
            let q = |p: &PoleJson| {
                if p.im.abs() > 1e-12 {
                    format!("{:.3}{:+.3}i", p.re, p.im)
                } else {
                    format!("{:.3}", p.re)
                }
            };
            let _ = writeln!(
                o,
                "  poles -omega q: q1 = {}, q2 = {}; damping ratio {}, natural frequency {} rad/s",
                q(&c.q1),
                q(&c.q2),
                opt(c.damping_ratio, 3),
                opt(c.natural_frequency_rad_s, 3)
            );
            let _ = writeln!(
                o,
                "  stable region: {}, {} of the capture strip; samples S1/S2/S3: {}/{}/{}",
                c.region.kind.as_deref().unwrap_or("-"),
                c.region
                    .strip_share
                    .map_or("-".into(), |v| format!("{:.1} %", 100.0 * v)),
                c.samples_per_mode.S1,
                c.samples_per_mode.S2,
                c.samples_per_mode.S3
            );
            let r = &c.residuals;
            let _ = writeln!(
                o,
                "  residuals: RMS acceleration {} m/s^2, RMS ZMP {} mm, 1 - R^2 {}, leave-one-trial-out ZMP {} mm",
                num(r.rms_accel_m_s2, 4),
                num(r.rms_zmp_mm, 2),
                num(r.one_minus_r2, 5),
                opt(r.loto_rms_zmp_mm, 2)
            );
            let p = &r.physical_corr;
            let _ = writeln!(
                o,
                "  Table I corr(eps, w^2 (x - xZ)) {}; with the physical omega: corr with w^2 (x - xZ) {}, xd {}, xdd {}, dxZ/dt {}",
                num(r.table1_corr, 3),
                num(p.plant, 3),
                num(p.xd, 3),
                num(p.xdd, 3),
                num(p.zmp_rate, 3)
            );
            if let Some(d) = &c.omega_by_direction {
                let _ = writeln!(
                    o,
                    "  omega by direction: outward {}, inward {}; difference 95 % interval {}",
                    num(d.outward, 3),
                    num(d.inward, 3),
                    d.difference_ci95
                        .map_or("-".into(), |[a, b]| format!("[{a:.3}, {b:.3}]"))
                );
            }
            for w in &c.warnings {
                let _ = writeln!(o, "  warning: {}", w.line());
            }
            o.push('\n');
        }
        o
    }
}

impl SessionResults {
    /// The `results.json` of the session.
    pub fn results(&self) -> Results {
        Results::new(self)
    }

    /// `results.json` as pretty-printed text.
    pub fn to_json_string(&self) -> String {
        self.results().to_json_string()
    }

    /// The tables like the paper's Tables II and III, one per condition (`table.txt`).
    pub fn table(&self) -> String {
        self.results().table()
    }

    /// Write `results.json`, `table.txt` and `switches.csv` into `dir` (atomically, never over
    /// `inputs`).
    pub fn write(&self, dir: &Path, inputs: &[&Path]) -> Result<(), WriteError> {
        let results = self.results();
        write_atomic(
            &dir.join("results.json"),
            results.to_json_string().as_bytes(),
            inputs,
        )?;
        write_atomic(&dir.join("table.txt"), results.table().as_bytes(), inputs)?;
        write_atomic(
            &dir.join("switches.csv"),
            switches_csv(&self.conditions).as_bytes(),
            inputs,
        )
    }
}

/// The switches of every trial as CSV (`switches.csv`:
/// `condition,file,motion,t_s,from,to`).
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nulls_read_back_as_nan_and_a_results_file_round_trips() {
        let p = ParamResult {
            ci95: None,
            reason: Some("why".into()),
            status: "not_identifiable".into(),
            value: f64::NAN,
        };
        let text = serde_json::to_string(&p).expect("json");
        assert_eq!(
            text,
            r#"{"ci95":null,"reason":"why","status":"not_identifiable","value":null}"#
        );
        let back: ParamResult = serde_json::from_str(&text).expect("read");
        assert!(back.value.is_nan() && back.reason.as_deref() == Some("why"));
        // No reason: the key is left out, and reads back as none.
        let q: ParamResult =
            serde_json::from_str(r#"{"ci95":[1.0,2.0],"status":"identified","value":1.5}"#)
                .expect("read");
        assert_eq!(q.ci95, Some([1.0, 2.0]));
        assert!(!serde_json::to_string(&q).expect("json").contains("reason"));
        assert!(
            Results::parse("{\"bootstrap\": 1}", "r.json")
                .unwrap_err()
                .to_string()
                .contains("r.json: not a comzmp results.json")
        );
    }
}
