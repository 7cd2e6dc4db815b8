//! The controller's fit: the saturated piecewise-linear ZMP law by the active-set (structured)
//! iteration with guard intervals, the M-step of every labelling method, and the paper's design.

use super::*;

/// The controller part of a fit.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ControllerFit {
    pub(super) zmin: f64,
    pub(super) zmax: f64,
    pub(super) k1: f64,
    pub(super) k2: f64,
    pub(super) intercepts: Vec<f64>,
    /// Which intercepts speak for the subject's reference: 1 for a trial's own, 0 for the shared
    /// one of trials too short for their own (all 1 where every trial shares it).
    pub(super) reference_weights: Vec<f64>,
    pub(super) labels: Vec<Vec<Option<Mode>>>,
    pub(super) iterations: usize,
    pub(super) converged: bool,
    pub(super) warnings: Vec<Warning>,
    pub(super) eiv_shift: [f64; 2],
}

pub(super) fn percentile(v: &mut [f64], p: f64) -> f64 {
    let k = ((v.len() - 1) as f64 * p).round() as usize;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// How the labelling loop assigns samples to modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Labeler {
    Partition,
    Residual,
    Em,
}

/// The weighted median of (value, weight) pairs `v`, those of a window about it where `outside`
/// holds the weights below and above the window (`[0, 0]`: every pair): `Ok(None)` when all
/// weights sum to (nearly) 0, `Err(())` when the median lies outside the window (the pairs there
/// are needed). The limits are medians, not means, of their mode's ZMP: where labels lead the
/// real saturation (a feedback delay, a ZMP lag) the first samples of a plateau still rise
/// towards it, and a mean follows them inwards (2.5 mm at 180 ms + 30 ms lag), a median does not.
///
/// The median is the first value, in increasing order, at which the running weight reaches half
/// the total. It is found by selection, not by sorting: each step partitions the range still in
/// question about its middle element and keeps the half that holds the median (linear time; the
/// EM fit's soft weights put every sample in both saturated modes).
pub(super) fn weighted_median_within(
    v: &mut [(f64, f64)],
    outside: [f64; 2],
) -> Result<Option<f64>, ()> {
    let inside: f64 = v.iter().map(|p| p.1).sum();
    let total = outside[0] + inside + outside[1];
    if total <= 1e-9 {
        return Ok(None);
    }
    let half = 0.5 * total;
    if outside[0] >= half || outside[0] + inside < half {
        return Err(());
    }
    let by_value = |a: &(f64, f64), b: &(f64, f64)| a.0.total_cmp(&b.0);
    // The median's index (in sorted order) lies in lo..hi; `below` is the weight of v[..lo] and
    // of the pairs below the window.
    let (mut lo, mut hi, mut below) = (0, v.len(), outside[0]);
    while hi - lo > 32 {
        let mid = lo + (hi - lo) / 2;
        v[lo..hi].select_nth_unstable_by(mid - lo, by_value);
        let left: f64 = v[lo..mid].iter().map(|p| p.1).sum();
        if below + left >= half {
            hi = mid;
        } else {
            below += left;
            lo = mid;
        }
    }
    let rest = &mut v[lo..hi];
    rest.sort_unstable_by(by_value);
    let mut acc = below;
    for p in rest.iter() {
        acc += p.1;
        if acc >= half {
            return Ok(Some(p.0));
        }
    }
    Ok(rest.last().map(|p| p.0))
}

/// The result of one M-step.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct MStep {
    pub(super) zmin: f64,
    pub(super) zmax: f64,
    pub(super) k1: f64,
    pub(super) k2: f64,
    pub(super) intercepts: Vec<f64>,
    /// As [`ControllerFit`]'s.
    pub(super) reference_weights: Vec<f64>,
    pub(super) warnings: Vec<Warning>,
    /// Gains with the errors-in-variables correction minus without it.
    pub(super) eiv_shift: [f64; 2],
}

/// What one trial gives the M-step under its weights (`w[i]`: of S1, S2, S3): its saturated
/// samples' ZMP levels with their weights, the weighted sums of (x, xd, zmp, 1) over S2 (x and xd
/// a delay earlier), the S2 regression's normal equations about the trial's own S2 means, and the
/// range of its ZMP. The M-step is a function of these alone, so a trial drawn several times (the
/// bootstrap) or left out (leave-one-trial-out) is a count, not a pass over its samples.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct TrialStats {
    up: Vec<(f64, f64)>,
    down: Vec<(f64, f64)>,
    /// The weights of the saturated modes' levels left out of `up` and `down`: below and above
    /// the E-step's window about each limit ([`em_e_step`]); 0 where every level is kept.
    up_outside: [f64; 2],
    down_outside: [f64; 2],
    sums: [f64; 4],
    normal: Normal<2>,
    zlo: f64,
    zhi: f64,
}

impl TrialStats {
    /// The statistics of trial `t` with delay `delay` (samples) under weights `w`.
    pub(super) fn of(t: &IdTrial, delay: usize, w: &[[f64; 3]]) -> Self {
        let (mut up, mut down) = (Vec::new(), Vec::new());
        let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut m = [0.0; 4];
        for (i, s) in t.samples.iter().enumerate().skip(delay) {
            let ww = w[i];
            let p = &t.samples[i - delay];
            if ww[0] > 0.0 {
                up.push((s.zmp_level_m, ww[0]));
            }
            if ww[2] > 0.0 {
                down.push((s.zmp_level_m, ww[2]));
            }
            zlo = zlo.min(s.zmp_m);
            zhi = zhi.max(s.zmp_m);
            m[0] += ww[1] * p.x_m;
            m[1] += ww[1] * p.xd_m_s;
            m[2] += ww[1] * s.zmp_m;
            m[3] += ww[1];
        }
        let mut normal = Normal::<2>::default();
        if m[3] > 0.0 {
            let c = centre(&m);
            for (i, s) in t.samples.iter().enumerate().skip(delay) {
                let ww = w[i][1];
                if ww > 0.0 {
                    let p = &t.samples[i - delay];
                    normal.add([p.x_m - c[0], p.xd_m_s - c[1]], s.zmp_m - c[2], ww);
                }
            }
        }
        TrialStats {
            up,
            down,
            up_outside: [0.0; 2],
            down_outside: [0.0; 2],
            sums: m,
            normal,
            zlo,
            zhi,
        }
    }
}

/// The weighted means (x, xd, zmp) of weighted sums (x, xd, zmp, weight).
fn centre(m: &[f64; 4]) -> [f64; 3] {
    [m[0] / m[3], m[1] / m[3], m[2] / m[3]]
}

