//! An EM refit's E-step without its certain samples.
//!
//! A refit starts at the fixed point of the loop on all trials (the anchor) and moves little from
//! it. At the anchor most samples lie so deep inside one mode that each other mode's density is
//! far under [`NEGLIGIBLE_LOG_RATIO`] of it, where [`em_e_step`] gives those modes no weight: the
//! sample's terms are its mode's alone. A bound on the densities keeps that so for every state in
//! a box about the anchor ([`EmBox`]): the limits and the trial's linear command moved by at most
//! a few millimetres at each of those samples, each mode's $1/(2\sigma^2)$ within a factor and its
//! log-scale within a few tenths. Over a trial, a mode's certain (hard) samples then add terms
//! that are functions of a few moments of them ([`Moments`]): the sums of squared residuals are
//! quadratics in the state, the S2 normal equations and sums fixed, the saturated levels a sorted
//! list cut at the window about the limit.
//!
//! A trial's E-step at a state inside its box visits only its other (soft) samples and adds the
//! hard samples' moments; at a state outside it (a jump too far, a replicate far from the
//! anchor) it visits every sample as before. The sums are those of [`em_e_step`] over every
//! sample, in another order: equal to rounding (`hard_samples_add_the_terms_of_their_visits`).
//!
//! No crate does this: it is the E-step's own bookkeeping.

use super::controller::{TrialStats, centre};
use super::em::{EmSample, EmSums, MixtureTerms, NEGLIGIBLE_LOG_RATIO, Params, em_e_step};

/// How far from the anchor a refit's state may be for a trial's hard samples to stay hard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct EmBox {
    /// Of each limit (m).
    pub(super) limit_m: f64,
    /// Of the linear command `c + k1 x + k2 xd` at each hard sample of the trial (m).
    pub(super) command_m: f64,
    /// Each mode's $1/(2\sigma^2)$ within `[a/r, a r]` of the anchor's `a` (r > 1).
    pub(super) inv_var_ratio: f64,
    /// Of each mode's log-scale, $\ln \pi - \ln(2\pi\sigma^2)/2$.
    pub(super) log_scale: f64,
}

/// The box of a refitter whose support spans `range_m`: limits and commands within a hundredth of
/// it (4 mm for a 0.4 m support; a refit's limits moved by under 0.3 mm per pass), each
/// variance within a factor 1.5, each log-scale within 0.5.
pub(super) fn box_about(range_m: f64) -> EmBox {
    EmBox {
        limit_m: 0.01 * range_m,
        command_m: 0.01 * range_m,
        inv_var_ratio: 1.5,
        log_scale: 0.5,
    }
}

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

/// A trial's samples for a refit's E-step: the soft ones first, then the hard ones (those whose
/// mode cannot change within the box about the anchor) with their moments.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SplitTrial {
    samples: Vec<EmSample>,
    soft: usize,
    /// With hard samples: their moments, the anchor (its parameters, this trial's intercept and
    /// the mixture), the box, and the centre and radius of the hard samples' (x, xd).
    hard: Option<Box<(Hard, Anchor)>>,
}

#[derive(Debug, Clone, PartialEq)]
struct Anchor {
    p: Params,
    c: f64,
    mix: MixtureTerms,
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
        let modes: Vec<Option<usize>> = self
            .samples
            .iter()
            .map(|s| hard_mode(s, p, c, mix, &bx))
            .collect();
        let (mut soft, mut hard, mut hard_modes) = (Vec::new(), Vec::new(), Vec::new());
        for (s, m) in self.samples.into_iter().zip(modes) {
            match m {
                Some(k) => {
                    hard.push(s);
                    hard_modes.push(k);
                }
                None => soft.push(s),
            }
        }
        if hard.is_empty() {
            return SplitTrial::whole(soft);
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for s in &hard {
            for (a, v) in [s.x_m, s.xd_m_s].into_iter().enumerate() {
                lo[a] = lo[a].min(v);
                hi[a] = hi[a].max(v);
            }
        }
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let radius = [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1])];
        let moments = Hard::of(&hard, &hard_modes);
        let n_soft = soft.len();
        soft.extend(hard);
        SplitTrial {
            samples: soft,
            soft: n_soft,
            hard: Some(Box::new((
                moments,
                Anchor {
                    p: *p,
                    c,
                    mix: *mix,
                    bx,
                    centre,
                    radius,
                },
            ))),
        }
    }

    /// The samples not taken as hard, and all of them.
    #[cfg(test)]
    pub(super) fn counts(&self) -> (usize, usize) {
        (self.soft, self.samples.len())
    }

    /// True where the trial has hard samples and the state lies in their anchor's box.
    #[cfg(test)]
    pub(super) fn holds(&self, c: f64, p: &Params, mix: &MixtureTerms) -> bool {
        self.hard.as_ref().is_some_and(|h| h.1.holds(c, p, mix))
    }

    /// The hard samples.
    #[cfg(test)]
    pub(super) fn hard_samples(&self) -> &[EmSample] {
        &self.samples[self.soft..]
    }

    /// The trial's E-step ([`em_e_step`], without labels) at intercept `c`, parameters `p` and
    /// mixture `mix`: over the soft samples with the hard ones' moments where the state lies in
    /// the anchor's box, else over every sample.
    pub(super) fn e_step(
        &self,
        c: f64,
        p: &Params,
        mix: &MixtureTerms,
        window_m: Option<f64>,
        out: &mut TrialStats,
    ) -> EmSums {
        match &self.hard {
            Some(h) if h.1.holds(c, p, mix) => {
                let mut e = em_e_step(&self.samples[..self.soft], c, p, mix, window_m, None, out);
                h.0.add_to(&mut e, c, p, mix, window_m, out);
                e
            }
            _ => em_e_step(&self.samples, c, p, mix, window_m, None, out),
        }
    }
}

