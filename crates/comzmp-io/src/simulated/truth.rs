//! `truth.json`, the truth of a simulated session (`comzmp simulate`), read and written by serde.
//! The fields are in key order, as the file has always been written.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Each condition's true controller and effects, by label.
    pub conditions: BTreeMap<String, TruthCondition>,
    /// The lab frame.
    pub frame: TruthFrame,
    /// `comzmp VERSION simulate`.
    pub generator: String,
    /// The protocol simulated.
    pub protocol: String,
    /// The seed.
    pub seed: u64,
    /// The simulated sensors.
    pub sensors: TruthSensors,
    /// Every trial.
    pub trials: Vec<TruthTrial>,
}

/// The lab frame of a simulated session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthFrame {
    /// The lateral axis (`x` or `y`).
    pub lateral_axis: String,
    /// The stance centre along it (m).
    pub stance_centre_m: f64,
    /// The vertical axis.
    pub vertical_axis: String,
}

/// The plates of a simulated session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthPlates {
    /// The assist plate.
    pub assist: usize,
    /// The foot plates.
    pub feet: Vec<usize>,
    /// Their `FORCE_PLATFORM:TYPE`.
    #[serde(rename = "type")]
    pub kind: i64,
}

/// The simulated sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthSensors {
    /// Force-plate rate (Hz).
    pub analog_rate_hz: f64,
    /// COM noise SD (m).
    pub com_noise_m: f64,
    /// Force noise SD (N).
    pub force_noise_n: f64,
    /// The plates.
    pub plates: TruthPlates,
    /// Motion-capture rate (Hz).
    pub point_rate_hz: f64,
}

/// The effects of a condition (0 where off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthEffects {
    /// Feedback delay (s).
    pub delay_s: f64,
    /// COM height curvature (1/m).
    pub height_kappa_per_m: f64,
    /// ZMP lag (s).
    pub lag_s: f64,
    /// OU disturbance SD (m/s^2).
    pub ou_sd_m_s2: f64,
    /// OU time constant (s).
    pub ou_tau_s: f64,
    /// Per-trial reference SD (m).
    pub reference_sd_m: f64,
}

/// A pole factor q of the poles `-omega q`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthPole {
    /// Imaginary part.
    pub im: f64,
    /// Real part.
    pub re: f64,
}

/// The true controller of a condition (limits relative to the stance centre, as `Subject` has them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthCondition {
    /// COM height (m).
    pub com_height_m: f64,
    /// Its effects.
    pub effects: TruthEffects,
    /// Position gain.
    pub k1: f64,
    /// Velocity gain (s).
    pub k2: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// omega (1/s).
    pub omega: f64,
    /// First pole factor.
    pub q1: TruthPole,
    /// Second pole factor.
    pub q2: TruthPole,
    /// The reference (m, lab).
    pub reference_m: f64,
    /// Upper support limit (m).
    pub zmp_max_m: f64,
    /// Lower support limit (m).
    pub zmp_min_m: f64,
}

impl TruthCondition {
    /// A parameter by its results.json key (`omega`, `zmp_min_m`, `zmp_max_m`, `k1`, `k2`,
    /// `reference_m`); the delay is the feedback delay plus the ZMP lag.
    pub fn value(&self, key: &str) -> Option<f64> {
        Some(match key {
            "omega" => self.omega,
            "zmp_min_m" => self.zmp_min_m,
            "zmp_max_m" => self.zmp_max_m,
            "k1" => self.k1,
            "k2" => self.k2,
            "reference_m" => self.reference_m,
            "delay_s" => self.effects.delay_s + self.effects.lag_s,
            _ => return None,
        })
    }
}

/// The state at a trial's valid start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthState {
    /// Position (m).
    pub x_m: f64,
    /// Velocity (m/s).
    pub xd_m_s: f64,
}

/// One simulated trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthTrial {
    /// Its condition.
    pub condition: String,
    /// Its length (s).
    pub duration_s: f64,
    /// The COM was caught.
    pub fell: bool,
    /// The file, relative to the manifest.
    pub file: String,
    /// The motion type.
    pub motion: String,
    /// Its reference (m, lab).
    pub reference_m: f64,
    /// The valid start (s).
    pub release_s: f64,
    /// `left` or `right`.
    pub side: String,
    /// The state at the valid start.
    pub state_at_release: TruthState,
    /// Its mode switches: (time s, from, to).
    pub switches: Vec<(f64, String, String)>,
}

impl Truth {
    /// Whether `generator` names comzmp's simulator.
    pub fn is_ours(&self) -> bool {
        self.generator.starts_with("comzmp ") && self.generator.ends_with(" simulate")
    }

    /// Read a `truth.json`; the error names the file.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = crate::read_input_text(path)
            .map_err(|e| format!("{}: cannot read the truth ({e})", path.display()))?;
        serde_json::from_str(&text).map_err(|e| {
            format!(
                "{}: not a truth.json of comzmp simulate ({e})",
                path.display()
            )
        })
    }

    /// The file's text (pretty-printed JSON).
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