/// Weighted M-step: limits as weighted medians of their modes' ZMP levels, gains by weighted least
/// squares with shared or per-trial intercepts (within-trial transformation). `w[j][i]` are the
/// weights of (S1, S2, S3).
pub(super) fn m_step(
    trials: &[&IdTrial],
    delay: &[usize],
    w: &[Vec<[f64; 3]>],
    per_trial: bool,
    prev: Option<(f64, f64)>,
) -> Result<MStep, IdError> {
    let stats: Vec<TrialStats> = trials
        .iter()
        .enumerate()
        .map(|(j, t)| TrialStats::of(t, delay[j], &w[j]))
        .collect();
    let parts: Vec<(&IdTrial, &TrialStats, f64)> = trials
        .iter()
        .zip(&stats)
        .map(|(t, st)| (*t, st, 1.0))
        .collect();
    m_step_of(&parts, per_trial, prev)
}

/// The M-step of trials given by their statistics, each counted `count` times (`(trial, stats,
/// count)`); intercepts and reference weights come one per part. The normal equations of a trial
/// about another centre than its own add its weight times the centres' offset (the parallel-axis
/// shift): the same sums as over its samples, to rounding.
pub(super) fn m_step_of(
    parts: &[(&IdTrial, &TrialStats, f64)],
    per_trial: bool,
    prev: Option<(f64, f64)>,
) -> Result<MStep, IdError> {
    m_step_within(parts, per_trial, prev)?.ok_or_else(|| {
        IdError::Singular("a limit's median fell outside the levels kept for it".into())
    })
}

/// [`m_step_of`] on statistics whose levels may be kept in windows about the limits
/// ([`em_e_step`]): `Ok(None)` where a limit's median lies outside its window.
pub(super) fn m_step_within(
    parts: &[(&IdTrial, &TrialStats, f64)],
    per_trial: bool,
    prev: Option<(f64, f64)>,
) -> Result<Option<MStep>, IdError> {
    let mut warnings = Vec::new();
    // The saturated modes' ZMP levels with their weights: each limit is their weighted median.
    // A trial counted k times weighs k times (the same median as k copies of its samples).
    let mut up: Vec<(f64, f64)> = Vec::new();
    let mut down: Vec<(f64, f64)> = Vec::new();
    let (mut up_outside, mut down_outside) = ([0.0; 2], [0.0; 2]);
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, st, k) in parts {
        up.extend(st.up.iter().map(|&(z, w)| (z, w * k)));
        down.extend(st.down.iter().map(|&(z, w)| (z, w * k)));
        for a in 0..2 {
            up_outside[a] += k * st.up_outside[a];
            down_outside[a] += k * st.down_outside[a];
        }
        zlo = zlo.min(st.zlo);
        zhi = zhi.max(st.zhi);
    }
    let Ok(zmax_median) = weighted_median_within(&mut up, up_outside) else {
        return Ok(None);
    };
    let Ok(zmin_median) = weighted_median_within(&mut down, down_outside) else {
        return Ok(None);
    };
    // Per-trial weighted sums of (x, xd, zmp, 1) over S2, counted.
    let means: Vec<[f64; 4]> = parts
        .iter()
        .map(|(_, st, k)| st.sums.map(|v| v * k))
        .collect();
    let add = |a: [f64; 4], m: &[f64; 4]| [a[0] + m[0], a[1] + m[1], a[2] + m[2], a[3] + m[3]];
    let pooled = means.iter().fold([0.0; 4], add);
    if pooled[3] < 10.0 {
        return Err(IdError::TooLittle(format!(
            "only {:.0} samples in the linear mode S2: the gains cannot be fitted",
            pooled[3]
        )));
    }
    // A trial gets its own intercept where it has enough linear-mode samples to fix it; the others
    // share one, fitted on them alone (a dummy-variable regression, by centring).
    let own: Vec<bool> = parts
        .iter()
        .map(|(t, st, _)| per_trial && st.sums[3] * t.dt_s >= MIN_OWN_INTERCEPT_S)
        .collect();
    let rest = means
        .iter()
        .zip(&own)
        .filter(|(_, o)| !**o)
        .fold([0.0; 4], |a, (m, _)| add(a, m));
    let pc = if rest[3] > 1e-9 {
        centre(&rest)
    } else {
        centre(&pooled)
    };
    let mut n = Normal::<2>::default();
    let mut eiv = [0.0; 2];
    for (j, (t, st, k)) in parts.iter().enumerate() {
        if st.sums[3] > 0.0 {
            // About the trial's own centre, shifted to the shared one where it has none of its
            // own: sum w (u - c)(v - c') = sum w (u - m)(v - m') + W (m - c)(m' - c').
            let own_c = centre(&st.sums);
            let d = if own[j] {
                [0.0; 3]
            } else {
                [own_c[0] - pc[0], own_c[1] - pc[1], own_c[2] - pc[2]]
            };
            let sw = st.sums[3];
            for a in 0..2 {
                for b in 0..2 {
                    n.xtx[a][b] += k * (st.normal.xtx[a][b] + sw * d[a] * d[b]);
                }
                n.xty[a] += k * (st.normal.xty[a] + sw * d[a] * d[2]);
            }
            n.weight += k * st.normal.weight;
        }
        // Errors in variables: the noise in the regressors inflates their sums of squares.
        eiv[0] += means[j][3] * t.state_noise_var[0];
        eiv[1] += means[j][3] * t.state_noise_var[1];
    }
    let plain = n.solve();
    n.xtx[0][0] -= eiv[0];
    n.xtx[1][1] -= eiv[1];
    let [k1, k2] = n.solve().ok_or_else(|| {
        IdError::Singular(
            "the linear-mode samples do not excite position and velocity independently: k1, k2 cannot be separated".into(),
        )
    })?;
    let pooled_c = pc[2] - k1 * pc[0] - k2 * pc[1];
    let intercepts: Vec<f64> = parts
        .iter()
        .zip(&own)
        .map(|((_, st, _), own)| {
            if *own {
                let c = centre(&st.sums);
                c[2] - k1 * c[0] - k2 * c[1]
            } else {
                pooled_c
            }
        })
        .collect();
    let zmax = if let Some(v) = zmax_median {
        v
    } else {
        warnings.push(Warning::new(
            "limit_not_reached",
            &[Param::ZmpMax],
            Status::NotIdentifiable,
            format!(
                "no fitted sample is saturated at the upper limit: the ZMP reached [{zlo:.4}, {zhi:.4}] m (lab), the limit lies at or beyond {zhi:.4} m; the value given only keeps the labelling consistent, it is no measurement"
            ),
        ));
        prev.map_or(zhi, |p| p.1.max(zhi))
    };
    let zmin = if let Some(v) = zmin_median {
        v
    } else {
        warnings.push(Warning::new(
            "limit_not_reached",
            &[Param::ZmpMin],
            Status::NotIdentifiable,
            format!(
                "no fitted sample is saturated at the lower limit: the ZMP reached [{zlo:.4}, {zhi:.4}] m (lab), the limit lies at or below {zlo:.4} m; the value given only keeps the labelling consistent, it is no measurement"
            ),
        ));
        prev.map_or(zlo, |p| p.0.min(zlo))
    };
    // The shared intercept rests on the few linear-mode samples of the short trials; counted once
    // per trial in the mean reference it outweighed the trials' own (2.3 mm off over 40 trials with
    // a 8 mm reference spread, 16 of them sharing).
    let reference_weights: Vec<f64> = if own.iter().any(|o| *o) {
        own.iter().map(|o| f64::from(u8::from(*o))).collect()
    } else {
        vec![1.0; parts.len()]
    };
    Ok(Some(MStep {
        zmin,
        zmax,
        k1,
        k2,
        intercepts,
        reference_weights,
        warnings,
        eiv_shift: plain.map_or([0.0; 2], |[a, b]| [k1 - a, k2 - b]),
    }))
}

