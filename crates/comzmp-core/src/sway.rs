//! Posturography: the standard sway measures of a centre-of-pressure (or COM) trajectory in the
//! horizontal plane, per axis (medio-lateral, antero-posterior) and in the plane.
//!
//! The trajectory is low-passed first (the project's zero-phase Butterworth, [`SwayOptions::cutoff_hz`];
//! 0 keeps the raw signal), over the whole recording (the stretch of defined samples around the
//! window, where some are not numbers), and only then cut to the analysis window, so the window
//! carries no filter transient. Every measure is taken about the window's mean.
//!
//! Per axis:
//! - **range** (max - min), **RMS** about the mean (population, 1/n), **path length** $\sum |\Delta x|$
//!   and **mean velocity** (path length over the duration $(n-1)/f_s$);
//! - the **power spectrum** by Welch's method ([`welch_psd`]: periodic Hann window, 50 % overlap,
//!   each segment's mean removed, one-sided density in m²/Hz, as scipy's `signal.welch` with
//!   `detrend='constant'`), and from its bins with $0 < f \le$ [`SwayOptions::spectrum_max_hz`]: the
//!   **total power** $\sum P\,\Delta f$, **F50** and **F95** (the lowest bin frequency at which the
//!   cumulative power reaches 50 % and 95 % of the total), the **centroid frequency**
//!   $\mu_1/\mu_0$ and the **frequency dispersion** $\sqrt{1 - \mu_1^2/(\mu_0 \mu_2)}$ with
//!   $\mu_k = \sum f^k P$ (Vieira et al. 2009; Prieto et al. 1996). F50 and F95 are bin
//!   frequencies: exact to the resolution $f_s / N_{seg}$.
//!
//! In the plane (about the mean point):
//! - **path length** $\sum |\Delta \mathbf p|$ and **mean velocity** (over the duration);
//! - **mean distance** and **RMS distance** from the mean point;
//! - the **95 % prediction ellipse** (Schubert and Kirchner 2014): the ellipse that holds a new
//!   sample with probability 0.95 under a bivariate normal, $\chi^2_{2,0.95} = -2\ln 0.05 = 5.9915$
//!   times the sample covariance (1/(n-1)); area $\pi\,\chi^2 \sqrt{\lambda_1 \lambda_2}$, semi-axes
//!   $\sqrt{\chi^2 \lambda_i}$, and the major axis's angle from the medio-lateral axis towards the
//!   antero-posterior one. This is not the older confidence ellipse (an F quantile, describing the
//!   mean rather than the samples), which the literature often confuses with it;
//! - **sway area per second** (Hufschmidt et al. 1980): the area swept by the radius from the mean
//!   point, $\frac{1}{2T}\sum |x_i y_{i+1} - x_{i+1} y_i|$.
//!
//! Defaults (Duarte and Freitas 2010): a 10 Hz low-pass (second-order Butterworth run forwards and
//! backwards, scipy's padding), Welch segments of 20 s (0.05 Hz resolution; the whole window when it
//! is shorter), spectral measures up to 5 Hz (quiet-standing sway has practically no power above).
//!
//! ## References
//! Prieto TE et al. (1996) IEEE Trans Biomed Eng 43:956-966; Schubert P, Kirchner M (2014) Gait
//! Posture 39:518-522; Duarte M, Freitas SMSF (2010) Rev Bras Fisioter 14:183-192; Hufschmidt A et
//! al. (1980) Arch Psychiatr Nervenkr 228:135-150; Vieira TMM et al. (2009) J
//! Electromyogr Kinesiol 19:e513-e519.

use crate::signal::{FilterError, Padding, butter_filtfilt_many};
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// $\chi^2$ with 2 degrees of freedom at 0.95: $-2 \ln 0.05$.
pub const CHI2_2DOF_95: f64 = 5.991_464_547_107_979;

/// How the measures are taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwayOptions {
    /// Low-pass cutoff (Hz) of the zero-phase Butterworth applied before any measure; 0 for the
    /// raw signal.
    pub cutoff_hz: f64,
    /// The Butterworth's order (each pass; the zero-phase filter's is twice it).
    pub filter_order: usize,
    /// The analysis window (s from the first sample), `None` for the whole recording.
    pub window_s: Option<[f64; 2]>,
    /// Welch segment length (s); the whole window where it is shorter.
    pub segment_s: f64,
    /// Highest frequency (Hz) of the spectral measures.
    pub spectrum_max_hz: f64,
}

impl Default for SwayOptions {
    fn default() -> Self {
        Self {
            cutoff_hz: 10.0,
            filter_order: 2,
            window_s: None,
            segment_s: 20.0,
            spectrum_max_hz: 5.0,
        }
    }
}

