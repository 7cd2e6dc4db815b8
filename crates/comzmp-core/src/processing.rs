//! A trial's signals to its COM/ZMP state trajectory, on arrays (paper section III): the pure
//! maths of `comzmp process`, unit-testable without a file. `comzmp_io::process` reads a recording
//! into a [`RawTrial`] (one function per COM source) and calls [`process_raw`] with the session's
//! [`ProcessSpec`].
//!
//! Both the COM (point rate) and the feet's signals (analog rate) are low-passed with one
//! zero-phase Butterworth ([`FilterSpec`]: same design cutoff, each at its own rate; at the analog
//! rate it is also the anti-alias filter before the signals are sampled at the point frames), then
//! differentiated by central differences. The vertical force of the feet gives the physical
//! $\omega^2 = F_z/(m z)$ per sample. The assist plate's lateral force is kept (filtered the same
//! way), and the valid start is where that force (20 Hz low-pass, relative to its level after the
//! release) falls, after its peak, below max(0.5 % of body weight, 5 SD of its noise after the
//! release) for good (0.2 s); without a release, the time of a valid-start event, else the first
//! frame (with a warning). Filtering runs over the whole recording, and trials are cut at the valid
//! start afterwards, so no guard interval is lost to the filter's start transient.
//!
//! Trimming: after the valid start, the trial ends 0.1 s before the feet carry under 80 % of body
//! weight for 50 ms (the subject is caught, or steps off the plates).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III; `../shared/notes/science.md` section 4.

use crate::identify::{IdSample, IdTrial};
use crate::model::GRAVITY_M_S2;
use crate::protocol::Motion;
use crate::signal::{FilterError, Padding, butter_filtfilt_many, butter_filtfilt_two, derivative};

/// The session's zero-phase low-pass: a Butterworth of `order` at the design cutoff `cutoff_hz`,
/// run forwards and backwards with `padding`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterSpec {
    /// Order of the Butterworth (the paper: 2).
    pub order: usize,
    /// Design cutoff (Hz; the paper: 2).
    pub cutoff_hz: f64,
    /// Padding at the ends.
    pub padding: Padding,
}

impl FilterSpec {
    /// `v` sampled at `fs` Hz, filtered.
    pub fn apply(&self, v: &[f64], fs: f64) -> Result<Vec<f64>, FilterError> {
        let [out] = self.apply_many([v], fs)?;
        Ok(out)
    }

    /// [`FilterSpec::apply`] of `L` signals of one length at once (each result the same to the
    /// bit, [`crate::signal::filtfilt_many`]).
    pub fn apply_many<const L: usize>(
        &self,
        vs: [&[f64]; L],
        fs: f64,
    ) -> Result<[Vec<f64>; L], FilterError> {
        butter_filtfilt_many(vs, self.order, self.cutoff_hz, fs, self.padding)
    }

    /// White-noise power gains of the filter at `rate` Hz, for the filtered signal and its
    /// central-difference derivative: sums of squares of their impulse responses.
    ///
    /// A function of the filter and the rate alone, which every trial of a session shares: each
    /// (filter, rate) is computed once per process and remembered (the same bits as computing it
    /// again; at most [`GAIN_CACHE_ENTRIES`] are kept).
    pub fn white_noise_gains(&self, rate: f64) -> Result<[f64; 2], FilterError> {
        use std::sync::{Mutex, PoisonError};
        type Key = (usize, u64, Padding, u64);
        static CACHE: Mutex<Vec<(Key, [f64; 2])>> = Mutex::new(Vec::new());
        let key: Key = (
            self.order,
            self.cutoff_hz.to_bits(),
            self.padding,
            rate.to_bits(),
        );
        let known = |cache: &[(Key, [f64; 2])]| cache.iter().find(|(k, _)| *k == key).map(|e| e.1);
        if let Some(g) = known(&CACHE.lock().unwrap_or_else(PoisonError::into_inner)) {
            return Ok(g);
        }
        let g = self.white_noise_gains_computed(rate)?;
        let mut cache = CACHE.lock().unwrap_or_else(PoisonError::into_inner);
        if known(&cache).is_none() {
            if cache.len() >= GAIN_CACHE_ENTRIES {
                cache.remove(0);
            }
            cache.push((key, g));
        }
        Ok(g)
    }