/// Flag each controller parameter of the paper's method that differs from the structured fit's by
/// more than 2 mm (limits) or 2 % (gains).
pub(super) fn paper_vs_structured(paper: &ControllerFit, st: &ControllerFit, w: &mut Vec<Warning>) {
    let pairs = [
        (
            Param::ZmpMin,
            paper.zmin,
            st.zmin,
            (paper.zmin - st.zmin).abs() > 0.002,
        ),
        (
            Param::ZmpMax,
            paper.zmax,
            st.zmax,
            (paper.zmax - st.zmax).abs() > 0.002,
        ),
        (
            Param::K1,
            paper.k1,
            st.k1,
            (paper.k1 - st.k1).abs() > 0.02 * st.k1.abs(),
        ),
        (
            Param::K2,
            paper.k2,
            st.k2,
            (paper.k2 - st.k2).abs() > 0.02 * st.k2.abs(),
        ),
    ];
    for (p, a, b, off) in pairs {
        if off {
            w.push(Warning::new(
                "paper_labels_biased",
                &[p],
                Status::PoorlyDetermined,
                format!(
                    "the paper's method (labels by trial type) gives {} = {a:.4}, the structured fit of the same trials {b:.4} (limits in the lab frame): labelling by trial type mixes the modes where a stable locus starts saturated or a fall is still reaching its plateau; use --method structured for the subject's value",
                    p.key()
                ),
            ));
        }
    }
}

/// The longest lag the lag scan tries for a method without a delay (s).
pub const LAG_SCAN_MAX_S: f64 = 0.3;

/// A ZMP range (2nd to 98th percentile, m) below this is quiet standing: no saturation to find.
pub(super) const QUIET_ZMP_RANGE_M: f64 = 0.04;

/// Linear-mode time a trial needs for an intercept (reference) of its own (s, fitted samples).
pub(super) const MIN_OWN_INTERCEPT_S: f64 = 0.3;

/// Hard weights from labels, zero within `guard` samples of a label change.
pub(super) fn guarded_weights(labels: &[Option<Mode>], guard: usize) -> Vec<[f64; 3]> {
    let n = labels.len();
    let mut w = vec![[0.0; 3]; n];
    // Distance to the nearest change, by two sweeps.
    let mut since = vec![usize::MAX; n];
    let mut last: Option<usize> = None;
    for i in 0..n {
        if i > 0 && labels[i] != labels[i - 1] {
            last = Some(i);
        }
        if let Some(l) = last {
            since[i] = i - l;
        }
    }
    let mut next: Option<usize> = None;
    for i in (0..n).rev() {
        if i + 1 < n && labels[i] != labels[i + 1] {
            next = Some(i + 1);
        }
        let until = next.map_or(usize::MAX, |k| k - 1 - i);
        let d = since[i].min(until);
        if let Some(m) = labels[i] {
            if d >= guard {
                w[i][mode_index(m)] = 1.0;
            }
        }
    }
    w
}

/// The weights of a hard labelling: [`guarded_weights`] times the samples' own
/// ([`sample_weights`]).
pub(super) fn hard_weights(t: &IdTrial, labels: &[Option<Mode>], guard: usize) -> Vec<[f64; 3]> {
    let mut w = guarded_weights(labels, guard);
    sample_weights(&mut w, t);
    w
}

/// Mode weights times the samples' own: the level weight for the saturated modes, the fit weight
/// for S2.
pub(super) fn sample_weights(w: &mut [[f64; 3]], t: &IdTrial) {
    for (w, s) in w.iter_mut().zip(&t.samples) {
        w[0] *= s.level_weight;
        w[1] *= s.fit_weight;
        w[2] *= s.level_weight;
    }
}

/// The mode of the lowest of three scores (of S1, S2, S3; the first of equal ones).
fn lowest(scores: &[f64; 3]) -> Mode {
    let k = (0..3)
        .min_by(|&a, &b| scores[a].total_cmp(&scores[b]))
        .unwrap_or(1);
    [Mode::S1, Mode::S2, Mode::S3][k]
}

/// A sample's mode by a hard labeller: the partition of the command `cmd` against the limits, or
/// (k-means) the mode whose model leaves the smallest residual `res` (of S1, S2, S3).
pub(super) fn hard_label(labeler: Labeler, cmd: f64, zmin: f64, zmax: f64, res: &[f64; 3]) -> Mode {
    match labeler {
        Labeler::Residual => lowest(&res.map(f64::abs)),
        _ => label_partition(cmd, zmin, zmax),
    }
}

pub(super) fn label_partition(c: f64, zmin: f64, zmax: f64) -> Mode {
    if c >= zmax {
        Mode::S1
    } else if c <= zmin {
        Mode::S3
    } else {
        Mode::S2
    }
}

/// The controller's parameters during a labelling loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Params {
    pub(super) zmin: f64,
    pub(super) zmax: f64,
    pub(super) k1: f64,
    pub(super) k2: f64,
}

/// The EM fit's mixture: the mixing weights and residual variances of (S1, S2, S3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Mixture {
    pi: [f64; 3],
    var: [f64; 3],
}

impl Mixture {
    /// The start for a ZMP range of `range` (m): weights 1/4, 1/2, 1/4, each residual's standard
    /// deviation a hundredth of the range.
    pub(super) fn start(range: f64) -> Self {
        Mixture {
            pi: [0.25, 0.5, 0.25],
            var: [(0.01 * range).powi(2).max(1e-10); 3],
        }
    }

    /// The terms of the E-step that do not depend on the sample.
    pub(super) fn terms(&self) -> MixtureTerms {
        MixtureTerms {
            log_scale: std::array::from_fn(|k| {
                self.pi[k].ln() - 0.5 * (2.0 * std::f64::consts::PI * self.var[k]).ln()
            }),
            half_inv_var: self.var.map(|v| 0.5 / v),
        }
    }
}

/// [`Mixture::terms`]: a mode's log-density at residual `r` is `log_scale - r^2 half_inv_var`.
pub(super) struct MixtureTerms {
    log_scale: [f64; 3],
    half_inv_var: [f64; 3],
}