/// The spectral measures of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumMeasures {
    /// Power in the band (m²).
    pub total_power_m2: f64,
    /// Frequency below which half the band's power lies (Hz).
    pub f50_hz: f64,
    /// Frequency below which 95 % of the band's power lies (Hz).
    pub f95_hz: f64,
    /// Centroid frequency $\mu_1/\mu_0$ (Hz).
    pub centroid_hz: f64,
    /// Frequency dispersion $\sqrt{1 - \mu_1^2/(\mu_0\mu_2)}$ (0 for a pure tone, 1 at most).
    pub dispersion: f64,
    /// Bin spacing of the spectrum (Hz): the resolution of F50 and F95.
    pub resolution_hz: f64,
}

/// The measures of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisMeasures {
    /// max - min (m).
    pub range_m: f64,
    /// RMS about the mean (m).
    pub rms_m: f64,
    /// $\sum |\Delta x|$ (m).
    pub path_length_m: f64,
    /// Path length over the duration (m/s).
    pub mean_velocity_m_s: f64,
    /// The spectrum's measures.
    pub spectrum: SpectrumMeasures,
}

/// The 95 % prediction ellipse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse95 {
    /// Area (m²).
    pub area_m2: f64,
    /// Semi-major axis (m).
    pub semi_major_m: f64,
    /// Semi-minor axis (m).
    pub semi_minor_m: f64,
    /// Angle of the major axis from the medio-lateral axis towards the antero-posterior one (rad,
    /// in (-pi/2, pi/2]).
    pub angle_rad: f64,
}

/// The measures in the plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneMeasures {
    /// $\sum |\Delta \mathbf p|$ (m).
    pub path_length_m: f64,
    /// Path length over the duration (m/s).
    pub mean_velocity_m_s: f64,
    /// Mean distance from the mean point (m).
    pub mean_distance_m: f64,
    /// RMS distance from the mean point (m).
    pub rms_distance_m: f64,
    /// The 95 % prediction ellipse.
    pub ellipse95: Ellipse95,
    /// Area swept per second by the radius from the mean point (m²/s).
    pub sway_area_per_s_m2_s: f64,
}

/// Every measure of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwayMeasures {
    /// Samples in the window.
    pub samples: usize,
    /// Duration of the window, $(n-1)/f_s$ (s).
    pub duration_s: f64,
    /// Medio-lateral axis.
    pub ml: AxisMeasures,
    /// Antero-posterior axis.
    pub ap: AxisMeasures,
    /// The plane.
    pub plane: PlaneMeasures,
}

/// Why the measures cannot be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwayError {
    /// The filter cannot be designed or run.
    #[error("{0}")]
    Filter(#[from] FilterError),
    /// Too few samples.
    #[error(
        "{samples} samples in the analysis window: at least {needed} are needed; widen --window-s or check the file"
    )]
    TooShort {
        /// Samples in the window.
        samples: usize,
        /// Samples needed.
        needed: usize,
    },
    /// A sample is not a number.
    #[error(
        "{count} samples of the analysis window are not numbers (the first at sample {first}): the COP is undefined there (an unloaded plate?); choose a window without them (--window-s)"
    )]
    NotFinite {
        /// How many.
        count: usize,
        /// The first (0-based, in the recording).
        first: usize,
    },
    /// A setting out of range.
    #[error("{0}")]
    Setting(String),
}

/// Fewest samples the measures need.
pub const MIN_SAMPLES: usize = 16;

/// The sway measures of the trajectory (`ml_m`, `ap_m`) sampled at `rate_hz`.
pub fn sway_measures(
    ml_m: &[f64],
    ap_m: &[f64],
    rate_hz: f64,
    opts: &SwayOptions,
) -> Result<SwayMeasures, SwayError> {
    let [ml, ap] = prepare(ml_m, ap_m, rate_hz, opts)?;
    prepared_measures(&ml, &ap, rate_hz, opts)
}