impl Anchor {
    /// True when the state (intercept `c`, parameters `p`, mixture `mix`) lies in the box: no
    /// hard sample's mode can have changed. False for anything not finite.
    fn holds(&self, c: f64, p: &Params, mix: &MixtureTerms) -> bool {
        let b = &self.bx;
        let (dk1, dk2) = (p.k1 - self.p.k1, p.k2 - self.p.k2);
        // The command's change at any hard sample: at the centre of their (x, xd), plus the gains'
        // changes over the radius.
        let command = (c - self.c + dk1 * self.centre[0] + dk2 * self.centre[1]).abs()
            + dk1.abs() * self.radius[0]
            + dk2.abs() * self.radius[1];
        (p.zmax - self.p.zmax).abs() <= b.limit_m
            && (p.zmin - self.p.zmin).abs() <= b.limit_m
            && command <= b.command_m
            && (0..3).all(|k| {
                let r = mix.half_inv_var[k] / self.mix.half_inv_var[k];
                r <= b.inv_var_ratio
                    && r * b.inv_var_ratio >= 1.0
                    && (mix.log_scale[k] - self.mix.log_scale[k]).abs() <= b.log_scale
            })
    }
}

/// The mode (0 S1, 1 S2, 2 S3) of sample `s` where every state in box `bx` about the anchor
/// (parameters `p`, intercept `c`, mixture `mix`) gives each other mode a log-density under
/// [`NEGLIGIBLE_LOG_RATIO`] - [`HARD_MARGIN`] relative to it; `None` where one might not.
///
/// Within the box a mode's residual moves by at most its line's change (`limit_m` for a limit,
/// `command_m` for the linear command), its $1/(2\sigma^2)$ by the factor and its log-scale by
/// `log_scale`: another mode's log-density is at most its log-scale plus that, less the least
/// factor times its residual's least square; the mode's own at least its log-scale less that,
/// less the largest factor times its residual's largest square.
pub(super) fn hard_mode(
    s: &EmSample,
    p: &Params,
    c: f64,
    mix: &MixtureTerms,
    bx: &EmBox,
) -> Option<usize> {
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
    let cmd = c + p.k1 * s.x_m + p.k2 * s.xd_m_s;
    let res = [s.zmp_m - p.zmax, s.zmp_m - cmd, s.zmp_m - p.zmin];
    let lg: [f64; 3] =
        std::array::from_fn(|k| mix.log_scale[k] - res[k] * res[k] * mix.half_inv_var[k]);
    let top = if lg[0] >= lg[1] && lg[0] >= lg[2] {
        0
    } else if lg[1] >= lg[2] {
        1
    } else {
        2
    };
    let moved = [bx.limit_m, bx.command_m, bx.limit_m];
    let own = mix.log_scale[top]
        - bx.log_scale
        - bx.inv_var_ratio * mix.half_inv_var[top] * (res[top].abs() + moved[top]).powi(2);
    let hard = (0..3).filter(|&k| k != top).all(|k| {
        let near = (res[k].abs() - moved[k]).max(0.0);
        let other =
            mix.log_scale[k] + bx.log_scale - mix.half_inv_var[k] / bx.inv_var_ratio * near * near;
        other - own < NEGLIGIBLE_LOG_RATIO - HARD_MARGIN
    });
    (hard && own.is_finite()).then_some(top)
}