/// An E-step's sums for the mixture's update: the log-likelihood and, per mode, the
/// responsibilities (times the samples' own weights) and their squared residuals.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct EmSums {
    pub(super) ll: f64,
    sw: [f64; 3],
    sr: [f64; 3],
}

impl EmSums {
    /// Add `e`, counted `k` times.
    pub(super) fn add(&mut self, e: &EmSums, k: f64) {
        self.ll += k * e.ll;
        for m in 0..3 {
            self.sw[m] += k * e.sw[m];
            self.sr[m] += k * e.sr[m];
        }
    }

    /// The mixture these sums give: the responsibilities' shares and the weighted residual
    /// variances.
    pub(super) fn mixture(&self) -> Mixture {
        let total: f64 = self.sw.iter().sum();
        Mixture {
            pi: std::array::from_fn(|m| (self.sw[m] / total).max(1e-6)),
            var: std::array::from_fn(|m| (self.sr[m] / self.sw[m].max(1e-12)).max(1e-12)),
        }
    }

    /// True when `self`'s log-likelihood is within 1e-9 (relative) of `last`: the EM loop's
    /// stopping rule.
    pub(super) fn settled(&self, last: f64) -> bool {
        (self.ll - last).abs() <= 1e-9 * self.ll.abs().max(1.0)
    }
}

/// Below this log-ratio to the most likely mode's density a mode's responsibility is taken as
/// 0: $e^{-36.74} < 2^{-53}$, under the rounding of the densities' sum.
const NEGLIGIBLE_LOG_RATIO: f64 = -36.74;

/// Samples per logarithm of the running product in [`em_e_step`]'s likelihood: each factor lies
/// in [1, 3], so 256 of them stay under 1e123.
const LOG_BLOCK: usize = 256;

/// A sample as [`em_e_step`] reads it: the COM state a feedback delay earlier, the ZMP, its
/// level and the sample's weights, in 48 bytes (an [`IdSample`] holds 72: the passes stream a
/// third less memory).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct EmSample {
    x_m: f64,
    xd_m_s: f64,
    zmp_m: f64,
    level_m: f64,
    fit_weight: f64,
    level_weight: f64,
}

/// The samples of `t` from `delay` on, as [`em_e_step`] reads them.
pub(super) fn em_samples(t: &IdTrial, delay: usize) -> Vec<EmSample> {
    t.samples
        .iter()
        .zip(t.samples.iter().skip(delay))
        .map(|(q, s)| EmSample {
            x_m: q.x_m,
            xd_m_s: q.xd_m_s,
            zmp_m: s.zmp_m,
            level_m: s.zmp_level_m,
            fit_weight: s.fit_weight,
            level_weight: s.level_weight,
        })
        .collect()
}

/// A saturated level `level` with weight `w`: kept in `kept` where it lies in `window`, else
/// its weight added to `outside` (below, above).
fn keep_level(
    level: f64,
    w: f64,
    window: (f64, f64),
    outside: &mut [f64; 2],
    kept: &mut Vec<(f64, f64)>,
) {
    if level < window.0 {
        outside[0] += w;
    } else if level > window.1 {
        outside[1] += w;
    } else {
        kept.push((level, w));
    }
}

/// Sample `s` with weight `w` in the linear mode: into the weighted sums `m` of (x, xd, zmp, 1)
/// and the normal equations about `shift`.
fn add_linear(s: &EmSample, w: f64, shift: &[f64; 3], m: &mut [f64; 4], normal: &mut Normal<2>) {
    m[0] += w * s.x_m;
    m[1] += w * s.xd_m_s;
    m[2] += w * s.zmp_m;
    m[3] += w;
    if w > 0.0 {
        normal.add(
            [s.x_m - shift[0], s.xd_m_s - shift[1]],
            s.zmp_m - shift[2],
            w,
        );
    }
}

/// One trial's E-step on its `samples` ([`em_samples`]) under the parameters `p`, intercept `c`
/// and the mixture `mix`: its sums for the mixture's update, its M-step statistics into `out`
/// (whose buffers are reused), and each sample's most likely mode appended to `labels` where
/// given.
///
/// With `window_m`, a saturated mode's level is kept (for its limit's weighted median) only
/// within `window_m` of the limit, the weights below and above it summed: the median moves
/// little from pass to pass near the fixed point, and the M-step asks for every level where it
/// leaves the window ([`m_step_within`]).
///
/// One pass over the samples. The densities are taken relative to the most likely mode's (no
/// underflow, and one `exp` fewer); a mode under [`NEGLIGIBLE_LOG_RATIO`] gets no `exp` and no
/// weight. The log-likelihood is the sum of the top log-densities plus the logarithm of the
/// product of the relative sums (one `ln` per [`LOG_BLOCK`] samples). The S2 normal equations are
/// summed about the previous pass's centre and moved to this pass's (parallel axes).
pub(super) fn em_e_step(
    samples: &[EmSample],
    c: f64,
    p: &Params,
    mix: &MixtureTerms,
    window_m: Option<f64>,
    mut labels: Option<&mut Vec<Option<Mode>>>,
    out: &mut TrialStats,
) -> EmSums {
    let mut e = EmSums::default();
    let shift = if out.sums[3] > 0.0 {
        centre(&out.sums)
    } else {
        samples
            .first()
            .map_or([0.0; 3], |s| [s.x_m, s.xd_m_s, s.zmp_m])
    };
    out.up.clear();
    out.down.clear();
    let (mut up_outside, mut down_outside) = ([0.0; 2], [0.0; 2]);
    let w = window_m.unwrap_or(f64::INFINITY);
    let up_window = (p.zmax - w, p.zmax + w);
    let down_window = (p.zmin - w, p.zmin + w);
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut m = [0.0; 4];
    let mut normal = Normal::<2>::default();
    let (mut product, mut in_product) = (1.0f64, 0);
    for s in samples {
        let cmd = c + p.k1 * s.x_m + p.k2 * s.xd_m_s;
        let res = [s.zmp_m - p.zmax, s.zmp_m - cmd, s.zmp_m - p.zmin];
        let lg: [f64; 3] =
            std::array::from_fn(|k| mix.log_scale[k] - res[k] * res[k] * mix.half_inv_var[k]);
        // The most likely mode, the first of equal ones.
        let top = if lg[0] >= lg[1] && lg[0] >= lg[2] {
            0
        } else if lg[1] >= lg[2] {
            1
        } else {
            2
        };
        if let Some(l) = labels.as_deref_mut() {
            l.push(Some([Mode::S1, Mode::S2, Mode::S3][top]));
        }
        zlo = zlo.min(s.zmp_m);
        zhi = zhi.max(s.zmp_m);
        let (a, b) = match top {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        if lg[a] - lg[top] < NEGLIGIBLE_LOG_RATIO && lg[b] - lg[top] < NEGLIGIBLE_LOG_RATIO {
            // One mode only: its weight is the sample's own, the others' 0 (the same sums as
            // below, without the terms that add 0).
            e.ll += lg[top];
            in_product += 1;
            if in_product == LOG_BLOCK {
                e.ll += product.ln();
                (product, in_product) = (1.0, 0);
            }
            let w = if top == 1 {
                s.fit_weight
            } else {
                s.level_weight
            };
            e.sw[top] += w;
            e.sr[top] += w * res[top] * res[top];
            match top {
                0 if w > 0.0 => keep_level(s.level_m, w, up_window, &mut up_outside, &mut out.up),
                2 if w > 0.0 => {
                    keep_level(s.level_m, w, down_window, &mut down_outside, &mut out.down);
                }
                1 => add_linear(s, w, &shift, &mut m, &mut normal),
                _ => {}
            }
            continue;
        }
        let rel: [f64; 3] = std::array::from_fn(|k| {
            let d = lg[k] - lg[top];
            if k == top {
                1.0
            } else if d < NEGLIGIBLE_LOG_RATIO {
                0.0
            } else {
                d.exp()
            }
        });
        let tot = rel[0] + rel[1] + rel[2];
        e.ll += lg[top];
        product *= tot;
        in_product += 1;
        if in_product == LOG_BLOCK {
            e.ll += product.ln();
            (product, in_product) = (1.0, 0);
        }
        let inv = 1.0 / tot;
        let ww = [
            rel[0] * inv * s.level_weight,
            rel[1] * inv * s.fit_weight,
            rel[2] * inv * s.level_weight,
        ];
        for k in 0..3 {
            e.sw[k] += ww[k];
            e.sr[k] += ww[k] * res[k] * res[k];
        }
        if ww[0] > 0.0 {
            keep_level(s.level_m, ww[0], up_window, &mut up_outside, &mut out.up);
        }
        if ww[2] > 0.0 {
            keep_level(
                s.level_m,
                ww[2],
                down_window,
                &mut down_outside,
                &mut out.down,
            );
        }
        add_linear(s, ww[1], &shift, &mut m, &mut normal);
    }
    e.ll += product.ln();
    if m[3] > 0.0 {
        // About the pass's own centre: sum w (u - m)(v - m') = sum w (u - s)(v - s')
        // - W (m - s)(m' - s').
        let cm = centre(&m);
        let d = [cm[0] - shift[0], cm[1] - shift[1], cm[2] - shift[2]];
        for a in 0..2 {
            for b in 0..2 {
                normal.xtx[a][b] -= m[3] * d[a] * d[b];
            }
            normal.xty[a] -= m[3] * d[a] * d[2];
        }
    }
    out.up_outside = up_outside;
    out.down_outside = down_outside;
    out.sums = m;
    out.normal = normal;
    out.zlo = zlo;
    out.zhi = zhi;
    e
}

/// Where an EM loop is: the controller, each trial's intercept and the mixture.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct EmState {
    pub(super) p: Params,
    pub(super) intercepts: Vec<f64>,
    pub(super) mixture: Mixture,
}

