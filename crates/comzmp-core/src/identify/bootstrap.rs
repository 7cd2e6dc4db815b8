//! Trial-level stratified bootstrap: trials are resampled with replacement within each (motion type,
//! side) stratum and the whole fit, labelling included, is rerun on each replicate (on all cores;
//! from per-trial statistics, `refit`).
//! Per-sample least-squares errors would be too small (the 2 Hz filter correlates neighbouring
//! samples); bootstraps do not cover systematic bias.
//!
//! Resampling `n` trials with replacement within a stratum spreads a mean by only $(n-1)/n$ of its
//! sampling variance; with the protocol's small strata (8 trials) that narrows a percentile interval
//! by 7 %. [`interval`] widens the percentiles about the point estimate by $\sqrt{n/(n-1)}$, with $n$
//! the mean stratum size ([`stratum_size`]).

use super::refit::Refits;
use super::{Fit, IdError, IdTrial, Options, Start, identify};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// A 95 % percentile interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// 2.5th percentile.
    pub lo: f64,
    /// 97.5th percentile.
    pub hi: f64,
}

impl Interval {
    /// True when `v` lies inside.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

/// Mean number of trials per (motion type, side) stratum.
pub fn stratum_size(trials: &[IdTrial]) -> f64 {
    let mut strata: BTreeMap<(&str, i8), usize> = BTreeMap::new();
    for t in trials {
        *strata.entry((t.motion.label(), t.side())).or_default() += 1;
    }
    trials.len() as f64 / strata.len().max(1) as f64
}

/// The 95 % interval of `f` over bootstrap replicates about the point estimate `estimate`: the
/// percentiles, their distances from the estimate widened by $\sqrt{n/(n-1)}$ for strata of `n`
/// trials (`n` <= 1: plain percentiles). `None` without replicates.
pub fn interval(
    replicates: &[Fit],
    estimate: f64,
    stratum_trials: f64,
    f: impl Fn(&Fit) -> f64,
) -> Option<Interval> {
    let p = percentile_interval(replicates, f)?;
    let k = if stratum_trials > 1.0 {
        (stratum_trials / (stratum_trials - 1.0)).sqrt()
    } else {
        1.0
    };
    if !estimate.is_finite() {
        return Some(p);
    }
    Some(Interval {
        lo: estimate - k * (estimate - p.lo).max(0.0),
        hi: estimate + k * (p.hi - estimate).max(0.0),
    })
}

/// The normal's 97.5th percentile.
pub const Z_975: f64 = 1.959_964;

/// The 97.5th percentile of Student's t with `df` degrees of freedom (Cornish-Fisher expansion
/// about the normal's 1.96; within 0.3 % for `df` >= 3, exact as `df` grows; `df` < 3 is taken as 3).
pub fn student_t_975(df: usize) -> f64 {
    let z = Z_975;
    let n = df.max(3) as f64;
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * n)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * n * n)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * n * n * n)
}

/// The plain 95 % percentile interval of `f` over bootstrap replicates.
pub fn percentile_interval(replicates: &[Fit], f: impl Fn(&Fit) -> f64) -> Option<Interval> {
    let mut v: Vec<f64> = replicates.iter().map(f).filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let at = |p: f64| {
        let k = p * (v.len() - 1) as f64;
        let (i, frac) = (k.floor() as usize, k - k.floor());
        if i + 1 < v.len() {
            v[i] + frac * (v[i + 1] - v[i])
        } else {
            v[i]
        }
    };
    Some(Interval {
        lo: at(0.025),
        hi: at(0.975),
    })
}

