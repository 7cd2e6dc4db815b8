//! Refits on resampled trials from per-trial statistics: the bootstrap's replicates and
//! leave-one-trial-out.
//!
//! A replicate draws trials with replacement and leave-one-trial-out drops one; both rerun the
//! warm-started labelling loop of the fit ([`fit_controller`]) on the trials drawn, where a trial
//! drawn k times adds k times its samples. Here a replicate is a count per trial, and the loop runs
//! on per-trial sums:
//! - $\omega$ from each trial's sums ([`OmegaStats`]), counted;
//! - the loop's first pass labels every trial at the start (the fit of all trials, one intercept),
//!   which is the same for every replicate: those labels and each trial's M-step statistics
//!   ([`TrialStats`]) are computed once, here;
//! - each later pass relabels every trial drawn once (not once per draw) from a compact copy of
//!   its state, and recomputes the statistics only of the trials whose labels changed (a switching
//!   line that moved across some of their samples);
//! - the M-step is [`m_step_of`] on the statistics with their counts: linear in the trials, not in
//!   the samples.
//!
//! The labels, iterations and parameters are those of the refit over the samples (the same loop
//! and the same labelling arithmetic); sums in another order move the parameters by rounding only
//! (a few 1e-14 relative on the demo session; `refits_from_statistics_equal_refits_over_samples`
//! checks it against [`identify`] on the drawn trials). The refits carry no labels
//! ([`Fit::labels`] is empty: a replicate's labels are the resampled trials' and nothing reads
//! them) and only the fit's own warnings (not the sample-count checks of [`identify`]).
//!
//! The robust fit's delay search ([`RobustRefitter`]) is a refit without delay, the lag scan on its
//! labels and a refit with the delay found; the scan is a sum over trials of per-trial sums per
//! lag ([`LagMoments`]), computed once for the first pass's labels and again only for a trial
//! whose labels moved; the refit with a delay reuses a [`Refitter`] per delay in samples.
//!
//! EM ([`EmRefitter`]): its soft weights change at every sample in every pass, so a refit's
//! E-step visits the samples of each trial drawn, once however often it is drawn, its sums and
//! M-step statistics counted, each limit's levels kept within a window about it; a sample whose
//! other modes stay negligible at the refit's state is not visited but added from its tier's
//! moments ([`em_hard`]; 46 % of the visits skipped on the 128-trial session). The loop is
//! [`em_loop`], from the loop's end on all trials, stopping on the parameters
//! ([`EmStop::Parameters`]). The passes and parameters are those of the loop over the drawn
//! trials' samples from that state (`em_refits_from_statistics_equal_the_loop_over_samples`).

