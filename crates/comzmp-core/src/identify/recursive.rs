//! A recursive (online) estimator of the same parameters, sample by sample, for the live display.
//!
//! $\omega^2$ as the running mean of the physical $F_z/(m z)$ where nine samples in ten carry it (as
//! [`super::OmegaMode::Auto`] offline: the fit of the acceleration is biased low by the filter and
//! by noise in $x - x_Z$ over short trials), else by scalar recursive least squares of $\ddot x$ on
//! $x - x_Z$; the gains and intercept by
//! three-parameter recursive least squares of the ZMP on $(1, x, \dot x)$ over the samples it labels
//! linear; the limits as running means of the ZMP over the samples it labels saturated. Labels come
//! from the current estimate's partition once it has enough linear samples (before that, from the
//! ZMP's position within the range seen so far), and a sample is used only when it lies clearly
//! inside its mode (a margin from the switching lines), so the rounded corners of filtered
//! saturation do not leak into the gains. A forgetting factor below 1 lets the estimate follow slow
//! changes.
//!
//! The journal successor (Sugihara, Kaneta, Murai 2022) reports that a motion's first half suffices;
//! the tests check that claim on simulated trials.

// Dense matrix code indexes rows and columns by number.
#![allow(clippy::needless_range_loop)]

use super::IdSample;
use crate::model::ControllerParams;

/// The running estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecursiveEstimate {
    /// The controller so far (lab frame); a number is NaN until the data carry it ($\omega$ before
    /// the first informative sample, the gains and the reference before 20 samples of S2).
    pub controller: ControllerParams,
    /// Samples seen.
    pub samples: usize,
    /// Samples used for the gains.
    pub linear_samples: usize,
    /// Samples that went to each mode's estimate (S1: the upper limit, S2: the gains, S3: the
    /// lower limit).
    pub samples_per_mode: [usize; 3],
    /// $\omega$ is the physical one ($F_z/(m z)$), not the fit of the acceleration.
    pub omega_physical: bool,
}

/// Recursive estimator state.
#[derive(Debug, Clone, PartialEq)]
pub struct RecursiveEstimator {
    lambda: f64,
    margin_m: f64,
    w2_num: f64,
    w2_den: f64,
    theta: [f64; 3],
    p: [[f64; 3]; 3],
    n_lin: usize,
    sums: [(f64, f64); 2],
    lo: f64,
    hi: f64,
    n: usize,
    /// Running sum and weight of the physical $\omega^2$, and the samples that had one.
    phys: (f64, f64),
    n_phys: usize,
    n_saturated: [usize; 2],
}

impl Default for RecursiveEstimator {
    fn default() -> Self {
        Self::new(1.0, 0.01)
    }
}

impl RecursiveEstimator {
    /// A fresh estimator with forgetting factor `lambda` (1 = none; e.g. 0.999 at 200 Hz forgets over
    /// about 5 s) and a labelling margin (m) from the switching lines.
    pub fn new(lambda: f64, margin_m: f64) -> Self {
        let big = 1e6;
        Self {
            lambda: lambda.clamp(0.9, 1.0),
            margin_m: margin_m.max(0.0),
            w2_num: 0.0,
            w2_den: 0.0,
            theta: [0.0; 3],
            p: [[big, 0.0, 0.0], [0.0, big, 0.0], [0.0, 0.0, big]],
            n_lin: 0,
            sums: [(0.0, 0.0); 2],
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
            n: 0,
            phys: (0.0, 0.0),
            n_phys: 0,
            n_saturated: [0; 2],
        }
    }

    fn limits(&self) -> (f64, f64) {
        let mean = |(s, w): (f64, f64), fallback: f64| if w > 0.0 { s / w } else { fallback };
        (mean(self.sums[1], self.lo), mean(self.sums[0], self.hi))
    }

