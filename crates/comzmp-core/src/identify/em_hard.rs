//! An EM refit's E-step without its certain samples.
//!
//! A refit starts at the fixed point of the loop on all trials (the anchor) and moves little from
//! it. At the anchor most samples lie so deep inside one mode that each other mode's density is
//! far under [`NEGLIGIBLE_LOG_RATIO`] of it, where [`em_e_step`] gives those modes no weight: the
//! sample's terms are its mode's alone. Over a trial, a mode's certain (hard) samples add terms
//! that are functions of a few moments of them ([`Moments`]): the sums of squared residuals are
//! quadratics in the state, the S2 normal equations and sums fixed, the saturated levels a sorted
//! list cut at the window about the limit.
//!
//! Whether a sample stays hard at another state is bounded without visiting it. The limits and
//! the trial's linear command are held in a box about the anchor's ([`EmBox`], a few millimetres):
//! within it a mode's residual grows or shrinks by at most its line's move, so the log-ratio of
//! another mode `k` to the sample's mode `t` is at most `L_k - L_t - h_k B + h_t A` (`L` the
//! log-scales, `h` the $1/(2\sigma^2)$ of the state, `A` the square of the own residual grown by
//! the move, `B` of the other shrunk). The mixture itself is free: a replicate's variances of the
//! saturated modes move by factors of ten. Over a set of samples the bound's largest value is
//! linear in `(h_t, h_k)` and taken at a vertex of the lower convex hull of their `(A, B)`, a few
//! points kept per mode pair ([`Tier`]).
//!
//! The hard samples are sorted by their margin at the anchor into tiers, the least certain first.
//! A trial's E-step visits its soft samples and each tier whose bound fails at the state (with
//! every less certain one before it) and adds the remaining tiers' moments; outside the box it
//! visits every sample as before. The sums are those of [`em_e_step`] over every sample, in
//! another order: equal to rounding (`hard_samples_add_the_terms_of_their_visits`).
//!
//! No crate does this: it is the E-step's own bookkeeping.

use super::controller::{TrialStats, centre};
use super::em::{
    EmSample, EmSums, MixtureTerms, NEGLIGIBLE_LOG_RATIO, Params, em_e_step, mode_densities,
};

/// How far from the anchor a refit's limits and linear command may move for the hard samples'
/// bounds to hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct EmBox {
    /// Of each limit (m).
    pub(super) limit_m: f64,
    /// Of the linear command `c + k1 x + k2 xd` at each hard sample of the trial (m).
    pub(super) command_m: f64,
}

/// The box of a refitter whose support spans `range_m`: limits and commands within a hundredth of
/// it (4 mm for a 0.4 m support; on the 128-trial session no refit moved a limit by a tenth of
/// that, and 1.8 % of its E-steps had a command past it; half or twice the box left more visits).
pub(super) fn box_about(range_m: f64) -> EmBox {
    EmBox {
        limit_m: 0.01 * range_m,
        command_m: 0.01 * range_m,
    }
}

/// The tiers' least margins at the anchor (log units) beyond the bound's [`HARD_MARGIN`]: a
/// sample with a margin in `[TIERS[i], TIERS[i + 1])` is in tier `i`.
const TIERS: [f64; 5] = [0.0, 2.0, 8.0, 32.0, 128.0];

/// The bound's margin below [`NEGLIGIBLE_LOG_RATIO`]: a log unit for the rounding of the
/// densities [`em_e_step`] computes.
const HARD_MARGIN: f64 = 1.0;

/// The weight, weighted mean and weighted scatter about it of points in $R^K$.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Moments<const K: usize> {
    w: f64,
    mean: [f64; K],
    scatter: [[f64; K]; K],
}

impl<const K: usize> Moments<K> {
    /// The moments of `points` (point, weight), in two passes.
    fn of(points: &[([f64; K], f64)]) -> Self {
        let w: f64 = points.iter().map(|p| p.1).sum();
        let mut mean = [0.0; K];
        if w > 0.0 {
            for (x, pw) in points {
                for a in 0..K {
                    mean[a] += pw * x[a];
                }
            }
            mean = mean.map(|m| m / w);
        }
        let mut scatter = [[0.0; K]; K];
        for (x, pw) in points {
            for a in 0..K {
                let da = pw * (x[a] - mean[a]);
                for b in 0..K {
                    scatter[a][b] += da * (x[b] - mean[b]);
                }
            }
        }
        Moments { w, mean, scatter }
    }