use super::em_hard::{self, SplitTrial};
use super::lag_scan::{LagMoments, lag_grid, lag_point, lag_sums};
use super::*;
use omega::{OmegaStats, omega_by_direction_of, plant_omega_of, resolve_of};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// The refits of a method: hard-labelled ([`Refitter`]), robust with its delay search
/// ([`RobustRefitter`]) or EM ([`EmRefitter`]).
pub(super) enum Refits<'a> {
    /// Structured, k-means, or robust with its delay fixed.
    Labels(Box<Refitter<'a>>),
    /// Robust with a delay search.
    Robust(Box<RobustRefitter<'a>>),
    /// EM.
    Em(Box<EmRefitter<'a>>),
}

impl<'a> Refits<'a> {
    /// The refits of `trials` with `opts` (warm-started: the start must be set); `None` for the
    /// paper's method or without a start.
    pub(super) fn new(trials: &'a [IdTrial], opts: &Options) -> Option<Self> {
        if let Some(r) = Refitter::new(trials, opts) {
            return Some(Refits::Labels(Box::new(r)));
        }
        if let Some(r) = RobustRefitter::new(trials, opts) {
            return Some(Refits::Robust(Box::new(r)));
        }
        EmRefitter::new(trials, opts).map(|r| Refits::Em(Box::new(r)))
    }

    /// [`Refitter::fit`], [`RobustRefitter::fit`] or [`EmRefitter::fit`].
    pub(super) fn fit(&self, counts: &[usize]) -> Result<Fit, IdError> {
        match self {
            Refits::Labels(r) => r.fit(counts),
            Refits::Robust(r) => r.fit(counts),
            Refits::Em(r) => r.fit(counts),
        }
    }
}

/// The robust fit's refits with its delay search: [`identify`]'s (a refit without delay, the lag
/// scan on its labels up to the largest delay asked for, [`delay_evidence`], a refit with the
/// delay found) on per-trial sums.
pub(super) struct RobustRefitter<'a> {
    trials: &'a [IdTrial],
    opts: Options,
    max_lag_s: f64,
    undelayed: Refitter<'a>,
    /// Per trial, its sums at each lag of the scan under the undelayed refit's first labels.
    first_lags: Vec<Vec<LagMoments>>,
    /// The refitters with a delay, by the delay in samples of each trial.
    delayed: Mutex<HashMap<Vec<usize>, Arc<Refitter<'a>>>>,
}

impl<'a> RobustRefitter<'a> {
    /// The robust refits of `trials` with `opts` (robust with several delays, warm-started).
    pub(super) fn new(trials: &'a [IdTrial], opts: &Options) -> Option<Self> {
        opts.start?;
        if opts.method != Method::Robust || opts.delays_s.len() < 2 {
            return None;
        }
        let max_lag_s = opts.delays_s.iter().copied().fold(0.0, f64::max);
        let undelayed = Refitter::new(
            trials,
            &Options {
                delays_s: vec![0.0],
                ..opts.clone()
            },
        )?;
        let first_lags = (0..trials.len())
            .map(|j| lag_sums(&trials[j], &undelayed.first_labels[j], max_lag_s))
            .collect();
        Some(RobustRefitter {
            trials,
            opts: opts.clone(),
            max_lag_s,
            undelayed,
            first_lags,
            delayed: Mutex::new(HashMap::new()),
        })
    }

    /// The robust fit of the trials drawn `counts[j]` times each, without labels.
    pub(super) fn fit(&self, counts: &[usize]) -> Result<Fit, IdError> {
        let run = self.undelayed.run(counts)?;
        // The lag scan on the undelayed refit's labels: a trial whose labels moved has its sums
        // computed here, the others were computed once.
        let moved: Vec<Option<Vec<LagMoments>>> = run
            .drawn
            .iter()
            .zip(&run.labels)
            .map(|(&j, l)| {
                l.as_ref()
                    .map(|l| lag_sums(&self.trials[j], l, self.max_lag_s))
            })
            .collect();
        let scan: Vec<LagPoint> = lag_grid(self.max_lag_s)
            .enumerate()
            .map_while(|(g, lag_s)| {
                let parts: Vec<(&LagMoments, usize, Motion)> = run
                    .drawn
                    .iter()
                    .zip(&moved)
                    .filter_map(|(&j, m)| {
                        let sums = m.as_ref().unwrap_or(&self.first_lags[j]).get(g)?;
                        Some((sums, counts[j], self.trials[j].motion))
                    })
                    .collect();
                lag_point(&parts, lag_s)
            })
            .collect();
        let evidence = delay_evidence(&scan);
        let delay_s = evidence.filter(|e| e.determined()).map_or(0.0, |e| e.lag_s);
        let key: Vec<usize> = self
            .trials
            .iter()
            .map(|t| (delay_s / t.dt_s).round() as usize)
            .collect();
        let found = self
            .delayed
            .lock()
            .map_err(|_| IdError::Singular("a refit thread failed".into()))?
            .get(&key)
            .cloned();
        let refitter = match found {
            Some(r) => r,
            None => {
                let o = Options {
                    delays_s: vec![delay_s],
                    ..self.opts.clone()
                };
                let r = Arc::new(Refitter::new(self.trials, &o).ok_or_else(|| {
                    IdError::Singular("the robust refit with a delay needs a start".into())
                })?);
                self.delayed
                    .lock()
                    .map_err(|_| IdError::Singular("a refit thread failed".into()))?
                    .entry(key)
                    .or_insert(r)
                    .clone()
            }
        };
        let mut fit = refitter.fit(counts)?;
        fit.delay_s = delay_s;
        fit.delay_evidence = evidence;
        Ok(fit)
    }
}

/// What the refits of one set of trials share: each trial's compact state, its statistics at the
/// start, and the settings.
pub(super) struct Refitter<'a> {
    trials: &'a [IdTrial],
    opts: Options,
    start: Start,
    labeler: Labeler,
    delay_s: f64,
    delay: Vec<usize>,
    guard: Vec<usize>,
    sums: DrawSums,
    /// Per trial, from its sample `delay` on: (x and xd a delay earlier, zmp).
    state: Vec<Vec<[f64; 3]>>,
    first_labels: Vec<Vec<Option<Mode>>>,
    first_stats: Vec<TrialStats>,
}

