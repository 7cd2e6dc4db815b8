//! The data of identification: samples and trials in, options, the fit out, and its errors.

use super::*;

/// One processed sample (lab frame along the lateral axis, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IdSample {
    /// Lateral COM position (m).
    pub x_m: f64,
    /// Lateral COM velocity (m/s).
    pub xd_m_s: f64,
    /// The plant's lateral acceleration (m/s²): from a recording the feet's lateral ground reaction
    /// over the body mass (io's `fx_feet_n / mass_kg`, filtered like the state), not the twice
    /// differentiated COM; from the simulator the true acceleration.
    pub plant_accel_m_s2: f64,
    /// ZMP (m), filtered like the state (for the gains and the labels).
    pub zmp_m: f64,
    /// ZMP (m) for the saturation levels: lightly low-passed, so that the heavy filter's ringing after
    /// a jump of the ZMP (a reference change) does not shift the plateaus. Equal to `zmp_m` unless
    /// set.
    pub zmp_level_m: f64,
    /// Physical $\omega^2 = F_z/(m z)$ (1/s²).
    pub omega2_phys: f64,
    /// Kinematic $\omega^2 = (\ddot z + g)/z$ (1/s²).
    pub omega2_kin: f64,
    /// 1 where the sample is fitted, 0 where it is only labelled (guard intervals).
    pub fit_weight: f64,
    /// 1 where the sample may fix a saturation level (S1/S3, from [`IdSample::zmp_level_m`]), 0
    /// where not. The level needs only the lightly filtered ZMP, so its guards are short: a short
    /// fall keeps its saturated samples where the heavy filter's guards would eat them.
    pub level_weight: f64,
}

impl IdSample {
    /// The weight of this sample in mode `m`'s fit: the level weight in the saturated modes, the
    /// fit weight in the linear one.
    pub fn weight_in(&self, m: Mode) -> f64 {
        match m {
            Mode::S2 => self.fit_weight,
            Mode::S1 | Mode::S3 => self.level_weight,
        }
    }
}

impl IdSample {
    /// A sample from the processed columns; $\omega^2$ kinematic from the height and its acceleration.
    pub fn new(
        x_m: f64,
        xd_m_s: f64,
        plant_accel_m_s2: f64,
        zmp_m: f64,
        z_m: f64,
        zdd_m_s2: f64,
        omega2_phys: f64,
    ) -> Self {
        Self {
            x_m,
            xd_m_s,
            plant_accel_m_s2,
            zmp_m,
            zmp_level_m: zmp_m,
            omega2_phys,
            omega2_kin: (zdd_m_s2 + GRAVITY_M_S2) / z_m,
            fit_weight: 1.0,
            level_weight: 1.0,
        }
    }
}

/// One trial's valid samples, equally spaced.
#[derive(Debug, Clone, PartialEq)]
pub struct IdTrial {
    /// A name for messages (the file).
    pub name: String,
    /// Motion type.
    pub motion: Motion,
    /// Sample period (s).
    pub dt_s: f64,
    /// Samples from the valid start.
    pub samples: Vec<IdSample>,
    /// Variance of the measurement noise left in the filtered position and velocity, (m², m²/s²):
    /// subtracted from the gains' normal equations (errors-in-variables), 0 when unknown.
    pub state_noise_var: [f64; 2],
}

impl IdTrial {
    /// The side: +1 when the trial starts above where it ends (along the lateral axis), else -1;
    /// 0 for push-back and quiet-standing trials.
    pub fn side(&self) -> i8 {
        // Push-back and quiet-standing trials start and end at the reference: no side (their
        // first and last samples differ by noise, and a 7-to-1 split of 8 trials left a stratum of
        // one, so no interval at all).
        if matches!(self.motion, Motion::Push | Motion::Quiet) {
            return 0;
        }
        match (self.samples.first(), self.samples.last()) {
            (Some(a), Some(b)) if a.x_m >= b.x_m => 1,
            _ => -1,
        }
    }
}

/// Identification method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    /// The paper's design: omega from (a)(c)(d)(e), limits from (c)(e), gains from (a)(d)
    Paper,
    /// Active-set fit: samples labelled by the partition until the labels settle (default)
    Structured,
    /// Structured with one reference per trial and a feedback delay chosen by trajectory error
    Robust,
    /// Clustering by the best-predicting mode (journal successor)
    #[cfg_attr(feature = "clap", value(name = "kmeans"))]
    KMeans,
    /// Mixture of regressions by expectation maximisation (journal successor)
    Em,
}

impl Method {
    /// Every method, in the order of the command line's help.
    pub const ALL: [Method; 5] = [
        Method::Paper,
        Method::Structured,
        Method::Robust,
        Method::KMeans,
        Method::Em,
    ];
    /// The method named `label` (its command-line name, [`Method::label`]), if there is one.
    pub fn from_label(label: &str) -> Option<Method> {
        Self::ALL.into_iter().find(|m| m.label() == label.trim())
    }
    /// Name on the command line.
    pub fn label(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::Structured => "structured",
            Method::Robust => "robust",
            Method::KMeans => "kmeans",
            Method::Em => "em",
        }
    }
}

