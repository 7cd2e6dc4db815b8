//! Zero-phase Butterworth filtering and derivatives of sampled signals.
//!
//! # Filter
//! A digital Butterworth low-pass of order $N$ designed as scipy's `butter(N, fc, fs=fs)`: the analog
//! prototype poles $e^{i\pi(2k + N + 1)/(2N)}$, the cutoff prewarped to $\Omega_c = 2 f_s \tan(\pi f_c / f_s)$,
//! the bilinear transform, unit gain at DC; applied as a transposed direct-form II filter (scipy's
//! `lfilter`). Zero phase: forward then backward (`filtfilt`), with odd padding at both ends and the
//! steady-state initial conditions of `lfilter_zi` scaled by the first sample of each pass.
//!
//! **Cutoff convention.** `cutoff_hz` is the design cutoff of each pass, as in the paper and in
//! scipy: the single pass is -3 dB there, the forward-backward result -6 dB (its -3 dB point is at
//! about 0.80 `cutoff_hz` for order 2). [`winter_corrected_cutoff_hz`] gives the design cutoff whose
//! forward-backward -3 dB point is a wanted frequency.
//!
//! **Padding.** [`Padding::Scipy`] reproduces scipy's default (`padlen = 3 max(len(a), len(b))`, 9
//! samples for order 2); [`Padding::Seconds`] pads by a duration (about 1 s by default in comzmp), which
//! short trials need (the filtfilt impulse response lasts about 0.5 s at 2 Hz).
//!
//! Written here because it is a few dozen lines that must match scipy to 1e-9; the filter crates
//! tried (see the project's notes) pad differently or lack initial conditions.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III ("a second-order Butterworth filter with 2 Hz of cutoff");
//! D. A. Winter, *Biomechanics and Motor Control of Human Movement* (the cutoff correction).

use num_complex::Complex64;

/// Errors of filter design.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// The cutoff must lie between 0 and the Nyquist frequency.
    #[error(
        "cutoff {cutoff_hz} Hz is not between 0 and the Nyquist frequency {nyquist_hz} Hz; lower the cutoff or check the sample rate"
    )]
    CutoffAboveNyquist {
        /// Cutoff asked for.
        cutoff_hz: f64,
        /// Half the sample rate.
        nyquist_hz: f64,
    },
    /// Order 1 to 4 (in transfer-function form, higher orders at low cutoffs lose precision).
    #[error("filter order {order} is not supported: use 1 to 4 (the paper uses 2)")]
    BadOrder {
        /// Order asked for.
        order: usize,
    },
    /// Too few samples for the padding.
    #[error(
        "{len} samples are too few for a padding of {padlen}: the signal needs more than the padding"
    )]
    TooShort {
        /// Samples.
        len: usize,
        /// Padding.
        padlen: usize,
    },
}

/// A digital filter in transfer-function form, `a[0] = 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// Numerator.
    pub b: Vec<f64>,
    /// Denominator (`a[0] = 1`).
    pub a: Vec<f64>,
}

fn poly_mul(p: &[Complex64], q: &[Complex64]) -> Vec<Complex64> {
    let mut r = vec![Complex64::new(0.0, 0.0); p.len() + q.len() - 1];
    for (i, x) in p.iter().enumerate() {
        for (j, y) in q.iter().enumerate() {
            r[i + j] += x * y;
        }
    }
    r
}