    /// [`FilterSpec::white_noise_gains`], computed: the filter run on an impulse.
    fn white_noise_gains_computed(&self, rate: f64) -> Result<[f64; 2], FilterError> {
        let n = ((8.0 / self.cutoff_hz) * rate).round().max(64.0) as usize;
        let mut imp = vec![0.0; 2 * n + 1];
        imp[n] = 1.0;
        let h = self.apply(&imp, rate)?;
        let dh = derivative(&h, 1.0 / rate);
        Ok([
            h.iter().map(|v| v * v).sum(),
            dh.iter().map(|v| v * v).sum(),
        ])
    }
}

/// How many (filter, rate) pairs [`FilterSpec::white_noise_gains`] remembers.
pub const GAIN_CACHE_ENTRIES: usize = 16;

/// What processing needs to know of the session.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSpec {
    /// Body mass (kg).
    pub mass_kg: f64,
    /// The zero-phase filter.
    pub filter: FilterSpec,
    /// The session has an assist plate (its release is the valid start).
    pub assist_plate: bool,
    /// Label of the valid-start event, for the warning when none is found.
    pub valid_start_label: String,
    /// Its context, if the session names one.
    pub valid_start_context: Option<String>,
}

/// Errors processing a trial's signals; each names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProcessingError {
    /// Filter design failed.
    #[error("{file}: {source}")]
    Filter {
        /// File.
        file: String,
        /// Cause.
        source: FilterError,
    },
    /// Something the data cannot give.
    #[error("{file}: {problem}")]
    Data {
        /// File.
        file: String,
        /// What and the fix.
        problem: String,
    },
}

/// A change of the ZMP across the valid start larger than this (m) is a jump (a reference change).
pub const ZMP_JUMP_M: f64 = 0.02;

/// Guard at a trial's start and end for the saturation levels (s): the 20 Hz ZMP settles in a
/// few tens of milliseconds, so a fall shorter than the heavy filter's guards keeps its plateau.
pub const LEVEL_GUARD_S: f64 = 0.1;

/// The signals of one trial as read, before any filter: the COM at the point rate (lateral and
/// height, gaps filled), and the feet's net COP, vertical and lateral force and the assist plate's
/// lateral force at the analog rate (lab frame along the session's axes, SI). The offline path
/// (`comzmp_io::process::process_trial`) and the live replay share it.
#[derive(Debug, Clone)]
pub struct RawTrial {
    /// The C3D file, for messages.
    pub file: String,
    /// Point (frame) rate (Hz).
    pub rate_hz: f64,
    /// Analog rate (Hz).
    pub analog_rate_hz: f64,
    /// Analog samples per frame.
    pub samples_per_frame: usize,
    /// The file's first frame number (1-based).
    pub first_frame: u32,
    /// Lateral COM per frame (m).
    pub x_m: Vec<f64>,
    /// COM height per frame (m).
    pub z_m: Vec<f64>,
    /// Lateral net COP of the feet per analog sample (m).
    pub zmp_analog_m: Vec<f64>,
    /// Vertical force of the feet per analog sample (N).
    pub fz_analog_n: Vec<f64>,
    /// Lateral force of the assist plate per analog sample (N), zeros without one.
    pub assist_analog_n: Vec<f64>,
    /// Lateral force of the feet per analog sample (N).
    pub fx_feet_analog_n: Vec<f64>,
    /// Time of the file's valid-start event (s), if any.
    pub valid_start_event_s: Option<f64>,
    /// Warnings so far.
    pub warnings: Vec<String>,
}