/// [`sway_measures`] of a trajectory already [`prepare`]d with `opts` (a caller that needs the
/// prepared samples too prepares them once).
pub fn prepared_measures(
    ml: &[f64],
    ap: &[f64],
    rate_hz: f64,
    opts: &SwayOptions,
) -> Result<SwayMeasures, SwayError> {
    let n = ml.len();
    if n < MIN_SAMPLES {
        return Err(SwayError::TooShort {
            samples: n,
            needed: MIN_SAMPLES,
        });
    }
    let duration_s = (n - 1) as f64 / rate_hz;
    let segment = segment_samples(opts.segment_s, rate_hz, n);
    let axis = |v: &[f64]| -> AxisMeasures {
        let mean = mean(v);
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let rms_m = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let path_length_m: f64 = v.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        let (f, p) = welch_psd(v, rate_hz, segment);
        AxisMeasures {
            range_m: hi - lo,
            rms_m,
            path_length_m,
            mean_velocity_m_s: path_length_m / duration_s,
            spectrum: spectrum_measures(&f, &p, opts.spectrum_max_hz),
        }
    };
    let ml_measures = axis(ml);
    let ap_measures = axis(ap);
    let (mx, my) = (mean(ml), mean(ap));
    let x: Vec<f64> = ml.iter().map(|v| v - mx).collect();
    let y: Vec<f64> = ap.iter().map(|v| v - my).collect();
    let path_length_m: f64 = (1..n)
        .map(|i| (x[i] - x[i - 1]).hypot(y[i] - y[i - 1]))
        .sum();
    let mean_distance_m = (0..n).map(|i| x[i].hypot(y[i])).sum::<f64>() / n as f64;
    let rms_distance_m = ((0..n).map(|i| x[i] * x[i] + y[i] * y[i]).sum::<f64>() / n as f64).sqrt();
    let swept: f64 = (1..n)
        .map(|i| (x[i - 1] * y[i] - x[i] * y[i - 1]).abs())
        .sum();
    Ok(SwayMeasures {
        samples: n,
        duration_s,
        ml: ml_measures,
        ap: ap_measures,
        plane: PlaneMeasures {
            path_length_m,
            mean_velocity_m_s: path_length_m / duration_s,
            mean_distance_m,
            rms_distance_m,
            ellipse95: ellipse95(&x, &y),
            sway_area_per_s_m2_s: 0.5 * swept / duration_s,
        },
    })
}

/// The trajectory checked, low-passed over the whole recording (the stretch of defined samples
/// around the window) and cut to the window: what every measure is taken on.
pub fn prepare(
    ml: &[f64],
    ap: &[f64],
    rate_hz: f64,
    opts: &SwayOptions,
) -> Result<[Vec<f64>; 2], SwayError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(SwayError::Setting(format!(
            "sample rate {rate_hz} Hz: it must be a positive number"
        )));
    }
    if ml.len() != ap.len() {
        return Err(SwayError::Setting(format!(
            "{} medio-lateral and {} antero-posterior samples: the axes must have as many",
            ml.len(),
            ap.len()
        )));
    }
    if !(opts.segment_s.is_finite() && opts.segment_s > 0.0) {
        return Err(SwayError::Setting(format!(
            "Welch segment {} s: it must be a positive number of seconds",
            opts.segment_s
        )));
    }
    if !(opts.spectrum_max_hz.is_finite() && opts.spectrum_max_hz > 0.0) {
        return Err(SwayError::Setting(format!(
            "spectral band up to {} Hz: it must be a positive frequency",
            opts.spectrum_max_hz
        )));
    }
    if !(opts.cutoff_hz.is_finite() && opts.cutoff_hz >= 0.0) {
        return Err(SwayError::Setting(format!(
            "cutoff {} Hz: give a positive cutoff, or 0 for the raw signal",
            opts.cutoff_hz
        )));
    }
    let (lo, hi) = match opts.window_s {
        None => (0, ml.len()),
        Some([a, b]) => {
            if !(a.is_finite() && b.is_finite() && a >= 0.0 && b > a) {
                return Err(SwayError::Setting(format!(
                    "window {a},{b} s: give A,B with 0 <= A < B (s from the first sample)"
                )));
            }
            let lo = (a * rate_hz).ceil() as usize;
            let hi = ((b * rate_hz).floor() as usize + 1).min(ml.len());
            (lo.min(hi), hi)
        }
    };
    if hi - lo < MIN_SAMPLES {
        return Err(SwayError::TooShort {
            samples: hi - lo,
            needed: MIN_SAMPLES,
        });
    }
    // The window must be defined throughout; the filter runs over the whole stretch of defined
    // samples around it (the recording, where every sample is a number).
    let finite = |i: usize| ml[i].is_finite() && ap[i].is_finite();
    let count = (lo..hi).filter(|&i| !finite(i)).count();
    if count > 0 {
        let first = (lo..hi).find(|&i| !finite(i)).unwrap_or(lo);
        return Err(SwayError::NotFinite { count, first });
    }
    if opts.cutoff_hz == 0.0 {
        return Ok([ml[lo..hi].to_vec(), ap[lo..hi].to_vec()]);
    }
    let start = (0..lo).rev().find(|&i| !finite(i)).map_or(0, |i| i + 1);
    let end = (hi..ml.len()).find(|&i| !finite(i)).unwrap_or(ml.len());
    let [f_ml, f_ap] = butter_filtfilt_many(
        [&ml[start..end], &ap[start..end]],
        opts.filter_order,
        opts.cutoff_hz,
        rate_hz,
        Padding::Scipy,
    )?;
    Ok([
        f_ml[lo - start..hi - start].to_vec(),
        f_ap[lo - start..hi - start].to_vec(),
    ])
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The extrapolated centre of mass (Hof et al. 2005) along one axis: $x + \dot x/\omega_0$ with
/// $\omega_0 = \sqrt{g/l}$, `com_height_m` the pendulum length $l$ and $\dot x$ by central differences
/// (one-sided at the ends) of `com_m` sampled at `rate_hz`. It is where the COM would come to rest
/// over a support point: the capture point of the linear inverted pendulum.
pub fn extrapolated_com(com_m: &[f64], rate_hz: f64, com_height_m: f64) -> Vec<f64> {
    let w0 = (crate::model::GRAVITY_M_S2 / com_height_m).sqrt();
    let v = crate::signal::derivative(com_m, 1.0 / rate_hz);
    com_m.iter().zip(&v).map(|(x, xd)| x + xd / w0).collect()
}

