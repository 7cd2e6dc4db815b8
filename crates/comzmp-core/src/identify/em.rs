//! EM labelling: the mixture of the three modes' ZMP residuals, its fused E-step over compact
//! copies of the samples, the EM loop (accelerated by SQUAREM for refits), and the EM point fit.
//! The M-step it calls is the controller fit's ([`super::controller`]).

use super::*;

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

    /// The mixture of weights `pi` and variances `var`.
    #[cfg(test)]
    pub(super) fn of(pi: [f64; 3], var: [f64; 3]) -> Self {
        Mixture { pi, var }
    }

    /// The weights and the variances.
    #[cfg(test)]
    pub(super) fn parts(&self) -> ([f64; 3], [f64; 3]) {
        (self.pi, self.var)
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
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct MixtureTerms {
    pub(super) log_scale: [f64; 3],
    pub(super) half_inv_var: [f64; 3],
}

/// An E-step's sums for the mixture's update: the log-likelihood and, per mode, the
/// responsibilities (times the samples' own weights) and their squared residuals.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct EmSums {
    pub(super) ll: f64,
    pub(super) sw: [f64; 3],
    pub(super) sr: [f64; 3],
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
pub(super) const NEGLIGIBLE_LOG_RATIO: f64 = -36.74;

/// Samples per logarithm of the running product in [`em_e_step`]'s likelihood: each factor lies
/// in [1, 3], so 256 of them stay under 1e123.
const LOG_BLOCK: usize = 256;

/// A sample as [`em_e_step`] reads it: the COM state a feedback delay earlier, the ZMP, its
/// level and the sample's weights, in 48 bytes (an [`IdSample`] holds 72: the passes stream a
/// third less memory).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct EmSample {
    pub(super) x_m: f64,
    pub(super) xd_m_s: f64,
    pub(super) zmp_m: f64,
    pub(super) level_m: f64,
    pub(super) fit_weight: f64,
    pub(super) level_weight: f64,
}

/// Sample `s`'s residual to each mode's line (S1's upper limit, S2's command `c + k1 x + k2 xd`,
/// S3's lower limit), each mode's log-density there with mixture `mix`, and the most likely mode
/// (0 S1, 1 S2, 2 S3; the first of equal ones).
#[inline(always)]
pub(super) fn mode_densities(
    s: &EmSample,
    c: f64,
    p: &Params,
    mix: &MixtureTerms,
) -> ([f64; 3], [f64; 3], usize) {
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
    (res, lg, top)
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
        let (res, lg, top) = mode_densities(s, c, p, mix);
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
