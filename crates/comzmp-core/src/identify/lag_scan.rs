//! The lag scan: the equation error of the linear controller against a feedback lag, from
//! per-trial sums at every lag of a 10 ms grid ([`lag_scan`]), what it says about a delay
//! ([`delay_evidence`]), and how a found delay's split into a pure delay and a ZMP lag moves the
//! gains ([`lag_split_spread`]). The refits count each trial's sums ([`super::refit`]).

use super::{Fit, IdTrial};
use crate::model::Mode;
use crate::protocol::Motion;
use std::borrow::Borrow;

/// Relative rise of the lag scan's RMS 50 ms either side of its minimum that counts as a sharp
/// minimum: a delay the data fix.
pub const SHARP_MINIMUM: f64 = 0.2;

/// Paired t statistic (over the push-back trials) of the rise of the mean squared residual from the lag scan's
/// minimum to another lag, at and above which that lag is excluded. Where sensor noise dominates the
/// residual the relative rise ([`SHARP_MINIMUM`]) stays small although every push-back trial fits
/// its own delay much better: the trials' agreement is the evidence then. 3.5 rather than 2: every
/// lag 50 ms or more away must be excluded, and the trials are few.
pub const EXCLUDE_T: f64 = 3.5;

/// Residuals below this (m) are taken as exact: on noise-free linear-mode loci every lag fits
/// (the lagged state is a linear map of the current one), and rounding must not make a minimum.
pub const SCAN_FLOOR_M: f64 = 1e-4;

/// One lag of the lag scan ([`lag_scan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LagPoint {
    /// The lag (s).
    pub lag_s: f64,
    /// RMS ZMP residual over all trials (m).
    pub rms_m: f64,
    /// (k1, k2) of the regression at this lag.
    pub gains: [f64; 2],
    /// Each trial's mean squared residual (m^2), number of samples (0: none) and motion type.
    pub trial_mse: Vec<(f64, usize, Motion)>,
}

/// The (lag s, RMS m) pairs of a lag scan.
pub fn lag_scan_rms(scan: &[LagPoint]) -> Vec<(f64, f64)> {
    scan.iter().map(|p| (p.lag_s, p.rms_m)).collect()
}

/// What the lag scan says about a feedback delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayEvidence {
    /// Lag of the minimum (s), refined between the grid points by a parabola.
    pub lag_s: f64,
    /// RMS ZMP residual at the minimum and without lag (m).
    pub rms_at_lag_m: f64,
    /// RMS ZMP residual without lag (m).
    pub rms_no_lag_m: f64,
    /// The smallest rise of the RMS at lags 50 ms or more from the minimum, relative to the
    /// minimum (or to [`SCAN_FLOOR_M`] where the minimum is smaller).
    pub sharpness: f64,
    /// The smallest paired t (over the push-back trials) of the rise at lags 50 ms or more from
    /// the minimum (0 with fewer than 3 push-back trials).
    pub trials_t: f64,
    /// The lags not excluded (s): neither [`SHARP_MINIMUM`] higher than the minimum nor
    /// [`EXCLUDE_T`] from it by the trials' paired t.
    pub admissible_s: [f64; 2],
    /// The largest change of (k1, k2) between the minimum and the admissible lags: what an
    /// undetected delay within them would move the no-delay gains by.
    pub gain_spread: [f64; 2],
    /// The minimum sits on the last lag scanned.
    pub at_bound: bool,
}

impl DelayEvidence {
    /// True when every lag 50 ms or more from the minimum is excluded and the minimum lies inside
    /// the scanned range.
    pub fn determined(&self) -> bool {
        (self.sharpness >= SHARP_MINIMUM || self.trials_t >= EXCLUDE_T) && !self.at_bound
    }
}

/// Paired t over the push-back trials of the rise of the mean squared residual from `best` to
/// `other`: each trial's rise weighted by its samples at the minimum. Push-back trials only: they
/// answer unmeasured pushes, the excitation that fixes a delay, and pooled with the smooth loci of
/// (a) to (e) their agreement would drown in the others' noise. The smooth loci's own agreement is
/// no evidence: their scan differences are the filter's and the sample selection's, alike in every
/// trial (in the identification matrix a group of (a) to (e) trials agreed on no delay in a session
/// with a 150 ms one).
fn paired_t(best: &LagPoint, other: &LagPoint) -> f64 {
    let d: Vec<f64> = best
        .trial_mse
        .iter()
        .zip(&other.trial_mse)
        .filter(|(a, b)| a.1 > 0 && b.1 > 0 && a.2 == Motion::Push)
        .map(|(a, b)| a.1 as f64 * (b.0 - a.0))
        .collect();
    let n = d.len();
    if n < 3 {
        return 0.0;
    }
    let mean = d.iter().sum::<f64>() / n as f64;
    let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    if var <= 0.0 {
        return if mean > 0.0 { f64::INFINITY } else { 0.0 };
    }
    mean / (var / n as f64).sqrt()
}