impl<'a> Refitter<'a> {
    /// The refitter of `trials` with `opts` (whose start must be set: the refits are
    /// warm-started); `None` where the method's refits need the samples (EM, robust's delay
    /// search) or without a start.
    pub(super) fn new(trials: &'a [IdTrial], opts: &Options) -> Option<Self> {
        let start = opts.start?;
        let (labeler, delay_s) = match (opts.method, opts.delays_s.as_slice()) {
            (Method::Structured, _) => (Labeler::Partition, 0.0),
            (Method::KMeans, _) => (Labeler::Residual, 0.0),
            (Method::Robust, [only]) => (Labeler::Partition, *only),
            _ => return None,
        };
        let delay = in_samples(trials, delay_s);
        let guard = in_samples(trials, opts.guard_s);
        let state: Vec<Vec<[f64; 3]>> = trials
            .iter()
            .zip(&delay)
            .map(|(t, &d)| {
                (d..t.samples.len())
                    .map(|i| {
                        let p = &t.samples[i - d];
                        [p.x_m, p.xd_m_s, t.samples[i].zmp_m]
                    })
                    .collect()
            })
            .collect();
        let mut r = Refitter {
            trials,
            opts: opts.clone(),
            start,
            labeler,
            delay_s,
            sums: DrawSums::of(trials),
            delay,
            guard,
            state,
            first_labels: Vec::new(),
            first_stats: Vec::new(),
        };
        let p = Params {
            zmin: start.zmp_min_m,
            zmax: start.zmp_max_m,
            k1: start.k1,
            k2: start.k2,
        };
        let mut first_labels = Vec::with_capacity(trials.len());
        let mut first_stats = Vec::with_capacity(trials.len());
        for j in 0..trials.len() {
            let mut lab = Vec::new();
            r.label(j, start.intercept_m, &p, &mut lab);
            first_stats.push(r.stats(j, &lab));
            first_labels.push(lab);
        }
        r.first_labels = first_labels;
        r.first_stats = first_stats;
        Some(r)
    }

    /// Labels of trial `j` under `p` with intercept `c`, into `out` (`None` where its delay
    /// leaves no earlier state): the labelling of [`fit_controller`].
    fn label(&self, j: usize, c: f64, p: &Params, out: &mut Vec<Option<Mode>>) {
        out.clear();
        out.resize(self.delay[j].min(self.trials[j].samples.len()), None);
        out.extend(self.state[j].iter().map(|&[x, xd, zmp]| {
            let cmd = c + p.k1 * x + p.k2 * xd;
            let res = [zmp - p.zmax, zmp - cmd, zmp - p.zmin];
            Some(hard_label(self.labeler, cmd, p.zmin, p.zmax, &res))
        }));
    }

    /// The M-step statistics of trial `j` under `labels`.
    fn stats(&self, j: usize, labels: &[Option<Mode>]) -> TrialStats {
        let t = &self.trials[j];
        TrialStats::of(t, self.delay[j], &hard_weights(t, labels, self.guard[j]))
    }

    /// The fit of the trials drawn `counts[j]` times each (the counts sum to the trials of the
    /// refit; 0 leaves a trial out): [`identify`]'s result on them, without labels.
    pub(super) fn fit(&self, counts: &[usize]) -> Result<Fit, IdError> {
        Ok(self.run(counts)?.fit)
    }

