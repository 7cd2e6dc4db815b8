//! Residual analysis of a fit: the paper's Table I correlation and the better-posed checks of
//! science.md section 3, the stable region of the identified controller, loci that leave or re-enter
//! it, mode sequences with switch times, and leave-one-trial-out prediction.

use super::{Fit, IdError, IdTrial, Method, Options, Start, Status, Warning, identify, omega2_of};
use crate::model::{Mode, State};
use crate::protocol::Motion;
use crate::region::{RegionKind, StableRegion};
use std::borrow::Borrow;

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
    /// The lag scan of [`lag_scan`]: (lag s, RMS ZMP residual m).
    pub lag_scan: Vec<(f64, f64)>,
    /// What that scan says about a feedback delay.
    pub delay_evidence: Option<DelayEvidence>,
    /// Warnings from these checks.
    pub warnings: Vec<Warning>,
}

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
fn lag_points<T: Borrow<IdTrial>>(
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
    // Two passes over the trials, each reading a trial once while it is in the cache: the lag
    // scan's sums and the residuals' first pass, then the correlations' centred sums and the
    // locus against the stable region.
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
    // The methods with a labelling loop refit from per-trial statistics ([`super::refit`]).
    let refitter = super::refit::Refits::new(trials, &o);
    let parts: Vec<Result<(f64, usize), IdError>> = (0..trials.len())
        .into_par_iter()
        .map(|j| {
            let f = match &refitter {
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
                    identify(&rest, &o)?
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