    /// The estimate now.
    pub fn estimate(&self) -> RecursiveEstimate {
        let (zmin, zmax) = self.limits();
        let [c, k1, k2] = self.theta;
        let ready = self.n_lin >= 20;
        let omega_physical = self.n_phys > 0 && self.phys.1 > 0.0 && self.n_phys * 10 >= self.n * 9;
        let controller = ControllerParams {
            omega: if omega_physical {
                (self.phys.0 / self.phys.1).sqrt()
            } else if self.w2_den > 0.0 && self.w2_num > 0.0 {
                (self.w2_num / self.w2_den).sqrt()
            } else {
                f64::NAN
            },
            zmp_min_m: zmin,
            zmp_max_m: zmax,
            k1: if ready { k1 } else { f64::NAN },
            k2: if ready { k2 } else { f64::NAN },
            reference_m: if ready && (1.0 - k1).abs() > 1e-9 {
                c / (1.0 - k1)
            } else {
                f64::NAN
            },
        };
        RecursiveEstimate {
            controller,
            samples: self.n,
            linear_samples: self.n_lin,
            samples_per_mode: [self.n_saturated[0], self.n_lin, self.n_saturated[1]],
            omega_physical,
        }
    }

    /// Take one sample; returns the updated estimate.
    pub fn update(&mut self, s: &IdSample) -> RecursiveEstimate {
        let finite = s.x_m.is_finite()
            && s.xd_m_s.is_finite()
            && s.plant_accel_m_s2.is_finite()
            && s.zmp_m.is_finite();
        if !finite {
            return self.estimate();
        }
        self.n += 1;
        let l = self.lambda;
        let d = s.x_m - s.zmp_m;
        self.w2_num = l * self.w2_num + d * s.plant_accel_m_s2;
        self.w2_den = l * self.w2_den + d * d;
        let w2p = s.omega2_phys;
        if w2p.is_finite() && w2p > 0.0 {
            self.phys = (l * self.phys.0 + w2p, l * self.phys.1 + 1.0);
            self.n_phys += 1;
        }
        self.lo = self.lo.min(s.zmp_m);
        self.hi = self.hi.max(s.zmp_m);
        let (zmin, zmax) = self.limits();
        let m = self.margin_m;
        let phi = [1.0, s.x_m, s.xd_m_s];
        // Label: by the estimate's partition once it has linear samples, else by the ZMP's place in
        // the range seen so far.
        let (linear, upper, lower) = if self.n_lin >= 20 {
            let cmd: f64 = (0..3).map(|k| self.theta[k] * phi[k]).sum();
            (
                cmd > zmin + m && cmd < zmax - m && s.zmp_m > zmin + m && s.zmp_m < zmax - m,
                cmd >= zmax + m,
                cmd <= zmin - m,
            )
        } else {
            let r = self.hi - self.lo;
            (
                r > 4.0 * m && s.zmp_m > self.lo + 0.25 * r && s.zmp_m < self.hi - 0.25 * r,
                false,
                false,
            )
        };
        for (k, on) in [(0, upper), (1, lower)] {
            self.n_saturated[k] += usize::from(on);
            let (sum, w) = self.sums[k];
            self.sums[k] = if on {
                (l * sum + s.zmp_m, l * w + 1.0)
            } else {
                (l * sum, l * w)
            };
        }
        if linear {
            // RLS: K = P phi / (lambda + phi' P phi); theta += K e; P = (P - K phi' P) / lambda.
            let pphi: [f64; 3] =
                std::array::from_fn(|a| (0..3).map(|b| self.p[a][b] * phi[b]).sum());
            let denom = l + (0..3).map(|a| phi[a] * pphi[a]).sum::<f64>();
            let gain: [f64; 3] = std::array::from_fn(|a| pphi[a] / denom);
            let e = s.zmp_m - (0..3).map(|k| self.theta[k] * phi[k]).sum::<f64>();
            for a in 0..3 {
                self.theta[a] += gain[a] * e;
            }
            let mut p = self.p;
            for a in 0..3 {
                for b in 0..3 {
                    p[a][b] = (self.p[a][b] - gain[a] * pphi[b]) / l;
                }
            }
            self.p = p;
            self.n_lin += 1;
        }
        self.estimate()
    }
}