/// Design a Butterworth low-pass filter (scipy `butter(order, cutoff_hz, fs=sample_rate_hz)`).
pub fn butter_lowpass(
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
) -> Result<Filter, FilterError> {
    if !(1..=4).contains(&order) {
        return Err(FilterError::BadOrder { order });
    }
    let nyq = 0.5 * sample_rate_hz;
    if !(cutoff_hz > 0.0 && cutoff_hz < nyq) {
        return Err(FilterError::CutoffAboveNyquist {
            cutoff_hz,
            nyquist_hz: nyq,
        });
    }
    let fs2 = 2.0 * sample_rate_hz;
    let wc = fs2 * (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
    let n = order as f64;
    // Analog poles, scaled; bilinear z = (fs2 + s)/(fs2 - s); all zeros at z = -1.
    let mut den = vec![Complex64::new(1.0, 0.0)];
    let mut num = vec![Complex64::new(1.0, 0.0)];
    for k in 0..order {
        let theta = std::f64::consts::PI * (2.0 * k as f64 + n + 1.0) / (2.0 * n);
        let s = Complex64::from_polar(wc, theta);
        let z = (fs2 + s) / (fs2 - s);
        den = poly_mul(&den, &[Complex64::new(1.0, 0.0), -z]);
        num = poly_mul(&num, &[Complex64::new(1.0, 0.0), Complex64::new(1.0, 0.0)]);
    }
    let a: Vec<f64> = den.iter().map(|c| c.re).collect();
    let b0: Vec<f64> = num.iter().map(|c| c.re).collect();
    // Unit gain at DC (z = 1).
    let k = a.iter().sum::<f64>() / b0.iter().sum::<f64>();
    Ok(Filter {
        b: b0.iter().map(|v| v * k).collect(),
        a,
    })
}

/// The design cutoff (Hz) whose forward-backward filter of `order` is -3 dB at `wanted_hz`
/// (Winter's correction: for order 2, `wanted_hz / 0.802`).
pub fn winter_corrected_cutoff_hz(order: usize, wanted_hz: f64) -> f64 {
    // |H|^2 = 1/(1 + (f/fc)^(2N)) per pass; two passes: (1 + (f/fc)^(2N))^-1 = 1/sqrt(2).
    let c = (2f64.sqrt() - 1.0).powf(1.0 / (2.0 * order as f64));
    wanted_hz / c
}

impl Filter {
    /// Steady-state initial conditions for a unit step (scipy `lfilter_zi`).
    pub fn lfilter_zi(&self) -> Vec<f64> {
        let n = self.a.len().max(self.b.len());
        let m = n - 1;
        if m == 0 {
            return Vec::new();
        }
        let a = |i: usize| self.a.get(i).copied().unwrap_or(0.0);
        let b = |i: usize| self.b.get(i).copied().unwrap_or(0.0);
        // (I - companion(a)^T) zi = b[1:] - a[1:] b[0].
        let mut mat = vec![vec![0.0; m]; m];
        for (i, row) in mat.iter_mut().enumerate() {
            row[i] += 1.0;
            // companion(a)^T: first column -a[1..], superdiagonal ones.
            row[0] += a(i + 1);
            if i + 1 < m {
                row[i + 1] -= 1.0;
            }
        }
        let mut rhs: Vec<f64> = (1..n).map(|i| b(i) - a(i) * b(0)).collect();
        // Gaussian elimination with partial pivoting (m <= 4).
        for col in 0..m {
            let piv = (col..m)
                .max_by(|&i, &j| mat[i][col].abs().total_cmp(&mat[j][col].abs()))
                .unwrap_or(col);
            mat.swap(col, piv);
            rhs.swap(col, piv);
            let d = mat[col][col];
            let (top, bottom) = mat.split_at_mut(col + 1);
            let pivot = &top[col];
            for (k, row) in bottom.iter_mut().enumerate() {
                let f = row[col] / d;
                for (x, p) in row[col..].iter_mut().zip(&pivot[col..]) {
                    *x -= f * p;
                }
                rhs[col + 1 + k] -= f * rhs[col];
            }
        }
        let mut zi = vec![0.0; m];
        for r in (0..m).rev() {
            let s: f64 = (r + 1..m).map(|c| mat[r][c] * zi[c]).sum();
            zi[r] = (rhs[r] - s) / mat[r][r];
        }
        zi
    }

    /// Filter `x` (scipy `lfilter` with initial state `zi`), transposed direct form II.
    pub fn lfilter(&self, x: &[f64], zi: &[f64]) -> Vec<f64> {
        let n = self.a.len().max(self.b.len());
        let a = |i: usize| self.a.get(i).copied().unwrap_or(0.0);
        let b = |i: usize| self.b.get(i).copied().unwrap_or(0.0);
        let mut z: Vec<f64> = (0..n - 1)
            .map(|i| zi.get(i).copied().unwrap_or(0.0))
            .collect();
        let mut y = Vec::with_capacity(x.len());
        for &xi in x {
            let yi = b(0) * xi + z.first().copied().unwrap_or(0.0);
            for k in 0..n.saturating_sub(1) {
                let next = if k + 1 < n - 1 { z[k + 1] } else { 0.0 };
                z[k] = b(k + 1) * xi + next - a(k + 1) * yi;
            }
            y.push(yi);
        }
        y
    }
}

/// Padding of the zero-phase filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Padding {
    /// scipy's default: odd padding of `3 max(len(a), len(b))` samples.
    Scipy,
    /// Odd padding of this many seconds (limited to the signal length minus one).
    Seconds(f64),
}

/// Zero-phase filtering (scipy `filtfilt` with `padtype='odd'`).
pub fn filtfilt(filter: &Filter, x: &[f64], padlen: usize) -> Result<Vec<f64>, FilterError> {
    let n = x.len();
    if n <= padlen {
        return Err(FilterError::TooShort { len: n, padlen });
    }
    let mut ext = Vec::with_capacity(n + 2 * padlen);
    for i in (1..=padlen).rev() {
        ext.push(2.0 * x[0] - x[i]);
    }
    ext.extend_from_slice(x);
    for i in 1..=padlen {
        ext.push(2.0 * x[n - 1] - x[n - 1 - i]);
    }
    let zi = filter.lfilter_zi();
    let z0: Vec<f64> = zi.iter().map(|z| z * ext[0]).collect();
    let mut y = filter.lfilter(&ext, &z0);
    y.reverse();
    let z1: Vec<f64> = zi.iter().map(|z| z * y[0]).collect();
    let mut y = filter.lfilter(&y, &z1);
    y.reverse();
    Ok(y[padlen..padlen + n].to_vec())
}