/// The passes of an EM loop over a set of trials.
pub(super) trait EmPasses {
    /// The E-step at `s` over every trial: the mixture's sums; each trial's M-step statistics are
    /// kept for [`EmPasses::m_step`], every saturated level with them where `keep_all` (else
    /// they may be kept in windows about the limits, [`em_e_step`]).
    fn e_step(&mut self, s: &EmState, keep_all: bool) -> EmSums;
    /// The M-step on the last E-step's statistics; `prev` are the limits before it. `None` where
    /// a limit's median left its window: the E-step is then run again keeping every level.
    fn m_step(&mut self, prev: (f64, f64)) -> Result<Option<MStep>, IdError>;
}

/// The M-step after the E-step at `s`, that E-step rerun keeping every level where a limit's
/// median left its window (the sums are the same).
fn em_m_step(passes: &mut impl EmPasses, s: &EmState) -> Result<MStep, IdError> {
    let prev = (s.p.zmin, s.p.zmax);
    if let Some(m) = passes.m_step(prev)? {
        return Ok(m);
    }
    passes.e_step(s, true);
    passes.m_step(prev)?.ok_or_else(|| {
        IdError::Singular("a limit's median fell outside the levels kept for it".into())
    })
}

/// Where an EM loop ended: its state (the last E-step's), the M-step that gave it (`None`: the
/// start), the passes run and whether the likelihood settled.
pub(super) struct EmEnd {
    pub(super) state: EmState,
    pub(super) step: Option<MStep>,
    pub(super) iterations: usize,
    pub(super) converged: bool,
}

/// The state an M-step and the E-step's mixture give.
fn em_next(m: &MStep, e: &EmSums) -> EmState {
    EmState {
        p: Params {
            zmin: m.zmin,
            zmax: m.zmax,
            k1: m.k1,
            k2: m.k2,
        },
        intercepts: m.intercepts.clone(),
        mixture: e.mixture(),
    }
}

/// The smooth coordinates of an EM state that the loop extrapolates: the gains, the intercepts,
/// the mixing weights and the logarithms of the residual variances. The limits are weighted
/// medians (they move in steps between sample values): not extrapolated.
fn em_coords(s: &EmState) -> Vec<f64> {
    let mut v = Vec::with_capacity(s.intercepts.len() + 8);
    v.extend([s.p.k1, s.p.k2]);
    v.extend(&s.intercepts);
    v.extend(s.mixture.pi);
    v.extend(s.mixture.var.map(f64::ln));
    v
}

/// The squared iterative extrapolation of three EM states (SQUAREM, Varadhan and Roland 2008,
/// step length SqS3): `x0 - 2 a r + a^2 v` with `r = x1 - x0`, `v = x2 - 2 x1 + x0` and
/// `a = -|r|/|v|`, limited to `[-max_step, -1]` (`a = -1` is `x2`, two plain passes). The
/// limits are `x2`'s; the weights are kept above 1e-6 and renormalised. `None` where the step
/// is that of two plain passes.
fn em_extrapolate(
    x0: &EmState,
    x1: &EmState,
    x2: &EmState,
    max_step: f64,
) -> Option<(EmState, f64)> {
    let (c0, c1, c2) = (em_coords(x0), em_coords(x1), em_coords(x2));
    let (mut rr, mut vv) = (0.0, 0.0);
    for i in 0..c0.len() {
        let r = c1[i] - c0[i];
        let v = c2[i] - 2.0 * c1[i] + c0[i];
        rr += r * r;
        vv += v * v;
    }
    // NaN (no change) or no longer than two plain passes: no jump.
    let a = -(rr / vv).sqrt();
    if a.is_nan() || a >= -1.0 {
        return None;
    }
    let a = a.max(-max_step);
    let c: Vec<f64> = (0..c0.len())
        .map(|i| c0[i] - 2.0 * a * (c1[i] - c0[i]) + a * a * (c2[i] - 2.0 * c1[i] + c0[i]))
        .collect();
    let n = x2.intercepts.len();
    if c.len() != n + 8 || c.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut pi: [f64; 3] = std::array::from_fn(|m| c[2 + n + m].max(1e-6));
    let total: f64 = pi.iter().sum();
    pi = pi.map(|w| w / total);
    Some((
        EmState {
            p: Params {
                zmin: x2.p.zmin,
                zmax: x2.p.zmax,
                k1: c[0],
                k2: c[1],
            },
            intercepts: c[2..2 + n].to_vec(),
            mixture: Mixture {
                pi,
                var: std::array::from_fn(|m| c[5 + n + m].exp().max(1e-12)),
            },
        },
        a,
    ))
}

