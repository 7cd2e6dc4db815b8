//! Residual analysis of a fit: the paper's Table I correlation and the better-posed checks of
//! science.md section 3, the stable region of the identified controller, loci that leave or re-enter
//! it, mode sequences with switch times, and leave-one-trial-out prediction.

use super::{Fit, IdError, IdTrial, Method, Options, Start, identify, omega2_of};
use crate::model::{ClosedLoop, Controller, Gains, Mode, State, Support};
use crate::region::StableRegion;

/// Loci against the stable region of the identified controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LociCrossings {
    /// Trials whose locus starts inside the region and leaves it.
    pub left: usize,
    /// Trials whose locus is outside the region at some time and inside later (it "came back").
    pub reentered: usize,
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
    /// With the physical $\omega^2 = F_z/(m z)$: correlation of $\varepsilon$ with
    /// $\omega^2 (x - x_Z)$, $\dot x$, $\ddot x$ and $\dot x_Z$.
    pub phys_corr: [f64; 4],
    /// Correlation of $x$ and $\dot x$ over the linear-mode samples (near ±1: gains poorly excited).
    pub excitation_corr: f64,
    /// Kind of the identified controller's stable region.
    pub region_kind: Option<String>,
    /// Its share of the capture strip (default box).
    pub strip_share: Option<f64>,
    /// Loci against that region.
    pub crossings: LociCrossings,
    /// Each trial's locus against the region: `inside`, `outside`, `left` (starts inside, ends
    /// outside), `reentered` (outside, later inside) or `none` (no samples, or no region).
    pub trial_region: Vec<&'static str>,
    /// Mode switches of each trial over all its samples, guard intervals included: (time from the
    /// first sample s, from, to).
    pub switches: Vec<Vec<(f64, Mode, Mode)>>,
    /// Warnings from these checks.
    pub warnings: Vec<String>,
}

fn corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 3 {
        return f64::NAN;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (da, db) = (a[i] - ma, b[i] - mb);
        sab += da * db;
        saa += da * da;
        sbb += db * db;
    }
    sab / (saa * sbb).sqrt()
}

/// The stable region of a fit's controller (session reference).
pub fn region_of(fit: &Fit) -> Option<StableRegion> {
    let support = Support::new(fit.zmp_min_m, fit.zmp_max_m).ok()?;
    let c = Controller::new(
        support,
        Gains {
            k1: fit.k1,
            k2: fit.k2,
        },
        fit.reference_m,
    )
    .ok()?;
    let cl = ClosedLoop::new(fit.omega, c).ok()?;
    StableRegion::with_default_box(&cl).ok()
}