    /// [`Refitter::fit`], with the trials drawn and their final labels (`None`: the first pass's).
    fn run(&self, counts: &[usize]) -> Result<Run, IdError> {
        let draw = self.sums.draw(&self.opts, counts)?;
        let (drawn, k) = (&draw.drawn, &draw.k);
        // The labelling loop of fit_controller, warm-started: labels and statistics of the
        // trials whose labels differ from the first pass's kept here, the others read there.
        let mut p = Params {
            zmin: self.start.zmp_min_m,
            zmax: self.start.zmp_max_m,
            k1: self.start.k1,
            k2: self.start.k2,
        };
        let mut intercepts = vec![self.start.intercept_m; drawn.len()];
        let mut own: Vec<Option<(Vec<Option<Mode>>, TrialStats)>> = vec![None; drawn.len()];
        let mut scratch = Vec::new();
        let mut step: Option<MStep> = None;
        let (mut iterations, mut converged) = (0, false);
        while iterations < self.opts.max_iterations {
            iterations += 1;
            if iterations > 1 {
                let mut changed = false;
                for (d, &j) in drawn.iter().enumerate() {
                    self.label(j, intercepts[d], &p, &mut scratch);
                    let now = own[d].as_ref().map_or(&self.first_labels[j], |o| &o.0);
                    if scratch != *now {
                        changed = true;
                        let st = self.stats(j, &scratch);
                        own[d] = Some((std::mem::take(&mut scratch), st));
                    }
                }
                if !changed {
                    converged = true;
                    break;
                }
            }
            let parts: Vec<(&IdTrial, &TrialStats, f64)> = drawn
                .iter()
                .enumerate()
                .map(|(d, &j)| {
                    let st = own[d].as_ref().map_or(&self.first_stats[j], |o| &o.1);
                    (&self.trials[j], st, k[d])
                })
                .collect();
            let m = m_step_of(&parts, true, Some((p.zmin, p.zmax)))?;
            p = Params {
                zmin: m.zmin,
                zmax: m.zmax,
                k1: m.k1,
                k2: m.k2,
            };
            intercepts.clone_from(&m.intercepts);
            step = Some(m);
        }
        let fit = draw.finish(&self.opts, self.delay_s, p, step, iterations, converged)?;
        Ok(Run {
            fit,
            labels: own.into_iter().map(|o| o.map(|(l, _)| l)).collect(),
            drawn: draw.drawn,
        })
    }
}

/// A refit with the trials it drew (indices into the refitter's trials) and each one's final
/// labels (`None`: the first pass's, [`Refitter::first_labels`]).
struct Run {
    fit: Fit,
    drawn: Vec<usize>,
    labels: Vec<Option<Vec<Option<Mode>>>>,
}

/// The trials a refit draws (indices into the refitter's trials, each with its count) and the
/// plant's omega of the draw.
struct Draw {
    drawn: Vec<usize>,
    /// Per trial drawn, its count.
    k: Vec<f64>,
    /// Per trial of the refitter, its count (0: not drawn).
    counts: Vec<usize>,
    omega_mode: OmegaMode,
    omega: f64,
    omega_by_direction: Option<(f64, f64)>,
}

/// What a draw needs of each trial of a refitter: its omega sums and its count of fitted samples.
struct DrawSums {
    omega: Vec<OmegaStats>,
    n_fit: Vec<usize>,
}

impl DrawSums {
    /// Those of `trials`.
    fn of(trials: &[IdTrial]) -> Self {
        DrawSums {
            omega: trials.iter().map(OmegaStats::of).collect(),
            n_fit: trials
                .iter()
                .map(|t| t.samples.iter().filter(|s| s.fit_weight > 0.0).count())
                .collect(),
        }
    }