/// The distance between two EM states in [`em_coords`].
fn em_distance(a: &EmState, b: &EmState) -> f64 {
    let (a, b) = (em_coords(a), em_coords(b));
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// When an EM loop has converged; either rule is tested after a plain pass (an E-step and the
/// M-step on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum EmStop {
    /// The pass moved the log-likelihood by under 1e-9 of itself ([`EmSums::settled`]): the
    /// point fit's rule, whose labels (each sample's most likely mode) rest on the mixture too.
    Likelihood,
    /// That, or the pass's M-step moved no controller parameter (limits, gains, intercepts) by
    /// more than [`EM_PARAMETER_TOL`] of itself (the intercepts and limits of the ZMP's range)
    /// and the mixture by no more than [`EM_MIXTURE_TOL`]: the rule of the refits, which give
    /// the controller alone. It is tested before the E-step at the new state, which is then not
    /// run (the likelihood's rule needs it).
    Parameters,
}

/// [`EmStop::Parameters`]'s tolerance for the controller, relative.
pub(super) const EM_PARAMETER_TOL: f64 = 1e-7;

/// [`EmStop::Parameters`]'s tolerance for the mixture: of each mixing weight, and of each
/// residual variance relative to itself. Under it a refit's limits (weighted medians, which hold
/// still for a pass and then step to a neighbouring sample's level as the weights drift) came
/// within 0.03 of their bootstrap standard error of the fully converged refit's (0.7 um) on the
/// 128-trial session; without it a pass that left the limits still stopped refits 1.7 standard
/// errors short (docs/performance.md).
pub(super) const EM_MIXTURE_TOL: f64 = 1e-3;

/// True when the controller parameters of `b` are within [`EM_PARAMETER_TOL`] of `a`'s and its
/// mixture within [`EM_MIXTURE_TOL`].
fn em_parameters_settled(a: &EmState, b: &EmState) -> bool {
    let range = (a.p.zmax - a.p.zmin).abs().max(1e-3);
    let tol_m = EM_PARAMETER_TOL * range;
    (a.p.zmin - b.p.zmin).abs() <= tol_m
        && (a.p.zmax - b.p.zmax).abs() <= tol_m
        && (a.p.k1 - b.p.k1).abs() <= EM_PARAMETER_TOL * a.p.k1.abs().max(1e-3)
        && (a.p.k2 - b.p.k2).abs() <= EM_PARAMETER_TOL * a.p.k2.abs().max(1e-3)
        && (0..3).all(|m| {
            (a.mixture.pi[m] - b.mixture.pi[m]).abs() <= EM_MIXTURE_TOL
                && (a.mixture.var[m] - b.mixture.var[m]).abs() <= EM_MIXTURE_TOL * a.mixture.var[m]
        })
        && a.intercepts.len() == b.intercepts.len()
        && a.intercepts
            .iter()
            .zip(&b.intercepts)
            .all(|(x, y)| (x - y).abs() <= tol_m)
}

/// The EM loop from `start`, at most `max_iterations` E-steps, until `stop` holds.
///
/// The passes converge linearly, and slowly where the modes overlap (a rate of 0.87 per pass on
/// a session with a broad saturated mode: a hundred passes to settle). With `accelerate` the
/// loop takes SQUAREM's strides ([`em_extrapolate`]): two plain passes, then a jump along their
/// path. The
/// M-step is not the likelihood's maximiser (the limits are weighted medians, the gains
/// corrected for errors in variables), so the likelihood need not rise from pass to pass and
/// cannot guard a jump; the pass's own step does: a jump is kept where the pass from it moves
/// the state by no more than the second plain pass did, else the loop goes on from that pass's
/// state (two plain passes, one E-step lost) and the step limit falls back to its start. The
/// limit starts at 4 and grows fourfold each time a kept jump reached it. A fixed point is the
/// passes', but EM has many: from far (a cold start) a jump may land in another's basin, so the
/// point fit does not jump; the refits start at a fixed point and move little.
pub(super) fn em_loop(
    start: EmState,
    max_iterations: usize,
    stop: EmStop,
    accelerate: bool,
    passes: &mut impl EmPasses,
) -> Result<EmEnd, IdError> {
    const START_STEP: f64 = 4.0;
    let mut x0 = start;
    let mut e0 = passes.e_step(&x0, false);
    let mut step0: Option<MStep> = None;
    let mut iterations = 1;
    let mut max_step = START_STEP;
    // After a jump: the plain state it replaced, its M-step, the second plain pass's step and
    // whether the jump reached the step limit.
    let mut fallback: Option<(EmState, MStep, f64, bool)> = None;
    // The parameters' rule needs no E-step at the new state: tested before it.
    let parameters_settled =
        |a: &EmState, b: &EmState| stop == EmStop::Parameters && em_parameters_settled(a, b);
    let end = |state, step, iterations, converged| {
        Ok(EmEnd {
            state,
            step,
            iterations,
            converged,
        })
    };
    loop {
        if iterations >= max_iterations {
            return end(x0, step0, iterations, false);
        }
        let m0 = em_m_step(passes, &x0)?;
        let x1 = em_next(&m0, &e0);
        if let Some((x2, m1, plain, at_limit)) = fallback.take() {
            if em_distance(&x0, &x1) > plain {
                // The jump overshot: back to the plain passes' state.
                x0 = x2;
                e0 = passes.e_step(&x0, false);
                iterations += 1;
                step0 = Some(m1);
                max_step = START_STEP;
                continue;
            }
            if at_limit {
                max_step *= 4.0;
            }
        }
        if parameters_settled(&x0, &x1) {
            return end(x1, Some(m0), iterations, true);
        }
        let e1 = passes.e_step(&x1, false);
        iterations += 1;
        if e1.settled(e0.ll) {
            return end(x1, Some(m0), iterations, true);
        }
        if iterations >= max_iterations {
            return end(x1, Some(m0), iterations, false);
        }
        let m1 = em_m_step(passes, &x1)?;
        let x2 = em_next(&m1, &e1);
        if parameters_settled(&x1, &x2) {
            return end(x2, Some(m1), iterations, true);
        }
        // A jump costs an E-step and, where it overshoots, another for the plain state.
        let jump = if accelerate && iterations + 2 < max_iterations {
            em_extrapolate(&x0, &x1, &x2, max_step)
        } else {
            None
        };
        let jumped = jump.is_some();
        (x0, step0) = match jump {
            Some((xe, a)) => {
                let plain = em_distance(&x1, &x2);
                fallback = Some((x2, m1.clone(), plain, a <= -max_step));
                (xe, Some(m1))
            }
            None => (x2, Some(m1)),
        };
        e0 = passes.e_step(&x0, false);
        iterations += 1;
        if !jumped && e0.settled(e1.ll) {
            // A second plain pass that settled.
            return end(x0, step0, iterations, true);
        }
    }
}