/// Where $\omega$ comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OmegaMode {
    /// Least squares of $\ddot x$ on $x - x_Z$ over all samples.
    Fit,
    /// The measured $F_z/(m z)$ per sample (immune to the closed-loop bias of process noise).
    Physical,
    /// $(\ddot z + g)/z$ per sample (the paper's P2 analysis).
    Varying,
    /// [`OmegaMode::Physical`] where the session has it (a finite $F_z/(m z)$ in at least 90 % of
    /// the fitted samples), else [`OmegaMode::Fit`]: the fitted value is biased towards 0 by
    /// process noise (closed-loop bias, science.md section 3), the plates' is not. Resolved by
    /// [`OmegaMode::resolve`]; a fit records the mode it used.
    Auto,
}

impl OmegaMode {
    /// Every mode.
    pub const ALL: [OmegaMode; 4] = [
        OmegaMode::Auto,
        OmegaMode::Fit,
        OmegaMode::Physical,
        OmegaMode::Varying,
    ];
    /// The mode named `label` ([`OmegaMode::label`]), if there is one.
    pub fn from_label(label: &str) -> Option<OmegaMode> {
        Self::ALL.into_iter().find(|m| m.label() == label.trim())
    }
    /// Name on the command line.
    pub fn label(self) -> &'static str {
        match self {
            OmegaMode::Fit => "fit",
            OmegaMode::Physical => "physical",
            OmegaMode::Varying => "varying",
            OmegaMode::Auto => "auto",
        }
    }
    /// The mode used on `trials`: [`OmegaMode::Auto`] resolved, the others as they are.
    pub fn resolve<T: Borrow<IdTrial>>(self, trials: &[T]) -> OmegaMode {
        if self != OmegaMode::Auto {
            return self;
        }
        let (mut n, mut finite) = (0usize, 0usize);
        for s in trials
            .iter()
            .flat_map(|t| &t.borrow().samples)
            .filter(|s| s.fit_weight > 0.0)
        {
            n += 1;
            finite += usize::from(s.omega2_phys.is_finite() && s.omega2_phys > 0.0);
        }
        if n > 0 && finite as f64 >= 0.9 * n as f64 {
            OmegaMode::Physical
        } else {
            OmegaMode::Fit
        }
    }
}

/// Settings of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Method.
    pub method: Method,
    /// $\omega$ source.
    pub omega: OmegaMode,
    /// Samples within this time of a label change are not fitted (s).
    pub guard_s: f64,
    /// Iteration limit of the labelling loops.
    pub max_iterations: usize,
    /// Delays of [`Method::Robust`] (s): the largest bounds its lag scan; a single value fixes the
    /// delay (leave-one-trial-out refits keep the full fit's).
    pub delays_s: Vec<f64>,
    /// Where the labelling loop starts (default: from the ZMP's percentiles).
    pub start: Option<Start>,
}

/// A starting point of the labelling loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Lower limit (m).
    pub zmp_min_m: f64,
    /// Upper limit (m).
    pub zmp_max_m: f64,
    /// Position gain.
    pub k1: f64,
    /// Velocity gain (s).
    pub k2: f64,
    /// Intercept $c$ (m), every trial.
    pub intercept_m: f64,
}

impl Start {
    /// The start at a fit.
    pub fn from_fit(f: &Fit) -> Self {
        Self {
            zmp_min_m: f.controller.zmp_min_m,
            zmp_max_m: f.controller.zmp_max_m,
            k1: f.controller.k1,
            k2: f.controller.k2,
            intercept_m: f.intercepts_m.iter().sum::<f64>() / f.intercepts_m.len().max(1) as f64,
        }
    }
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: Method::Structured,
            omega: OmegaMode::Auto,
            guard_s: 0.1,
            max_iterations: 100,
            delays_s: (0..=30).map(|k| k as f64 * 0.01).collect(),
            start: None,
        }
    }
}

/// Errors of identification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdError {
    /// Not enough data.
    #[error("{0}")]
    TooLittle(String),
    /// A regression had no unique solution.
    #[error("{0}")]
    Singular(String),
}

