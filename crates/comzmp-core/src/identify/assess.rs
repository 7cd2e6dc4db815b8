//! What a fit can claim: a status per parameter and structured warnings.
//!
//! Every check of a fit (in [`super::identify`], [`super::diagnose`] and [`assess`] here) that finds
//! a parameter the data do not determine produces a [`Warning`] with a machine-readable `code`, the
//! [`Param`]s it concerns and the [`Status`] it gives them. A parameter's status is the worst status
//! any warning gives it; its reason is that warning's message. A 95 % interval is kept only where it
//! is honest: never of zero width, never from strata of one trial.
//!
//! The warning codes are documented in `docs/identification.md`.

use super::delay_checks::delay_checks;
use super::{Diagnostics, Fit, IdTrial, Interval, Method, OmegaMode, interval};
use crate::identify::{Z_975, stratum_size, student_t_975};
use crate::protocol::Motion;
use std::collections::BTreeMap;

/// A parameter of a fit, named by its key in the JSON output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Param {
    /// $\omega$ (1/s).
    Omega,
    /// Lower support limit relative to the reference (m).
    ZmpMin,
    /// Upper support limit relative to the reference (m).
    ZmpMax,
    /// Position gain.
    K1,
    /// Velocity gain (s).
    K2,
    /// Reference position (m, lab).
    Reference,
    /// Feedback delay (s).
    Delay,
}

impl Param {
    /// Every parameter, in output order.
    pub const ALL: [Param; 7] = [
        Param::Omega,
        Param::ZmpMin,
        Param::ZmpMax,
        Param::K1,
        Param::K2,
        Param::Reference,
        Param::Delay,
    ];
    /// The controller's parameters (everything but the plant's $\omega$ and the delay).
    pub const CONTROLLER: [Param; 5] = [
        Param::ZmpMin,
        Param::ZmpMax,
        Param::K1,
        Param::K2,
        Param::Reference,
    ];
    /// The key in the JSON output.
    pub fn key(self) -> &'static str {
        match self {
            Param::Omega => "omega",
            Param::ZmpMin => "zmp_min_m",
            Param::ZmpMax => "zmp_max_m",
            Param::K1 => "k1",
            Param::K2 => "k2",
            Param::Reference => "reference_m",
            Param::Delay => "delay_s",
        }
    }
    /// The parameter's value in a fit (limits relative to the reference).
    pub fn value(self, f: &Fit) -> f64 {
        match self {
            Param::Omega => f.controller.omega,
            Param::ZmpMin => f.zmp_min_rel_m(),
            Param::ZmpMax => f.zmp_max_rel_m(),
            Param::K1 => f.controller.k1,
            Param::K2 => f.controller.k2,
            Param::Reference => f.controller.reference_m,
            Param::Delay => f.delay_s,
        }
    }
}

/// How far a parameter's value can be trusted, worst last.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Status {
    /// Determined by the data, within its interval.
    Identified,
    /// The value of an equivalent model, not the physical parameter (the gains of a delayed
    /// feedback fitted as an undelayed one).
    Effective,
    /// The data carry it only weakly, or a check failed: the value may be far off.
    PoorlyDetermined,
    /// The data do not carry it at all; the value is a placeholder for the output's shape.
    NotIdentifiable,
}

impl Status {
    /// Name in the output.
    pub fn label(self) -> &'static str {
        match self {
            Status::Identified => "identified",
            Status::Effective => "effective",
            Status::PoorlyDetermined => "poorly_determined",
            Status::NotIdentifiable => "not_identifiable",
        }
    }
}

/// A finding about a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// Machine-readable code (`docs/identification.md` lists them).
    pub code: &'static str,
    /// The parameters it concerns (may be empty: a note about the data).
    pub parameters: Vec<Param>,
    /// The status it gives those parameters.
    pub status: Status,
    /// What was found and what to do, for a person.
    pub message: String,
}