/// Zero-phase Butterworth low-pass of a signal sampled at `sample_rate_hz`.
pub fn butter_filtfilt(
    x: &[f64],
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
    padding: Padding,
) -> Result<Vec<f64>, FilterError> {
    let f = butter_lowpass(order, cutoff_hz, sample_rate_hz)?;
    let padlen = match padding {
        Padding::Scipy => 3 * f.a.len().max(f.b.len()),
        Padding::Seconds(s) => {
            ((s * sample_rate_hz).round() as usize).min(x.len().saturating_sub(1))
        }
    };
    filtfilt(&f, x, padlen)
}

/// Central differences (one-sided at the ends): the derivative of `x` sampled every `dt_s`, same
/// length and time stamps as `x`.
pub fn derivative(x: &[f64], dt_s: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|i| {
            if i == 0 {
                (x[1] - x[0]) / dt_s
            } else if i == n - 1 {
                (x[n - 1] - x[n - 2]) / dt_s
            } else {
                (x[i + 1] - x[i - 1]) / (2.0 * dt_s)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_matches_the_closed_form() {
        let f = butter_lowpass(2, 2.0, 1000.0).unwrap();
        let k = (std::f64::consts::PI * 2.0 / 1000.0).tan();
        let norm = 1.0 / (1.0 + 2f64.sqrt() * k + k * k);
        let b0 = k * k * norm;
        assert!((f.b[0] - b0).abs() < 1e-15 && (f.b[1] - 2.0 * b0).abs() < 1e-15);
        assert!((f.a[1] - 2.0 * (k * k - 1.0) * norm).abs() < 1e-14);
        assert!((f.a[2] - (1.0 - 2f64.sqrt() * k + k * k) * norm).abs() < 1e-14);
    }

    #[test]
    fn a_ramp_stays_a_ramp_and_the_cutoff_halves_the_amplitude() {
        let fs = 200.0;
        let x: Vec<f64> = (0..2000).map(|i| 0.01 * i as f64).collect();
        let y = butter_filtfilt(&x, 2, 2.0, fs, Padding::Seconds(1.0)).unwrap();
        // Exact away from the ends; within the padding's decayed start transient at the ends.
        for (i, (a, b)) in x.iter().zip(&y).enumerate() {
            let tol = if (400..1600).contains(&i) { 1e-9 } else { 1e-4 };
            assert!((a - b).abs() < tol, "{i}: {a} {b}");
        }
        // A sine at the design cutoff: forward-backward gain 1/2 (-6 dB).
        let s: Vec<f64> = (0..20000)
            .map(|i| (2.0 * std::f64::consts::PI * 2.0 * i as f64 / fs).sin())
            .collect();
        let y = butter_filtfilt(&s, 2, 2.0, fs, Padding::Seconds(1.0)).unwrap();
        let amp = y[5000..15000].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((amp - 0.5).abs() < 2e-3, "{amp}");
        // Winter: design 2 / 0.802 Hz for -3 dB at 2 Hz.
        assert!((winter_corrected_cutoff_hz(2, 2.0) - 2.0 / 0.802).abs() < 2e-3);
    }

    #[test]
    fn zero_phase_means_time_reversal_symmetry() {
        let x: Vec<f64> = (0..500).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        // Symmetric up to the initial-condition transients, which 3 s of padding make negligible.
        let y = butter_filtfilt(&x, 2, 5.0, 100.0, Padding::Seconds(3.0)).unwrap();
        let mut xr = x.clone();
        xr.reverse();
        let mut yr = butter_filtfilt(&xr, 2, 5.0, 100.0, Padding::Seconds(3.0)).unwrap();
        yr.reverse();
        for (a, b) in y.iter().zip(&yr) {
            assert!((a - b).abs() < 1e-9, "{a} {b}");
        }
    }

    #[test]
    fn steady_state_initial_conditions_for_every_order() {
        for order in 1..=4 {
            let f = butter_lowpass(order, 3.0, 250.0).unwrap();
            let zi = f.lfilter_zi();
            let y = f.lfilter(&[1.0; 50], &zi);
            for v in y {
                assert!((v - 1.0).abs() < 1e-9, "order {order}: {v}");
            }
        }
    }

    #[test]
    fn derivative_of_t_squared() {
        let dt = 0.01;
        let x: Vec<f64> = (0..100).map(|i| (i as f64 * dt).powi(2)).collect();
        let d = derivative(&x, dt);
        for (i, v) in d.iter().enumerate().skip(1).take(98) {
            assert!((v - 2.0 * i as f64 * dt).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_designs_are_refused() {
        assert!(butter_lowpass(2, 600.0, 1000.0).is_err());
        assert!(butter_lowpass(0, 2.0, 1000.0).is_err());
        assert!(butter_filtfilt(&[1.0; 5], 2, 2.0, 1000.0, Padding::Scipy).is_err());
    }
}