    /// The draw of `counts` (per trial, how often it is drawn; 0 leaves it out): [`identify`]'s
    /// omega and its check of the samples.
    fn draw(&self, opts: &Options, counts: &[usize]) -> Result<Draw, IdError> {
        let (omega, n_fit) = (&self.omega, &self.n_fit);
        let drawn: Vec<usize> = (0..omega.len().min(counts.len()))
            .filter(|&j| counts[j] > 0)
            .collect();
        if drawn.is_empty() {
            return Err(IdError::TooLittle("no trials to identify".into()));
        }
        let k: Vec<f64> = drawn.iter().map(|&j| counts[j] as f64).collect();
        let omega_parts: Vec<(&OmegaStats, f64)> = drawn
            .iter()
            .zip(&k)
            .map(|(&j, &k)| (&omega[j], k))
            .collect();
        let omega_mode = resolve_of(opts.omega, &omega_parts);
        let omega_value = plant_omega_of(&omega_parts, omega_mode)?;
        let n_fit: usize = drawn.iter().map(|&j| counts[j] * n_fit[j]).sum();
        let n_drawn: usize = drawn.iter().map(|&j| counts[j]).sum();
        if n_fit < 20 {
            return Err(IdError::TooLittle(format!(
                "{n_fit} samples in {n_drawn} trials: too few to identify"
            )));
        }
        let omega_by_direction = (omega_mode == OmegaMode::Fit)
            .then(|| omega_by_direction_of(&omega_parts))
            .flatten();
        Ok(Draw {
            counts: counts[..omega.len().min(counts.len())].to_vec(),
            drawn,
            k,
            omega_mode,
            omega: omega_value,
            omega_by_direction,
        })
    }
}

impl Draw {
    /// The refit's [`Fit`] from its loop's last parameters `p` and M-step `step` (`None`: no
    /// iteration ran), as [`identify`] gives it, without labels.
    fn finish(
        &self,
        opts: &Options,
        delay_s: f64,
        p: Params,
        step: Option<MStep>,
        iterations: usize,
        converged: bool,
    ) -> Result<Fit, IdError> {
        let Some(m) = step else {
            return Err(IdError::TooLittle(
                "no labelling iteration allowed (max_iterations = 0)".into(),
            ));
        };
        let mut warnings = m.warnings;
        if !converged {
            warnings.push(labels_not_settled(opts.max_iterations));
        }
        if !(p.zmin < p.zmax && p.k1.is_finite() && p.k2.is_finite()) {
            return Err(IdError::Singular(format!(
                "the {} fit ended with limits [{:.4}, {:.4}] m and gains k1 = {:.3}, k2 = {:.3}: its modes are not separated by these data",
                opts.method.label(),
                p.zmin,
                p.zmax,
                p.k1,
                p.k2
            )));
        }
        // One intercept and reference weight per trial drawn, as a refit over the drawn list has.
        let expand = |v: &[f64]| -> Vec<f64> {
            self.drawn
                .iter()
                .zip(v)
                .flat_map(|(&j, &x)| std::iter::repeat_n(x, self.counts[j]))
                .collect()
        };
        let (intercepts_m, reference_weights) =
            (expand(&m.intercepts), expand(&m.reference_weights));
        let reference_m = mean_reference(&intercepts_m, &reference_weights, p.k1);
        if !reference_m.is_finite() {
            warnings.push(reference_not_identifiable());
        }
        Ok(Fit {
            method: opts.method,
            omega_mode: self.omega_mode,
            controller: ControllerParams {
                omega: self.omega,
                zmp_min_m: p.zmin,
                zmp_max_m: p.zmax,
                k1: p.k1,
                k2: p.k2,
                reference_m,
            },
            intercepts_m,
            reference_weights,
            delay_s,
            labels: Vec::new(),
            iterations,
            converged,
            omega_by_direction: self.omega_by_direction,
            warnings,
            delay_evidence: None,
            eiv_shift: m.eiv_shift,
            lag_split_spread: [0.0; 2],
        })
    }
}