impl Warning {
    /// A warning.
    pub fn new(
        code: &'static str,
        parameters: &[Param],
        status: Status,
        message: impl Into<String>,
    ) -> Self {
        Self {
            code,
            parameters: parameters.to_vec(),
            status,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Warning {
    /// One line: the code, the parameters with the status it gives them, the message
    /// (`delay_undetermined [k1, k2: effective]: ...`), as the CLI and table.txt print it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.code)?;
        if let Some((last, rest)) = self.parameters.split_last() {
            write!(f, " [")?;
            for p in rest {
                write!(f, "{}, ", p.key())?;
            }
            write!(f, "{}: {}]", last.key(), self.status.label())?;
        }
        write!(f, ": {}", self.message)
    }
}

/// One parameter's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The parameter.
    pub param: Param,
    /// Its value (limits relative to the reference).
    pub value: f64,
    /// Its honest 95 % interval, if any.
    pub ci95: Option<Interval>,
    /// Its status.
    pub status: Status,
    /// Why, when not identified.
    pub reason: Option<String>,
    /// False for a parameter the method does not estimate (the delay of every method but
    /// `robust`): its status is `not_identifiable` and it does not count as a finding.
    pub estimated: bool,
}

/// Every parameter's verdict and every warning of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// In the order of [`Param::ALL`].
    pub verdicts: Vec<Verdict>,
    /// The fit's, the diagnostics' and the assessment's own warnings.
    pub warnings: Vec<Warning>,
}

impl Assessment {
    /// The verdict of `p`.
    pub fn verdict(&self, p: Param) -> &Verdict {
        // Built from Param::ALL in order.
        &self.verdicts[Param::ALL.iter().position(|q| *q == p).unwrap_or(0)]
    }
    /// The estimated parameters that are not `identified`.
    pub fn not_identified(&self) -> impl Iterator<Item = &Verdict> {
        self.verdicts
            .iter()
            .filter(|v| v.estimated && v.status != Status::Identified)
    }
}

/// Share of failed bootstrap replicates above which no interval is trusted.
const MAX_FAILED_SHARE: f64 = 0.1;
/// Relative gap between the fitted and the physical $\omega$ that is flagged.
const OMEGA_GAP: f64 = 0.05;

/// Assess a fit: gather its warnings and the diagnostics', add the plausibility checks and the
/// interval checks, and give each parameter its status. `replicates` are the bootstrap fits (may be
/// empty when no bootstrap was asked for), `failed` the replicates whose fit failed.
pub fn assess(
    trials: &[IdTrial],
    fit: &Fit,
    diagnostics: &Diagnostics,
    replicates: &[Fit],
    failed: usize,
) -> Assessment {
    assess_of(
        trials,
        fit,
        diagnostics,
        &FitSums::of(trials, fit).sums,
        replicates,
        failed,
    )
}

/// [`assess`] with the sums of the fit's samples ([`FitSums`], from [`super::diagnose_summed`]):
/// the same assessment, without a pass over the samples. Sums taken for another fit, or for
/// trials of other counts or lengths, are taken again here ([`FitSums`] says what is not seen).
pub fn assess_summed(
    trials: &[IdTrial],
    fit: &Fit,
    diagnostics: &Diagnostics,
    sums: &FitSums,
    replicates: &[Fit],
    failed: usize,
) -> Assessment {
    if sums.matches(trials, fit) {
        assess_of(trials, fit, diagnostics, &sums.sums, replicates, failed)
    } else {
        assess(trials, fit, diagnostics, replicates, failed)
    }
}