/// One processed trial at the point rate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProcessedTrial {
    /// Time (s) from the first frame.
    pub time_s: Vec<f64>,
    /// Lateral COM position (m), velocity, acceleration.
    pub x_m: Vec<f64>,
    /// Lateral COM velocity (m/s).
    pub xd_m_s: Vec<f64>,
    /// Lateral COM acceleration (m/s²).
    pub xdd_m_s2: Vec<f64>,
    /// COM height (m).
    pub z_m: Vec<f64>,
    /// Vertical COM velocity (m/s).
    pub zd_m_s: Vec<f64>,
    /// Vertical COM acceleration (m/s²).
    pub zdd_m_s2: Vec<f64>,
    /// ZMP: net COP of the feet along the lateral axis (m).
    pub zmp_m: Vec<f64>,
    /// The ZMP low-passed at 20 Hz only (anti-alias), m: its saturation plateaus are free of the
    /// session filter's ringing after a jump.
    pub zmp_lp20_m: Vec<f64>,
    /// Vertical force of the feet (N).
    pub fz_n: Vec<f64>,
    /// Physical $\omega^2 = F_z/(m z)$ (1/s²).
    pub omega2_phys: Vec<f64>,
    /// Lateral force of the assist plate on the subject (N), 0 without an assist plate.
    pub assist_n: Vec<f64>,
    /// Lateral force of the feet on the subject (N): $m \omega^2 (x - x_Z)$ in the model, measured
    /// without differentiation.
    pub fx_feet_n: Vec<f64>,
    /// Variance of the white measurement noise of the raw lateral COM as it remains in the filtered
    /// position and velocity (m², m²/s²): the raw noise SD from the median absolute second
    /// difference, times the filter's (and the derivative's) white-noise gain.
    pub state_noise_var: [f64; 2],
    /// Index of the valid start.
    pub valid_start: usize,
    /// One past the last valid sample (the trial's end, or where it was trimmed).
    pub valid_end: usize,
    /// Point rate (Hz).
    pub rate_hz: f64,
    /// Things to know.
    pub warnings: Vec<String>,
}

/// One time series of a processed trial.
pub type Series = fn(&ProcessedTrial) -> &Vec<f64>;

