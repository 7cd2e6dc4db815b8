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
/// fitted or fixes a level, and the fitted ones). [`identify_summed`] uses them for the trial they
/// were taken from and recomputes them where they do not match it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSums {
    pub(super) omega: omega::OmegaStats,
    pub(super) n_fit: usize,
    /// The ZMP (m) of the fitted or level samples and of the fitted ones; `None` where not kept
    /// (a fit with a warm start reads none).
    pub(super) zmps: Option<(Vec<f64>, Vec<f64>)>,
    key: Key,
}

/// What [`TrialSums::matches`] compares: the trial's period and length and the bits of its first
/// and last samples' position, ZMP and weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Key {
    dt: u64,
    len: usize,
    ends: [[u64; 4]; 2],
}

impl Key {
    fn of(t: &IdTrial) -> Self {
        let bits = |s: &IdSample| [s.x_m, s.zmp_m, s.fit_weight, s.level_weight].map(f64::to_bits);
        Key {
            dt: t.dt_s.to_bits(),
            len: t.samples.len(),
            ends: [
                t.samples.first().map_or([0; 4], bits),
                t.samples.last().map_or([0; 4], bits),
            ],
        }
    }
}

impl TrialSums {
    /// The sums of trial `t`, with the ZMPs of a cold start.
    pub fn of(t: &IdTrial) -> Self {
        TrialSums::gather(t, true)
    }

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
            key: Key::of(t),
        }
    }

    /// Whether these are the sums of trial `t`, as far as its period, its length and its first and
    /// last samples tell (a trial edited in place between the sums and the fit is the caller's
    /// mistake that this does not see).
    pub fn matches(&self, t: &IdTrial) -> bool {
        self.key == Key::of(t)
    }
}

/// [`identify`] with the first pass's sums of each trial ([`TrialSums::of`], in the order of
/// `trials`): the same fit, without reading the samples for them. Where `sums` do not match the
/// trials (another count, a trial they were not taken from) they are taken again here.
pub fn identify_summed<T: Borrow<IdTrial>>(
    trials: &[T],
    sums: &[TrialSums],
    opts: &Options,
) -> Result<Fit, IdError> {
    let trials: Vec<&IdTrial> = trials.iter().map(Borrow::borrow).collect();
    let usable = sums.len() == trials.len()
        && trials.iter().zip(sums).all(|(t, s)| s.matches(t))
        && (!needs_zmps(opts) || sums.iter().all(|s| s.zmps.is_some()));
    if usable {
        identify_with(&trials, sums, opts)
    } else {
        identify(&trials, opts)
    }
}

/// Whether a fit with `opts` reads the start's ZMPs: a cold start of the labelling loop (the
/// paper's method too, for its check against the structured fit).
pub(super) fn needs_zmps(opts: &Options) -> bool {
    opts.start.is_none()
}
