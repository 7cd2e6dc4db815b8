//! Residual analysis of a fit: the paper's Table I correlation and the better-posed checks of
//! science.md section 3, the stable region of the identified controller, loci that leave or re-enter
//! it, mode sequences with switch times, and leave-one-trial-out prediction. The lag scan is in
//! [`super::lag_scan`].

use super::lag_scan::{DelayEvidence, delay_evidence, lag_points, lag_scan_rms, lag_sums};
use super::{
    Fit, FitSums, IdError, IdTrial, Method, Options, Resampling, Status, Warning, identify,
    omega2_of,
};
use crate::model::{Mode, State};
use crate::region::{RegionKind, StableRegion};

/// Loci against the stable region of the identified controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LociCrossings {
    /// Trials whose locus starts inside the region and leaves it.
    pub left: usize,
    /// Trials whose locus is outside the region at some time and inside later (it "came back").
    pub reentered: usize,
}

/// How a trial's locus lies against the identified stable region (runs under 0.1 s, flicker along
/// the boundary, take their neighbours' side).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrialRegion {
    /// Inside throughout.
    Inside,
    /// Outside throughout (from its first sample).
    Outside,
    /// Starts inside and ends outside.
    Left,
    /// Outside at some time and inside later: it came back.
    Reentered,
    /// No samples, or no region.
    None,
}

impl TrialRegion {
    /// `inside`, `outside`, `left`, `reentered` or `none` (results.json).
    pub fn label(self) -> &'static str {
        match self {
            TrialRegion::Inside => "inside",
            TrialRegion::Outside => "outside",
            TrialRegion::Left => "left",
            TrialRegion::Reentered => "reentered",
            TrialRegion::None => "none",
        }
    }
}

/// With the physical $\omega^2 = F_z/(m z)$: the correlations of the plant residual
/// $\varepsilon$ with what a missing term would follow (near 0 when the model holds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantCorrelations {
    /// With $\omega^2 (x - x_Z)$: a wrong $\omega$.
    pub plant: f64,
    /// With $\dot x$: damping the model lacks.
    pub xd: f64,
    /// With $\ddot x$: a scale error of the acceleration.
    pub xdd: f64,
    /// With $\dot x_Z$: a lag of the ZMP.
    pub zmp_rate: f64,
}

/// Residuals and checks of a fit (residuals over the fitted samples).
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// RMS of $\varepsilon = \ddot x - \omega^2 (x - x_Z)$ with the fit's plant (m/s²).
    pub rms_accel_m_s2: f64,
    /// RMS of the measured minus the predicted ZMP (m).
    pub rms_zmp_m: f64,
    /// $1 - R^2$ of the ZMP model.
    pub one_minus_r2: f64,
    /// The paper's Table I: correlation of $\varepsilon$ with $\omega^2 (x - x_Z)$, the fit's $\omega$
    /// (near 0 by construction when $\omega$ is fitted on the same samples).
    pub table1_corr: f64,
    /// With the physical $\omega^2 = F_z/(m z)$: correlations of $\varepsilon$.
    pub phys_corr: PlantCorrelations,
    /// Correlation of $x$ and $\dot x$ over the linear-mode samples (near ±1: gains poorly excited).
    pub excitation_corr: f64,
    /// Kind of the identified controller's stable region.
    pub region_kind: Option<RegionKind>,
    /// Its share of the capture strip (default box).
    pub strip_share: Option<f64>,
    /// Loci against that region.
    pub crossings: LociCrossings,
    /// Each trial's locus against the region.
    pub trial_region: Vec<TrialRegion>,
    /// Mode switches of each trial over all its samples, guard intervals included: (time from the
    /// first sample s, from, to).
    pub switches: Vec<Vec<(f64, Mode, Mode)>>,
    /// The lag scan of [`super::lag_scan()`]: (lag s, RMS ZMP residual m).
    pub lag_scan: Vec<(f64, f64)>,
    /// What that scan says about a feedback delay.
    pub delay_evidence: Option<DelayEvidence>,
    /// Warnings from these checks.
    pub warnings: Vec<Warning>,
}