/// `n` bootstrap replicates of the fit of `trials` with `opts`, reproducible from `seed`. Replicates
/// whose fit fails are dropped; their count is returned too. The replicates of the structured,
/// k-means and robust fits are refitted from per-trial sums, those of EM with one E-step per trial
/// drawn (the project's docs/performance.md); they carry no labels ([`Fit::labels`] empty) nor
/// the sample-count warnings of [`identify`].
pub fn bootstrap(
    trials: &[IdTrial],
    opts: &Options,
    n: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<(Vec<Fit>, usize), IdError> {
    let full = identify(trials, opts)?;
    Ok(bootstrap_from(trials, opts, &full, n, seed, progress))
}

/// [`bootstrap`] about `full`, the fit of all `trials` with `opts` ([`identify`]'s), where the
/// caller has it already (the same replicates). [`Resampling::bootstrap`]: with
/// leave-one-trial-out too, build the [`Resampling`] once.
pub fn bootstrap_from(
    trials: &[IdTrial],
    opts: &Options,
    full: &Fit,
    n: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> (Vec<Fit>, usize) {
    Resampling::new(trials, opts, full).bootstrap(n, seed, progress)
}

/// The resamplings of one fit, the bootstrap's and leave-one-trial-out's, sharing their refits:
/// each method's refitter (`refit`) is built once, on first use, for both (EM's runs its loop
/// on all trials, 10 to 40 ms on one core on the 128-trial session). Robust's
/// leave-one-trial-out keeps the fit's delay, so it builds its own.
pub struct Resampling<'a> {
    pub(super) trials: &'a [IdTrial],
    pub(super) fit: &'a Fit,
    /// The options warm-started at `fit`.
    pub(super) warm: Options,
    refits: OnceLock<Option<Refits<'a>>>,
}

impl<'a> Resampling<'a> {
    /// The resamplings of `fit`, the fit of `trials` with `opts` ([`identify`]'s).
    pub fn new(trials: &'a [IdTrial], opts: &Options, fit: &'a Fit) -> Self {
        // Every refit starts its labelling loop at the fit of all trials (it converges in fewer
        // passes there; it still relabels and refits until its own labels settle).
        let mut warm = opts.clone();
        warm.start = Some(Start::from_fit(fit));
        Resampling {
            trials,
            fit,
            warm,
            refits: OnceLock::new(),
        }
    }

    /// The refits from per-trial statistics with the warm options; `None` for the paper's method
    /// (no labelling loop), refitted over the drawn trials' samples.
    pub(super) fn refits(&self) -> Option<&Refits<'a>> {
        self.refits
            .get_or_init(|| Refits::new(self.trials, &self.warm))
            .as_ref()
    }

    /// `n` bootstrap replicates ([`bootstrap`]), reproducible from `seed`; `progress` is called
    /// after each.
    pub fn bootstrap(
        &self,
        n: usize,
        seed: u64,
        progress: &(dyn Fn() + Sync),
    ) -> (Vec<Fit>, usize) {
        use rayon::prelude::*;
        let trials = self.trials;
        let mut strata: BTreeMap<(&str, i8), Vec<usize>> = BTreeMap::new();
        for (j, t) in trials.iter().enumerate() {
            strata
                .entry((t.motion.label(), t.side()))
                .or_default()
                .push(j);
        }
        let refitter = if n > 0 { self.refits() } else { None };
        let results: Vec<Option<Fit>> = (0..n)
            .into_par_iter()
            .map(|b| {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    seed ^ (b as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
                );
                let mut pick = Vec::with_capacity(trials.len());
                for members in strata.values() {
                    for _ in 0..members.len() {
                        pick.push(members[rng.random_range(0..members.len())]);
                    }
                }
                let r = match refitter {
                    Some(r) => {
                        let mut counts = vec![0; trials.len()];
                        for &j in &pick {
                            counts[j] += 1;
                        }
                        r.fit(&counts).ok()
                    }
                    None => {
                        let drawn: Vec<&IdTrial> = pick.iter().map(|&j| &trials[j]).collect();
                        identify(&drawn, &self.warm).ok()
                    }
                };
                progress();
                r
            })
            .collect();
        let failed = results.iter().filter(|r| r.is_none()).count();
        (results.into_iter().flatten().collect(), failed)
    }
}
