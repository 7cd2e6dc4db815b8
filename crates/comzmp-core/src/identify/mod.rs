//! Identification of the standing controller from processed trials (paper sections III and V;
//! `../shared/notes/science.md` section 3).
//!
//! # Model
//! Plant $\ddot x = \omega^2 (x - x_Z)$ over every sample; controller
//! $x_Z = \mathrm{sat}(c_j + k_1 x + k_2 \dot x)$ with $c_j = (1 - k_1)\,{}^d x_j$ (one reference for
//! the session, or one per trial), saturated at $x_{Z\min}$ (S3) and $x_{Z\max}$ (S1), optionally on
//! the state a delay $\tau$ earlier.
//!
//! The plant and the controller are fitted separately: the ZMP is measured (the net COP of the feet),
//! so the controller is a regression of the ZMP on the state, free of the double differentiation, of
//! process noise in $\ddot x$ (P1) and of $\omega$; $\omega$ comes from the plant alone, by one of
//! [`OmegaMode`]. The io crate gives the plant's acceleration as the feet's lateral force over the
//! mass ([`IdSample::xdd_m_s2`]), filtered like the state and the ZMP, so that the plant relation
//! holds sample by sample for the filtered signals.
//!
//! # Methods
//! - [`Method::Paper`]: the paper's design, by motion type: $\omega$ from (a)(c)(d)(e), the limits
//!   from the falls (c)(e) with every sample taken as saturated, the gains from (a)(d) with every
//!   sample taken as linear, all by regressions of $\ddot x$ (paper Tables II and III). Biased where a
//!   stable locus starts saturated.
//! - [`Method::Structured`] (default): the active-set fit. Limits start at the 2nd/98th percentiles of
//!   the ZMP and the gains from the samples in the middle of its range; then each sample is labelled
//!   by the partition ($s = c_j + k_1 x + k_2 \dot x$ against the limits) and each mode refitted
//!   (the limits as the median ZMP of their mode (of [`IdSample::zmp_level_m`]), the gains by least
//!   squares with one intercept per trial where the trial allows it, corrected for the noise left
//!   in the filtered state, [`IdTrial::state_noise_var`]), until the labels stop changing. Samples within a guard interval of a label change are not fitted (the
//!   2 Hz filter rounds the corners of the saturation).
//! - [`Method::Robust`]: the structured fit with a feedback delay (P4) where the data fix one: the
//!   sharp minimum of the lag scan ([`lag_scan`], [`DelayEvidence`]). On smooth loci a delayed
//!   linear feedback fits the ZMP as well as an undelayed one with other gains, and then no delay is
//!   fitted and [`assess`] labels the gains effective.
//! - [`Method::KMeans`]: the clustering alternative of the journal successor: each sample goes to the
//!   mode whose model predicts its ZMP best, then the modes are refitted.
//! - [`Method::Em`]: a mixture of three regressions with Gaussian residuals fitted by expectation
//!   maximisation (soft labels).
//!
//! ## References
//! Kaneta, Murai, Sugihara (the paper); T. Sugihara, D. Kaneta, N. Murai, Frontiers in Robotics and
//! AI 8:729575 (2022) (the K-means and EM fits); `../shared/notes/science.md` section 3.

mod assess;
mod bootstrap;
mod diagnostics;
pub mod lsq;
mod recursive;

pub use assess::{Assessment, Param, Status, Verdict, Warning, assess};
pub use bootstrap::{
    Interval, Z_975, bootstrap, interval, percentile_interval, stratum_size, student_t_975,
};
pub use diagnostics::{
    DelayEvidence, Diagnostics, EXCLUDE_T, LagPoint, LociCrossings, SCAN_FLOOR_M, SHARP_MINIMUM,
    SPLIT_TOLERANCE, delay_evidence, diagnose, lag_scan, lag_scan_rms, lag_split_spread,
    leave_one_trial_out, region_of,
};
pub use recursive::{RecursiveEstimate, RecursiveEstimator};

use crate::model::{GRAVITY_M_S2, Mode};
use crate::protocol::Motion;
use lsq::Normal;
use std::borrow::Borrow;