/// Pearson correlations of one series `a` with `K` series `b`, streamed twice in the same order:
/// [`Corrs::first`] for the means, then (after [`Corrs::centre`]) [`Corrs::second`] for the
/// centred sums. These are the sums of the two-pass formula over stored vectors in the same order
/// (each starting from -0.0, as `Iterator::sum` does), so the values are equal to the bit, and
/// nothing is stored. Fewer than 3 pairs give NaN.
struct Corrs<const K: usize> {
    n: usize,
    sum_a: f64,
    sum_b: [f64; K],
    mean_a: f64,
    mean_b: [f64; K],
    saa: f64,
    sab: [f64; K],
    sbb: [f64; K],
}

impl<const K: usize> Corrs<K> {
    fn new() -> Self {
        Corrs {
            n: 0,
            sum_a: -0.0,
            sum_b: [-0.0; K],
            mean_a: 0.0,
            mean_b: [0.0; K],
            saa: 0.0,
            sab: [0.0; K],
            sbb: [0.0; K],
        }
    }
    fn first(&mut self, a: f64, b: [f64; K]) {
        self.n += 1;
        self.sum_a += a;
        for (s, b) in self.sum_b.iter_mut().zip(b) {
            *s += b;
        }
    }
    fn centre(&mut self) {
        let n = self.n as f64;
        self.mean_a = self.sum_a / n;
        self.mean_b = self.sum_b.map(|s| s / n);
    }
    fn second(&mut self, a: f64, b: [f64; K]) {
        let da = a - self.mean_a;
        self.saa += da * da;
        for (((b, m), sab), sbb) in b
            .into_iter()
            .zip(self.mean_b)
            .zip(&mut self.sab)
            .zip(&mut self.sbb)
        {
            let db = b - m;
            *sab += da * db;
            *sbb += db * db;
        }
    }
    fn values(&self) -> [f64; K] {
        std::array::from_fn(|k| {
            if self.n < 3 {
                f64::NAN
            } else {
                self.sab[k] / (self.saa * self.sbb[k]).sqrt()
            }
        })
    }
}

/// The stable region of a fit's controller (session reference).
pub fn region_of(fit: &Fit) -> Option<StableRegion> {
    let cl = fit.controller.closed_loop().ok()?;
    StableRegion::with_default_box(&cl).ok()
}

/// Residuals and checks of `fit` on `trials`.
pub fn diagnose(trials: &[IdTrial], fit: &Fit) -> Diagnostics {
    diagnose_of(trials, fit, None)
}

/// [`diagnose`], and the sums [`super::assess_summed`] reads of the fit's samples, taken in the same pass
/// over each trial.
pub fn diagnose_summed(trials: &[IdTrial], fit: &Fit) -> (Diagnostics, FitSums) {
    let mut sums = FitSums::start(trials, fit);
    let d = diagnose_of(trials, fit, Some(&mut sums));
    (d, sums)
}

