//! Trial-level stratified bootstrap: trials are resampled with replacement within each (motion type,
//! side) stratum and the whole fit, labelling included, is rerun on each replicate (on all cores).
//! Per-sample least-squares errors would be too small (the 2 Hz filter correlates neighbouring
//! samples); bootstraps do not cover systematic bias.

use super::{Fit, IdError, IdTrial, Options, identify};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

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

/// The 95 % percentile interval of `f` over bootstrap replicates (`None` without replicates).
pub fn interval(replicates: &[Fit], f: impl Fn(&Fit) -> f64) -> Option<Interval> {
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
/// whose fit fails are dropped; their count is returned too.
pub fn bootstrap(
    trials: &[IdTrial],
    opts: &Options,
    n: usize,
    seed: u64,
    progress: &(dyn Fn() + Sync),
) -> Result<(Vec<Fit>, usize), IdError> {
    use rayon::prelude::*;
    let mut strata: BTreeMap<(&str, i8), Vec<usize>> = BTreeMap::new();
    for (j, t) in trials.iter().enumerate() {
        strata
            .entry((t.motion.label(), t.side()))
            .or_default()
            .push(j);
    }
    let results: Vec<Option<Fit>> = (0..n)
        .into_par_iter()
        .map(|b| {
            let mut rng =
                ChaCha8Rng::seed_from_u64(seed ^ (b as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
            let mut pick = Vec::with_capacity(trials.len());
            for members in strata.values() {
                for _ in 0..members.len() {
                    pick.push(&trials[members[rng.random_range(0..members.len())]]);
                }
            }
            let r = identify(&pick, opts).ok();
            progress();
            r
        })
        .collect();
    let failed = results.iter().filter(|r| r.is_none()).count();
    Ok((results.into_iter().flatten().collect(), failed))
}