/// The EM fit's refits: [`fit_controller`]'s EM loop ([`em_loop`]) on the trials drawn, each
/// E-step run once per trial drawn (not once per draw) with its sums and M-step statistics
/// counted.
///
/// Each refit starts where the loop run on all trials from the fit's start ends: each trial's
/// own intercept and the converged mixture, not one shared intercept and the mixture's cold
/// start (which would cost every refit the passes that move them there). A refit's first E-step
/// is then the same for every refit and is computed once, here. EM's soft weights change every
/// sample every pass, so each later pass visits the drawn trials' samples.
pub(super) struct EmRefitter<'a> {
    trials: &'a [IdTrial],
    opts: Options,
    sums: DrawSums,
    /// Where each refit starts; its intercepts are per trial of the refitter.
    warm: EmState,
    /// Per trial, its first E-step at `warm`.
    first: Vec<(EmSums, TrialStats)>,
    /// The half-width of the E-steps' windows about the limits ([`em_e_step`]).
    window_m: f64,
    /// Per trial, its samples as the E-step reads them, split about the warm state: the hard
    /// ones ([`em_hard`]) are not visited at a state near it.
    samples: Vec<SplitTrial>,
}

/// The half-width of a refit's windows about the limits, as a share of the ZMP's range between
/// them: 4 mm for a 0.4 m support, where a refit's limits moved by under 0.3 mm per pass.
const EM_WINDOW_SHARE: f64 = 0.01;

/// [`EmPasses`] over the trials of a draw, from the refitter's warm state.
struct DrawPasses<'r, 'a> {
    r: &'r EmRefitter<'a>,
    draw: &'r Draw,
    /// Per trial drawn, its M-step statistics.
    stats: Vec<TrialStats>,
    /// The next E-step is the first, at the warm state: the refitter's own.
    first: bool,
    /// The E-steps' trials on all cores (the refitter's own loop on all trials, run alone; a
    /// replicate's runs beside the others).
    parallel: bool,
}

impl EmPasses for DrawPasses<'_, '_> {
    fn e_step(&mut self, s: &EmState, keep_all: bool) -> EmSums {
        let mut sums = EmSums::default();
        if std::mem::take(&mut self.first) && !keep_all {
            for (d, (&j, &k)) in self.draw.drawn.iter().zip(&self.draw.k).enumerate() {
                sums.add(&self.r.first[j].0, k);
                self.stats[d].clone_from(&self.r.first[j].1);
            }
            return sums;
        }
        let terms = s.mixture.terms();
        let window = (!keep_all).then_some(self.r.window_m);
        let step = |d: usize, st: &mut TrialStats| {
            let j = self.draw.drawn[d];
            self.r.samples[j].e_step(s.intercepts[d], &s.p, &terms, window, st)
        };
        if self.parallel {
            use rayon::prelude::*;
            // Each trial's sums as in the loop below, added in the same order.
            let each: Vec<EmSums> = self
                .stats
                .par_iter_mut()
                .enumerate()
                .map(|(d, st)| step(d, st))
                .collect();
            for (e, &k) in each.iter().zip(&self.draw.k) {
                sums.add(e, k);
            }
        } else {
            for (d, (st, &k)) in self.stats.iter_mut().zip(&self.draw.k).enumerate() {
                sums.add(&step(d, st), k);
            }
        }
        sums
    }

    fn m_step(&mut self, prev: (f64, f64)) -> Result<Option<MStep>, IdError> {
        let parts: Vec<(&IdTrial, &TrialStats, f64)> = self
            .draw
            .drawn
            .iter()
            .zip(&self.stats)
            .zip(&self.draw.k)
            .map(|((&j, st), &k)| (&self.r.trials[j], st, k))
            .collect();
        m_step_within(&parts, true, Some(prev))
    }
}

impl<'a> EmRefitter<'a> {
    /// The EM refits of `trials` with `opts` (EM, warm-started: the start must be set).
    pub(super) fn new(trials: &'a [IdTrial], opts: &Options) -> Option<Self> {
        let start = opts.start?;
        if opts.method != Method::Em {
            return None;
        }
        let p = Params {
            zmin: start.zmp_min_m,
            zmax: start.zmp_max_m,
            k1: start.k1,
            k2: start.k2,
        };
        let mut r = EmRefitter {
            trials,
            opts: opts.clone(),
            sums: DrawSums::of(trials),
            warm: EmState {
                p,
                intercepts: vec![start.intercept_m; trials.len()],
                mixture: Mixture::start(p.zmax - p.zmin),
            },
            first: Vec::new(),
            window_m: EM_WINDOW_SHARE * (p.zmax - p.zmin).abs(),
            samples: trials
                .iter()
                .map(|t| SplitTrial::whole(em_samples(t, 0)))
                .collect(),
        };
        r.first = r.first_steps();
        if let Ok((_, end)) = r.run(&vec![1; trials.len()], true) {
            r.warm = end;
            r.anchor();
        }
        Some(r)
    }