/// [`diagnose`], adding each trial to `fit_sums` where given.
fn diagnose_of(trials: &[IdTrial], fit: &Fit, mut fit_sums: Option<&mut FitSums>) -> Diagnostics {
    // Two passes over the trials, each reading a trial once while it is in the cache: the lag
    // scan's sums and the residuals' first pass, then the correlations' centred sums, the locus
    // against the stable region and the assessment's sums.
    let max_lag_s = super::LAG_SCAN_MAX_S;
    let mut res = Residuals::new();
    let mut sums = Vec::with_capacity(trials.len());
    let mut switches = Vec::with_capacity(trials.len());
    for (j, t) in trials.iter().enumerate() {
        sums.push(lag_sums(t, &fit.labels[j], max_lag_s));
        switches.push(res.first(fit, trials, j));
    }
    let scan = lag_points(trials, &sums, max_lag_s);
    res.centre();
    let region = region_of(fit);
    let mut crossings = LociCrossings::default();
    let mut trial_region = Vec::with_capacity(trials.len());
    for (j, t) in trials.iter().enumerate() {
        res.second(fit, t, j);
        if let Some(f) = fit_sums.as_deref_mut() {
            f.add(trials, fit, j);
        }
        if let Some(r) = &region {
            let status = locus_against(r, fit, t, j);
            match status {
                TrialRegion::Reentered => crossings.reentered += 1,
                TrialRegion::Left => crossings.left += 1,
                _ => {}
            }
            trial_region.push(status);
        }
    }
    let var_z = res.zs2 / res.nz.max(1) as f64 - (res.zs / res.nz.max(1) as f64).powi(2);
    let mut warnings = Vec::new();
    let [excitation_corr] = res.lin.values();
    if excitation_corr.abs() > 0.95 && excitation_corr.abs() <= 0.98 {
        warnings.push(Warning::new(
            "gains_weakly_excited",
            &[],
            Status::Identified,
            format!(
                "position and velocity move together in the linear mode (correlation {excitation_corr:.3}): k1 and k2 are weakly excited"
            ),
        ));
    }
    if region.is_some() && crossings.left + crossings.reentered > 0 {
        warnings.push(Warning::new(
            "loci_cross_region",
            &[],
            Status::Identified,
            format!(
                "{} loci leave the identified stable region and {} come back into it: the model does not hold everywhere",
                crossings.left, crossings.reentered
            ),
        ));
    }
    let [plant, xd, xdd, zmp_rate] = res.phys.values();
    Diagnostics {
        rms_accel_m_s2: (res.eps2 / res.table1.n.max(1) as f64).sqrt(),
        rms_zmp_m: (res.zres2 / res.nz.max(1) as f64).sqrt(),
        one_minus_r2: if var_z > 0.0 {
            res.zres2 / res.nz as f64 / var_z
        } else {
            f64::NAN
        },
        table1_corr: res.table1.values()[0],
        phys_corr: PlantCorrelations {
            plant,
            xd,
            xdd,
            zmp_rate,
        },
        excitation_corr,
        region_kind: region.as_ref().map(|r| r.kind().clone()),
        strip_share: region
            .as_ref()
            .map(|r| r.area_share(r.domain(), 400).strip_share),
        crossings,
        trial_region,
        switches,
        lag_scan: lag_scan_rms(&scan),
        delay_evidence: delay_evidence(&scan),
        warnings,
    }
}

/// The sums of [`diagnose`]'s residuals over the fitted samples, taken trial by trial in two
/// passes ([`Residuals::first`], [`Residuals::centre`], [`Residuals::second`]): nothing per sample
/// is stored.
struct Residuals {
    /// The plant's equation error against the model's acceleration (the paper's Table I).
    table1: Corrs<1>,
    /// The equation error with the physical omega against the plant, xd, xdd and the ZMP's rate.
    phys: Corrs<4>,
    /// Position against velocity in the linear mode.
    lin: Corrs<1>,
    eps2: f64,
    zres2: f64,
    zs: f64,
    zs2: f64,
    nz: usize,
}

impl Residuals {
    fn new() -> Self {
        Residuals {
            table1: Corrs::new(),
            phys: Corrs::new(),
            lin: Corrs::new(),
            eps2: -0.0,
            zres2: 0.0,
            zs: 0.0,
            zs2: 0.0,
            nz: 0,
        }
    }

    /// Sample `i` of `t` (fitted): the equation error and the model's acceleration, and with a
    /// finite physical omega the physical equation error and (plant, xd, xdd, ZMP rate).
    fn values(fit: &Fit, t: &IdTrial, i: usize) -> (f64, f64, Option<(f64, [f64; 4])>) {
        let s = &t.samples[i];
        let w2 = omega2_of(fit.omega_mode, fit.controller.omega, s);
        let p = w2 * (s.x_m - s.zmp_m);
        let pp = s.omega2_phys * (s.x_m - s.zmp_m);
        let phys = pp.is_finite().then(|| {
            let n = t.samples.len();
            let zd = if i > 0 && i + 1 < n {
                (t.samples[i + 1].zmp_m - t.samples[i - 1].zmp_m) / (2.0 * t.dt_s)
            } else {
                0.0
            };
            (
                s.plant_accel_m_s2 - pp,
                [pp, s.xd_m_s, s.plant_accel_m_s2, zd],
            )
        });
        (s.plant_accel_m_s2 - p, p, phys)
    }