/// One processed sample (lab frame along the lateral axis, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IdSample {
    /// Lateral COM position (m).
    pub x_m: f64,
    /// Lateral COM velocity (m/s).
    pub xd_m_s: f64,
    /// Lateral COM acceleration (m/s²).
    pub xdd_m_s2: f64,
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
        xdd_m_s2: f64,
        zmp_m: f64,
        z_m: f64,
        zdd_m_s2: f64,
        omega2_phys: f64,
    ) -> Self {
        Self {
            x_m,
            xd_m_s,
            xdd_m_s2,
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
pub enum Method {
    /// The paper's labelling by motion type.
    Paper,
    /// Active-set fit (default).
    Structured,
    /// Structured with per-trial references and a feedback delay.
    Robust,
    /// Hard clustering by the best-predicting mode.
    KMeans,
    /// Mixture of regressions by expectation maximisation.
    Em,
}

impl Method {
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
            zmp_min_m: f.zmp_min_m,
            zmp_max_m: f.zmp_max_m,
            k1: f.k1,
            k2: f.k2,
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
    /// $\omega$ (1/s): fitted, or the root of the mean per-sample $\omega^2$.
    pub omega: f64,
    /// Lower support limit (m, lab frame).
    pub zmp_min_m: f64,
    /// Upper support limit (m, lab frame).
    pub zmp_max_m: f64,
    /// Position gain.
    pub k1: f64,
    /// Velocity gain (s).
    pub k2: f64,
    /// Reference position (m, lab frame): the session's, or the mean of the trials'.
    pub reference_m: f64,
    /// Controller intercept $c_j = (1 - k_1)\,{}^d x_j$ per trial (m).
    pub intercepts_m: Vec<f64>,
    /// Which trials' intercepts the mean reference rests on: 1 for a trial with an intercept of its
    /// own, 0 for the trials too short for one (they share an intercept); all 1 where none has its
    /// own.
    pub reference_weights: Vec<f64>,
    /// Feedback delay (s).
    pub delay_s: f64,
    /// Mode of each sample of each trial (`None` where a delay leaves no earlier state).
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
        if (1.0 - self.k1).abs() < 1e-9 {
            self.reference_m
        } else {
            self.intercepts_m[j] / (1.0 - self.k1)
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
        self.zmp_min_m - self.reference_m
    }
    /// Upper limit relative to the reference.
    pub fn zmp_max_rel_m(&self) -> f64 {
        self.zmp_max_m - self.reference_m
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
        Some(self.intercepts_m[j] + self.k1 * s.x_m + self.k2 * s.xd_m_s)
    }
    /// The predicted ZMP of sample `i` of trial `j`.
    pub fn predicted_zmp<T: Borrow<IdTrial>>(
        &self,
        trials: &[T],
        j: usize,
        i: usize,
    ) -> Option<f64> {
        self.command(trials, j, i)
            .map(|c| c.clamp(self.zmp_min_m, self.zmp_max_m))
    }
}

pub(crate) fn mode_index(m: Mode) -> usize {
    match m {
        Mode::S1 => 0,
        Mode::S2 => 1,
        Mode::S3 => 2,
    }
}

/// The per-sample $\omega^2$ of a fit's plant.
pub fn omega2_of(mode: OmegaMode, omega: f64, s: &IdSample) -> f64 {
    match mode {
        OmegaMode::Fit => omega * omega,
        OmegaMode::Physical | OmegaMode::Auto => s.omega2_phys,
        OmegaMode::Varying => s.omega2_kin,
    }
}

/// $\omega$ of the plant: least squares of $\ddot x$ on $x - x_Z$ ([`OmegaMode::Fit`]) or the root
/// of the mean per-sample value.
pub fn plant_omega<T: Borrow<IdTrial>>(trials: &[T], mode: OmegaMode) -> Result<f64, IdError> {
    let trials: Vec<&IdTrial> = trials.iter().map(Borrow::borrow).collect();
    let mode = mode.resolve(&trials);
    let all = trials
        .iter()
        .flat_map(|t| &t.samples)
        .filter(|s| s.fit_weight > 0.0);
    let w2 = match mode {
        OmegaMode::Fit => {
            let mut n = Normal::<1>::default();
            for s in all {
                n.add([s.x_m - s.zmp_m], s.xdd_m_s2, s.fit_weight);
            }
            n.solve().ok_or_else(|| {
                IdError::Singular("the COM never leaves the ZMP: omega cannot be fitted".into())
            })?[0]
        }
        OmegaMode::Physical | OmegaMode::Varying | OmegaMode::Auto => {
            let (mut sum, mut n) = (0.0, 0usize);
            for s in all {
                let v = if mode == OmegaMode::Physical {
                    s.omega2_phys
                } else {
                    s.omega2_kin
                };
                if v.is_finite() {
                    sum += v;
                    n += 1;
                }
            }
            if n == 0 {
                return Err(IdError::TooLittle(format!(
                    "no finite {} omega^2 samples",
                    mode.label()
                )));
            }
            sum / n as f64
        }
    };
    if w2 > 0.0 && w2.is_finite() {
        return Ok(w2.sqrt());
    }
    // Why: too little excursion of the COM from the ZMP (quiet standing), or a plant that pulls
    // the COM towards the ZMP, which points to a wrong axis or sign.
    let (mut sum, mut n) = (0.0, 0usize);
    for s in trials
        .iter()
        .flat_map(|t| &t.samples)
        .filter(|s| s.fit_weight > 0.0)
    {
        sum += (s.x_m - s.zmp_m).powi(2);
        n += 1;
    }
    let rms_mm = 1e3 * (sum / n.max(1) as f64).sqrt();
    Err(IdError::Singular(if rms_mm < 10.0 {
        format!(
            "omega^2 fitted as {w2:.3}: the COM stays within {rms_mm:.1} mm (RMS) of the ZMP, too little to fit omega (quiet standing?); use --omega physical"
        )
    } else {
        format!(
            "omega^2 fitted as {w2:.3} although the COM moves {rms_mm:.0} mm (RMS) from the ZMP: the plant pulls the COM towards the ZMP, so the lateral axis or the ZMP's sign is likely wrong (check [axes] in the session)"
        )
    }))
}

/// $\omega$ fitted separately where the COM moves away from the ZMP ($\dot x (x - x_Z) > 0$) and
/// towards it: the paper's closing hypothesis of direction-dependent asymptotes.
pub fn omega_by_direction<T: Borrow<IdTrial>>(trials: &[T]) -> Option<(f64, f64)> {
    let trials: Vec<&IdTrial> = trials.iter().map(Borrow::borrow).collect();
    let (mut out, mut inward) = (Normal::<1>::default(), Normal::<1>::default());
    for s in trials
        .iter()
        .flat_map(|t| &t.samples)
        .filter(|s| s.fit_weight > 0.0)
    {
        let d = s.x_m - s.zmp_m;
        if s.xd_m_s * d > 0.0 {
            out.add([d], s.xdd_m_s2, 1.0);
        } else {
            inward.add([d], s.xdd_m_s2, 1.0);
        }
    }
    let a = out.solve()?[0];
    let b = inward.solve()?[0];
    (a > 0.0 && b > 0.0).then(|| (a.sqrt(), b.sqrt()))
}

/// The controller part of a fit.
#[derive(Debug, Clone, PartialEq)]
struct ControllerFit {
    zmin: f64,
    zmax: f64,
    k1: f64,
    k2: f64,
    intercepts: Vec<f64>,
    /// Which intercepts speak for the subject's reference: 1 for a trial's own, 0 for the shared
    /// one of trials too short for their own (all 1 where every trial shares it).
    reference_weights: Vec<f64>,
    labels: Vec<Vec<Option<Mode>>>,
    iterations: usize,
    converged: bool,
    warnings: Vec<Warning>,
    eiv_shift: [f64; 2],
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    let k = ((v.len() - 1) as f64 * p).round() as usize;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// How the labelling loop assigns samples to modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Labeler {
    Partition,
    Residual,
    Em,
}

/// The weighted median of (value, weight) pairs; `None` when the weights sum to (nearly) 0. The
/// limits are medians, not means, of their mode's ZMP: where labels lead the real saturation (a
/// feedback delay, a ZMP lag) the first samples of a plateau still rise towards it, and a mean
/// follows them inwards (2.5 mm at 180 ms + 30 ms lag), a median does not.
fn weighted_median(v: &mut [(f64, f64)]) -> Option<f64> {
    let total: f64 = v.iter().map(|p| p.1).sum();
    if total <= 1e-9 {
        return None;
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut acc = 0.0;
    for p in v.iter() {
        acc += p.1;
        if acc >= 0.5 * total {
            return Some(p.0);
        }
    }
    v.last().map(|p| p.0)
}

/// The result of one M-step.
#[derive(Debug, Clone, PartialEq)]
struct MStep {
    zmin: f64,
    zmax: f64,
    k1: f64,
    k2: f64,
    intercepts: Vec<f64>,
    /// As [`ControllerFit`]'s.
    reference_weights: Vec<f64>,
    warnings: Vec<Warning>,
    /// Gains with the errors-in-variables correction minus without it.
    eiv_shift: [f64; 2],
}

/// Weighted M-step: limits as weighted mean ZMPs, gains by weighted least squares with shared or
/// per-trial intercepts (within-trial transformation). `w[j][i]` are the weights of (S1, S2, S3).
#[allow(clippy::type_complexity)]
fn m_step(
    trials: &[&IdTrial],
    delay: &[usize],
    w: &[Vec<[f64; 3]>],
    per_trial: bool,
    prev: Option<(f64, f64)>,
) -> Result<MStep, IdError> {
    let mut warnings = Vec::new();
    // The saturated modes' ZMP levels with their weights: each limit is their weighted median.
    let (mut up, mut down): (Vec<(f64, f64)>, Vec<(f64, f64)>) = (Vec::new(), Vec::new());
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    // Per-trial weighted means of (x, xd, zmp) over S2, and the pooled ones.
    let mut means = vec![[0.0; 4]; trials.len()];
    for (j, t) in trials.iter().enumerate() {
        for (i, s) in t.samples.iter().enumerate().skip(delay[j]) {
            let ww = w[j][i];
            let p = &t.samples[i - delay[j]];
            if ww[0] > 0.0 {
                up.push((s.zmp_level_m, ww[0]));
            }
            if ww[2] > 0.0 {
                down.push((s.zmp_level_m, ww[2]));
            }
            zlo = zlo.min(s.zmp_m);
            zhi = zhi.max(s.zmp_m);
            let m = &mut means[j];
            m[0] += ww[1] * p.x_m;
            m[1] += ww[1] * p.xd_m_s;
            m[2] += ww[1] * s.zmp_m;
            m[3] += ww[1];
        }
    }
    let add = |a: [f64; 4], m: &[f64; 4]| [a[0] + m[0], a[1] + m[1], a[2] + m[2], a[3] + m[3]];
    let pooled = means.iter().fold([0.0; 4], add);
    if pooled[3] < 10.0 {
        return Err(IdError::TooLittle(format!(
            "only {:.0} samples in the linear mode S2: the gains cannot be fitted",
            pooled[3]
        )));
    }
    // A trial gets its own intercept where it has enough linear-mode samples to fix it; the others
    // share one, fitted on them alone (a dummy-variable regression, by centring).
    let own: Vec<bool> = trials
        .iter()
        .zip(&means)
        .map(|(t, m)| per_trial && m[3] * t.dt_s >= MIN_OWN_INTERCEPT_S)
        .collect();
    let rest = means
        .iter()
        .zip(&own)
        .filter(|(_, o)| !**o)
        .fold([0.0; 4], |a, (m, _)| add(a, m));
    let centre = |m: &[f64; 4]| [m[0] / m[3], m[1] / m[3], m[2] / m[3]];
    let pc = if rest[3] > 1e-9 {
        centre(&rest)
    } else {
        centre(&pooled)
    };
    let mut n = Normal::<2>::default();
    let mut eiv = [0.0; 2];
    for (j, t) in trials.iter().enumerate() {
        let c = if own[j] { centre(&means[j]) } else { pc };
        for (i, s) in t.samples.iter().enumerate().skip(delay[j]) {
            let ww = w[j][i][1];
            if ww > 0.0 {
                let p = &t.samples[i - delay[j]];
                n.add([p.x_m - c[0], p.xd_m_s - c[1]], s.zmp_m - c[2], ww);
            }
        }
        // Errors in variables: the noise in the regressors inflates their sums of squares.
        eiv[0] += means[j][3] * t.state_noise_var[0];
        eiv[1] += means[j][3] * t.state_noise_var[1];
    }
    let plain = n.solve();
    n.xtx[0][0] -= eiv[0];
    n.xtx[1][1] -= eiv[1];
    let [k1, k2] = n.solve().ok_or_else(|| {
        IdError::Singular(
            "the linear-mode samples do not excite position and velocity independently: k1, k2 cannot be separated".into(),
        )
    })?;
    let pooled_c = pc[2] - k1 * pc[0] - k2 * pc[1];
    let intercepts: Vec<f64> = means
        .iter()
        .zip(&own)
        .map(|(m, own)| {
            if *own {
                let c = centre(m);
                c[2] - k1 * c[0] - k2 * c[1]
            } else {
                pooled_c
            }
        })
        .collect();
    let zmax = if let Some(v) = weighted_median(&mut up) {
        v
    } else {
        warnings.push(Warning::new(
            "limit_not_reached",
            &[Param::ZmpMax],
            Status::NotIdentifiable,
            format!(
                "no fitted sample is saturated at the upper limit: the ZMP reached [{zlo:.4}, {zhi:.4}] m (lab), the limit lies at or beyond {zhi:.4} m; the value given only keeps the labelling consistent, it is no measurement"
            ),
        ));
        prev.map_or(zhi, |p| p.1.max(zhi))
    };
    let zmin = if let Some(v) = weighted_median(&mut down) {
        v
    } else {
        warnings.push(Warning::new(
            "limit_not_reached",
            &[Param::ZmpMin],
            Status::NotIdentifiable,
            format!(
                "no fitted sample is saturated at the lower limit: the ZMP reached [{zlo:.4}, {zhi:.4}] m (lab), the limit lies at or below {zlo:.4} m; the value given only keeps the labelling consistent, it is no measurement"
            ),
        ));
        prev.map_or(zlo, |p| p.0.min(zlo))
    };
    // The shared intercept rests on the few linear-mode samples of the short trials; counted once
    // per trial in the mean reference it outweighed the trials' own (2.3 mm off over 40 trials with
    // a 8 mm reference spread, 16 of them sharing).
    let reference_weights: Vec<f64> = if own.iter().any(|o| *o) {
        own.iter().map(|o| f64::from(u8::from(*o))).collect()
    } else {
        vec![1.0; trials.len()]
    };
    Ok(MStep {
        zmin,
        zmax,
        k1,
        k2,
        intercepts,
        reference_weights,
        warnings,
        eiv_shift: plain.map_or([0.0; 2], |[a, b]| [k1 - a, k2 - b]),
    })
}

/// Flag each controller parameter of the paper's method that differs from the structured fit's by
/// more than 2 mm (limits) or 2 % (gains).
fn paper_vs_structured(paper: &ControllerFit, st: &ControllerFit, w: &mut Vec<Warning>) {
    let pairs = [
        (
            Param::ZmpMin,
            paper.zmin,
            st.zmin,
            (paper.zmin - st.zmin).abs() > 0.002,
        ),
        (
            Param::ZmpMax,
            paper.zmax,
            st.zmax,
            (paper.zmax - st.zmax).abs() > 0.002,
        ),
        (
            Param::K1,
            paper.k1,
            st.k1,
            (paper.k1 - st.k1).abs() > 0.02 * st.k1.abs(),
        ),
        (
            Param::K2,
            paper.k2,
            st.k2,
            (paper.k2 - st.k2).abs() > 0.02 * st.k2.abs(),
        ),
    ];
    for (p, a, b, off) in pairs {
        if off {
            w.push(Warning::new(
                "paper_labels_biased",
                &[p],
                Status::PoorlyDetermined,
                format!(
                    "the paper's method (labels by trial type) gives {} = {a:.4}, the structured fit of the same trials {b:.4} (limits in the lab frame): labelling by trial type mixes the modes where a stable locus starts saturated or a fall is still reaching its plateau; use --method structured for the subject's value",
                    p.key()
                ),
            ));
        }
    }
}

/// The longest lag the lag scan tries for a method without a delay (s).
pub const LAG_SCAN_MAX_S: f64 = 0.3;

/// A ZMP range (2nd to 98th percentile, m) below this is quiet standing: no saturation to find.
const QUIET_ZMP_RANGE_M: f64 = 0.04;

/// Linear-mode time a trial needs for an intercept (reference) of its own (s, fitted samples).
const MIN_OWN_INTERCEPT_S: f64 = 0.3;

/// Hard weights from labels, zero within `guard` samples of a label change.
fn guarded_weights(labels: &[Option<Mode>], guard: usize) -> Vec<[f64; 3]> {
    let n = labels.len();
    let mut w = vec![[0.0; 3]; n];
    // Distance to the nearest change, by two sweeps.
    let mut since = vec![usize::MAX; n];
    let mut last: Option<usize> = None;
    for i in 0..n {
        if i > 0 && labels[i] != labels[i - 1] {
            last = Some(i);
        }
        if let Some(l) = last {
            since[i] = i - l;
        }
    }
    let mut next: Option<usize> = None;
    for i in (0..n).rev() {
        if i + 1 < n && labels[i] != labels[i + 1] {
            next = Some(i + 1);
        }
        let until = next.map_or(usize::MAX, |k| k - 1 - i);
        let d = since[i].min(until);
        if let Some(m) = labels[i] {
            if d >= guard {
                w[i][mode_index(m)] = 1.0;
            }
        }
    }
    w
}

fn label_partition(c: f64, zmin: f64, zmax: f64) -> Mode {
    if c >= zmax {
        Mode::S1
    } else if c <= zmin {
        Mode::S3
    } else {
        Mode::S2
    }
}

/// The labelling loop shared by the structured, robust, k-means and EM fits.
fn fit_controller(
    trials: &[&IdTrial],
    delay_s: f64,
    per_trial: bool,
    labeler: Labeler,
    opts: &Options,
) -> Result<ControllerFit, IdError> {
    let delay: Vec<usize> = trials
        .iter()
        .map(|t| (delay_s / t.dt_s).round() as usize)
        .collect();
    let guard: Vec<usize> = trials
        .iter()
        .map(|t| (opts.guard_s / t.dt_s).round() as usize)
        .collect();
    let n_fit: usize = trials
        .iter()
        .map(|t| t.samples.iter().filter(|s| s.fit_weight > 0.0).count())
        .sum();
    if n_fit < 20 {
        return Err(IdError::TooLittle(format!(
            "{n_fit} samples in {} trials: too few to identify",
            trials.len()
        )));
    }
    let (mut zmin, mut zmax, mut k1, mut k2, mut intercepts, r) = match &opts.start {
        // A warm start (the bootstrap's, from the fit of all trials): the loop below still
        // relabels and refits until the labels settle.
        Some(st) => (
            st.zmp_min_m,
            st.zmp_max_m,
            st.k1,
            st.k2,
            vec![st.intercept_m; trials.len()],
            st.zmp_max_m - st.zmp_min_m,
        ),
        None => {
            // The limits start from every sample that may fix one (a short fall's plateau lies in
            // the level guards only), the gains from the fitted ones.
            let mut zmps: Vec<f64> = trials
                .iter()
                .flat_map(|t| {
                    t.samples
                        .iter()
                        .filter(|s| s.fit_weight > 0.0 || s.level_weight > 0.0)
                        .map(|s| s.zmp_m)
                })
                .collect();
            let mut fitted: Vec<f64> = trials
                .iter()
                .flat_map(|t| {
                    t.samples
                        .iter()
                        .filter(|s| s.fit_weight > 0.0)
                        .map(|s| s.zmp_m)
                })
                .collect();
            let mut lo = percentile(&mut zmps, 0.02);
            let mut hi = percentile(&mut zmps, 0.98);
            if hi - lo < QUIET_ZMP_RANGE_M {
                // Quiet standing: the ZMP never nears the support's edges; start with every
                // sample linear (the limits are then reported as not reached).
                let (a, b) = zmps
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
                        (a.min(z), b.max(z))
                    });
                lo = a - QUIET_ZMP_RANGE_M;
                hi = b + QUIET_ZMP_RANGE_M;
            }
            let r = hi - lo;
            // Start: the gains from the middle of the ZMP range, all samples there linear; where
            // under a tenth of the fitted samples lie there (the ZMP's range is lopsided), from
            // its middle half instead.
            let (mut band_lo, mut band_hi) = (lo + 0.25 * r, hi - 0.25 * r);
            let inside = fitted
                .iter()
                .filter(|z| **z > band_lo && **z < band_hi)
                .count();
            if inside * 10 < fitted.len() {
                band_lo = percentile(&mut fitted, 0.25);
                band_hi = percentile(&mut fitted, 0.75);
            }
            let w0: Vec<Vec<[f64; 3]>> = trials
                .iter()
                .enumerate()
                .map(|(j, t)| {
                    t.samples
                        .iter()
                        .enumerate()
                        .map(|(i, s)| {
                            let mid = s.zmp_m >= band_lo && s.zmp_m <= band_hi;
                            [
                                0.0,
                                if i >= delay[j] && mid {
                                    s.fit_weight
                                } else {
                                    0.0
                                },
                                0.0,
                            ]
                        })
                        .collect()
                })
                .collect();
            let m = m_step(trials, &delay, &w0, per_trial, None)?;
            (lo, hi, m.k1, m.k2, m.intercepts, r)
        }
    };
    let mut w: Vec<Vec<[f64; 3]>>;
    let mut labels: Vec<Vec<Option<Mode>>> = Vec::new();
    let mut warnings = Vec::new();
    let mut reference_weights = vec![1.0; trials.len()];
    let mut eiv_shift = [0.0; 2];
    let mut converged = false;
    let mut iterations = 0;
    // EM state: mixing weights and residual variances of (S1, S2, S3).
    let mut pi: [f64; 3] = [0.25, 0.5, 0.25];
    let mut var = [(0.01 * r).powi(2).max(1e-10); 3];
    let mut last_ll = f64::NEG_INFINITY;
    while iterations < opts.max_iterations {
        iterations += 1;
        let mut new_labels = Vec::with_capacity(trials.len());
        let mut new_w = Vec::with_capacity(trials.len());
        let mut ll = 0.0;
        for (j, t) in trials.iter().enumerate() {
            let mut lab = Vec::with_capacity(t.samples.len());
            let mut ws = Vec::with_capacity(t.samples.len());
            for (i, s) in t.samples.iter().enumerate() {
                if i < delay[j] {
                    lab.push(None);
                    ws.push([0.0; 3]);
                    continue;
                }
                let p = &t.samples[i - delay[j]];
                let cmd = intercepts[j] + k1 * p.x_m + k2 * p.xd_m_s;
                let res = [s.zmp_m - zmax, s.zmp_m - cmd, s.zmp_m - zmin];
                let m = match labeler {
                    Labeler::Partition => label_partition(cmd, zmin, zmax),
                    Labeler::Residual | Labeler::Em => {
                        let k = (0..3)
                            .min_by(|&a, &b| {
                                let (ra, rb) = if labeler == Labeler::Em {
                                    (
                                        res[a].powi(2) / var[a] + var[a].ln() - 2.0 * pi[a].ln(),
                                        res[b].powi(2) / var[b] + var[b].ln() - 2.0 * pi[b].ln(),
                                    )
                                } else {
                                    (res[a].abs(), res[b].abs())
                                };
                                ra.total_cmp(&rb)
                            })
                            .unwrap_or(1);
                        [Mode::S1, Mode::S2, Mode::S3][k]
                    }
                };
                lab.push(Some(m));
                if labeler == Labeler::Em {
                    let dens: Vec<f64> = (0..3)
                        .map(|k| {
                            pi[k] * (-0.5 * res[k].powi(2) / var[k]).exp()
                                / (2.0 * std::f64::consts::PI * var[k]).sqrt()
                        })
                        .collect();
                    let tot: f64 = dens.iter().sum::<f64>().max(1e-300);
                    ll += tot.ln();
                    ws.push([dens[0] / tot, dens[1] / tot, dens[2] / tot]);
                }
            }
            if labeler != Labeler::Em {
                ws = guarded_weights(&lab, guard[j]);
            }
            for (w, s) in ws.iter_mut().zip(&t.samples) {
                w[0] *= s.level_weight;
                w[1] *= s.fit_weight;
                w[2] *= s.level_weight;
            }
            new_labels.push(lab);
            new_w.push(ws);
        }
        let same = new_labels == labels;
        labels = new_labels;
        w = new_w;
        if labeler == Labeler::Em {
            // Residual variances and mixing weights from the responsibilities.
            let mut sw = [0.0; 3];
            let mut sr = [0.0; 3];
            for (j, t) in trials.iter().enumerate() {
                for (i, s) in t.samples.iter().enumerate().skip(delay[j]) {
                    let p = &t.samples[i - delay[j]];
                    let cmd = intercepts[j] + k1 * p.x_m + k2 * p.xd_m_s;
                    let res = [s.zmp_m - zmax, s.zmp_m - cmd, s.zmp_m - zmin];
                    for k in 0..3 {
                        sw[k] += w[j][i][k];
                        sr[k] += w[j][i][k] * res[k] * res[k];
                    }
                }
            }
            let total: f64 = sw.iter().sum();
            for k in 0..3 {
                pi[k] = (sw[k] / total).max(1e-6);
                var[k] = (sr[k] / sw[k].max(1e-12)).max(1e-12);
            }
            let done = (ll - last_ll).abs() <= 1e-9 * ll.abs().max(1.0);
            last_ll = ll;
            if done {
                converged = true;
                break;
            }
        } else if same {
            converged = true;
            break;
        }
        let m = m_step(trials, &delay, &w, per_trial, Some((zmin, zmax)))?;
        zmin = m.zmin;
        zmax = m.zmax;
        k1 = m.k1;
        k2 = m.k2;
        intercepts = m.intercepts;
        reference_weights = m.reference_weights;
        warnings = m.warnings;
        eiv_shift = m.eiv_shift;
    }
    if !converged {
        warnings.push(Warning::new(
            "labels_not_settled",
            &Param::CONTROLLER,
            Status::PoorlyDetermined,
            format!(
                "the mode labels did not settle in {} iterations: the fit may sit between two labellings",
                opts.max_iterations
            ),
        ));
    }
    Ok(ControllerFit {
        zmin,
        zmax,
        k1,
        k2,
        intercepts,
        reference_weights,
        labels,
        iterations,
        converged,
        warnings,
        eiv_shift,
    })
}

/// The paper's design (Tables II and III): regressions of $\ddot x$ with samples labelled by motion
/// type.
fn fit_paper(trials: &[&IdTrial], omega: f64) -> Result<ControllerFit, IdError> {
    let w2 = omega * omega;
    let (mut up, mut nu, mut down, mut nd) = (0.0, 0usize, 0.0, 0usize);
    let mut gains = Normal::<3>::default();
    // Centre the regressors of the gains for conditioning.
    let lin: Vec<&IdSample> = trials
        .iter()
        .filter(|t| matches!(t.motion, Motion::A | Motion::D))
        .flat_map(|t| &t.samples)
        .filter(|s| s.fit_weight > 0.0)
        .collect();
    if lin.len() < 10 {
        return Err(IdError::TooLittle(
            "the paper's method needs (a) or (d) trials for the gains".into(),
        ));
    }
    let mx = lin.iter().map(|s| s.x_m).sum::<f64>() / lin.len() as f64;
    for s in &lin {
        gains.add([1.0, s.x_m - mx, s.xd_m_s], s.xdd_m_s2, 1.0);
    }
    let mut labels = Vec::with_capacity(trials.len());
    for t in trials {
        let fall = matches!(t.motion, Motion::C | Motion::E);
        // A fall's direction: where it ends relative to where it starts.
        let towards_max = t.side() < 0;
        labels.push(
            t.samples
                .iter()
                .map(|s| {
                    if fall && s.fit_weight > 0.0 {
                        // xdd = w^2 (x - limit): the limit is x - xdd / w^2, averaged.
                        let l = s.x_m - s.xdd_m_s2 / w2;
                        if towards_max {
                            up += l;
                            nu += 1;
                            Some(Mode::S1)
                        } else {
                            down += l;
                            nd += 1;
                            Some(Mode::S3)
                        }
                    } else if fall {
                        Some(if towards_max { Mode::S1 } else { Mode::S3 })
                    } else {
                        Some(Mode::S2)
                    }
                })
                .collect(),
        );
    }
    if nu == 0 || nd == 0 {
        return Err(IdError::TooLittle(
            "the paper's method needs (c) or (e) falls to both sides for the limits".into(),
        ));
    }
    let [a, b, c] = gains
        .solve()
        .ok_or_else(|| IdError::Singular("(a)(d) samples do not separate k1 and k2".into()))?;
    // xdd = -w^2 (k1 - 1) (x - dx) - w^2 k2 xd = a + b (x - mx) + c xd.
    let k1 = 1.0 - b / w2;
    let k2 = -c / w2;
    let dx = if (k1 - 1.0).abs() > 1e-9 {
        mx + a / (w2 * (k1 - 1.0))
    } else {
        mx
    };
    Ok(ControllerFit {
        zmin: down / nd as f64,
        zmax: up / nu as f64,
        k1,
        k2,
        intercepts: vec![(1.0 - k1) * dx; trials.len()],
        reference_weights: vec![1.0; trials.len()],
        labels,
        iterations: 1,
        converged: true,
        warnings: Vec::new(),
        eiv_shift: [0.0; 2],
    })
}

/// Identify the controller of a set of trials (one condition).
pub fn identify<T: Borrow<IdTrial>>(trials: &[T], opts: &Options) -> Result<Fit, IdError> {
    let trials: Vec<&IdTrial> = trials.iter().map(Borrow::borrow).collect();
    if trials.is_empty() {
        return Err(IdError::TooLittle("no trials to identify".into()));
    }
    let omega_mode = opts.omega.resolve(&trials);
    let omega = plant_omega(&trials, omega_mode)?;
    // Robust: the delay is the lag scan's sharp minimum on the undelayed fit (up to the largest of
    // `delays_s`; one value in `delays_s` fixes the delay). Elsewhere none: assess() then labels
    // the gains effective and the delay not identifiable.
    let (delay, evidence) = match (opts.method, opts.delays_s.as_slice()) {
        (Method::Robust, [only]) => (*only, None),
        (Method::Robust, many) if !many.is_empty() => {
            let max_lag = many.iter().copied().fold(0.0, f64::max);
            let o = Options {
                delays_s: vec![0.0],
                ..opts.clone()
            };
            let f0 = identify(&trials, &o)?;
            let ev = delay_evidence(&lag_scan(&trials, &f0, max_lag));
            (ev.filter(|e| e.determined()).map_or(0.0, |e| e.lag_s), ev)
        }
        _ => (0.0, None),
    };
    let mut fit = {
        let c = match opts.method {
            Method::Paper => fit_paper(&trials, omega)?,
            Method::Structured => fit_controller(&trials, 0.0, true, Labeler::Partition, opts)?,
            Method::Robust => fit_controller(&trials, delay, true, Labeler::Partition, opts)?,
            Method::KMeans => fit_controller(&trials, 0.0, true, Labeler::Residual, opts)?,
            Method::Em => fit_controller(&trials, 0.0, true, Labeler::Em, opts)?,
        };
        if !(c.zmin < c.zmax && c.k1.is_finite() && c.k2.is_finite()) {
            return Err(IdError::Singular(format!(
                "the {} fit ended with limits [{:.4}, {:.4}] m and gains k1 = {:.3}, k2 = {:.3}: its modes are not separated by these data (try --method structured)",
                opts.method.label(),
                c.zmin,
                c.zmax,
                c.k1,
                c.k2
            )));
        }
        let weight: f64 = c.reference_weights.iter().sum();
        let mean_c = c
            .intercepts
            .iter()
            .zip(&c.reference_weights)
            .map(|(c, w)| c * w)
            .sum::<f64>()
            / weight.max(1e-12);
        let reference_m = if (1.0 - c.k1).abs() > 1e-9 {
            mean_c / (1.0 - c.k1)
        } else {
            f64::NAN
        };
        let mut warnings = c.warnings.clone();
        // The paper's method labels samples by trial type and averages each mode: it reproduces the
        // paper's tables, and it is biased wherever a stable locus starts saturated or a fall is
        // still reaching its plateau. Checked against the structured fit of the same trials (not
        // in the bootstrap's replicates, whose warnings are not used).
        if opts.method == Method::Paper && opts.start.is_none() {
            if let Ok(st) = fit_controller(&trials, 0.0, true, Labeler::Partition, opts) {
                paper_vs_structured(&c, &st, &mut warnings);
            }
        }
        if !reference_m.is_finite() {
            warnings.push(Warning::new(
                "reference_not_identifiable",
                &[Param::Reference],
                Status::NotIdentifiable,
                "k1 = 1: the reference position is not identifiable",
            ));
        }
        Fit {
            method: opts.method,
            omega_mode,
            omega,
            zmp_min_m: c.zmin,
            zmp_max_m: c.zmax,
            k1: c.k1,
            k2: c.k2,
            reference_m,
            intercepts_m: c.intercepts,
            reference_weights: c.reference_weights,
            delay_s: delay,
            labels: c.labels,
            iterations: c.iterations,
            converged: c.converged,
            omega_by_direction: (omega_mode == OmegaMode::Fit)
                .then(|| omega_by_direction(&trials))
                .flatten(),
            warnings,
            delay_evidence: evidence,
            eiv_shift: c.eiv_shift,
            lag_split_spread: [0.0; 2],
        }
    };
    if fit.delay_s > 0.0 {
        let max_lag = opts.delays_s.iter().copied().fold(fit.delay_s, f64::max);
        fit.lag_split_spread =
            lag_split_spread(&trials, &fit, max_lag, [fit.k1, fit.k2]).unwrap_or([0.0; 2]);
    }
    let [n1, _, n3] = fit.samples_per_mode(&trials);
    for (n, edge, param) in [
        (n1, "upper (S1)", Param::ZmpMax),
        (n3, "lower (S3)", Param::ZmpMin),
    ] {
        // None at all is `limit_not_reached`: from the M-step where no sample weighs on the limit,
        // here where soft weights (EM) gave it a level but no sample is labelled saturated.
        let flagged = fit
            .warnings
            .iter()
            .any(|w| w.code == "limit_not_reached" && w.parameters.contains(&param));
        if n == 0 && !flagged {
            fit.warnings.push(Warning::new(
                "limit_not_reached",
                &[param],
                Status::NotIdentifiable,
                format!(
                    "no sample is labelled saturated at the {edge} limit: the value given comes from the {} method's soft weights alone, it is no measurement",
                    fit.method.label()
                ),
            ));
        }
        if n > 0 && n < 50 {
            fit.warnings.push(Warning::new(
                "few_saturated_samples",
                &[param],
                Status::PoorlyDetermined,
                format!(
                    "only {n} samples saturated at the {edge} limit: that limit is poorly determined"
                ),
            ));
        }
    }
    Ok(fit)
}

#[cfg(test)]
mod tests;