    /// $\sum w (a \cdot x + b)^2$ over the points: the mean's part and the scatter's.
    fn sum_sq(&self, a: [f64; K], b: f64) -> f64 {
        let at_mean: f64 = (0..K).map(|i| a[i] * self.mean[i]).sum::<f64>() + b;
        let mut q = 0.0;
        for i in 0..K {
            for j in 0..K {
                q += a[i] * self.scatter[i][j] * a[j];
            }
        }
        self.w * at_mean * at_mean + q
    }
}

/// A trial's hard samples as the E-step adds them: per mode, the moments of the ZMP (saturated
/// modes) or of (x, xd, zmp) (S2) over every sample (the log-likelihood counts each) and weighted
/// by the samples' own weights (the mixture's and the M-step's sums); each saturated mode's
/// levels of positive weight in increasing order with the running sums of their weights.
#[derive(Debug, Clone, PartialEq)]
struct Hard {
    saturated: [Moments<1>; 2],
    saturated_weighted: [Moments<1>; 2],
    linear: Moments<3>,
    linear_weighted: Moments<3>,
    levels: [Vec<(f64, f64)>; 2],
    below: [Vec<f64>; 2],
    zlo: f64,
    zhi: f64,
}

impl Hard {
    /// The moments of `samples`, each of the mode (0 S1, 1 S2, 2 S3) `modes[i]`.
    fn of(samples: &[EmSample], modes: &[usize]) -> Self {
        let of_mode = |k: usize| samples.iter().zip(modes).filter(move |(_, m)| **m == k);
        let saturated_of = |k: usize, weighted: bool| {
            let p: Vec<([f64; 1], f64)> = of_mode(k)
                .map(|(s, _)| ([s.zmp_m], if weighted { s.level_weight } else { 1.0 }))
                .collect();
            Moments::of(&p)
        };
        let linear_of = |weighted: bool| {
            let p: Vec<([f64; 3], f64)> = of_mode(1)
                .map(|(s, _)| {
                    let w = if weighted { s.fit_weight } else { 1.0 };
                    ([s.x_m, s.xd_m_s, s.zmp_m], w)
                })
                .collect();
            Moments::of(&p)
        };
        let levels_of = |k: usize| {
            let mut v: Vec<(f64, f64)> = of_mode(k)
                .filter(|(s, _)| s.level_weight > 0.0)
                .map(|(s, _)| (s.level_m, s.level_weight))
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut below = Vec::with_capacity(v.len() + 1);
            let mut run = 0.0;
            below.push(run);
            for p in &v {
                run += p.1;
                below.push(run);
            }
            (v, below)
        };
        let (up, up_below) = levels_of(0);
        let (down, down_below) = levels_of(2);
        Hard {
            saturated: [saturated_of(0, false), saturated_of(2, false)],
            saturated_weighted: [saturated_of(0, true), saturated_of(2, true)],
            linear: linear_of(false),
            linear_weighted: linear_of(true),
            levels: [up, down],
            below: [up_below, down_below],
            zlo: samples
                .iter()
                .map(|s| s.zmp_m)
                .fold(f64::INFINITY, f64::min),
            zhi: samples
                .iter()
                .map(|s| s.zmp_m)
                .fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// Add the hard samples' terms at intercept `c`, parameters `p` and mixture `mix` to the
    /// sums `e` and statistics `out` of the soft samples' [`em_e_step`] (with the same window).
    fn add_to(
        &self,
        e: &mut EmSums,
        c: f64,
        p: &Params,
        mix: &MixtureTerms,
        window_m: Option<f64>,
        out: &mut TrialStats,
    ) {
        let (ls, h) = (mix.log_scale, mix.half_inv_var);
        for (s, k, level) in [(0, 0, p.zmax), (1, 2, p.zmin)] {
            let all = &self.saturated[s];
            e.ll += all.w * ls[k] - h[k] * all.sum_sq([1.0], -level);
            let w = &self.saturated_weighted[s];
            e.sw[k] += w.w;
            e.sr[k] += w.sum_sq([1.0], -level);
        }
        let a = [-p.k1, -p.k2, 1.0];
        e.ll += self.linear.w * ls[1] - h[1] * self.linear.sum_sq(a, -c);
        let lw = &self.linear_weighted;
        e.sw[1] += lw.w;
        e.sr[1] += lw.sum_sq(a, -c);
        // The levels within the windows about the limits, the others' weights summed.
        let half = window_m.unwrap_or(f64::INFINITY);
        let windows = [
            (p.zmax - half, p.zmax + half),
            (p.zmin - half, p.zmin + half),
        ];
        for (s, (lo_m, hi_m)) in windows.into_iter().enumerate() {
            let (levels, below) = (&self.levels[s], &self.below[s]);
            let lo = levels.partition_point(|l| l.0 < lo_m);
            let hi = lo + levels[lo..].partition_point(|l| l.0 <= hi_m);
            let (kept, outside) = if s == 0 {
                (&mut out.up, &mut out.up_outside)
            } else {
                (&mut out.down, &mut out.down_outside)
            };
            kept.extend_from_slice(&levels[lo..hi]);
            outside[0] += below[lo];
            outside[1] += below[levels.len()] - below[hi];
        }
        // The S2 sums and normal equations: the soft samples' about their centre and the hard
        // samples' about theirs, moved to the whole's (parallel axes).
        if lw.w > 0.0 {
            let soft_w = out.sums[3];
            let soft_c = if soft_w > 0.0 {
                centre(&out.sums)
            } else {
                [0.0; 3]
            };
            for i in 0..3 {
                out.sums[i] += lw.w * lw.mean[i];
            }
            out.sums[3] += lw.w;
            let whole = centre(&out.sums);
            let normal = &mut out.normal;
            for (w, c, scatter) in [(soft_w, soft_c, None), (lw.w, lw.mean, Some(&lw.scatter))] {
                if w <= 0.0 {
                    continue;
                }
                let d = [c[0] - whole[0], c[1] - whole[1], c[2] - whole[2]];
                for i in 0..2 {
                    for j in 0..2 {
                        normal.xtx[i][j] += w * d[i] * d[j] + scatter.map_or(0.0, |s| s[i][j]);
                    }
                    normal.xty[i] += w * d[i] * d[2] + scatter.map_or(0.0, |s| s[i][2]);
                }
            }
            normal.weight += lw.w;
        }
        out.zlo = out.zlo.min(self.zlo);
        out.zhi = out.zhi.max(self.zhi);
    }
}

/// The other modes of each mode, in the order the bounds keep them.
const OTHERS: [[usize; 2]; 3] = [[1, 2], [0, 2], [0, 1]];

/// A tier of a trial's hard samples: their moments and, per mode `t` and other mode
/// `OTHERS[t][j]`, the vertices of the lower convex hull of their `(A, B)` (module docs).
#[derive(Debug, Clone, PartialEq)]
struct Tier {
    /// The tier's first sample in [`SplitTrial::samples`].
    start: usize,
    hard: Hard,
    hulls: [[Vec<(f64, f64)>; 2]; 3],
}

impl Tier {
    /// True when at mixture `mix` (limits and command in the box) no sample of the tier has a
    /// second mode within [`NEGLIGIBLE_LOG_RATIO`] - [`HARD_MARGIN`] of its own; false for
    /// anything not finite.
    fn holds(&self, mix: &MixtureTerms) -> bool {
        let (ls, h) = (mix.log_scale, mix.half_inv_var);
        (0..3).all(|t| {
            OTHERS[t].iter().zip(&self.hulls[t]).all(|(&k, hull)| {
                hull.is_empty() || {
                    let rhs = NEGLIGIBLE_LOG_RATIO - HARD_MARGIN - (ls[k] - ls[t]);
                    hull.iter().all(|&(a, b)| h[t] * a - h[k] * b < rhs)
                }
            })
        })
    }
}

/// The vertices of the lower convex hull of `points`, sorted by their first coordinate: the
/// largest of `u a - v b` over the points, for any `u >= 0` and `v >= 0`, is taken at one of them.
fn lower_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.total_cmp(&q.1)));
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for p in points {
        while let [.., o, a] = hull[..] {
            // Drop `a` where it does not lie strictly below the line from `o` to `p`.
            if (a.0 - o.0) * (p.1 - o.1) - (a.1 - o.1) * (p.0 - o.0) <= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(p);
    }
    hull
}

