//! The residual map: where in the phase plane the identified controller predicts the ZMP less
//! well. The RMS of the measured minus the predicted ZMP over the fitted samples, in cells of the
//! plane relative to each trial's reference.

use super::{Fit, IdTrial, region_of};

/// The RMS ZMP residual (m) per cell of a grid over the phase plane, positions relative to each
/// trial's reference.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualMap {
    /// The x range of the grid (m, relative to the reference).
    pub x_range_m: (f64, f64),
    /// The xd range of the grid (m/s).
    pub xd_range_m_s: (f64, f64),
    /// `rms_m[ix][iv]`: the RMS residual (m) of the cell, `None` where no fitted sample falls.
    pub rms_m: Vec<Vec<Option<f64>>>,
}

/// The residual map of `fit` on `trials` in `nx` by `nv` cells over the identified region's
/// default box (about the reference), or x within ±0.5 m and xd within ±1.5 m/s without a region.
pub fn residual_map(fit: &Fit, trials: &[IdTrial], nx: usize, nv: usize) -> ResidualMap {
    let (nx, nv) = (nx.max(1), nv.max(1));
    let reference = fit.controller.reference_m;
    let (xr, vr) = match region_of(fit) {
        Some(reg) => {
            let b = *reg.domain();
            ((b.x.0 - reference, b.x.1 - reference), b.xd)
        }
        None => ((-0.5, 0.5), (-1.5, 1.5)),
    };
    let mut sum = vec![vec![(0.0, 0usize); nv]; nx];
    for (j, t) in trials.iter().enumerate() {
        let refj = fit.trial_reference_m(j);
        for (i, smp) in t.samples.iter().enumerate() {
            if smp.fit_weight <= 0.0 {
                continue;
            }
            let Some(zp) = fit.predicted_zmp(trials, j, i) else {
                continue;
            };
            let fx = (smp.x_m - refj - xr.0) / (xr.1 - xr.0);
            let fv = (smp.xd_m_s - vr.0) / (vr.1 - vr.0);
            if (0.0..1.0).contains(&fx) && (0.0..1.0).contains(&fv) {
                let c = &mut sum[(fx * nx as f64) as usize][(fv * nv as f64) as usize];
                c.0 += (smp.zmp_m - zp).powi(2);
                c.1 += 1;
            }
        }
    }
    ResidualMap {
        x_range_m: xr,
        xd_range_m_s: vr,
        rms_m: sum
            .iter()
            .map(|col| {
                col.iter()
                    .map(|(s2, n)| (*n > 0).then(|| (s2 / *n as f64).sqrt()))
                    .collect()
            })
            .collect(),
    }
}