    /// The warm state for the trials drawn `counts[j]` times each, in order, one intercept per
    /// draw: where the loop over their samples starts as a refit does.
    #[cfg(test)]
    pub(super) fn warm_state_of(&self, counts: &[usize]) -> EmState {
        EmState {
            p: self.warm.p,
            intercepts: counts
                .iter()
                .zip(&self.warm.intercepts)
                .flat_map(|(&k, &c)| std::iter::repeat_n(c, k))
                .collect(),
            mixture: self.warm.mixture,
        }
    }

    /// The refitter with windows of `window_m` about the limits (0: every median leaves its
    /// window, every M-step asks for every level).
    #[cfg(test)]
    pub(super) fn with_window(mut self, window_m: f64) -> Self {
        self.window_m = window_m;
        self.first = self.first_steps();
        self
    }

    /// Split each trial's samples about the warm state ([`SplitTrial::anchored`]) and take its
    /// E-step there, the trials on all cores.
    fn anchor(&mut self) {
        use rayon::prelude::*;
        let terms = self.warm.mixture.terms();
        let bx = em_hard::box_about((self.warm.p.zmax - self.warm.p.zmin).abs());
        let samples = std::mem::take(&mut self.samples);
        self.samples = samples
            .into_par_iter()
            .zip(&self.warm.intercepts)
            .map(|(t, &c)| t.anchored(&self.warm.p, c, &terms, bx))
            .collect();
        self.first = self.first_steps();
    }

    /// Each trial's E-step at the warm state, the trials on all cores.
    fn first_steps(&self) -> Vec<(EmSums, TrialStats)> {
        use rayon::prelude::*;
        let terms = self.warm.mixture.terms();
        self.samples
            .par_iter()
            .zip(&self.warm.intercepts)
            .map(|(samples, &c)| {
                let mut st = TrialStats::default();
                let e = samples.e_step(c, &self.warm.p, &terms, Some(self.window_m), &mut st);
                (e, st)
            })
            .collect()
    }

    /// Per trial, its samples not taken as hard and all of them.
    #[cfg(test)]
    pub(super) fn split_counts(&self) -> Vec<(usize, usize)> {
        self.samples.iter().map(SplitTrial::counts).collect()
    }

    /// The EM fit of the trials drawn `counts[j]` times each: [`identify`]'s on them, without
    /// labels.
    pub(super) fn fit(&self, counts: &[usize]) -> Result<Fit, IdError> {
        Ok(self.run(counts, false)?.0)
    }

    /// [`EmRefitter::fit`] from the warm state, with the state where its loop ended (its
    /// intercepts per trial of the refitter; the warm state's for a trial not drawn); each E-step
    /// on all cores where `parallel`.
    fn run(&self, counts: &[usize], parallel: bool) -> Result<(Fit, EmState), IdError> {
        let draw = self.sums.draw(&self.opts, counts)?;
        let start = EmState {
            p: self.warm.p,
            intercepts: draw
                .drawn
                .iter()
                .map(|&j| self.warm.intercepts[j])
                .collect(),
            mixture: self.warm.mixture,
        };
        let mut passes = DrawPasses {
            r: self,
            draw: &draw,
            stats: vec![TrialStats::default(); draw.drawn.len()],
            first: true,
            parallel,
        };
        let end = em_loop(
            start,
            self.opts.max_iterations,
            EmStop::Parameters,
            true,
            &mut passes,
        )?;
        let mut warm = self.warm.clone();
        warm.p = end.state.p;
        warm.mixture = end.state.mixture;
        for (d, &j) in draw.drawn.iter().enumerate() {
            warm.intercepts[j] = end.state.intercepts[d];
        }
        let fit = draw.finish(
            &self.opts,
            0.0,
            end.state.p,
            end.step,
            end.iterations,
            end.converged,
        )?;
        Ok((fit, warm))
    }
}
