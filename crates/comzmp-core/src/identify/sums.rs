//! The sums of [`identify`]'s first pass over a trial's samples, taken where the trial is built.
//!
//! [`identify`] reads every sample once for the plant's omega and the labelling loop's start
//! before it can fit anything. Where the trials were just built (the io crate's pipeline makes
//! each one while its samples are in the cache), taking those sums there spares [`identify`] a
//! pass over samples that by then stream from memory: a 2,048-trial session holds 80 MB of them
//! ([`identify_summed`]).

use super::*;

/// What [`identify`]'s first pass takes from one trial's samples: the plant's omega sums, the
/// count of fitted samples and the ZMPs the labelling loop's cold start reads (every sample that is
/// fitted or fixes a level, and the fitted ones).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct TrialSums {
    pub(super) omega: omega::OmegaStats,
    pub(super) n_fit: usize,
    /// The ZMP (m) of the fitted or level samples and of the fitted ones; `None` where not kept
    /// (a fit with a warm start reads none).
    pub(super) zmps: Option<(Vec<f64>, Vec<f64>)>,
}

impl TrialSums {
    /// The sums of trial `t`, its ZMPs kept where `keep_zmps`.
    pub(super) fn gather(t: &IdTrial, keep_zmps: bool) -> Self {
        let omega = omega::OmegaStats::of(t);
        let mut n_fit = 0;
        let (mut zmps, mut fitted) = (Vec::new(), Vec::new());
        if keep_zmps {
            zmps.reserve(t.samples.len());
            fitted.reserve(t.samples.len());
        }
        for s in &t.samples {
            if s.fit_weight > 0.0 {
                n_fit += 1;
                if keep_zmps {
                    fitted.push(s.zmp_m);
                }
            }
            if keep_zmps && (s.fit_weight > 0.0 || s.level_weight > 0.0) {
                zmps.push(s.zmp_m);
            }
        }
        TrialSums {
            omega,
            n_fit,
            zmps: keep_zmps.then_some((zmps, fitted)),
        }
    }
}

/// An identification trial with its first pass's sums, taken where it is built
/// ([`SummedTrial::new`]). The trial cannot be changed while it is held here (only read, or taken
/// out with [`SummedTrial::into_trial`]), so the sums are always the trial's own.
#[derive(Debug, Clone, PartialEq)]
pub struct SummedTrial {
    trial: IdTrial,
    sums: TrialSums,
}

impl SummedTrial {
    /// `trial` and its sums (one pass over its samples, best taken while they are in the cache).
    pub fn new(trial: IdTrial) -> Self {
        let sums = TrialSums::gather(&trial, true);
        SummedTrial { trial, sums }
    }

    /// The trial.
    pub fn trial(&self) -> &IdTrial {
        &self.trial
    }

    /// The trial, its sums dropped.
    pub fn into_trial(self) -> IdTrial {
        self.trial
    }
}

/// [`identify`] of trials with their first pass's sums ([`SummedTrial`]): the same fit, without
/// reading the samples for those sums.
pub fn identify_summed(trials: &[SummedTrial], opts: &Options) -> Result<Fit, IdError> {
    let refs: Vec<&IdTrial> = trials.iter().map(SummedTrial::trial).collect();
    let sums: Vec<&TrialSums> = trials.iter().map(|t| &t.sums).collect();
    identify_with(&refs, &sums, opts)
}

/// Whether a fit with `opts` reads the start's ZMPs: a cold start of the labelling loop (the
/// paper's method too, for its check against the structured fit).
pub(super) fn needs_zmps(opts: &Options) -> bool {
    opts.start.is_none()
}