/// The margin of stability to one edge of the support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeMargin {
    /// The edge (m).
    pub edge_m: f64,
    /// Smallest margin (m; negative: the extrapolated COM passed the edge).
    pub min_m: f64,
    /// When it was smallest (s from the window's start).
    pub at_s: f64,
    /// Time with the margin below the threshold (s: samples times the sample interval).
    pub time_below_s: f64,
}

/// The margins of stability (Hof et al. 2005) of an extrapolated COM to the two edges of the
/// support along its axis.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginOfStability {
    /// To the lower edge: $x_{CoM,ext} - b_{lo}$.
    pub lower: EdgeMargin,
    /// To the upper edge: $b_{hi} - x_{CoM,ext}$.
    pub upper: EdgeMargin,
    /// The threshold of `time_below_s` (m).
    pub threshold_m: f64,
    /// Per sample, the margins to the lower and upper edge (m).
    pub per_sample_m: Vec<[f64; 2]>,
}

/// The margins of stability of the extrapolated COM `xcom_m` (sampled at `rate_hz`) to the support
/// edges `[lo, hi]` (m, the frame of `xcom_m`), positive inside; `time_below_s` counts the samples
/// whose margin is under `threshold_m`.
pub fn margin_of_stability(
    xcom_m: &[f64],
    rate_hz: f64,
    edges_m: [f64; 2],
    threshold_m: f64,
) -> Result<MarginOfStability, SwayError> {
    let [lo, hi] = edges_m;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(SwayError::Setting(format!(
            "support edges {lo},{hi} m: give LOWER,UPPER with LOWER < UPPER"
        )));
    }
    if xcom_m.is_empty() {
        return Err(SwayError::TooShort {
            samples: 0,
            needed: 1,
        });
    }
    let per_sample_m: Vec<[f64; 2]> = xcom_m.iter().map(|x| [x - lo, hi - x]).collect();
    let edge = |k: usize, edge_m: f64| {
        let (i, min_m) = per_sample_m.iter().map(|m| m[k]).enumerate().fold(
            (0, f64::INFINITY),
            |(bi, bm), (i, m)| {
                if m < bm { (i, m) } else { (bi, bm) }
            },
        );
        let below = per_sample_m.iter().filter(|m| m[k] < threshold_m).count();
        EdgeMargin {
            edge_m,
            min_m,
            at_s: i as f64 / rate_hz,
            time_below_s: below as f64 / rate_hz,
        }
    };
    Ok(MarginOfStability {
        lower: edge(0, lo),
        upper: edge(1, hi),
        threshold_m,
        per_sample_m,
    })
}

/// Welch segment length in samples: `segment_s` at `rate_hz`, at most `n`, at least 2.
pub fn segment_samples(segment_s: f64, rate_hz: f64, n: usize) -> usize {
    ((segment_s * rate_hz).round() as usize).clamp(2, n.max(2))
}