/// A trial's samples for a refit's E-step: the soft ones first, then the hard ones (those whose
/// mode cannot change within the box about the anchor at the anchor's mixture) in tiers of
/// increasing margin.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SplitTrial {
    samples: Vec<EmSample>,
    soft: usize,
    /// With hard samples: the anchor and the tiers.
    hard: Option<Box<(Anchor, Vec<Tier>)>>,
}

/// The anchor's limits and this trial's intercept, the box, and the centre and half-widths of
/// the hard samples' (x, xd).
#[derive(Debug, Clone, PartialEq)]
struct Anchor {
    p: Params,
    c: f64,
    bx: EmBox,
    centre: [f64; 2],
    radius: [f64; 2],
}

impl SplitTrial {
    /// Every sample soft: [`em_e_step`] over them all.
    pub(super) fn whole(samples: Vec<EmSample>) -> Self {
        let soft = samples.len();
        SplitTrial {
            samples,
            soft,
            hard: None,
        }
    }

    /// The samples, split about the anchor: parameters `p`, this trial's intercept `c`, the
    /// mixture `mix`, within box `bx`.
    pub(super) fn anchored(self, p: &Params, c: f64, mix: &MixtureTerms, bx: EmBox) -> Self {
        let mut soft = Vec::new();
        // Per tier, its samples with their modes and bounds.
        let mut tiers: Vec<Vec<(EmSample, HardSample)>> = vec![Vec::new(); TIERS.len()];
        for s in self.samples {
            match hard_margin(&s, p, c, mix, &bx) {
                Some(h) => {
                    let tier = TIERS.partition_point(|&m| m <= h.margin) - 1;
                    tiers[tier].push((s, h));
                }
                None => soft.push(s),
            }
        }
        if tiers.iter().all(Vec::is_empty) {
            return SplitTrial::whole(soft);
        }
        let n_soft = soft.len();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (s, _) in tiers.iter().flatten() {
            for (a, v) in [s.x_m, s.xd_m_s].into_iter().enumerate() {
                lo[a] = lo[a].min(v);
                hi[a] = hi[a].max(v);
            }
        }
        let mut samples = soft;
        let mut kept = Vec::new();
        for members in tiers.into_iter().filter(|t| !t.is_empty()) {
            let start = samples.len();
            let modes: Vec<usize> = members.iter().map(|m| m.1.mode).collect();
            let hulls = std::array::from_fn(|t| {
                std::array::from_fn(|j| {
                    lower_hull(
                        members
                            .iter()
                            .filter(|m| m.1.mode == t)
                            .map(|m| m.1.bounds[j])
                            .collect(),
                    )
                })
            });
            samples.extend(members.into_iter().map(|m| m.0));
            let hard = Hard::of(&samples[start..], &modes);
            kept.push(Tier { start, hard, hulls });
        }
        let anchor = Anchor {
            p: *p,
            c,
            bx,
            centre: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])],
            radius: [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1])],
        };
        SplitTrial {
            samples,
            soft: n_soft,
            hard: Some(Box::new((anchor, kept))),
        }
    }

    /// The samples not taken as hard, and all of them.
    #[cfg(test)]
    pub(super) fn counts(&self) -> (usize, usize) {
        (self.soft, self.samples.len())
    }

    /// The samples the E-step at the state visits, and those it adds from moments.
    #[cfg(test)]
    pub(super) fn parts(
        &self,
        c: f64,
        p: &Params,
        mix: &MixtureTerms,
    ) -> (&[EmSample], &[EmSample]) {
        self.samples.split_at(self.visited(c, p, mix).0)
    }

    /// How many samples the E-step at the state visits (the first ones), and the tiers it adds
    /// from moments.
    fn visited(&self, c: f64, p: &Params, mix: &MixtureTerms) -> (usize, &[Tier]) {
        let Some((anchor, tiers)) = self.hard.as_deref() else {
            return (self.samples.len(), &[]);
        };
        if !anchor.holds(c, p) {
            return (self.samples.len(), &[]);
        }
        // The most certain tiers whose bounds hold, back to the first that fails.
        let first = tiers.len() - tiers.iter().rev().take_while(|t| t.holds(mix)).count();
        let visit = tiers.get(first).map_or(self.samples.len(), |t| t.start);
        (visit, &tiers[first..])
    }

    /// The trial's E-step ([`em_e_step`], without labels) at intercept `c`, parameters `p` and
    /// mixture `mix`: over the samples [`SplitTrial::visited`] visits, with the other tiers'
    /// moments.
    pub(super) fn e_step(
        &self,
        c: f64,
        p: &Params,
        mix: &MixtureTerms,
        window_m: Option<f64>,
        out: &mut TrialStats,
    ) -> EmSums {
        let (visit, added) = self.visited(c, p, mix);
        let mut e = em_e_step(&self.samples[..visit], c, p, mix, window_m, None, out);
        for t in added {
            t.hard.add_to(&mut e, c, p, mix, window_m, out);
        }
        e
    }
}

