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
                n.add([s.x_m - s.zmp_m], s.plant_accel_m_s2, s.fit_weight);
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
            out.add([d], s.plant_accel_m_s2, 1.0);
        } else {
            inward.add([d], s.plant_accel_m_s2, 1.0);
        }
    }
    let a = out.solve()?[0];
    let b = inward.solve()?[0];
    (a > 0.0 && b > 0.0).then(|| (a.sqrt(), b.sqrt()))
}