/// An identified controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// Method used.
    pub method: Method,
    /// $\omega$ source used.
    pub omega_mode: OmegaMode,
    /// The controller (lab frame): $\omega$ (1/s) fitted or the root of the mean per-sample
    /// $\omega^2$; the support limits; the gains; the reference, the session's or the mean of the
    /// trials'.
    pub controller: ControllerParams,
    /// Controller intercept $c_j = (1 - k_1)\,{}^d x_j$ per trial (m).
    pub intercepts_m: Vec<f64>,
    /// Which trials' intercepts the mean reference rests on: 1 for a trial with an intercept of its
    /// own, 0 for the trials too short for one (they share an intercept); all 1 where none has its
    /// own.
    pub reference_weights: Vec<f64>,
    /// Feedback delay (s).
    pub delay_s: f64,
    /// Mode of each sample of each trial (`None` where a delay leaves no earlier state); empty in
    /// the bootstrap's replicates of the methods with a labelling loop ([`bootstrap`]).
    pub labels: Vec<Vec<Option<Mode>>>,
    /// Labelling iterations used.
    pub iterations: usize,
    /// True when the labels stopped changing.
    pub converged: bool,
    /// $\omega$ fitted separately where the COM moves away from / towards the ZMP:
    /// (outward, inward), with [`OmegaMode::Fit`] only.
    pub omega_by_direction: Option<(f64, f64)>,
    /// What the fit found about its own parameters (see [`assess`]).
    pub warnings: Vec<Warning>,
    /// [`Method::Robust`]: the lag scan's evidence of a feedback delay on the undelayed fit's
    /// labels, by which it chose its delay. `None` for the other methods (their scan is the
    /// diagnostics', [`Diagnostics::lag_scan`]; replicates need none).
    pub delay_evidence: Option<DelayEvidence>,
    /// How far the errors-in-variables correction moved (k1, k2): the correction rests on the
    /// estimated noise left in the state, so half of it counts as systematic uncertainty.
    pub eiv_shift: [f64; 2],
    /// With a fitted delay: how far (k1, k2) move over the equally good splits of that delay into
    /// a pure delay and a first-order ZMP lag ([`lag_split_spread`]); zero without a delay.
    pub lag_split_spread: [f64; 2],
}

impl Fit {
    /// The reference of trial `j` (m, lab frame).
    pub fn trial_reference_m(&self, j: usize) -> f64 {
        if (1.0 - self.controller.k1).abs() < 1e-9 {
            self.controller.reference_m
        } else {
            self.intercepts_m[j] / (1.0 - self.controller.k1)
        }
    }
    /// The spread of the trials' own references: (sample SD m, number of trials with their own
    /// intercept); `None` with fewer than 3 such trials.
    pub fn trial_reference_spread(&self) -> Option<(f64, usize)> {
        let refs: Vec<f64> = (0..self.intercepts_m.len())
            .filter(|&j| self.reference_weights.get(j).copied().unwrap_or(0.0) > 0.0)
            .map(|j| self.trial_reference_m(j))
            .filter(|r| r.is_finite())
            .collect();
        let n = refs.len();
        if n < 3 {
            return None;
        }
        let mean = refs.iter().sum::<f64>() / n as f64;
        let var = refs.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        Some((var.sqrt(), n))
    }
    /// Lower limit relative to the reference (the paper's $x_{Z\min}$ with ${}^d x = 0$).
    pub fn zmp_min_rel_m(&self) -> f64 {
        self.controller.zmp_min_m - self.controller.reference_m
    }
    /// Upper limit relative to the reference.
    pub fn zmp_max_rel_m(&self) -> f64 {
        self.controller.zmp_max_m - self.controller.reference_m
    }
    /// Fitted samples labelled S1, S2, S3 (weight in their mode above 0, [`IdSample::weight_in`]).
    pub fn samples_per_mode<T: Borrow<IdTrial>>(&self, trials: &[T]) -> [usize; 3] {
        let mut n = [0; 3];
        for (t, labels) in trials.iter().zip(&self.labels) {
            for (s, l) in t.borrow().samples.iter().zip(labels) {
                if let Some(l) = l {
                    if s.weight_in(*l) > 0.0 {
                        n[mode_index(*l)] += 1;
                    }
                }
            }
        }
        n
    }
    /// Delay in samples for a period `dt_s`.
    pub fn delay_samples(&self, dt_s: f64) -> usize {
        (self.delay_s / dt_s).round() as usize
    }
    /// The controller's command for sample `i` of trial `j` (from the state `delay` earlier).
    pub fn command<T: Borrow<IdTrial>>(&self, trials: &[T], j: usize, i: usize) -> Option<f64> {
        let t: &IdTrial = trials[j].borrow();
        let d = self.delay_samples(t.dt_s);
        let s = t.samples.get(i.checked_sub(d)?)?;
        Some(self.intercepts_m[j] + self.controller.k1 * s.x_m + self.controller.k2 * s.xd_m_s)
    }
    /// The predicted ZMP of sample `i` of trial `j`.
    pub fn predicted_zmp<T: Borrow<IdTrial>>(
        &self,
        trials: &[T],
        j: usize,
        i: usize,
    ) -> Option<f64> {
        self.command(trials, j, i)
            .map(|c| c.clamp(self.controller.zmp_min_m, self.controller.zmp_max_m))
    }
}

pub(crate) fn mode_index(m: Mode) -> usize {
    match m {
        Mode::S1 => 0,
        Mode::S2 => 1,
        Mode::S3 => 2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_and_omega_mode_is_found_by_its_label_and_nothing_else_is() {
        for m in Method::ALL {
            assert_eq!(Method::from_label(m.label()), Some(m));
        }
        for m in OmegaMode::ALL {
            assert_eq!(OmegaMode::from_label(m.label()), Some(m));
        }
        assert_eq!(Method::from_label(" robust "), Some(Method::Robust));
        assert_eq!(Method::from_label("Robust"), None);
        assert_eq!(OmegaMode::from_label("fitted"), None);
    }
}