    /// The first pass over trial `j`: the means' sums, the ZMP's residual sums; its mode
    /// switches (time, from, to).
    fn first(&mut self, fit: &Fit, trials: &[IdTrial], j: usize) -> Vec<(f64, Mode, Mode)> {
        let t = &trials[j];
        let labels = &fit.labels[j];
        let mut sw = Vec::new();
        for (i, s) in t.samples.iter().enumerate() {
            let lab = labels.get(i).copied().flatten();
            if i > 0 {
                if let (Some(a), Some(b)) = (labels[i - 1], lab) {
                    if a != b {
                        sw.push((i as f64 * t.dt_s, a, b));
                    }
                }
            }
            // Residuals over the fitted samples only (not the guard intervals).
            if s.fit_weight <= 0.0 {
                continue;
            }
            let (e, p, phys) = Self::values(fit, t, i);
            self.eps2 += e * e;
            self.table1.first(e, [p]);
            if let Some((a, b)) = phys {
                self.phys.first(a, b);
            }
            if let Some(zp) = fit.predicted_zmp(trials, j, i) {
                self.zres2 += (s.zmp_m - zp).powi(2);
                self.zs += s.zmp_m;
                self.zs2 += s.zmp_m * s.zmp_m;
                self.nz += 1;
            }
            if lab == Some(Mode::S2) {
                self.lin.first(s.x_m, [s.xd_m_s]);
            }
        }
        sw
    }

    /// The means, after every trial's first pass.
    fn centre(&mut self) {
        self.table1.centre();
        self.phys.centre();
        self.lin.centre();
    }

    /// The second pass over trial `t` (number `j`): the correlations' centred sums.
    fn second(&mut self, fit: &Fit, t: &IdTrial, j: usize) {
        for (i, s) in t.samples.iter().enumerate() {
            if s.fit_weight <= 0.0 {
                continue;
            }
            let (e, p, phys) = Self::values(fit, t, i);
            self.table1.second(e, [p]);
            if let Some((a, b)) = phys {
                self.phys.second(a, b);
            }
            if fit.labels[j].get(i).copied().flatten() == Some(Mode::S2) {
                self.lin.second(s.x_m, [s.xd_m_s]);
            }
        }
    }
}

/// How the locus of trial `t` (number `j`, shifted to the session's reference) lies against the
/// stable region `r`; runs shorter than 0.1 s (flicker along the boundary) take their neighbours'
/// side.
fn locus_against(r: &StableRegion, fit: &Fit, t: &IdTrial, j: usize) -> TrialRegion {
    let shift = fit.controller.reference_m - fit.trial_reference_m(j);
    let min_run = ((0.1 / t.dt_s).round() as usize).max(1);
    let mut runs: Vec<(bool, usize)> = Vec::new();
    for s in &t.samples {
        let v = r.contains_state(State::new(s.x_m + shift, s.xd_m_s));
        match runs.last_mut() {
            Some((w, n)) if *w == v => *n += 1,
            _ => runs.push((v, 1)),
        }
    }
    let sides: Vec<bool> = runs
        .iter()
        .filter(|(_, n)| *n >= min_run)
        .map(|(v, _)| *v)
        .collect();
    match (sides.first(), sides.iter().position(|v| !v)) {
        (None, _) => TrialRegion::None,
        (Some(true), None) => TrialRegion::Inside,
        (Some(_), Some(out)) if sides[out..].contains(&true) => TrialRegion::Reentered,
        (Some(true), Some(_)) => TrialRegion::Left,
        (Some(false), _) => TrialRegion::Outside,
    }
}

/// Leave-one-trial-out: each trial's ZMP predicted by the fit of the others (the left-out trial gets
/// the others' mean reference); the RMS prediction error (m). The robust method keeps `fit`'s delay.
/// [`Resampling::leave_one_trial_out`]: with the bootstrap too, build the [`Resampling`] once.
pub fn leave_one_trial_out(trials: &[IdTrial], opts: &Options, fit: &Fit) -> Result<f64, IdError> {
    Resampling::new(trials, opts, fit).leave_one_trial_out()
}

impl Resampling<'_> {
    /// [`leave_one_trial_out`] of the fit.
    pub fn leave_one_trial_out(&self) -> Result<f64, IdError> {
        let (trials, fit) = (self.trials, self.fit);
        if trials.len() < 3 {
            return Err(IdError::TooLittle(
                "leave-one-trial-out needs at least 3 trials".into(),
            ));
        }
        // The methods with a labelling loop refit from per-trial statistics ([`super::refit`]);
        // robust's with the fit's delay, its own.
        let robust = (self.warm.method == Method::Robust).then(|| {
            let mut fixed = self.warm.clone();
            fixed.delays_s = vec![fit.delay_s];
            let r = super::refit::Refits::new(trials, &fixed);
            (fixed, r)
        });
        let (o, refitter) = match &robust {
            Some((fixed, r)) => (fixed, r.as_ref()),
            None => (&self.warm, self.refits()),
        };
        loto_parts(trials, o, refitter)
    }
}