fn assess_of(
    trials: &[IdTrial],
    fit: &Fit,
    diagnostics: &Diagnostics,
    sums: &ModeSums,
    replicates: &[Fit],
    failed: usize,
) -> Assessment {
    let mut w: Vec<Warning> = fit.warnings.clone();
    w.extend(diagnostics.warnings.iter().cloned());
    plausibility(fit, diagnostics, sums, &mut w);
    plateau_checks(fit, sums, &mut w);
    // Intervals.
    let n_strat = stratum_size(trials);
    let mut strata: BTreeMap<(Motion, i8), usize> = BTreeMap::new();
    for t in trials {
        *strata.entry((t.motion, t.side())).or_default() += 1;
    }
    let smallest = strata.values().copied().min().unwrap_or(0);
    let asked = !replicates.is_empty() || failed > 0;
    let mut honest = asked;
    if asked && smallest < 2 {
        honest = false;
        w.push(Warning::new(
            "no_interval",
            &Param::ALL,
            Status::PoorlyDetermined,
            format!(
                "a (motion type, side) stratum holds only {smallest} trial: the trial bootstrap cannot vary it, so no interval is given; record at least 2 trials of each type and side"
            ),
        ));
    }
    let total = replicates.len() + failed;
    if asked && total > 0 && failed as f64 > MAX_FAILED_SHARE * total as f64 {
        honest = false;
        w.push(Warning::new(
            "bootstrap_failures",
            &Param::ALL,
            Status::PoorlyDetermined,
            format!(
                "{failed} of {total} bootstrap replicates could not be fitted: the fit depends on a few trials, no interval is given"
            ),
        ));
    }
    let estimates_delay = fit.method == Method::Robust;
    delay_checks(fit, diagnostics, estimates_delay, &mut w);
    // A method without a delay whose scan fixes the delay near 0: the gains' intervals also span
    // the no-delay gains of every lag the scan admits (the bootstrap does not re-scan).
    let delay_spread = match diagnostics.delay_evidence {
        Some(ev) if !estimates_delay && ev.determined() => ev.gain_spread,
        _ => [0.0; 2],
    };
    if let (Some((o, i)), true) = (fit.omega_by_direction, honest) {
        let diff = |g: &Fit| g.omega_by_direction.map_or(f64::NAN, |(a, b)| a - b);
        let biased = w.iter().any(|x| x.code == "omega_fit_vs_physical");
        if let Some(c) = interval(replicates, o - i, n_strat, diff) {
            // Significant and large enough to matter (2 % of omega): a bootstrap interval of a few
            // thousandths excludes 0 for differences the filter's edges alone produce. Not where
            // the fitted omega is itself biased (process noise biases the two halves differently).
            if !biased && !c.contains(0.0) && (o - i).abs() > 0.02 * fit.controller.omega {
                w.push(Warning::new(
                    "omega_direction",
                    &[],
                    Status::Identified,
                    format!(
                        "omega differs with the direction of motion: {o:.3} outward, {i:.3} inward (over 2 %, and the 95 % interval of the difference excludes 0)"
                    ),
                ));
            }
        }
    }
    let mut verdicts = Vec::with_capacity(Param::ALL.len());
    for p in Param::ALL {
        let value = p.value(fit);
        let estimated = estimates_delay || p != Param::Delay;
        let ci = if honest && estimated {
            honest_interval(p, fit, replicates, trials, delay_spread, &mut w)
        } else {
            None
        };
        verdicts.push(Verdict {
            param: p,
            value,
            ci95: ci,
            status: if estimated {
                Status::Identified
            } else {
                Status::NotIdentifiable
            },
            reason: (!estimated).then(|| {
                format!(
                    "not estimated: the {} method assumes no feedback delay (--method robust estimates one)",
                    fit.method.label()
                )
            }),
            estimated,
        });
    }
    for v in verdicts.iter_mut().filter(|v| v.estimated) {
        for x in &w {
            if x.parameters.contains(&v.param) && x.status > v.status {
                v.status = x.status;
                v.reason = Some(x.message.clone());
            }
        }
    }
    // The limits are reported relative to the reference: a reference the data do not fix moves
    // them with it (the lab limits, `zmp_limits_lab_m`, are not affected).
    let reference = verdicts
        .iter()
        .find(|v| v.param == Param::Reference)
        .cloned();
    if let Some(reference) = reference.filter(|r| r.status >= Status::PoorlyDetermined) {
        for v in verdicts
            .iter_mut()
            .filter(|v| matches!(v.param, Param::ZmpMin | Param::ZmpMax))
        {
            if v.status < Status::PoorlyDetermined {
                v.status = Status::PoorlyDetermined;
                v.reason = Some(format!(
                    "relative to a reference that is {}: {}; the lab limits (zmp_limits_lab_m) do not depend on it",
                    reference.status.label(),
                    reference.reason.as_deref().unwrap_or("")
                ));
            }
        }
    }
    // A parameter the data do not identify has no interval: a limit never reached would otherwise
    // carry the bootstrap's spread of "the largest ZMP seen", an interval about something else.
    for v in verdicts
        .iter_mut()
        .filter(|v| v.status == Status::NotIdentifiable)
    {
        v.ci95 = None;
    }
    Assessment {
        verdicts,
        warnings: w,
    }
}