/// The labelling loop shared by the structured, robust, k-means and EM fits.
pub(super) fn fit_controller(
    trials: &[&IdTrial],
    delay_s: f64,
    per_trial: bool,
    labeler: Labeler,
    opts: &Options,
) -> Result<ControllerFit, IdError> {
    let delay = in_samples(trials, delay_s);
    let guard = in_samples(trials, opts.guard_s);
    let n_fit: usize = trials
        .iter()
        .map(|t| t.samples.iter().filter(|s| s.fit_weight > 0.0).count())
        .sum();
    if n_fit < 20 {
        return Err(IdError::TooLittle(format!(
            "{n_fit} samples in {} trials: too few to identify",
            trials.len()
        )));
    }
    let (mut zmin, mut zmax, mut k1, mut k2, mut intercepts, r) = match &opts.start {
        // A warm start (the bootstrap's, from the fit of all trials): the loop below still
        // relabels and refits until the labels settle.
        Some(st) => (
            st.zmp_min_m,
            st.zmp_max_m,
            st.k1,
            st.k2,
            vec![st.intercept_m; trials.len()],
            st.zmp_max_m - st.zmp_min_m,
        ),
        None => {
            // The limits start from every sample that may fix one (a short fall's plateau lies in
            // the level guards only), the gains from the fitted ones.
            let mut zmps: Vec<f64> = trials
                .iter()
                .flat_map(|t| {
                    t.samples
                        .iter()
                        .filter(|s| s.fit_weight > 0.0 || s.level_weight > 0.0)
                        .map(|s| s.zmp_m)
                })
                .collect();
            let mut fitted: Vec<f64> = trials
                .iter()
                .flat_map(|t| {
                    t.samples
                        .iter()
                        .filter(|s| s.fit_weight > 0.0)
                        .map(|s| s.zmp_m)
                })
                .collect();
            let mut lo = percentile(&mut zmps, 0.02);
            let mut hi = percentile(&mut zmps, 0.98);
            if hi - lo < QUIET_ZMP_RANGE_M {
                // Quiet standing: the ZMP never nears the support's edges; start with every
                // sample linear (the limits are then reported as not reached).
                let (a, b) = zmps
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
                        (a.min(z), b.max(z))
                    });
                lo = a - QUIET_ZMP_RANGE_M;
                hi = b + QUIET_ZMP_RANGE_M;
            }
            let r = hi - lo;
            // Start: the gains from the middle of the ZMP range, all samples there linear; where
            // under a tenth of the fitted samples lie there (the ZMP's range is lopsided), from
            // its middle half instead.
            let (mut band_lo, mut band_hi) = (lo + 0.25 * r, hi - 0.25 * r);
            let inside = fitted
                .iter()
                .filter(|z| **z > band_lo && **z < band_hi)
                .count();
            if inside * 10 < fitted.len() {
                band_lo = percentile(&mut fitted, 0.25);
                band_hi = percentile(&mut fitted, 0.75);
            }
            let w0: Vec<Vec<[f64; 3]>> = trials
                .iter()
                .enumerate()
                .map(|(j, t)| {
                    t.samples
                        .iter()
                        .enumerate()
                        .map(|(i, s)| {
                            let mid = s.zmp_m >= band_lo && s.zmp_m <= band_hi;
                            [
                                0.0,
                                if i >= delay[j] && mid {
                                    s.fit_weight
                                } else {
                                    0.0
                                },
                                0.0,
                            ]
                        })
                        .collect()
                })
                .collect();
            let m = m_step(trials, &delay, &w0, per_trial, None)?;
            (lo, hi, m.k1, m.k2, m.intercepts, r)
        }
    };
    if labeler == Labeler::Em {
        return fit_em(
            trials,
            &delay,
            per_trial,
            opts,
            EmState {
                p: Params { zmin, zmax, k1, k2 },
                intercepts,
                mixture: Mixture::start(r),
            },
            EmStop::Likelihood,
        );
    }
    let mut stats: Vec<Option<TrialStats>> = vec![None; trials.len()];
    let mut labels: Vec<Vec<Option<Mode>>> = Vec::new();
    let mut warnings = Vec::new();
    let mut reference_weights = vec![1.0; trials.len()];
    let mut eiv_shift = [0.0; 2];
    let mut converged = false;
    let mut iterations = 0;
    while iterations < opts.max_iterations {
        iterations += 1;
        let mut new_labels = Vec::with_capacity(trials.len());
        for (j, t) in trials.iter().enumerate() {
            let mut lab = Vec::with_capacity(t.samples.len());
            for (i, s) in t.samples.iter().enumerate() {
                if i < delay[j] {
                    lab.push(None);
                    continue;
                }
                let q = &t.samples[i - delay[j]];
                let cmd = intercepts[j] + k1 * q.x_m + k2 * q.xd_m_s;
                let res = [s.zmp_m - zmax, s.zmp_m - cmd, s.zmp_m - zmin];
                lab.push(Some(hard_label(labeler, cmd, zmin, zmax, &res)));
            }
            if labels.get(j) != Some(&lab) || stats[j].is_none() {
                // A hard labelling's M-step sums are a function of the trial's labels:
                // those of a trial whose labels did not move are kept.
                stats[j] = Some(TrialStats::of(
                    t,
                    delay[j],
                    &hard_weights(t, &lab, guard[j]),
                ));
            }
            new_labels.push(lab);
        }
        let same = new_labels == labels;
        labels = new_labels;
        if same {
            converged = true;
            break;
        }
        let parts: Vec<(&IdTrial, &TrialStats, f64)> = trials
            .iter()
            .zip(&stats)
            .filter_map(|(t, st)| st.as_ref().map(|st| (*t, st, 1.0)))
            .collect();
        let m = m_step_of(&parts, per_trial, Some((zmin, zmax)))?;
        zmin = m.zmin;
        zmax = m.zmax;
        k1 = m.k1;
        k2 = m.k2;
        intercepts = m.intercepts;
        reference_weights = m.reference_weights;
        warnings = m.warnings;
        eiv_shift = m.eiv_shift;
    }
    if !converged {
        warnings.push(labels_not_settled(opts.max_iterations));
    }
    Ok(ControllerFit {
        zmin,
        zmax,
        k1,
        k2,
        intercepts,
        reference_weights,
        labels,
        iterations,
        converged,
        warnings,
        eiv_shift,
    })
}