impl ProcessedTrial {
    /// The time series by name (the columns of the `process` CSV files and of the Python
    /// package's `ProcessedTrial.arrays`), in that order.
    pub const SERIES: [(&'static str, Series); 13] = [
        ("time_s", |t| &t.time_s),
        ("x_m", |t| &t.x_m),
        ("xd_m_s", |t| &t.xd_m_s),
        ("xdd_m_s2", |t| &t.xdd_m_s2),
        ("z_m", |t| &t.z_m),
        ("zd_m_s", |t| &t.zd_m_s),
        ("zdd_m_s2", |t| &t.zdd_m_s2),
        ("zmp_m", |t| &t.zmp_m),
        ("fz_n", |t| &t.fz_n),
        ("omega2_phys", |t| &t.omega2_phys),
        ("assist_n", |t| &t.assist_n),
        ("fx_feet_n", |t| &t.fx_feet_n),
        ("zmp_lp20_m", |t| &t.zmp_lp20_m),
    ];

    /// The valid start (s).
    pub fn valid_start_s(&self) -> f64 {
        self.valid_start as f64 / self.rate_hz
    }
}

/// Process a trial's raw signals (filter, derivatives, valid start, trimming).
pub fn process_raw(spec: &ProcessSpec, raw: RawTrial) -> Result<ProcessedTrial, ProcessingError> {
    let RawTrial {
        file,
        rate_hz: rate,
        analog_rate_hz: analog_rate,
        samples_per_frame: spf,
        first_frame,
        x_m: x,
        z_m: z,
        zmp_analog_m: zmp_a,
        fz_analog_n: fz_a,
        assist_analog_n: assist_a,
        fx_feet_analog_n: fx_feet_a,
        valid_start_event_s,
        mut warnings,
    } = raw;
    let n_analog = zmp_a.len();
    let data = |problem: String| ProcessingError::Data {
        file: file.clone(),
        problem,
    };
    let filter_error = |source| ProcessingError::Filter {
        file: file.clone(),
        source,
    };
    let n = x.len();
    if n < 10 || n_analog < (n - 1) * spf + 1 {
        return Err(data(format!(
            "{n} COM frames and {n_analog} analog samples: too short, or the plates do not cover the frames"
        )));
    }
    let at_frames = |v: &[f64]| -> Vec<f64> { (0..n).map(|f| v[f * spf]).collect() };
    let state_noise_var = {
        let sd = noise_sd_from_second_differences(&x);
        let [g0, g1] =
            spec.filter
                .white_noise_gains(rate)
                .map_err(|source| ProcessingError::Filter {
                    file: file.clone(),
                    source,
                })?;
        [sd * sd * g0, sd * sd * g1]
    };
    let [xf, zf] = spec
        .filter
        .apply_many([&x, &z], rate)
        .map_err(filter_error)?;
    // The analog signals at the session's filter, and (for the valid start and the trim) the
    // ZMP, the assist force and the feet's load at 20 Hz, in one pass where the rate allows.
    let analog = [&zmp_a[..], &fz_a, &assist_a, &fx_feet_a];
    let (filtered, lp20) = if analog_rate > 40.0 {
        let (f, lp) = butter_filtfilt_two(
            (
                analog,
                spec.filter.order,
                spec.filter.cutoff_hz,
                spec.filter.padding,
            ),
            (
                [&zmp_a, &assist_a, &fz_a],
                2,
                20.0_f64.min(0.4 * analog_rate),
                Padding::Seconds(0.2),
            ),
            analog_rate,
        )
        .map_err(filter_error)?;
        (f, Some(lp))
    } else {
        let f = spec
            .filter
            .apply_many(analog, analog_rate)
            .map_err(filter_error)?;
        (f, None)
    };
    let [zmp, fz, assist, fx_feet] = filtered.map(|v| at_frames(&v));
    let dt = 1.0 / rate;
    let xd = derivative(&xf, dt);
    let xdd = derivative(&xd, dt);
    let zd = derivative(&zf, dt);
    let zdd = derivative(&zd, dt);
    let omega2: Vec<f64> = fz
        .iter()
        .zip(&zf)
        .map(|(f, h)| f / (spec.mass_kg * h))
        .collect();
    let zmp_lp20 = match &lp20 {
        Some([zmp_lp, ..]) => at_frames(zmp_lp),
        None => zmp.clone(),
    };
    let from_plate = match &lp20 {
        Some([_, assist_lp, _]) if spec.assist_plate => {
            assist_release(assist_lp, spec.mass_kg, analog_rate)
                .map(|found| (found / spf + usize::from(found % spf != 0)).min(n - 1))
        }
        _ => None,
    };
    let from_event = valid_start_event_s.map(|time_s| {
        let frame = (time_s * rate).round() - (f64::from(first_frame) - 1.0);
        frame.clamp(0.0, (n - 1) as f64) as usize
    });
    let valid_start = from_plate.or(from_event).unwrap_or(0);
    if from_plate.is_none() && from_event.is_none() {
        warnings.push(format!(
            "no valid start found (no assist-plate release, no {:?} event{}): the whole recording is used; set [events] valid_start to the label your system writes",
            spec.valid_start_label,
            spec.valid_start_context
                .as_ref()
                .map_or(String::new(), |c| format!(" in context {c:?}"))
        ));
    }
    // Trimming: the trial ends where the feet stop carrying the body (caught by a spotter or a
    // harness, or a step off the plates), less a guard for the filter's smear. One unloaded foot is
    // not a step: with the ZMP at an edge of the support the other foot carries everything.
    let weight = spec.mass_kg * GRAVITY_M_S2;
    let mut valid_end = n;
    if let Some([_, _, fz_lp]) = &lp20 {
        let hold = ((0.05 * analog_rate) as usize).max(1);
        let mut run = 0usize;
        for (i, f) in fz_lp.iter().enumerate().skip(valid_start * spf) {
            if *f < 0.8 * weight {
                run += 1;
                if run >= hold {
                    let event = i + 1 - hold;
                    let guard = (0.1 * rate) as usize;
                    valid_end = (event / spf)
                        .saturating_sub(guard)
                        .max(valid_start + 1)
                        .min(n);
                    warnings.push(format!(
                        "trimmed at {:.3} s: the feet carry under 80 % of body weight (caught, or a step off the plates)",
                        event as f64 / analog_rate
                    ));
                    break;
                }
            } else {
                run = 0;
            }
        }
    }
    Ok(ProcessedTrial {
        time_s: (0..n).map(|i| i as f64 * dt).collect(),
        x_m: xf,
        xd_m_s: xd,
        xdd_m_s2: xdd,
        z_m: zf,
        zd_m_s: zd,
        zdd_m_s2: zdd,
        zmp_m: zmp,
        zmp_lp20_m: zmp_lp20,
        fz_n: fz,
        omega2_phys: omega2,
        assist_n: assist,
        fx_feet_n: fx_feet,
        state_noise_var,
        valid_start,
        valid_end,
        rate_hz: rate,
        warnings,
    })
}

/// SD of white noise on a smooth signal from its second differences: $\Delta^2$ of white noise has
/// variance $6\sigma^2$, the motion's own contributes $(\ddot x\,\Delta t^2)^2$, negligible at
/// motion-capture rates; the median absolute deviation ignores outliers.
pub fn noise_sd_from_second_differences(v: &[f64]) -> f64 {
    let mut d: Vec<f64> = v
        .windows(3)
        .map(|w| (w[0] - 2.0 * w[1] + w[2]).abs())
        .filter(|x| x.is_finite())
        .collect();
    upper_median(&mut d).map_or(0.0, |m| 1.4826 * m / 6.0f64.sqrt())
}

/// The element at `len / 2` of the values sorted by [`f64::total_cmp`] (the upper median), found
/// by selection (the order of `v` changes); `None` when empty.
pub fn upper_median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// The analog sample where the assist force (already 20 Hz low-passed) has fallen for good: from its
/// largest deviation on, the first sample after which it stays below max(0.5 % of body weight, 5 SD of
/// its noise after the release) for 0.2 s; `None` when the force never reaches a lean's (2 % of body
/// weight and twice that threshold).
///
/// The first and last [`FILTER_EDGE_S`] are left out: odd padding pins a filtered signal's end to the
/// raw end sample, so there the force is as noisy as the raw channel (a 7 N noise SD put spurious
/// releases at a recording's first or last frame).
fn assist_release(lp: &[f64], mass_kg: f64, analog_rate: f64) -> Option<usize> {
    let edge = ((FILTER_EDGE_S * analog_rate) as usize).min(lp.len() / 4);
    let offset = edge;
    let lp = &lp[edge..lp.len() - edge];
    if lp.is_empty() {
        return None;
    }
    // Noise SD of the last fifth (after the release), by the median absolute deviation.
    let tail = &lp[lp.len() * 4 / 5..];
    let m = upper_median(&mut tail.to_vec())?;
    let mut dev: Vec<f64> = tail.iter().map(|v| (v - m).abs()).collect();
    let sd = 1.4826 * upper_median(&mut dev)?;
    let threshold = (0.005 * mass_kg * GRAVITY_M_S2).max(5.0 * sd);
    let dev: Vec<f64> = lp.iter().map(|v| (v - m).abs()).collect();
    let peak = dev
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)
        .unwrap_or(0);
    // A lean on the ladder holds at least about 2 % of body weight; smaller peaks are noise.
    if dev[peak] <= (0.02 * mass_kg * GRAVITY_M_S2).max(2.0 * threshold) {
        return None;
    }
    let hold = ((0.2 * analog_rate) as usize).max(1);
    let mut quiet_since = None;
    for (i, d) in dev.iter().enumerate().skip(peak) {
        if *d > threshold {
            quiet_since = None;
        } else if quiet_since.is_none() {
            quiet_since = Some(i);
        }
        if let Some(q) = quiet_since {
            if i + 1 - q >= hold {
                return Some(q + offset);
            }
        }
    }
    Some(quiet_since.unwrap_or(dev.len() - 1) + offset)
}