/// The interval of `p`: the bootstrap's (about the estimate, widened for small strata), widened by
/// Student's t for the number of trials, plus the delay/lag split spread and `delay_spread` (the
/// gains' change over the lags the scan admits) for the gains, at least
/// the systematic allowance; `None` (with a warning) when every replicate agrees. A `wide_interval`
/// warning where it is wider than the value can bear.
fn honest_interval(
    p: Param,
    fit: &Fit,
    replicates: &[Fit],
    trials: &[IdTrial],
    delay_spread: [f64; 2],
    w: &mut Vec<Warning>,
) -> Option<Interval> {
    let value = p.value(fit);
    let mut c = interval(replicates, value, stratum_size(trials), |g| p.value(g))?;
    // A delay the lag scan fixes lies among the lags it admits, give or take its 10 ms grid, also
    // where every replicate finds the same grid point (a delay fixed at 0 is a finding, with the
    // admitted lags as its interval).
    if let (Param::Delay, Some(ev)) = (p, fit.delay_evidence.filter(|e| e.determined())) {
        c.lo = c.lo.min(ev.admissible_s[0] - 0.01).max(0.0);
        c.hi = c.hi.max(ev.admissible_s[1] + 0.01);
    }
    if c.hi - c.lo <= 1e-9 * value.abs().max(1e-3) {
        w.push(Warning::new(
            "zero_width_interval",
            &[p],
            Status::PoorlyDetermined,
            format!(
                "every bootstrap replicate gives {} = {value:.4}: the data do not vary it, which is no evidence of precision",
                p.key()
            ),
        ));
        return None;
    }
    // Few trials: the bootstrap's percentiles are normal-like tails of a mean over n trials;
    // Student's t for n - 1 degrees of freedom widens them (1.2x for 8 trials).
    let t = student_t_975(trials.len().saturating_sub(1)) / Z_975;
    let split = match p {
        Param::K1 => fit.lag_split_spread[0] + delay_spread[0],
        Param::K2 => fit.lag_split_spread[1] + delay_spread[1],
        Param::Reference | Param::ZmpMin | Param::ZmpMax => {
            reference_widening(fit, replicates, trials)
        }
        _ => 0.0,
    };
    let f = systematic_floor(p, fit);
    let mut c = Interval {
        lo: (value - t * (value - c.lo).max(0.0) - split).min(value - f),
        hi: (value + t * (c.hi - value).max(0.0) + split).max(value + f),
    };
    if p == Param::Delay {
        c.lo = c.lo.max(0.0);
    }
    if let Some(msg) = too_wide(p, value, c) {
        w.push(Warning::new(
            "wide_interval",
            &[p],
            Status::PoorlyDetermined,
            msg,
        ));
    }
    Some(c)
}

/// How much wider than the bootstrap's the reference's interval must be (m, each side): the
/// bootstrap resamples trials within (motion type, side) strata, which holds each stratum's mean
/// reference fixed; references that vary from trial to trial (P3) vary those means too. The mean of
/// the trials' own references has the standard error SD / sqrt(n) whatever the strata, so the
/// interval is at least Student's t(n - 1) times that. The limits, given relative to the reference,
/// move with it and are widened alike. (In the identification matrix a stratified interval of
/// +-2 mm missed a 2.4 mm mean of 24 references with an SD of 8 mm.)
fn reference_widening(fit: &Fit, replicates: &[Fit], trials: &[IdTrial]) -> f64 {
    let Some((sd, n)) = fit.trial_reference_spread() else {
        return 0.0;
    };
    let analytic = student_t_975(n - 1) * sd / (n as f64).sqrt();
    let value = fit.controller.reference_m;
    let boot = interval(replicates, value, stratum_size(trials), |g| {
        g.controller.reference_m
    })
    .map_or(0.0, |c| (value - c.lo).min(c.hi - value).max(0.0));
    let t = student_t_975(trials.len().saturating_sub(1)) / Z_975;
    (analytic - t * boot).max(0.0)
}

