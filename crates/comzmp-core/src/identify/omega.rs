//! omega: the plant's natural frequency from the acceleration (fitted) or from the plates
//! (physical), and by direction of motion.

use super::*;

/// The per-sample $\omega^2$ of a fit's plant.
pub fn omega2_of(mode: OmegaMode, omega: f64, s: &IdSample) -> f64 {
    match mode {
        OmegaMode::Fit => omega * omega,
        OmegaMode::Physical | OmegaMode::Auto => s.omega2_phys,
        OmegaMode::Varying => s.omega2_kin,
    }
}

/// What one trial gives the plant's $\omega$, over its fitted samples: the regression of the
/// plant's acceleration on $x - x_Z$ (all samples, and split by the direction of motion), the
/// sums of the finite per-sample $\omega^2$, and the counts [`OmegaMode::resolve`] reads. The
/// estimates are functions of these sums, so a trial drawn several times (the bootstrap) is a
/// count.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct OmegaStats {
    fit: Normal<1>,
    outward: Normal<1>,
    inward: Normal<1>,
    phys: (f64, usize),
    kin: (f64, usize),
    n_fit: usize,
    phys_positive: usize,
    deviation2: f64,
}

impl OmegaStats {
    /// The sums of trial `t`.
    pub(super) fn of(t: &IdTrial) -> Self {
        let mut o = OmegaStats::default();
        for s in t.samples.iter().filter(|s| s.fit_weight > 0.0) {
            let d = s.x_m - s.zmp_m;
            o.fit.add([d], s.plant_accel_m_s2, s.fit_weight);
            if s.xd_m_s * d > 0.0 {
                o.outward.add([d], s.plant_accel_m_s2, 1.0);
            } else {
                o.inward.add([d], s.plant_accel_m_s2, 1.0);
            }
            for (v, acc) in [(s.omega2_phys, &mut o.phys), (s.omega2_kin, &mut o.kin)] {
                if v.is_finite() {
                    acc.0 += v;
                    acc.1 += 1;
                }
            }
            o.n_fit += 1;
            o.phys_positive += usize::from(s.omega2_phys.is_finite() && s.omega2_phys > 0.0);
            o.deviation2 += d * d;
        }
        o
    }
}

/// The sum of normal equations counted `k` times.
fn add_normal(acc: &mut Normal<1>, n: &Normal<1>, k: f64) {
    acc.xtx[0][0] += k * n.xtx[0][0];
    acc.xty[0] += k * n.xty[0];
    acc.weight += k * n.weight;
}

/// [`OmegaMode::resolve`] of trials given by their sums, each counted `k` times.
pub(super) fn resolve_of(mode: OmegaMode, parts: &[(&OmegaStats, f64)]) -> OmegaMode {
    if mode != OmegaMode::Auto {
        return mode;
    }
    let n: f64 = parts.iter().map(|(o, k)| k * o.n_fit as f64).sum();
    let finite: f64 = parts.iter().map(|(o, k)| k * o.phys_positive as f64).sum();
    if n > 0.0 && finite >= 0.9 * n {
        OmegaMode::Physical
    } else {
        OmegaMode::Fit
    }
}

/// $\omega$ of the plant: least squares of $\ddot x$ on $x - x_Z$ ([`OmegaMode::Fit`]) or the root
/// of the mean per-sample value.
pub fn plant_omega<T: Borrow<IdTrial>>(trials: &[T], mode: OmegaMode) -> Result<f64, IdError> {
    let stats: Vec<OmegaStats> = trials.iter().map(|t| OmegaStats::of(t.borrow())).collect();
    let parts: Vec<(&OmegaStats, f64)> = stats.iter().map(|o| (o, 1.0)).collect();
    plant_omega_of(&parts, mode)
}

/// [`plant_omega`] of trials given by their sums, each counted `k` times.
pub(super) fn plant_omega_of(
    parts: &[(&OmegaStats, f64)],
    mode: OmegaMode,
) -> Result<f64, IdError> {
    let mode = resolve_of(mode, parts);
    let w2 = match mode {
        OmegaMode::Fit => {
            let mut n = Normal::<1>::default();
            for (o, k) in parts {
                add_normal(&mut n, &o.fit, *k);
            }
            n.solve().ok_or_else(|| {
                IdError::Singular("the COM never leaves the ZMP: omega cannot be fitted".into())
            })?[0]
        }
        OmegaMode::Physical | OmegaMode::Varying | OmegaMode::Auto => {
            let (mut sum, mut n) = (0.0, 0.0);
            for (o, k) in parts {
                let (s, c) = if mode == OmegaMode::Physical {
                    o.phys
                } else {
                    o.kin
                };
                sum += k * s;
                n += k * c as f64;
            }
            if n == 0.0 {
                return Err(IdError::TooLittle(format!(
                    "no finite {} omega^2 samples",
                    mode.label()
                )));
            }
            sum / n
        }
    };
    if w2 > 0.0 && w2.is_finite() {
        return Ok(w2.sqrt());
    }
    // Why: too little excursion of the COM from the ZMP (quiet standing), or a plant that pulls
    // the COM towards the ZMP, which points to a wrong axis or sign.
    let sum: f64 = parts.iter().map(|(o, k)| k * o.deviation2).sum();
    let n: f64 = parts.iter().map(|(o, k)| k * o.n_fit as f64).sum();
    let rms_mm = 1e3 * (sum / n.max(1.0)).sqrt();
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
    let stats: Vec<OmegaStats> = trials.iter().map(|t| OmegaStats::of(t.borrow())).collect();
    let parts: Vec<(&OmegaStats, f64)> = stats.iter().map(|o| (o, 1.0)).collect();
    omega_by_direction_of(&parts)
}

/// [`omega_by_direction`] of trials given by their sums, each counted `k` times.
pub(super) fn omega_by_direction_of(parts: &[(&OmegaStats, f64)]) -> Option<(f64, f64)> {
    let (mut out, mut inward) = (Normal::<1>::default(), Normal::<1>::default());
    for (o, k) in parts {
        add_normal(&mut out, &o.outward, *k);
        add_normal(&mut inward, &o.inward, *k);
    }
    let a = out.solve()?[0];
    let b = inward.solve()?[0];
    (a > 0.0 && b > 0.0).then(|| (a.sqrt(), b.sqrt()))
}