/// Residuals and checks of `fit` on `trials`.
pub fn diagnose(trials: &[IdTrial], fit: &Fit) -> Diagnostics {
    let mut eps = Vec::new();
    let mut plant = Vec::new();
    let (mut zres2, mut zs, mut zs2, mut nz) = (0.0, 0.0, 0.0, 0usize);
    let mut phys = [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let (mut lin_x, mut lin_xd) = (Vec::new(), Vec::new());
    let mut switches = Vec::with_capacity(trials.len());
    for (j, t) in trials.iter().enumerate() {
        let n = t.samples.len();
        let mut sw = Vec::new();
        for (i, s) in t.samples.iter().enumerate() {
            let lab = fit.labels[j].get(i).copied().flatten();
            if i > 0 {
                if let (Some(a), Some(b)) = (fit.labels[j][i - 1], lab) {
                    if a != b {
                        sw.push((i as f64 * t.dt_s, a, b));
                    }
                }
            }
            // Residuals over the fitted samples only (not the guard intervals).
            if s.fit_weight <= 0.0 {
                continue;
            }
            let w2 = omega2_of(fit.omega_mode, fit.omega, s);
            let p = w2 * (s.x_m - s.zmp_m);
            eps.push(s.xdd_m_s2 - p);
            plant.push(p);
            let pp = s.omega2_phys * (s.x_m - s.zmp_m);
            if pp.is_finite() {
                let zd = if i > 0 && i + 1 < n {
                    (t.samples[i + 1].zmp_m - t.samples[i - 1].zmp_m) / (2.0 * t.dt_s)
                } else {
                    0.0
                };
                phys[0].push(s.xdd_m_s2 - pp);
                phys[1].push(pp);
                phys[2].push(s.xd_m_s);
                phys[3].push(s.xdd_m_s2);
                phys[4].push(zd);
            }
            if let Some(zp) = fit.predicted_zmp(trials, j, i) {
                zres2 += (s.zmp_m - zp).powi(2);
                zs += s.zmp_m;
                zs2 += s.zmp_m * s.zmp_m;
                nz += 1;
            }
            if lab == Some(Mode::S2) {
                lin_x.push(s.x_m);
                lin_xd.push(s.xd_m_s);
            }
        }
        switches.push(sw);
    }
    let rms = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let var_z = zs2 / nz.max(1) as f64 - (zs / nz.max(1) as f64).powi(2);
    let mut warnings = Vec::new();
    let excitation_corr = corr(&lin_x, &lin_xd);
    if excitation_corr.abs() > 0.95 {
        warnings.push(format!(
            "position and velocity move together in the linear mode (correlation {excitation_corr:.3}): k1 and k2 are poorly excited"
        ));
    }
    let region = region_of(fit);
    let mut crossings = LociCrossings::default();
    let mut trial_region = Vec::with_capacity(trials.len());
    if let Some(r) = &region {
        for (j, t) in trials.iter().enumerate() {
            let shift = fit.reference_m - fit.trial_reference_m(j);
            let raw: Vec<bool> = t
                .samples
                .iter()
                .map(|s| r.contains_state(State::new(s.x_m + shift, s.xd_m_s)))
                .collect();
            // Runs shorter than 0.1 s (flicker along the boundary) take their neighbours' side.
            let min_run = ((0.1 / t.dt_s).round() as usize).max(1);
            let mut runs: Vec<(bool, usize)> = Vec::new();
            for v in raw {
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
            let status = match (sides.first(), sides.iter().position(|v| !v)) {
                (None, _) => "none",
                (Some(true), None) => "inside",
                (Some(_), Some(out)) if sides[out..].contains(&true) => {
                    crossings.reentered += 1;
                    "reentered"
                }
                (Some(true), Some(_)) => {
                    crossings.left += 1;
                    "left"
                }
                (Some(false), _) => "outside",
            };
            trial_region.push(status);
        }
        if crossings.left + crossings.reentered > 0 {
            warnings.push(format!(
                "{} loci leave the identified stable region and {} come back into it: the model does not hold everywhere",
                crossings.left, crossings.reentered
            ));
        }
    }
    Diagnostics {
        rms_accel_m_s2: rms(&eps),
        rms_zmp_m: (zres2 / nz.max(1) as f64).sqrt(),
        one_minus_r2: if var_z > 0.0 {
            zres2 / nz as f64 / var_z
        } else {
            f64::NAN
        },
        table1_corr: corr(&eps, &plant),
        phys_corr: [
            corr(&phys[0], &phys[1]),
            corr(&phys[0], &phys[2]),
            corr(&phys[0], &phys[3]),
            corr(&phys[0], &phys[4]),
        ],
        excitation_corr,
        region_kind: region.as_ref().map(|r| r.kind().label().to_string()),
        strip_share: region
            .as_ref()
            .map(|r| r.area_share(r.domain(), 400).strip_share),
        crossings,
        trial_region,
        switches,
        warnings,
    }
}

/// Leave-one-trial-out: each trial's ZMP predicted by the fit of the others (the left-out trial gets
/// the others' mean reference); the RMS prediction error (m). The robust method keeps `fit`'s delay.
pub fn leave_one_trial_out(trials: &[IdTrial], opts: &Options, fit: &Fit) -> Result<f64, IdError> {
    use rayon::prelude::*;
    if trials.len() < 3 {
        return Err(IdError::TooLittle(
            "leave-one-trial-out needs at least 3 trials".into(),
        ));
    }
    let mut o = opts.clone();
    if o.method == Method::Robust {
        o.delays_s = vec![fit.delay_s];
    }
    o.start = Some(Start::from_fit(fit));
    let parts: Vec<Result<(f64, usize), IdError>> = (0..trials.len())
        .into_par_iter()
        .map(|j| {
            let rest: Vec<&IdTrial> = trials
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != j)
                .map(|(_, t)| t)
                .collect();
            let f = identify(&rest, &o)?;
            let c = f.intercepts_m.iter().sum::<f64>() / f.intercepts_m.len() as f64;
            let t = &trials[j];
            let d = f.delay_samples(t.dt_s);
            let (mut s, mut n) = (0.0, 0usize);
            for i in d..t.samples.len() {
                if t.samples[i].fit_weight <= 0.0 {
                    continue;
                }
                let p = &t.samples[i - d];
                let z = (c + f.k1 * p.x_m + f.k2 * p.xd_m_s).clamp(f.zmp_min_m, f.zmp_max_m);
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