/// How long the 20 Hz low-pass stays pinned to the raw end samples by its odd padding (s).
pub const FILTER_EDGE_S: f64 = 0.1;

impl ProcessedTrial {
    /// The samples from the valid start to the trim, all labelled; fitted (`fit_weight` 1) from
    /// `start_guard_s` after the valid start (where the
    /// zero-phase filter still mixes in the preparatory phase; `jump_guard_s` more where the ZMP jumps
    /// there by over 2 cm, as at a reference change, whose ringing lasts longer) to `end_guard_s`
    /// before the trim or
    /// the end of the recording (where the filter's padding bends the derivatives of a fall: the
    /// second derivative of a padded, filtered signal is not the filtered second derivative). The
    /// acceleration is the plant's, $\ddot x - F_{assist}/m$: the assist force still leaks through
    /// the filter just after the release.
    pub fn to_id_trial(
        &self,
        name: &str,
        motion: Motion,
        mass_kg: f64,
        start_guard_s: f64,
        jump_guard_s: f64,
        end_guard_s: f64,
    ) -> IdTrial {
        let n = self.zmp_lp20_m.len();
        let k = (0.05 * self.rate_hz).round() as usize;
        let jumped = n > 0
            && (self.zmp_lp20_m[(self.valid_start + k).min(n - 1)]
                - self.zmp_lp20_m[self.valid_start.saturating_sub(k)])
            .abs()
                > ZMP_JUMP_M;
        let guard = start_guard_s.max(0.0) + if jumped { jump_guard_s.max(0.0) } else { 0.0 };
        let from = self.valid_start;
        let to = self.valid_end.min(self.time_s.len()).max(from);
        let fit_from = from + (guard * self.rate_hz).round() as usize;
        let fit_to = to.saturating_sub((end_guard_s.max(0.0) * self.rate_hz).round() as usize);
        // The saturation levels come from the 20 Hz ZMP: guards of its own settling time only.
        let level_from = from + (LEVEL_GUARD_S.min(guard) * self.rate_hz).round() as usize;
        let level_to = to.saturating_sub(
            (LEVEL_GUARD_S.min(end_guard_s.max(0.0)) * self.rate_hz).round() as usize,
        );
        IdTrial {
            name: name.to_string(),
            motion,
            dt_s: 1.0 / self.rate_hz,
            state_noise_var: self.state_noise_var,
            samples: (from..to)
                .map(|i| IdSample {
                    zmp_level_m: self.zmp_lp20_m[i],
                    fit_weight: if (fit_from..fit_to).contains(&i) {
                        1.0
                    } else {
                        0.0
                    },
                    level_weight: if (level_from..level_to).contains(&i) {
                        1.0
                    } else {
                        0.0
                    },
                    ..IdSample::new(
                        self.x_m[i],
                        self.xd_m_s[i],
                        self.fx_feet_n[i] / mass_kg,
                        self.zmp_m[i],
                        self.z_m[i],
                        self.zdd_m_s2[i],
                        self.omega2_phys[i],
                    )
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MASS_KG: f64 = 70.0;

    fn spec(assist_plate: bool) -> ProcessSpec {
        ProcessSpec {
            mass_kg: MASS_KG,
            filter: FilterSpec {
                order: 2,
                cutoff_hz: 2.0,
                padding: Padding::Seconds(1.0),
            },
            assist_plate,
            valid_start_label: "Valid start".into(),
            valid_start_context: None,
        }
    }

    /// The remembered gains are the computed ones, for every filter and rate asked, also when more
    /// pairs are asked than are kept; distinct filters do not share an entry.
    #[test]
    fn white_noise_gains_remembered_equal_computed() {
        let specs = [
            spec(false).filter,
            FilterSpec {
                order: 4,
                cutoff_hz: 6.0,
                padding: Padding::Scipy,
            },
        ];
        for round in 0..2 {
            for k in 0..GAIN_CACHE_ENTRIES + 3 {
                let rate = 50.0 + 10.0 * k as f64;
                for f in &specs {
                    let computed = f.white_noise_gains_computed(rate).unwrap();
                    assert_eq!(
                        f.white_noise_gains(rate).unwrap().map(f64::to_bits),
                        computed.map(f64::to_bits),
                        "round {round} {rate} Hz {f:?}"
                    );
                }
            }
        }
        let [a, b] = specs.map(|f| f.white_noise_gains(100.0).unwrap()[0]);
        assert!((a - b).abs() > 1e-6 * a, "{a} {b}");
    }

    /// 4 s at 100 Hz (plates at 1 kHz): a lean on the assist plate (50 N) released at 1.0 s, the
    /// feet carrying the body weight until they unload at 3.5 s.
    fn lean_and_catch() -> RawTrial {
        let (n, spf) = (400, 10);
        let na = (n - 1) * spf + 1;
        let t = |i: usize| i as f64 / 1000.0;
        let weight = MASS_KG * GRAVITY_M_S2;
        RawTrial {
            file: "lean.c3d".into(),
            rate_hz: 100.0,
            analog_rate_hz: 1000.0,
            samples_per_frame: spf,
            first_frame: 1,
            x_m: (0..n).map(|i| 0.01 * (i as f64 / 100.0).sin()).collect(),
            z_m: vec![1.0; n],
            zmp_analog_m: vec![0.0; na],
            fz_analog_n: (0..na)
                .map(|i| if t(i) < 3.5 { weight } else { 0.0 })
                .collect(),
            assist_analog_n: (0..na)
                .map(|i| if t(i) < 1.0 { 50.0 } else { 0.0 })
                .collect(),
            fx_feet_analog_n: vec![0.0; na],
            valid_start_event_s: None,
            warnings: vec![],
        }
    }

    #[test]
    fn the_valid_start_is_the_assist_release_and_the_trial_ends_before_the_feet_unload() {
        let p = process_raw(&spec(true), lean_and_catch()).unwrap();
        assert_eq!(p.x_m.len(), 400);
        // The 20 Hz low-passed force settles within a few tens of milliseconds of the release.
        assert!((100..=106).contains(&p.valid_start), "{}", p.valid_start);
        // Unloaded at 3.5 s (the zero-phase 20 Hz low-pass crosses 80 % 8 ms early), less the 0.1 s
        // guard.
        assert!((337..=345).contains(&p.valid_end), "{}", p.valid_end);
        assert!(
            p.warnings.iter().any(|w| w.contains("trimmed at 3.49")),
            "{:?}",
            p.warnings
        );
        // omega^2 = Fz / (m z) = g for a 1 m COM carried by the feet.
        approx::assert_abs_diff_eq!(p.omega2_phys[200], GRAVITY_M_S2, epsilon = 1e-3);
    }

    #[test]
    fn without_a_release_or_an_event_the_whole_recording_is_used_with_a_warning() {
        let mut raw = lean_and_catch();
        raw.assist_analog_n.iter_mut().for_each(|f| *f = 0.0);
        let p = process_raw(&spec(true), raw.clone()).unwrap();
        assert_eq!(p.valid_start, 0);
        assert!(
            p.warnings
                .iter()
                .any(|w| w.contains("no valid start found") && w.contains("\"Valid start\" event"))
        );
        // An event at 1.5 s (frame 151 counted from frame 1) is the valid start then.
        raw.valid_start_event_s = Some(1.5);
        assert_eq!(process_raw(&spec(false), raw).unwrap().valid_start, 150);
    }

    #[test]
    fn too_short_a_trial_is_refused_naming_the_file() {
        let mut raw = lean_and_catch();
        raw.x_m.truncate(5);
        raw.z_m.truncate(5);
        let e = process_raw(&spec(true), raw).unwrap_err();
        assert!(
            matches!(e, ProcessingError::Data { .. })
                && e.to_string().starts_with("lean.c3d: 5 COM frames"),
            "{e}"
        );
    }
}