/// The evidence of a lag scan ([`lag_scan`]); `None` for fewer than two lags.
pub fn delay_evidence(scan: &[LagPoint]) -> Option<DelayEvidence> {
    if scan.len() < 2 {
        return None;
    }
    let (k, bp) = scan
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.rms_m.total_cmp(&b.1.rms_m))?;
    let (lag, best) = (bp.lag_s, bp.rms_m);
    let at_bound = k + 1 == scan.len();
    let mut lag_s = lag;
    if k > 0 && k + 1 < scan.len() {
        let (a, b, c) = (scan[k - 1].rms_m, best, scan[k + 1].rms_m);
        let den = a - 2.0 * b + c;
        if den > 0.0 {
            let h = scan[k + 1].lag_s - lag;
            lag_s = lag + 0.5 * h * (a - c) / den;
        }
    }
    let rise = |p: &LagPoint| (p.rms_m - best) / best.max(SCAN_FLOOR_M);
    let far = || scan.iter().filter(|p| (p.lag_s - lag).abs() >= 0.05 - 1e-9);
    let sharpness = far().map(rise).fold(f64::INFINITY, f64::min);
    let trials_t = far().map(|p| paired_t(bp, p)).fold(f64::INFINITY, f64::min);
    let trials_t = if trials_t.is_finite() { trials_t } else { 0.0 };
    let excluded_by_trials = |p: &LagPoint| paired_t(bp, p) >= EXCLUDE_T;
    let mut admissible_s = [lag, lag];
    let mut gain_spread = [0.0f64; 2];
    for p in scan {
        if rise(p) < SHARP_MINIMUM && !excluded_by_trials(p) {
            admissible_s = [admissible_s[0].min(p.lag_s), admissible_s[1].max(p.lag_s)];
            for ((s, g), b) in gain_spread.iter_mut().zip(p.gains).zip(bp.gains) {
                *s = s.max((g - b).abs());
            }
        }
    }
    let finite_or_zero = |v: f64| if v.is_finite() { v } else { 0.0 };
    Some(DelayEvidence {
        lag_s: lag_s.max(0.0),
        rms_at_lag_m: best,
        rms_no_lag_m: scan[0].rms_m,
        sharpness: finite_or_zero(sharpness),
        trials_t,
        admissible_s,
        gain_spread,
        at_bound,
    })
}

/// The equation error of the linear controller against a feedback lag: for each lag $L$ (0 to
/// `max_lag_s` in 10 ms steps) the ZMP of the fit's linear-mode samples regressed on
/// $x(t - L)$, $\dot x(t - L)$ with one intercept per trial, and the RMS residual (m), the gains
/// and each trial's mean squared residual. A delayed feedback fitted without its delay leaves
/// residuals of second order in $\tau\omega$ (science.md section 3): a clear minimum at $L > 0$
/// is evidence of a delay. Samples within 0.2 s of a mode switch are left out (the filter mixes
/// the modes there and biases the scan).
pub fn lag_scan<T: Borrow<IdTrial>>(trials: &[T], fit: &Fit, max_lag_s: f64) -> Vec<LagPoint> {
    lag_points(trials, &lag_sums_of(trials, fit, max_lag_s), max_lag_s)
}

/// The lag scan's points from each trial's sums at every lag of the grid ([`lag_sums`]).
pub(super) fn lag_points<T: Borrow<IdTrial>>(
    trials: &[T],
    sums: &[Vec<LagMoments>],
    max_lag_s: f64,
) -> Vec<LagPoint> {
    lag_grid(max_lag_s)
        .enumerate()
        .map_while(|(g, lag_s)| {
            let parts: Vec<(&LagMoments, usize, Motion)> = sums
                .iter()
                .zip(trials)
                .map(|(m, t)| (&m[g], 1, t.borrow().motion))
                .collect();
            lag_point(&parts, lag_s)
        })
        .collect()
}

/// Each trial's sums at every lag of the grid up to `max_lag_s` under the fit's labels: trial by
/// trial, so that a trial's samples are read at every lag while they are in the cache.
fn lag_sums_of<T: Borrow<IdTrial>>(
    trials: &[T],
    fit: &Fit,
    max_lag_s: f64,
) -> Vec<Vec<LagMoments>> {
    trials
        .iter()
        .zip(&fit.labels)
        .map(|(t, labels)| lag_sums(t.borrow(), labels, max_lag_s))
        .collect()
}