/// [`EmPasses`] over every sample of `trials`, each sample's most likely mode kept.
struct SamplePasses<'a, 'b> {
    trials: &'a [&'b IdTrial],
    delay: &'a [usize],
    samples: Vec<Vec<EmSample>>,
    per_trial: bool,
    stats: Vec<TrialStats>,
    labels: Vec<Vec<Option<Mode>>>,
}

impl EmPasses for SamplePasses<'_, '_> {
    fn e_step(&mut self, s: &EmState, _keep_all: bool) -> EmSums {
        let terms = s.mixture.terms();
        let mut sums = EmSums::default();
        let trials = self
            .samples
            .iter()
            .zip(self.delay)
            .zip(&s.intercepts)
            .zip(self.labels.iter_mut().zip(&mut self.stats));
        for (((samples, &delay), &c), (labels, stats)) in trials {
            // No earlier state for the first `delay` samples: no label.
            labels.clear();
            labels.resize(delay, None);
            let e = em_e_step(samples, c, &s.p, &terms, None, Some(labels), stats);
            sums.add(&e, 1.0);
        }
        sums
    }

    fn m_step(&mut self, prev: (f64, f64)) -> Result<Option<MStep>, IdError> {
        let parts: Vec<(&IdTrial, &TrialStats, f64)> = self
            .trials
            .iter()
            .zip(&self.stats)
            .map(|(t, st)| (*t, st, 1.0))
            .collect();
        m_step_within(&parts, self.per_trial, Some(prev))
    }
}

/// The EM fit: [`em_loop`] over the samples of `trials` from `start`, each sample labelled with
/// its most likely mode at the end.
pub(super) fn fit_em(
    trials: &[&IdTrial],
    delay: &[usize],
    per_trial: bool,
    opts: &Options,
    start: EmState,
    stop: EmStop,
) -> Result<ControllerFit, IdError> {
    let mut passes = SamplePasses {
        trials,
        delay,
        samples: trials
            .iter()
            .zip(delay)
            .map(|(t, &d)| em_samples(t, d))
            .collect(),
        per_trial,
        stats: vec![TrialStats::default(); trials.len()],
        labels: vec![Vec::new(); trials.len()],
    };
    // The refits' loop is accelerated; the point fit's, from a cold start, is not: jumps there
    // could carry it into another basin of EM's many fixed points (they did on a session of the
    // independent generator: a linear mode whose variance collapsed on a few samples).
    let accelerate = stop == EmStop::Parameters;
    let end = em_loop(start, opts.max_iterations, stop, accelerate, &mut passes)?;
    let (reference_weights, mut warnings, eiv_shift) = end.step.map_or_else(
        || (vec![1.0; trials.len()], Vec::new(), [0.0; 2]),
        |m| (m.reference_weights, m.warnings, m.eiv_shift),
    );
    if !end.converged {
        warnings.push(labels_not_settled(opts.max_iterations));
    }
    let p = end.state.p;
    Ok(ControllerFit {
        zmin: p.zmin,
        zmax: p.zmax,
        k1: p.k1,
        k2: p.k2,
        intercepts: end.state.intercepts,
        reference_weights,
        labels: passes.labels,
        iterations: end.iterations,
        converged: end.converged,
        warnings,
        eiv_shift,
    })
}

/// The warning of a labelling loop that stopped at `max_iterations` with its labels still moving.
pub(super) fn labels_not_settled(max_iterations: usize) -> Warning {
    Warning::new(
        "labels_not_settled",
        &Param::CONTROLLER,
        Status::PoorlyDetermined,
        format!(
            "the mode labels did not settle in {max_iterations} iterations: the fit may sit between two labellings"
        ),
    )
}

/// The paper's design (Tables II and III): regressions of $\ddot x$ with samples labelled by motion
/// type.
pub(super) fn fit_paper(trials: &[&IdTrial], omega: f64) -> Result<ControllerFit, IdError> {
    let w2 = omega * omega;
    let (mut up, mut nu, mut down, mut nd) = (0.0, 0usize, 0.0, 0usize);
    let mut gains = Normal::<3>::default();
    // Centre the regressors of the gains for conditioning.
    let lin: Vec<&IdSample> = trials
        .iter()
        .filter(|t| matches!(t.motion, Motion::A | Motion::D))
        .flat_map(|t| &t.samples)
        .filter(|s| s.fit_weight > 0.0)
        .collect();
    if lin.len() < 10 {
        return Err(IdError::TooLittle(
            "the paper's method needs (a) or (d) trials for the gains".into(),
        ));
    }
    let mx = lin.iter().map(|s| s.x_m).sum::<f64>() / lin.len() as f64;
    for s in &lin {
        gains.add([1.0, s.x_m - mx, s.xd_m_s], s.plant_accel_m_s2, 1.0);
    }
    let mut labels = Vec::with_capacity(trials.len());
    for t in trials {
        let fall = matches!(t.motion, Motion::C | Motion::E);
        // A fall's direction: where it ends relative to where it starts.
        let towards_max = t.side() < 0;
        labels.push(
            t.samples
                .iter()
                .map(|s| {
                    if fall && s.fit_weight > 0.0 {
                        // xdd = w^2 (x - limit): the limit is x - xdd / w^2, averaged.
                        let l = s.x_m - s.plant_accel_m_s2 / w2;
                        if towards_max {
                            up += l;
                            nu += 1;
                            Some(Mode::S1)
                        } else {
                            down += l;
                            nd += 1;
                            Some(Mode::S3)
                        }
                    } else if fall {
                        Some(if towards_max { Mode::S1 } else { Mode::S3 })
                    } else {
                        Some(Mode::S2)
                    }
                })
                .collect(),
        );
    }
    if nu == 0 || nd == 0 {
        return Err(IdError::TooLittle(
            "the paper's method needs (c) or (e) falls to both sides for the limits".into(),
        ));
    }
    let [a, b, c] = gains
        .solve()
        .ok_or_else(|| IdError::Singular("(a)(d) samples do not separate k1 and k2".into()))?;
    // xdd = -w^2 (k1 - 1) (x - dx) - w^2 k2 xd = a + b (x - mx) + c xd.
    let k1 = 1.0 - b / w2;
    let k2 = -c / w2;
    let dx = if (k1 - 1.0).abs() > 1e-9 {
        mx + a / (w2 * (k1 - 1.0))
    } else {
        mx
    };
    Ok(ControllerFit {
        zmin: down / nd as f64,
        zmax: up / nu as f64,
        k1,
        k2,
        intercepts: vec![(1.0 - k1) * dx; trials.len()],
        reference_weights: vec![1.0; trials.len()],
        labels,
        iterations: 1,
        converged: true,
        warnings: Vec::new(),
        eiv_shift: [0.0; 2],
    })
}
