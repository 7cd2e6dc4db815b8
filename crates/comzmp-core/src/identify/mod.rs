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
//! mass ([`IdSample::plant_accel_m_s2`]), filtered like the state and the ZMP, so that the plant relation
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
mod controller;
mod delay_checks;
mod diagnostics;
mod em;
mod em_hard;
mod lag_scan;
pub mod lsq;
mod omega;
mod recursive;
mod refit;
mod residual_map;
mod sums;
mod types;

pub use assess::{Assessment, FitSums, Param, Status, Verdict, Warning, assess, assess_summed};
pub use bootstrap::{
    Interval, Resampling, Z_975, bootstrap, bootstrap_from, interval, percentile_interval,
    stratum_size, student_t_975,
};
pub use diagnostics::{
    Diagnostics, LociCrossings, PlantCorrelations, TrialRegion, diagnose, diagnose_summed,
    leave_one_trial_out, region_of,
};
pub use lag_scan::{
    DelayEvidence, EXCLUDE_T, LagPoint, SCAN_FLOOR_M, SHARP_MINIMUM, SPLIT_TOLERANCE,
    delay_evidence, lag_scan, lag_scan_rms, lag_split_spread,
};
pub use omega::{omega_by_direction, omega2_of, plant_omega};
pub use recursive::{RecursiveEstimate, RecursiveEstimator};
pub use residual_map::{ResidualMap, residual_map};
use sums::TrialSums;
pub use sums::{SummedTrial, identify_summed};
pub use types::*;

use controller::*;
use em::*;

use crate::model::{ControllerParams, GRAVITY_M_S2, Mode};
use crate::protocol::Motion;
use lsq::Normal;
use std::borrow::Borrow;

/// Identify the controller of a set of trials (one condition).
pub fn identify<T: Borrow<IdTrial>>(trials: &[T], opts: &Options) -> Result<Fit, IdError> {
    let trials: Vec<&IdTrial> = trials.iter().map(Borrow::borrow).collect();
    // One pass over the samples: omega's sums and the labelling loop's start, trial by trial.
    let keep = sums::needs_zmps(opts);
    let sums: Vec<TrialSums> = trials.iter().map(|t| TrialSums::gather(t, keep)).collect();
    let sums: Vec<&TrialSums> = sums.iter().collect();
    identify_with(&trials, &sums, opts)
}

/// [`identify`] of `trials` with their first pass's sums (`sums[j]` of `trials[j]`, its ZMPs kept
/// where [`sums::needs_zmps`]).
fn identify_with(trials: &[&IdTrial], sums: &[&TrialSums], opts: &Options) -> Result<Fit, IdError> {
    if trials.is_empty() {
        return Err(IdError::TooLittle("no trials to identify".into()));
    }
    let omega_parts: Vec<(&omega::OmegaStats, f64)> =
        sums.iter().map(|s| (&s.omega, 1.0)).collect();
    let omega_mode = omega::resolve_of(opts.omega, &omega_parts);
    let omega = omega::plant_omega_of(&omega_parts, omega_mode)?;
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
            let f0 = identify_with(trials, sums, &o)?;
            let ev = delay_evidence(&lag_scan(trials, &f0, max_lag));
            (ev.filter(|e| e.determined()).map_or(0.0, |e| e.lag_s), ev)
        }
        _ => (0.0, None),
    };
    let mut fit = {
        let start = || StartZmps::of(sums, opts);
        let c = match opts.method {
            Method::Paper => fit_paper(trials, omega)?,
            Method::Structured => {
                fit_controller(trials, 0.0, true, Labeler::Partition, opts, start())?
            }
            Method::Robust => {
                fit_controller(trials, delay, true, Labeler::Partition, opts, start())?
            }
            Method::KMeans => fit_controller(trials, 0.0, true, Labeler::Residual, opts, start())?,
            Method::Em => fit_controller(trials, 0.0, true, Labeler::Em, opts, start())?,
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
        let reference_m = mean_reference(&c.intercepts, &c.reference_weights, c.k1);
        let mut warnings = c.warnings.clone();
        // The paper's method labels samples by trial type and averages each mode: it reproduces the
        // paper's tables, and it is biased wherever a stable locus starts saturated or a fall is
        // still reaching its plateau. Checked against the structured fit of the same trials (not
        // in the bootstrap's replicates, whose warnings are not used).
        if opts.method == Method::Paper && opts.start.is_none() {
            if let Ok(st) = fit_controller(trials, 0.0, true, Labeler::Partition, opts, start()) {
                paper_vs_structured(&c, &st, &mut warnings);
            }
        }
        if !reference_m.is_finite() {
            warnings.push(reference_not_identifiable());
        }
        Fit {
            method: opts.method,
            omega_mode,
            controller: ControllerParams {
                omega,
                zmp_min_m: c.zmin,
                zmp_max_m: c.zmax,
                k1: c.k1,
                k2: c.k2,
                reference_m,
            },
            intercepts_m: c.intercepts,
            reference_weights: c.reference_weights,
            delay_s: delay,
            labels: c.labels,
            iterations: c.iterations,
            converged: c.converged,
            omega_by_direction: (omega_mode == OmegaMode::Fit)
                .then(|| omega::omega_by_direction_of(&omega_parts))
                .flatten(),
            warnings,
            delay_evidence: evidence,
            eiv_shift: c.eiv_shift,
            lag_split_spread: [0.0; 2],
        }
    };
    if fit.delay_s > 0.0 {
        let max_lag = opts.delays_s.iter().copied().fold(fit.delay_s, f64::max);
        fit.lag_split_spread = lag_split_spread(
            trials,
            &fit,
            max_lag,
            [fit.controller.k1, fit.controller.k2],
        )
        .unwrap_or([0.0; 2]);
    }
    let [n1, _, n3] = fit.samples_per_mode(trials);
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

/// The mean reference of a fit (m): the intercepts' mean, each weighted by its reference weight,
/// over $1 - k_1$; NaN where $k_1 = 1$ (see [`reference_not_identifiable`]).
fn mean_reference(intercepts: &[f64], weights: &[f64], k1: f64) -> f64 {
    let weight: f64 = weights.iter().sum();
    let mean_c = intercepts
        .iter()
        .zip(weights)
        .map(|(c, w)| c * w)
        .sum::<f64>()
        / weight.max(1e-12);
    if (1.0 - k1).abs() > 1e-9 {
        mean_c / (1.0 - k1)
    } else {
        f64::NAN
    }
}

/// The warning of a fit with $k_1 = 1$, whose reference position is not identifiable.
fn reference_not_identifiable() -> Warning {
    Warning::new(
        "reference_not_identifiable",
        &[Param::Reference],
        Status::NotIdentifiable,
        "k1 = 1: the reference position is not identifiable",
    )
}

/// Each trial's duration `s` (seconds) in samples.
fn in_samples<T: Borrow<IdTrial>>(trials: &[T], s: f64) -> Vec<usize> {
    trials
        .iter()
        .map(|t| (s / t.borrow().dt_s).round() as usize)
        .collect()
}

#[cfg(test)]
mod tests;