/// A trial's lag-scan sums at each lag of the grid up to `max_lag_s`, under `labels`.
pub(super) fn lag_sums(t: &IdTrial, labels: &[Option<Mode>], max_lag_s: f64) -> Vec<LagMoments> {
    let rows = LagRows::of(t, labels);
    lag_grid(max_lag_s)
        .map(|lag_s| LagMoments::of(t, &rows, lag_s))
        .collect()
}

/// The lag scan's point at `lag_s` from the trials' sums at that lag, each counted `k` times
/// (`(sums, k, motion)`; a trial counted k times has k entries in [`LagPoint::trial_mse`], as it
/// would drawn k times).
pub(super) fn lag_point(parts: &[(&LagMoments, usize, Motion)], lag_s: f64) -> Option<LagPoint> {
    let counted: Vec<(&LagMoments, f64, Motion)> =
        parts.iter().map(|&(m, k, mo)| (m, k as f64, mo)).collect();
    let r = lag_fit(&counted, false)?;
    let trial_mse = r
        .trial_mse
        .iter()
        .zip(parts)
        .flat_map(|(e, &(_, k, _))| std::iter::repeat_n(*e, k))
        .collect();
    Some(LagPoint {
        lag_s,
        rms_m: r.rms_m,
        gains: [r.coef[0], r.coef[1]],
        trial_mse,
    })
}

/// The lags of a scan up to `max_lag_s`: 0 to it in 10 ms steps.
pub(super) fn lag_grid(max_lag_s: f64) -> impl Iterator<Item = f64> {
    let steps = (max_lag_s / 0.01).round().max(0.0) as usize;
    (0..=steps).map(|k| k as f64 * 0.01)
}

/// Relative rise of the RMS residual within which delay-plus-lag splits count as equally good.
pub const SPLIT_TOLERANCE: f64 = 0.1;

/// How much the gains depend on how a found delay splits into a pure delay and a first-order ZMP
/// lag $T$: the controller $x_Z + T \dot x_Z = c_j + k_1 x(t - L) + k_2 \dot x(t - L)$ fitted for
/// each $L$ up to `max_lag_s` (with $T$ free), and over the fits whose RMS residual lies within
/// [`SPLIT_TOLERANCE`] of the best, the largest distance of (k1, k2) from `gains`. The total
/// ($L + T$) is well fixed by a sharp lag scan, the split is not (a lag of 30 ms after a delay of
/// 100 ms fits nearly as well as a delay of 130 ms), and the gains move with it by 1 to 3 %.
pub fn lag_split_spread<T: Borrow<IdTrial>>(
    trials: &[T],
    fit: &Fit,
    max_lag_s: f64,
    gains: [f64; 2],
) -> Option<[f64; 2]> {
    let sums = lag_sums_of(trials, fit, max_lag_s);
    let fits: Vec<(f64, [f64; 3])> = (0..lag_grid(max_lag_s).count())
        .filter_map(|g| {
            let parts: Vec<(&LagMoments, f64, Motion)> = sums
                .iter()
                .zip(trials)
                .map(|(m, t)| (&m[g], 1.0, t.borrow().motion))
                .collect();
            lag_fit(&parts, true).map(|r| (r.rms_m, r.coef))
        })
        .collect();
    let best = fits.iter().map(|f| f.0).fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return None;
    }
    let mut spread = [0.0f64; 2];
    for (rms, b) in &fits {
        if *rms <= (1.0 + SPLIT_TOLERANCE) * best.max(SCAN_FLOOR_M) && b[2] >= 0.0 {
            spread[0] = spread[0].max((b[0] - gains[0]).abs());
            spread[1] = spread[1].max((b[1] - gains[1]).abs());
        }
    }
    Some(spread)
}

/// A regression of [`lag_fit`].
struct LagFit {
    rms_m: f64,
    coef: [f64; 3],
    trial_mse: Vec<(f64, usize, Motion)>,
}

/// The samples of one trial that the lag scans regress (the same at every lag): the fitted
/// samples labelled S2, not within 0.2 s of a change of the fit's labels (the filter mixes the
/// modes there and biases the scan), with a neighbour on each side; in increasing order, with the
/// ZMP's central-difference rate at each.
pub(super) struct LagRows {
    index: Vec<usize>,
    rate: Vec<f64>,
}

impl LagRows {
    /// The rows of trial `t` under its labels.
    pub(super) fn of(t: &IdTrial, labels: &[Option<Mode>]) -> Self {
        let guard = (0.2 / t.dt_s).round() as usize;
        let m = t.samples.len().min(labels.len());
        let mut near = vec![false; m];
        for i in 1..m {
            if labels[i] != labels[i - 1] {
                for v in near
                    .iter_mut()
                    .take((i + guard).min(m))
                    .skip(i.saturating_sub(guard))
                {
                    *v = true;
                }
            }
        }
        let index: Vec<usize> = (1..m.saturating_sub(1))
            .filter(|&i| t.samples[i].fit_weight > 0.0 && labels[i] == Some(Mode::S2) && !near[i])
            .collect();
        let rate = index
            .iter()
            .map(|&i| (t.samples[i + 1].zmp_m - t.samples[i - 1].zmp_m) / (2.0 * t.dt_s))
            .collect();
        LagRows { index, rate }
    }
}