/// The systematic allowance every interval includes (half-width): the trial bootstrap measures
/// the spread between trials, not the bias that filtering, sampling and the plates' calibration
/// leave in every trial alike (0.1 to 0.3 % in omega, up to 0.5 % in the gains on push sessions, up to
/// about a millimetre in the limits with a ZMP lag; force-plate COP accuracy is a few millimetres).
///
/// The gains' allowance also covers half of the errors-in-variables correction
/// ([`Fit::eiv_shift`]): it rests on an estimate of the noise left in the filtered state, which
/// matters most where the state moves little (the quiet standing between pushes). With a fitted
/// delay, [`assess`] also adds the spread of the gains over the equally good delay-and-lag splits
/// ([`Fit::lag_split_spread`]) to both sides of their intervals: a systematic shift on top of the
/// sampling spread.
pub fn systematic_floor(p: Param, fit: &Fit) -> f64 {
    let value = p.value(fit);
    match p {
        Param::Omega => 0.003 * value.abs(),
        Param::ZmpMin | Param::ZmpMax | Param::Reference => 0.002,
        Param::K1 => (0.01 * value.abs()).max(0.5 * fit.eiv_shift[0].abs()),
        Param::K2 => (0.01 * value.abs()).max(0.5 * fit.eiv_shift[1].abs()),
        Param::Delay => 0.01,
    }
}

/// An interval too wide for the value to mean much, with the message.
fn too_wide(p: Param, value: f64, c: Interval) -> Option<String> {
    let width = c.hi - c.lo;
    let (limit, what) = match p {
        Param::Omega => (0.2 * value.abs(), "20 % of omega"),
        Param::ZmpMin | Param::ZmpMax | Param::Reference => (0.03, "3 cm"),
        Param::K1 => (0.5 * (value - 1.0).abs().max(0.1), "half of k1 - 1"),
        Param::K2 => (0.5 * value.abs().max(0.05), "half of k2"),
        Param::Delay => (0.1, "100 ms"),
    };
    (width > limit).then(|| {
        format!(
            "the 95 % interval of {} is [{:.4}, {:.4}], wider than {what}",
            p.key(),
            c.lo,
            c.hi
        )
    })
}

/// How far beyond a limit (m) a linear-mode ZMP sample counts as outside it: several times the
/// filtered ZMP noise at 4x the default sensor noise.
const BEYOND_LIMIT_M: f64 = 0.003;
/// The share of linear-mode samples beyond a limit that refutes it.
const BEYOND_LIMIT_SHARE: f64 = 0.02;

/// What the checks of [`plateau_checks`] and [`plausibility`] take from the samples under the
/// fit's labels, in one pass: the fitted samples and the trials per mode (a sample counts in its
/// mode where its weight there is above 0, as [`Fit::samples_per_mode`] counts), and for the upper
/// (0) and lower (1) limit its saturated samples' squared distances from the limit and from the
/// linear command, and the linear-mode samples more than [`BEYOND_LIMIT_M`] beyond it; with each
/// trial's omega sums, for the fitted and the physical omega.
#[derive(Debug, Clone, PartialEq)]
struct ModeSums {
    omega: Vec<super::omega::OmegaStats>,
    samples: [usize; 3],
    trials: [usize; 3],
    flat: [f64; 2],
    lin: [f64; 2],
    saturated: [usize; 2],
    beyond: [usize; 2],
}

impl ModeSums {
    /// None yet, for `n` trials.
    fn new(n: usize) -> Self {
        ModeSums {
            omega: Vec::with_capacity(n),
            samples: [0; 3],
            trials: [0; 3],
            flat: [0.0; 2],
            lin: [0.0; 2],
            saturated: [0; 2],
            beyond: [0; 2],
        }
    }

    /// Add trial `j` of `trials` (the trials must be added in order, from the first).
    fn add(&mut self, trials: &[IdTrial], fit: &Fit, j: usize) {
        use crate::model::Mode;
        let limits = [fit.controller.zmp_max_m, fit.controller.zmp_min_m];
        let t = &trials[j];
        self.omega.push(super::omega::OmegaStats::of(t));
        let mut seen = [0usize; 3];
        for (i, (s, l)) in t.samples.iter().zip(&fit.labels[j]).enumerate() {
            let Some(mode) = *l else {
                continue;
            };
            if s.weight_in(mode) <= 0.0 {
                continue;
            }
            seen[super::mode_index(mode)] += 1;
            if mode == Mode::S2 {
                self.beyond[0] += usize::from(s.zmp_m - limits[0] > BEYOND_LIMIT_M);
                self.beyond[1] += usize::from(limits[1] - s.zmp_m > BEYOND_LIMIT_M);
            } else if let Some(c) = fit.command(trials, j, i) {
                let k = usize::from(mode == Mode::S3);
                self.flat[k] += (s.zmp_level_m - limits[k]).powi(2);
                self.lin[k] += (s.zmp_m - c).powi(2);
                self.saturated[k] += 1;
            }
        }
        for ((n, t), seen) in self.samples.iter_mut().zip(&mut self.trials).zip(seen) {
            *n += seen;
            *t += usize::from(seen > 0);
        }
    }
}