/// The one-sided power spectral density (m²/Hz) of `x` sampled at `rate_hz` by Welch's method:
/// segments of `segment` samples overlapping by half (`segment / 2`, rounded down), a periodic Hann
/// window, each segment's mean removed, the segments' periodograms averaged. Returns the bin
/// frequencies (Hz, from 0 to the Nyquist frequency) and the densities. As scipy's
/// `signal.welch(x, fs, window='hann', nperseg=segment, noverlap=segment//2, detrend='constant',
/// scaling='density')`; `segment` is clamped to the signal's length.
pub fn welch_psd(x: &[f64], rate_hz: f64, segment: usize) -> (Vec<f64>, Vec<f64>) {
    let nseg = segment.clamp(1, x.len().max(1));
    if x.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let step = (nseg - nseg / 2).max(1);
    let window: Vec<f64> = (0..nseg)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / nseg as f64).cos())
        .collect();
    let scale = 1.0 / (rate_hz * window.iter().map(|w| w * w).sum::<f64>());
    let bins = nseg / 2 + 1;
    let fft = FftPlanner::<f64>::new().plan_fft_forward(nseg);
    let mut acc = vec![0.0; bins];
    let mut buf = vec![Complex::new(0.0, 0.0); nseg];
    let mut count = 0usize;
    let mut start = 0;
    while start + nseg <= x.len() {
        let seg = &x[start..start + nseg];
        let m = mean(seg);
        for ((b, v), w) in buf.iter_mut().zip(seg).zip(&window) {
            *b = Complex::new((v - m) * w, 0.0);
        }
        fft.process(&mut buf);
        for (a, b) in acc.iter_mut().zip(&buf) {
            *a += b.norm_sqr();
        }
        count += 1;
        start += step;
    }
    let freqs: Vec<f64> = (0..bins)
        .map(|k| k as f64 * rate_hz / nseg as f64)
        .collect();
    let psd = acc
        .iter()
        .enumerate()
        .map(|(k, a)| {
            // One-sided: every bin but DC and (for an even length) Nyquist counts twice.
            let twice = k > 0 && !(nseg % 2 == 0 && k == nseg / 2);
            a * scale / count.max(1) as f64 * if twice { 2.0 } else { 1.0 }
        })
        .collect();
    (freqs, psd)
}

/// The spectral measures of the bins with $0 < f \le$ `max_hz` of the spectrum (`freqs`, `psd`).
/// NaN throughout where the band holds no bin or no power.
pub fn spectrum_measures(freqs: &[f64], psd: &[f64], max_hz: f64) -> SpectrumMeasures {
    let resolution_hz = freqs.get(1).copied().unwrap_or(f64::NAN);
    let band: Vec<(f64, f64)> = freqs
        .iter()
        .zip(psd)
        .filter(|(f, _)| **f > 0.0 && **f <= max_hz)
        .map(|(f, p)| (*f, *p))
        .collect();
    let m0: f64 = band.iter().map(|b| b.1).sum();
    if band.is_empty() || !(m0.is_finite() && m0 > 0.0) {
        return SpectrumMeasures {
            total_power_m2: if band.is_empty() { f64::NAN } else { 0.0 },
            f50_hz: f64::NAN,
            f95_hz: f64::NAN,
            centroid_hz: f64::NAN,
            dispersion: f64::NAN,
            resolution_hz,
        };
    }
    let m1: f64 = band.iter().map(|(f, p)| f * p).sum();
    let m2: f64 = band.iter().map(|(f, p)| f * f * p).sum();
    let at = |q: f64| {
        let mut acc = 0.0;
        for (f, p) in &band {
            acc += p;
            if acc >= q * m0 {
                return *f;
            }
        }
        band[band.len() - 1].0
    };
    SpectrumMeasures {
        total_power_m2: m0 * resolution_hz,
        f50_hz: at(0.5),
        f95_hz: at(0.95),
        centroid_hz: m1 / m0,
        dispersion: (1.0 - m1 * m1 / (m0 * m2)).max(0.0).sqrt(),
        resolution_hz,
    }
}