/// Leave-one-trial-out's RMS prediction error with options `o` and `refitter` (if any).
fn loto_parts(
    trials: &[IdTrial],
    o: &Options,
    refitter: Option<&super::refit::Refits<'_>>,
) -> Result<f64, IdError> {
    use rayon::prelude::*;
    let parts: Vec<Result<(f64, usize), IdError>> = (0..trials.len())
        .into_par_iter()
        .map(|j| {
            let f = match refitter {
                Some(r) => {
                    let mut counts = vec![1; trials.len()];
                    counts[j] = 0;
                    r.fit(&counts)?
                }
                None => {
                    let rest: Vec<&IdTrial> = trials
                        .iter()
                        .enumerate()
                        .filter(|(k, _)| *k != j)
                        .map(|(_, t)| t)
                        .collect();
                    identify(&rest, o)?
                }
            };
            let c = f.intercepts_m.iter().sum::<f64>() / f.intercepts_m.len() as f64;
            let t = &trials[j];
            let d = f.delay_samples(t.dt_s);
            let (mut s, mut n) = (0.0, 0usize);
            for i in d..t.samples.len() {
                if t.samples[i].fit_weight <= 0.0 {
                    continue;
                }
                let p = &t.samples[i - d];
                let z = (c + f.controller.k1 * p.x_m + f.controller.k2 * p.xd_m_s)
                    .clamp(f.controller.zmp_min_m, f.controller.zmp_max_m);
                s += (t.samples[i].zmp_m - z).powi(2);
                n += 1;
            }
            Ok((s, n))
        })
        .collect();
    let (mut s, mut n) = (0.0, 0usize);
    for p in parts {
        let (a, b) = p?;
        s += a;
        n += b;
    }
    Ok((s / n.max(1) as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::Corrs;
    use proptest::prelude::*;

    /// Pearson's r over stored vectors by the two-pass formula: the means, then the centred sums.
    fn stored(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len();
        if n < 3 {
            return f64::NAN;
        }
        let ma = a.iter().sum::<f64>() / n as f64;
        let mb = b.iter().sum::<f64>() / n as f64;
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (x, y) in a.iter().zip(b) {
            let (da, db) = (x - ma, y - mb);
            sab += da * db;
            saa += da * da;
            sbb += db * db;
        }
        sab / (saa * sbb).sqrt()
    }

    proptest! {
        #[test]
        fn streamed_correlations_equal_the_stored_two_pass_formula_to_the_bit(
            rows in prop::collection::vec((-1e3f64..1e3, -1.0f64..1.0, -1e-3f64..1e-3), 0..200),
        ) {
            let a: Vec<f64> = rows.iter().map(|r| r.0).collect();
            let b1: Vec<f64> = rows.iter().map(|r| r.1 + 0.01 * r.0).collect();
            let b2: Vec<f64> = rows.iter().map(|r| r.2).collect();
            let mut c = Corrs::<2>::new();
            for k in 0..a.len() {
                c.first(a[k], [b1[k], b2[k]]);
            }
            c.centre();
            for k in 0..a.len() {
                c.second(a[k], [b1[k], b2[k]]);
            }
            let [r1, r2] = c.values();
            for (got, want) in [(r1, stored(&a, &b1)), (r2, stored(&a, &b2))] {
                prop_assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()), "{got} against {want}");
            }
            if a.len() >= 3 {
                prop_assert!(r1.is_nan() || r1.abs() <= 1.0 + 1e-12);
            }
        }
    }

    #[test]
    fn too_few_or_constant_pairs_give_nan() {
        let mut c = Corrs::<1>::new();
        for v in [1.0, 2.0] {
            c.first(v, [v]);
        }
        c.centre();
        for v in [1.0, 2.0] {
            c.second(v, [v]);
        }
        assert!(c.values()[0].is_nan());
        let mut c = Corrs::<1>::new();
        for v in [1.0, 2.0, 3.0] {
            c.first(v, [0.5]);
        }
        c.centre();
        for v in [1.0, 2.0, 3.0] {
            c.second(v, [0.5]);
        }
        assert!(c.values()[0].is_nan());
    }
}