/// One trial's sums for the regression at one lag: its rows (state `lag_s` earlier, $-\dot x_Z$,
/// ZMP) centred on their own mean, as normal equations and the ZMP's sum of squares.
pub(super) struct LagMoments {
    n: usize,
    xtx: [[f64; 3]; 3],
    xty: [f64; 3],
    yy: f64,
}

impl LagMoments {
    /// The sums of trial `t` over `rows` at lag `lag_s` (rows from the lag's sample on).
    // Sums of products index rows and columns by number.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn of(t: &IdTrial, rows: &LagRows, lag_s: f64) -> Self {
        let d = (lag_s / t.dt_s).round() as usize;
        let from = rows.index.partition_point(|&i| i < d.max(1));
        let (index, rate) = (&rows.index[from..], &rows.rate[from..]);
        let row = |k: usize| {
            let i = index[k];
            let p = &t.samples[i - d];
            [p.x_m, p.xd_m_s, -rate[k], t.samples[i].zmp_m]
        };
        let n = index.len();
        let mut mean = [0.0; 4];
        for k in 0..n {
            let r = row(k);
            for c in 0..4 {
                mean[c] += r[c];
            }
        }
        let c = n.max(1) as f64;
        let mean = mean.map(|v| v / c);
        let (mut xtx, mut xty, mut yy) = ([[0.0; 3]; 3], [0.0; 3], 0.0);
        for k in 0..n {
            let r = row(k);
            let x = [r[0] - mean[0], r[1] - mean[1], r[2] - mean[2]];
            let y = r[3] - mean[3];
            // The upper triangle (x[a] x[b] = x[b] x[a] exactly, so the sums are symmetric).
            for a in 0..3 {
                for b in a..3 {
                    xtx[a][b] += x[a] * x[b];
                }
                xty[a] += x[a] * y;
            }
            yy += y * y;
        }
        for a in 1..3 {
            for b in 0..a {
                xtx[a][b] = xtx[b][a];
            }
        }
        LagMoments { n, xtx, xty, yy }
    }
}

/// The regression of the linear-mode ZMP on the state a lag earlier (and, `with_rate`, on
/// $-\dot x_Z$), one intercept per trial, from the trials' sums at that lag, each counted `k`
/// times (`(sums, k, motion)`): the RMS residual (m), (k1, k2, T) and each part's mean squared
/// residual (a residual sum of squares is $y^T y - 2 b^T X^T y + b^T X^T X b$ of centred sums).
// Sums of products index rows and columns by number.
#[allow(clippy::needless_range_loop)]
fn lag_fit(parts: &[(&LagMoments, f64, Motion)], with_rate: bool) -> Option<LagFit> {
    let mut xtx = [[0.0; 3]; 3];
    let mut xty = [0.0; 3];
    let mut rows = 0.0;
    for (m, k, _) in parts {
        for a in 0..3 {
            for b in 0..3 {
                xtx[a][b] += k * m.xtx[a][b];
            }
            xty[a] += k * m.xty[a];
        }
        rows += k * m.n as f64;
    }
    let b = if with_rate {
        let n = super::lsq::Normal::<3> {
            xtx,
            xty,
            weight: rows,
        };
        n.solve()?
    } else {
        let n = super::lsq::Normal::<2> {
            xtx: [[xtx[0][0], xtx[0][1]], [xtx[1][0], xtx[1][1]]],
            xty: [xty[0], xty[1]],
            weight: rows,
        };
        let [a, b] = n.solve()?;
        [a, b, 0.0]
    };
    let sse_of = |m: &LagMoments| {
        let mut s = m.yy;
        for a in 0..3 {
            s -= 2.0 * b[a] * m.xty[a];
            for c in 0..3 {
                s += b[a] * b[c] * m.xtx[a][c];
            }
        }
        s.max(0.0)
    };
    let mut sse = 0.0;
    let mut trial_mse = Vec::with_capacity(parts.len());
    for (m, k, motion) in parts {
        let s = sse_of(m);
        sse += k * s;
        trial_mse.push((if m.n > 0 { s / m.n as f64 } else { 0.0 }, m.n, *motion));
    }
    Some(LagFit {
        rms_m: (sse / rows.max(1.0)).sqrt(),
        coef: b,
        trial_mse,
    })
}