/// What [`assess`] reads of a fit's samples, taken trial by trial where another pass reads them
/// ([`super::diagnose_summed`] takes them in its own), so that [`assess_summed`] does not stream
/// the samples from memory once more. They hold what they were taken for (the fit's controller,
/// intercepts, delay and label counts, and each trial's length); [`assess_summed`] takes them
/// again for any other fit, or trials of other counts or lengths. Trials changed in place between
/// the two calls, their lengths kept, are not seen: pass both the same, unchanged trials.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSums {
    key: FitKey,
    sums: ModeSums,
}

#[derive(Debug, Clone, PartialEq)]
struct FitKey {
    controller: crate::model::ControllerParams,
    intercepts_m: Vec<f64>,
    delay_s: f64,
    lengths: Vec<(usize, usize)>,
}

impl FitKey {
    fn of(trials: &[IdTrial], fit: &Fit) -> Self {
        FitKey {
            controller: fit.controller,
            intercepts_m: fit.intercepts_m.clone(),
            delay_s: fit.delay_s,
            lengths: trials
                .iter()
                .zip(&fit.labels)
                .map(|(t, l)| (t.samples.len(), l.len()))
                .collect(),
        }
    }
}

impl FitSums {
    /// Those of `fit` on `trials`, in a pass of their own.
    pub fn of(trials: &[IdTrial], fit: &Fit) -> Self {
        let mut s = FitSums::start(trials, fit);
        for j in 0..trials.len() {
            s.add(trials, fit, j);
        }
        s
    }
    /// None taken yet.
    pub(super) fn start(trials: &[IdTrial], fit: &Fit) -> Self {
        FitSums {
            key: FitKey::of(trials, fit),
            sums: ModeSums::new(trials.len()),
        }
    }
    /// Add trial `j` (in order, from the first).
    pub(super) fn add(&mut self, trials: &[IdTrial], fit: &Fit, j: usize) {
        self.sums.add(trials, fit, j);
    }
    /// Whether these are the sums of `fit` on `trials`.
    fn matches(&self, trials: &[IdTrial], fit: &Fit) -> bool {
        self.sums.omega.len() == trials.len()
            && fit.labels.len() == trials.len()
            && self.key == FitKey::of(trials, fit)
    }
}

/// Each saturated mode must show a plateau: over its samples the ZMP must sit closer to the limit
/// than the linear model's command puts it (else the labelling loop settled on a spurious level,
/// e.g. the tops of pushes that never reach the support's edge).
fn plateau_checks(fit: &Fit, sums: &ModeSums, w: &mut Vec<Warning>) {
    let checks = [
        (fit.controller.zmp_max_m, Param::ZmpMax),
        (fit.controller.zmp_min_m, Param::ZmpMin),
    ];
    let n2 = sums.samples[1];
    for (k, (limit, param)) in checks.into_iter().enumerate() {
        let (flat, lin, n, beyond) = (sums.flat[k], sums.lin[k], sums.saturated[k], sums.beyond[k]);
        if beyond >= 20 && beyond as f64 > BEYOND_LIMIT_SHARE * n2 as f64 {
            w.push(Warning::new(
                "limit_inside_linear_mode",
                &[param],
                Status::PoorlyDetermined,
                format!(
                    "{beyond} of the {n2} linear-mode samples have their ZMP more than {:.0} mm beyond {} = {limit:.4} m (lab): a support limit bounds the linear mode, so this one is no edge of the support",
                    1e3 * BEYOND_LIMIT_M,
                    param.key()
                ),
            ));
        }
        if n > 0 && lin < 4.0 * flat {
            w.push(Warning::new(
                "no_plateau",
                &[param],
                Status::PoorlyDetermined,
                format!(
                    "the {n} samples labelled saturated at {} do not sit on a plateau (RMS {:.1} mm from it, {:.1} mm from the linear command): the ZMP may never have reached the support's edge",
                    param.key(),
                    1e3 * (flat / n as f64).sqrt(),
                    1e3 * (lin / n as f64).sqrt()
                ),
            ));
        }
    }
}

