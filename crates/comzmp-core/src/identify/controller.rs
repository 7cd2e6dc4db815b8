//! The controller's fit: the saturated piecewise-linear ZMP law by the active-set (structured)
//! iteration with guard intervals, the M-step of every labelling method, and the paper's design.
//! EM's E-step and loop are in [`super::em`].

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

/// The `lo` and `hi` percentiles (`lo <= hi`, as fractions) of `v`, which must not be empty: the
/// values at ranks `round((n - 1) p)`. The second selection runs over the part above the first
/// rank only.
pub(super) fn percentiles(v: &mut [f64], lo: f64, hi: f64) -> (f64, f64) {
    let rank = |p: f64| ((v.len() - 1) as f64 * p).round() as usize;
    let (a, b) = (rank(lo), rank(hi));
    let low = *v.select_nth_unstable_by(a, f64::total_cmp).1;
    let high = if b > a {
        *v[a + 1..]
            .select_nth_unstable_by(b - a - 1, f64::total_cmp)
            .1
    } else {
        low
    };
    (low, high)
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
    pub(super) up: Vec<(f64, f64)>,
    pub(super) down: Vec<(f64, f64)>,
    /// The weights of the saturated modes' levels left out of `up` and `down`: below and above
    /// the E-step's window about each limit ([`em_e_step`]); 0 where every level is kept.
    pub(super) up_outside: [f64; 2],
    pub(super) down_outside: [f64; 2],
    pub(super) sums: [f64; 4],
    pub(super) normal: Normal<2>,
    pub(super) zlo: f64,
    pub(super) zhi: f64,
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
pub(super) fn centre(m: &[f64; 4]) -> [f64; 3] {
    [m[0] / m[3], m[1] / m[3], m[2] / m[3]]
}

/// Weighted M-step: limits as weighted medians of their modes' ZMP levels, gains by weighted least
/// squares with shared or per-trial intercepts (within-trial transformation), from the trials'
/// statistics ([`TrialStats`]), each counted `count` times (`(trial, stats,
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
    let mut up: Vec<(f64, f64)> = Vec::with_capacity(parts.iter().map(|p| p.1.up.len()).sum());
    let mut down: Vec<(f64, f64)> = Vec::with_capacity(parts.iter().map(|p| p.1.down.len()).sum());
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

/// What the labelling loop's start takes from the samples: the count of fitted ones and, for a
/// cold start (no [`Options::start`]), the ZMP of every sample that may fix a limit (a short
/// fall's plateau lies in the level guards only) and of the fitted ones, every trial's in order
/// (from their [`TrialSums`]).
#[derive(Debug, Default)]
pub(super) struct StartZmps {
    n_fit: usize,
    zmps: Vec<f64>,
    fitted: Vec<f64>,
}

impl StartZmps {
    /// Those of the trials of `sums`, for a fit with `opts` (whose cold start needs the sums'
    /// ZMPs: [`sums::needs_zmps`]).
    pub(super) fn of(sums: &[&TrialSums], opts: &Options) -> Self {
        let mut s = StartZmps {
            n_fit: sums.iter().map(|t| t.n_fit).sum(),
            ..StartZmps::default()
        };
        if sums::needs_zmps(opts) {
            let parts = || sums.iter().filter_map(|t| t.zmps.as_ref());
            s.zmps.reserve(parts().map(|(z, _)| z.len()).sum());
            s.fitted.reserve(parts().map(|(_, f)| f.len()).sum());
            for (z, f) in parts() {
                s.zmps.extend_from_slice(z);
                s.fitted.extend_from_slice(f);
            }
        }
        s
    }
}

/// The labelling loop shared by the structured, robust, k-means and EM fits.
pub(super) fn fit_controller(
    trials: &[&IdTrial],
    delay_s: f64,
    per_trial: bool,
    labeler: Labeler,
    opts: &Options,
    start: StartZmps,
) -> Result<ControllerFit, IdError> {
    let delay = in_samples(trials, delay_s);
    let guard = in_samples(trials, opts.guard_s);
    let StartZmps {
        n_fit,
        mut zmps,
        mut fitted,
        ..
    } = start;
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
            // The limits start from the ZMP of every sample that may fix one, the gains from
            // the fitted ones.
            let (mut lo, mut hi) = percentiles(&mut zmps, 0.02, 0.98);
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
            drop(zmps);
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
                (band_lo, band_hi) = percentiles(&mut fitted, 0.25, 0.75);
            }
            drop(fitted);
            // Each trial's statistics under its start weights, which live only while it is read.
            let stats: Vec<TrialStats> = trials
                .iter()
                .zip(&delay)
                .map(|(t, &d)| {
                    let w0: Vec<[f64; 3]> = t
                        .samples
                        .iter()
                        .enumerate()
                        .map(|(i, s)| {
                            let mid = s.zmp_m >= band_lo && s.zmp_m <= band_hi;
                            [0.0, if i >= d && mid { s.fit_weight } else { 0.0 }, 0.0]
                        })
                        .collect();
                    TrialStats::of(t, d, &w0)
                })
                .collect();
            let parts: Vec<(&IdTrial, &TrialStats, f64)> = trials
                .iter()
                .zip(&stats)
                .map(|(t, st)| (*t, st, 1.0))
                .collect();
            let m = m_step_of(&parts, per_trial, None)?;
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
    // Each trial's labels are computed into `lab` and kept only where they moved.
    let mut lab: Vec<Option<Mode>> = Vec::new();
    // What the labels read, (x, xd, zmp) of every sample: a third of the samples' size, so that
    // the passes after the first stream less memory.
    let mut labelled: Vec<Vec<[f64; 3]>> = Vec::with_capacity(trials.len());
    while iterations < opts.max_iterations {
        iterations += 1;
        let mut moved = false;
        for (j, t) in trials.iter().enumerate() {
            if labelled.len() == j {
                labelled.push(
                    t.samples
                        .iter()
                        .map(|s| [s.x_m, s.xd_m_s, s.zmp_m])
                        .collect(),
                );
            }
            let c = &labelled[j];
            lab.clear();
            for (i, s) in c.iter().enumerate() {
                if i < delay[j] {
                    lab.push(None);
                    continue;
                }
                let q = &c[i - delay[j]];
                let cmd = intercepts[j] + k1 * q[0] + k2 * q[1];
                let res = [s[2] - zmax, s[2] - cmd, s[2] - zmin];
                lab.push(Some(hard_label(labeler, cmd, zmin, zmax, &res)));
            }
            if labels.get(j) != Some(&lab) {
                // A hard labelling's M-step sums are a function of the trial's labels:
                // those of a trial whose labels did not move are kept.
                stats[j] = Some(TrialStats::of(
                    t,
                    delay[j],
                    &hard_weights(t, &lab, guard[j]),
                ));
                match labels.get_mut(j) {
                    Some(old) => std::mem::swap(old, &mut lab),
                    None => labels.push(lab.clone()),
                }
                moved = true;
            }
        }
        if !moved {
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