impl Anchor {
    /// True when the limits `p` and the command with intercept `c` lie in the box at every hard
    /// sample. False for anything not finite.
    fn holds(&self, c: f64, p: &Params) -> bool {
        let b = &self.bx;
        let (dk1, dk2) = (p.k1 - self.p.k1, p.k2 - self.p.k2);
        // The command's change at any hard sample: at the centre of their (x, xd), plus the gains'
        // changes over the half-widths.
        let command = (c - self.c + dk1 * self.centre[0] + dk2 * self.centre[1]).abs()
            + dk1.abs() * self.radius[0]
            + dk2.abs() * self.radius[1];
        (p.zmax - self.p.zmax).abs() <= b.limit_m
            && (p.zmin - self.p.zmin).abs() <= b.limit_m
            && command <= b.command_m
    }
}

/// A hard sample at the anchor: its mode (0 S1, 1 S2, 2 S3), its `(A, B)` for each other mode
/// `OTHERS[mode][j]`, and the bound's margin at the anchor's mixture.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HardSample {
    mode: usize,
    bounds: [(f64, f64); 2],
    margin: f64,
}

/// Sample `s` as a hard sample of the anchor (parameters `p`, intercept `c`, mixture `mix`)
/// within box `bx`: where each other mode's log-density relative to its mode's is bounded under
/// [`NEGLIGIBLE_LOG_RATIO`] - [`HARD_MARGIN`] for limits and command anywhere in the box. `None`
/// where it is not, or anything is not finite.
///
/// Within the box a mode's residual moves by at most its line's move (`limit_m` for a limit,
/// `command_m` for the linear command): the own residual's square is at most `A`, the other's at
/// least `B`.
fn hard_margin(
    s: &EmSample,
    p: &Params,
    c: f64,
    mix: &MixtureTerms,
    bx: &EmBox,
) -> Option<HardSample> {
    let values = [
        s.x_m,
        s.xd_m_s,
        s.zmp_m,
        s.level_m,
        s.fit_weight,
        s.level_weight,
    ];
    if values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (ls, h) = (mix.log_scale, mix.half_inv_var);
    let (res, lg, top) = mode_densities(s, c, p, mix);
    let moved = [bx.limit_m, bx.command_m, bx.limit_m];
    let a = (res[top].abs() + moved[top]).powi(2);
    let bounds = OTHERS[top].map(|k| (a, (res[k].abs() - moved[k]).max(0.0).powi(2)));
    let worst = OTHERS[top]
        .iter()
        .zip(&bounds)
        .map(|(&k, &(a, b))| ls[k] - ls[top] - h[k] * b + h[top] * a)
        .fold(f64::NEG_INFINITY, f64::max);
    let margin = NEGLIGIBLE_LOG_RATIO - HARD_MARGIN - worst;
    // A margin of +inf (another mode of weight 0) is the last tier's; NaN none.
    (margin > 0.0
        && lg[top].is_finite()
        && bounds.iter().all(|b| b.0.is_finite() && b.1.is_finite()))
    .then_some(HardSample {
        mode: top,
        bounds,
        margin,
    })
}
