//! The result files of an identified session, each defined once with its reader and writer:
//! `results.json` ([`Results`]; docs/identification.md gives its keys), `table.txt` (like the
//! paper's Tables II and III, [`Results::table`]) and `switches.csv` ([`super::switches_csv`]).
//!
//! Frames: each parameter's `value` keeps the JSON keys of docs/identification.md, so `zmp_min_m`
//! and `zmp_max_m` are relative to the condition's reference; the lab-frame limits are
//! `zmp_limits_lab_m` ([`ConditionResults::zmp_limits_lab_m`]). Numbers that are not finite are
//! written as `null` and read back as NaN.

use comzmp_core::identify::Param;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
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