/// The 95 % prediction ellipse of the centred samples (`x`, `y`).
fn ellipse95(x: &[f64], y: &[f64]) -> Ellipse95 {
    let n = x.len() as f64;
    let d = (n - 1.0).max(1.0);
    let sxx = x.iter().map(|v| v * v).sum::<f64>() / d;
    let syy = y.iter().map(|v| v * v).sum::<f64>() / d;
    let sxy = x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / d;
    let half = 0.5 * (sxx - syy);
    let root = half.hypot(sxy);
    let mid = 0.5 * (sxx + syy);
    let (l1, l2) = (mid + root, (mid - root).max(0.0));
    let mut angle_rad = 0.5 * sxy.atan2(half);
    if angle_rad <= -std::f64::consts::FRAC_PI_2 {
        angle_rad += std::f64::consts::PI;
    }
    Ellipse95 {
        area_m2: std::f64::consts::PI * CHI2_2DOF_95 * (l1 * l2).sqrt(),
        semi_major_m: (CHI2_2DOF_95 * l1).sqrt(),
        semi_minor_m: (CHI2_2DOF_95 * l2).sqrt(),
        angle_rad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn raw() -> SwayOptions {
        SwayOptions {
            cutoff_hz: 0.0,
            ..SwayOptions::default()
        }
    }

    fn close(a: f64, b: f64, tol: f64, what: &str) {
        assert!(
            (a - b).abs() <= tol * b.abs().max(1e-300),
            "{what}: {a} vs {b} (rel {:e})",
            (a - b).abs() / b.abs()
        );
    }

    /// A circle of radius r, M samples per turn, K whole turns (no repeated end point): every
    /// measure in closed form.
    #[test]
    fn circle_measures_are_exact() {
        let (r, m, k, fs) = (0.01, 200usize, 6usize, 100.0);
        let n = m * k;
        let th = |i: usize| 2.0 * PI * i as f64 / m as f64;
        let ml: Vec<f64> = (0..n).map(|i| 0.3 + r * th(i).cos()).collect();
        let ap: Vec<f64> = (0..n).map(|i| -0.1 + r * th(i).sin()).collect();
        let s = sway_measures(&ml, &ap, fs, &raw()).unwrap();
        let t = (n - 1) as f64 / fs;
        let dth = 2.0 * PI / m as f64;
        let chord = 2.0 * r * (0.5 * dth).sin();
        close(s.duration_s, t, 1e-15, "duration");
        close(s.plane.path_length_m, (n - 1) as f64 * chord, 1e-9, "path");
        close(
            s.plane.mean_velocity_m_s,
            (n - 1) as f64 * chord / t,
            1e-9,
            "velocity",
        );
        close(s.plane.mean_distance_m, r, 1e-9, "mean distance");
        close(s.plane.rms_distance_m, r, 1e-9, "rms distance");
        close(
            s.plane.sway_area_per_s_m2_s,
            (n - 1) as f64 * 0.5 * r * r * dth.sin() / t,
            1e-9,
            "sway area",
        );
        for (a, what) in [(&s.ml, "ml"), (&s.ap, "ap")] {
            close(a.range_m, 2.0 * r, 1e-9, what);
            close(a.rms_m, r / 2f64.sqrt(), 1e-9, what);
        }
        // Sampled extremes: |dx| telescopes to 4 r per turn, less the last sample's step back to
        // the start: (n - 1) steps cover K turns minus one step.
        let last_step = |v: &[f64]| (v[0] - v[n - 1]).abs();
        close(
            s.ml.path_length_m,
            4.0 * r * k as f64 - last_step(&ml),
            1e-9,
            "ml path",
        );
        close(
            s.ap.path_length_m,
            4.0 * r * k as f64 - last_step(&ap),
            1e-9,
            "ap path",
        );
        // Sample covariance r^2/2 n/(n-1) on each axis, none across.
        let var = r * r / 2.0 * n as f64 / (n - 1) as f64;
        let e = s.plane.ellipse95;
        close(e.area_m2, PI * CHI2_2DOF_95 * var, 1e-9, "ellipse area");
        close(
            e.semi_major_m,
            (CHI2_2DOF_95 * var).sqrt(),
            1e-9,
            "semi-major",
        );
        close(
            e.semi_minor_m,
            (CHI2_2DOF_95 * var).sqrt(),
            1e-9,
            "semi-minor",
        );
    }

    /// A rotated ellipse of semi-axes A > B at angle phi: the covariance's eigenvalues A^2/2 and
    /// B^2/2 (times n/(n-1)), its major axis at phi.
    #[test]
    fn rotated_ellipse_has_its_axes_and_angle() {
        let (a, b, m) = (0.02, 0.005, 400usize);
        for phi in [0.3, -1.1, 1.5, 0.0] {
            let (c, s) = (f64::cos(phi), f64::sin(phi));
            let th = |i: usize| 2.0 * PI * i as f64 / m as f64;
            let ml: Vec<f64> = (0..m)
                .map(|i| a * th(i).cos() * c - b * th(i).sin() * s)
                .collect();
            let ap: Vec<f64> = (0..m)
                .map(|i| a * th(i).cos() * s + b * th(i).sin() * c)
                .collect();
            let e = sway_measures(&ml, &ap, 100.0, &raw())
                .unwrap()
                .plane
                .ellipse95;
            let k = m as f64 / (m - 1) as f64;
            close(
                e.semi_major_m,
                (CHI2_2DOF_95 * a * a / 2.0 * k).sqrt(),
                1e-9,
                "major",
            );
            close(
                e.semi_minor_m,
                (CHI2_2DOF_95 * b * b / 2.0 * k).sqrt(),
                1e-9,
                "minor",
            );
            close(e.area_m2, PI * CHI2_2DOF_95 * a * b / 2.0 * k, 1e-9, "area");
            assert!((e.angle_rad - phi).abs() < 1e-9, "{} vs {phi}", e.angle_rad);
        }
    }

    /// A sine on a bin: its power (a^2/2) in the band, F50 and the centroid at its frequency, F95
    /// one bin above (the Hann window's leakage into the neighbours is a quarter of the peak's
    /// power each side), the dispersion small.
    #[test]
    fn sine_spectrum_sits_at_its_frequency() {
        let (fs, amp) = (100.0, 0.004);
        let opts = raw();
        let nseg = segment_samples(opts.segment_s, fs, usize::MAX);
        let df = fs / nseg as f64;
        let f0 = 13.0 * df; // 0.65 Hz
        let x: Vec<f64> = (0..6000)
            .map(|i| amp * (2.0 * PI * f0 * i as f64 / fs).sin())
            .collect();
        let s = sway_measures(&x, &x, fs, &opts).unwrap().ml.spectrum;
        close(s.resolution_hz, df, 1e-12, "resolution");
        close(s.total_power_m2, amp * amp / 2.0, 1e-9, "power");
        close(s.f50_hz, f0, 1e-12, "F50");
        close(s.f95_hz, f0 + df, 1e-12, "F95");
        close(s.centroid_hz, f0, 1e-9, "centroid");
        // Three bins 1/4 : 1 : 1/4 at f0 - df, f0, f0 + df: mu2/mu0 - mu1^2/mu0^2 = df^2 / 3.
        close(
            s.dispersion,
            (1.0 - 1.0 / (1.0 + df * df / (3.0 * f0 * f0))).sqrt(),
            1e-6,
            "dispersion",
        );
    }

    /// White noise of variance s^2: a flat density 2 s^2 / fs, so the band to `max` holds
    /// 2 s^2 max / fs, F50 and the centroid near max/2, F95 near 0.95 max.
    #[test]
    fn white_noise_spectrum_is_flat() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (fs, sd, n) = (100.0, 0.002, 60_000);
        let d = Normal::new(0.0, sd).unwrap();
        let x: Vec<f64> = (0..n).map(|_| d.sample(&mut rng)).collect();
        let y: Vec<f64> = (0..n).map(|_| d.sample(&mut rng)).collect();
        let opts = SwayOptions {
            spectrum_max_hz: 40.0,
            ..raw()
        };
        let s = sway_measures(&x, &y, fs, &opts).unwrap();
        for a in [s.ml.spectrum, s.ap.spectrum] {
            close(a.total_power_m2, 2.0 * sd * sd * 40.0 / fs, 0.03, "power");
            close(a.f50_hz, 20.0, 0.03, "F50");
            close(a.f95_hz, 38.0, 0.02, "F95");
            close(a.centroid_hz, 20.0, 0.02, "centroid");
            // Flat on (0, M]: mu1^2/(mu0 mu2) = (M/2)^2 / (M^2/3) = 3/4.
            close(a.dispersion, 0.5, 0.03, "dispersion");
        }
        // Uncorrelated axes of equal variance: a circle of radius^2 = chi2 s^2.
        close(
            s.plane.ellipse95.area_m2,
            PI * CHI2_2DOF_95 * sd * sd,
            0.03,
            "ellipse",
        );
    }

    /// Filtering runs over the whole recording and the window cuts afterwards: the window's
    /// measures equal those of the filtered recording's samples in the window.
    #[test]
    fn window_cuts_after_the_filter() {
        let fs = 100.0;
        let x: Vec<f64> = (0..3000)
            .map(|i| 0.01 * (0.3 * i as f64 / fs).sin() + 0.001 * ((i * 7919) % 13) as f64)
            .collect();
        let y: Vec<f64> = x.iter().map(|v| 0.5 * v).collect();
        let opts = SwayOptions {
            window_s: Some([5.0, 20.0]),
            ..SwayOptions::default()
        };
        let s = sway_measures(&x, &y, fs, &opts).unwrap();
        let [fx, fy] = butter_filtfilt_many([&x, &y], 2, 10.0, fs, Padding::Scipy).unwrap();
        let (wx, wy) = (&fx[500..=2000], &fy[500..=2000]);
        let t = sway_measures(wx, wy, fs, &raw()).unwrap();
        assert_eq!(s.samples, 1501);
        close(s.ml.rms_m, t.ml.rms_m, 1e-12, "rms");
        close(s.plane.path_length_m, t.plane.path_length_m, 1e-12, "path");
        close(
            s.plane.ellipse95.area_m2,
            t.plane.ellipse95.area_m2,
            1e-12,
            "ellipse",
        );
    }

    /// A sample that is not a number outside the window: the filter runs over the defined stretch
    /// around the window, as if the recording began after it.
    #[test]
    fn undefined_samples_outside_the_window_bound_the_filter() {
        let fs = 100.0;
        let mut x: Vec<f64> = (0..600)
            .map(|i| 0.01 * (0.7 * i as f64 / fs).sin())
            .collect();
        let y = x.clone();
        x[10] = f64::NAN;
        let opts = SwayOptions {
            window_s: Some([1.0, 4.0]),
            ..SwayOptions::default()
        };
        let s = sway_measures(&x, &y, fs, &opts).unwrap();
        let [fx, fy] =
            butter_filtfilt_many([&x[11..], &y[11..]], 2, 10.0, fs, Padding::Scipy).unwrap();
        let t = sway_measures(&fx[89..=389], &fy[89..=389], fs, &raw()).unwrap();
        close(s.plane.path_length_m, t.plane.path_length_m, 1e-12, "path");
        close(s.ml.rms_m, t.ml.rms_m, 1e-12, "rms");
    }

    /// A COM moving at constant speed v: its extrapolated COM leads it by v/w0 exactly (central
    /// differences are exact on a line); the margins to [lo, hi] are then linear in time, with the
    /// minimum, its time and the time below the threshold in closed form.
    #[test]
    fn extrapolated_com_and_margins_of_a_ramp() {
        let (fs, v, l) = (100.0, 0.02, 0.9);
        let w0 = (crate::model::GRAVITY_M_S2 / l).sqrt();
        let x: Vec<f64> = (0..501).map(|i| -0.05 + v * i as f64 / fs).collect();
        let xc = extrapolated_com(&x, fs, l);
        for (a, b) in xc.iter().zip(&x) {
            assert!((a - (b + v / w0)).abs() < 1e-12);
        }
        let m = margin_of_stability(&xc, fs, [-0.1, 0.05], 0.01).unwrap();
        // Upper margin 0.05 - x - v/w0 falls to its minimum at the last sample.
        let last = x[500] + v / w0;
        close(m.upper.min_m, 0.05 - last, 1e-12, "upper min");
        close(m.upper.at_s, 5.0, 1e-12, "upper at");
        close(m.lower.min_m, x[0] + v / w0 + 0.1, 1e-12, "lower min");
        assert!(m.lower.at_s.abs() < 1e-15);
        // Below 0.01 m while x + v/w0 > 0.04: samples i with -0.05 + v i/fs + v/w0 > 0.04.
        let below = (0..501)
            .filter(|&i| 0.05 - (-0.05 + v * i as f64 / fs + v / w0) < 0.01)
            .count();
        close(m.upper.time_below_s, below as f64 / fs, 1e-12, "time below");
        assert!(below > 0 && below < 501);
        assert!(m.lower.time_below_s.abs() < 1e-15);
        assert_eq!(m.per_sample_m.len(), 501);
        assert!(margin_of_stability(&xc, fs, [0.1, -0.1], 0.0).is_err());
    }

    #[test]
    fn bad_input_is_named() {
        let x = vec![0.0; 100];
        let mut y = vec![0.0; 100];
        y[40] = f64::NAN;
        assert!(matches!(
            sway_measures(&x, &y, 100.0, &SwayOptions::default()),
            Err(SwayError::NotFinite {
                count: 1,
                first: 40
            })
        ));
        assert!(matches!(
            sway_measures(&x[..10], &x[..10], 100.0, &raw()),
            Err(SwayError::TooShort { samples: 10, .. })
        ));
        assert!(matches!(
            sway_measures(&x, &x[..50], 100.0, &raw()),
            Err(SwayError::Setting(_))
        ));
        let opts = SwayOptions {
            cutoff_hz: 80.0,
            ..SwayOptions::default()
        };
        assert!(matches!(
            sway_measures(&x, &x, 100.0, &opts),
            Err(SwayError::Filter(_))
        ));
        let opts = SwayOptions {
            window_s: Some([2.0, 1.0]),
            ..raw()
        };
        assert!(matches!(
            sway_measures(&x, &x, 100.0, &opts),
            Err(SwayError::Setting(_))
        ));
    }
}