/// The plausibility checks of a fit (issue 13, item 6).
fn plausibility(fit: &Fit, d: &Diagnostics, sums: &ModeSums, w: &mut Vec<Warning>) {
    if fit.controller.k1 <= 1.0 || fit.controller.k2 <= 0.0 {
        w.push(Warning::new(
            "gains_implausible",
            &[Param::K1, Param::K2, Param::Reference],
            Status::PoorlyDetermined,
            format!(
                "k1 = {:.3}, k2 = {:.3}: a standing subject needs k1 > 1 and k2 > 0 (else the reference is not a stable equilibrium); the linear-mode samples do not determine the gains",
                fit.controller.k1, fit.controller.k2
            ),
        ));
    }
    if d.one_minus_r2.is_finite() && d.one_minus_r2 > 0.5 {
        w.push(Warning::new(
            "poor_fit",
            &Param::CONTROLLER,
            Status::PoorlyDetermined,
            format!(
                "1 - R^2 of the ZMP model is {:.2} (over 0.5): the controller model explains less than half of the ZMP's variance",
                d.one_minus_r2
            ),
        ));
    }
    if d.excitation_corr.abs() > 0.98 {
        w.push(Warning::new(
            "gains_poorly_excited",
            &[Param::K1, Param::K2, Param::Reference],
            Status::PoorlyDetermined,
            format!(
                "position and velocity move together in the linear mode (correlation {:.3}): k1 and k2 cannot be told apart; add trials from other states",
                d.excitation_corr
            ),
        ));
    }
    // Fitted against physical omega.
    let omega_parts: Vec<_> = sums.omega.iter().map(|o| (o, 1.0)).collect();
    let plant_omega = |mode| super::omega::plant_omega_of(&omega_parts, mode);
    if fit.omega_mode == OmegaMode::Physical {
        if let Ok(fitted) = plant_omega(OmegaMode::Fit) {
            let gap = (fitted - fit.controller.omega) / fit.controller.omega;
            if gap.abs() > OMEGA_GAP {
                w.push(Warning::new(
                    "omega_fit_vs_physical",
                    &[Param::K1, Param::K2],
                    Status::PoorlyDetermined,
                    format!(
                        "the acceleration fits omega = {fitted:.3}, {:+.1} % from the plates' physical {:.3} used here: a disturbance (torque about the COM) or a COM-height error; the physical omega is kept, but a disturbance also moves the loci and may bias the gains by a few percent",
                        100.0 * gap,
                        fit.controller.omega
                    ),
                ));
            }
        }
    }
    if fit.omega_mode == OmegaMode::Fit {
        if let Ok(phys) = plant_omega(OmegaMode::Physical) {
            let gap = (fit.controller.omega - phys) / phys;
            if gap.abs() > OMEGA_GAP {
                w.push(Warning::new(
                    "omega_fit_vs_physical",
                    &[Param::Omega],
                    Status::PoorlyDetermined,
                    format!(
                        "the fitted omega {:.3} differs from the plates' physical omega {phys:.3} by {:+.1} % (over 5 %): process noise (a torque about the COM) biases the fit; use --omega physical",
                        fit.controller.omega,
                        100.0 * gap
                    ),
                ));
            }
        }
    }
    let (n2, tpm) = (sums.samples[1], sums.trials);
    if fit.method != Method::Paper && (n2 < 200 || tpm[1] < 3) {
        w.push(Warning::new(
            "few_linear_samples",
            &[Param::K1, Param::K2, Param::Reference],
            Status::PoorlyDetermined,
            format!(
                "only {n2} fitted samples in {} trials are in the linear mode S2: the gains rest on too little data",
                tpm[1]
            ),
        ));
    }
}
