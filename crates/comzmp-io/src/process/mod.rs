//! From a trial's recording to the COM/ZMP state trajectory (paper section III).
//!
//! For each trial of a [`Session`]: the COM from a named point (lab frame, along the configured lateral
//! and vertical axes, at the point rate); the ZMP as the net COP of the foot plates from their summed
//! wrench ([`crate::forceplate::net_cop_wrench`]: continuous as a foot unloads; the assist plate
//! never counts) at the analog rate; both low-passed with the session's zero-phase Butterworth (same
//! design cutoff, each at its own rate; the ZMP filter is also the anti-alias filter before it is
//! sampled at the point frames), then derivatives by central differences. The vertical force of the
//! feet gives the physical $\omega^2 = F_z/(m z)$ per sample. The assist plate's lateral force on the
//! subject is kept (filtered the same way) so that the plant $m\ddot x = F_{feet} + F_{assist}$ can be
//! used after the release, and the valid start is where that force (20 Hz low-pass, relative to its
//! level after the release) falls, after its peak, below max(0.5 % of body weight, 5 SD of its noise
//! after the release) for good (0.2 s). A threshold of 2 % of body weight fires up to 0.1 s early on
//! pushes that taper off.
//!
//! Where the assist plate shows no release (trials without a lean, or no assist plate), the valid
//! start is a C3D event labelled `Valid start` (any case, any context) if the file has one, else the
//! first frame (with a warning).
//!
//! Filtering runs over the whole recording with about 1 s of odd padding (or scipy's, `[filter]
//! padding = "scipy"`), and trials are cut at the
//! valid start afterwards, so no guard interval is lost to the filter's start transient.
//!
//! COM sources: a named point; an OpenSim `.sto` per trial (interpolated to the C3D's frame times,
//! with the file's own axes); the Plug-in Gait markers with de Leva's tables
//! ([`comzmp_core::segments`]); or zero-point-to-zero-point integration of the horizontal force of
//! the feet and assist plates ([`comzmp_core::com`], refused where the force keeps its sign for more
//! than 1 s, as in falls and leans), with a constant height of 0.55 of the body height.
//!
//! Trimming: after the valid start, the trial ends 0.1 s before the feet carry under 80 % of body
//! weight for 50 ms (the subject is caught, or steps off the plates); the `valid` column and
//! [`ProcessedTrial::valid_end`] mark it.
//!
//! [`process_session`] runs the trials on all cores (rayon).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III; `../shared/notes/science.md` section 4.

use crate::c3d::C3d;
use crate::forceplate::{
    AXIS_NAMES, PlateOptions, common_vertical_axis, net_cop_wrench, plate_info, plate_signals,
};
use crate::session::{Axis, ComSource, Session, Sex, Trial};
use crate::table::read_storage;
use comzmp_core::com::com_from_force;
use comzmp_core::identify::{IdSample, IdTrial};
use comzmp_core::model::GRAVITY_M_S2;
use comzmp_core::protocol::Motion;
use comzmp_core::segments::{DeLeva, PIG_MARKERS, pig_com};
use comzmp_core::signal::{Padding, butter_filtfilt, derivative};

mod raw;
pub use raw::*;

/// Errors processing a trial; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// Reading failed.
    #[error(transparent)]
    C3d(#[from] crate::c3d::C3dError),
    /// A plate problem.
    #[error(transparent)]
    Plate(#[from] crate::forceplate::PlateError),
    /// Filter design failed.
    #[error("{file}: {source}")]
    Filter {
        /// File.
        file: String,
        /// Cause.
        source: comzmp_core::signal::FilterError,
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

impl ProcessedTrial {
    /// The valid start (s).
    pub fn valid_start_s(&self) -> f64 {
        self.valid_start as f64 / self.rate_hz
    }
}

/// Process one trial of a session: [`read_raw_trial`], then [`process_raw`].
pub fn process_trial(session: &Session, trial: &Trial) -> Result<ProcessedTrial, ProcessError> {
    process_raw(session, read_raw_trial(session, trial)?)
}

/// Process a trial's raw signals (filter, derivatives, valid start, trimming).
pub fn process_raw(session: &Session, raw: RawTrial) -> Result<ProcessedTrial, ProcessError> {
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
    let data = |problem: String| ProcessError::Data {
        file: file.clone(),
        problem,
    };
    let filt = |v: &[f64], fs: f64| session_filter(session, &file, v, fs);
    let n = x.len();
    if n < 10 || n_analog < (n - 1) * spf + 1 {
        return Err(data(format!(
            "{n} COM frames and {n_analog} analog samples: too short, or the plates do not cover the frames"
        )));
    }
    let at_frames = |v: Vec<f64>| -> Vec<f64> { (0..n).map(|f| v[f * spf]).collect() };
    let state_noise_var = {
        let sd = noise_sd_from_second_differences(&x);
        let [g0, g1] = white_noise_gains(session, &file, rate)?;
        [sd * sd * g0, sd * sd * g1]
    };
    let xf = filt(&x, rate)?;
    let zf = filt(&z, rate)?;
    let zmp = at_frames(filt(&zmp_a, analog_rate)?);
    let fz = at_frames(filt(&fz_a, analog_rate)?);
    let assist = at_frames(filt(&assist_a, analog_rate)?);
    let fx_feet = at_frames(filt(&fx_feet_a, analog_rate)?);
    let dt = 1.0 / rate;
    let xd = derivative(&xf, dt);
    let xdd = derivative(&xd, dt);
    let zd = derivative(&zf, dt);
    let zdd = derivative(&zd, dt);
    let omega2: Vec<f64> = fz
        .iter()
        .zip(&zf)
        .map(|(f, h)| f / (session.mass_kg * h))
        .collect();
    let lp20 = |v: &[f64]| {
        butter_filtfilt(
            v,
            2,
            20.0_f64.min(0.4 * analog_rate),
            analog_rate,
            Padding::Seconds(0.2),
        )
        .map_err(|source| ProcessError::Filter {
            file: file.clone(),
            source,
        })
    };
    let zmp_lp20 = if analog_rate > 40.0 {
        at_frames(lp20(&zmp_a)?)
    } else {
        zmp.clone()
    };
    let from_plate = if session.assist.is_some() && analog_rate > 40.0 {
        assist_release(&lp20(&assist_a)?, session.mass_kg, analog_rate)
            .map(|found| (found / spf + usize::from(found % spf != 0)).min(n - 1))
    } else {
        None
    };
    let from_event = valid_start_event_s.map(|time_s| {
        let frame = (time_s * rate).round() - (f64::from(first_frame) - 1.0);
        frame.clamp(0.0, (n - 1) as f64) as usize
    });
    let valid_start = from_plate.or(from_event).unwrap_or(0);
    if from_plate.is_none() && from_event.is_none() {
        warnings.push(format!(
            "no valid start found (no assist-plate release, no {:?} event{}): the whole recording is used; set [events] valid_start to the label your system writes",
            session.valid_start_event.label,
            session
                .valid_start_event
                .context
                .as_ref()
                .map_or(String::new(), |c| format!(" in context {c:?}"))
        ));
    }
    // Trimming: the trial ends where the feet stop carrying the body (caught by a spotter or a
    // harness, or a step off the plates), less a guard for the filter's smear. One unloaded foot is
    // not a step: with the ZMP at an edge of the support the other foot carries everything.
    let weight = session.mass_kg * GRAVITY_M_S2;
    let mut valid_end = n;
    if analog_rate > 40.0 {
        let fz_lp = lp20(&fz_a)?;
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
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(f64::total_cmp);
    1.4826 * d[d.len() / 2] / 6.0f64.sqrt()
}

/// White-noise power gains of the session filter at `rate` Hz, for the filtered signal and its
/// central-difference derivative: sums of squares of their impulse responses.
fn white_noise_gains(session: &Session, file: &str, rate: f64) -> Result<[f64; 2], ProcessError> {
    let n = ((8.0 / session.cutoff_hz) * rate).round().max(64.0) as usize;
    let mut imp = vec![0.0; 2 * n + 1];
    imp[n] = 1.0;
    let h = session_filter(session, file, &imp, rate)?;
    let dh = derivative(&h, 1.0 / rate);
    Ok([
        h.iter().map(|v| v * v).sum(),
        dh.iter().map(|v| v * v).sum(),
    ])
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
    let mut med: Vec<f64> = tail.to_vec();
    med.sort_by(f64::total_cmp);
    let m = med[med.len() / 2];
    let mut dev: Vec<f64> = tail.iter().map(|v| (v - m).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let sd = 1.4826 * dev[dev.len() / 2];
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

/// Process every trial of a session on all cores; `progress` is called once per finished trial.
/// Results keep the manifest's order.
pub fn process_session(
    session: &Session,
    progress: &(dyn Fn() + Sync),
) -> Vec<Result<ProcessedTrial, ProcessError>> {
    use rayon::prelude::*;
    session
        .trials
        .par_iter()
        .map(|t| {
            let r = process_trial(session, t);
            progress();
            r
        })
        .collect()
}

/// The per-trial CSV: `time_s,x_m,xd_m_s,xdd_m_s2,z_m,zd_m_s,zdd_m_s2,zmp_m,fz_n,omega2_phys,
/// assist_n,fx_feet_n,zmp_lp20_m,valid` (valid = 1 from the valid start to the trim).
pub fn trial_csv(t: &ProcessedTrial) -> String {
    use std::fmt::Write as _;
    let mut o = String::from(
        "time_s,x_m,xd_m_s,xdd_m_s2,z_m,zd_m_s,zdd_m_s2,zmp_m,fz_n,omega2_phys,assist_n,fx_feet_n,zmp_lp20_m,valid\n",
    );
    for i in 0..t.time_s.len() {
        let _ = writeln!(
            o,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            t.time_s[i],
            t.x_m[i],
            t.xd_m_s[i],
            t.xdd_m_s2[i],
            t.z_m[i],
            t.zd_m_s[i],
            t.zdd_m_s2[i],
            t.zmp_m[i],
            t.fz_n[i],
            t.omega2_phys[i],
            t.assist_n[i],
            t.fx_feet_n[i],
            t.zmp_lp20_m[i],
            u8::from(i >= t.valid_start && i < t.valid_end)
        );
    }
    o
}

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

    fn session(height: &str) -> Session {
        let text = format!(
            "[subject]\nmass_kg = 70.0\n{height}\n[plates]\nfeet = [1, 2]\n[[trial]]\nfile = \"t.c3d\"\nmotion = \"quiet\"\n"
        );
        Session::parse(&text, std::path::Path::new("/nonexistent/session.toml")).expect("session")
    }

    #[test]
    fn a_com_at_the_floor_or_away_from_the_feet_is_flagged() {
        let n = 100;
        let zmp = vec![0.0; n * 10];
        let mut w = Vec::new();
        // Standing: 1.0 m high (0.55 of 1.81 m), 5 mm from the COP.
        com_plausibility(
            &session("height_m = 1.81"),
            &vec![0.005; n],
            &vec![1.0; n],
            &zmp,
            10,
            &mut w,
        );
        assert!(w.is_empty(), "{w:?}");
        // The trial: 0.42 m high and 22 cm from the COP.
        com_plausibility(
            &session("height_m = 1.81"),
            &vec![0.22; n],
            &vec![0.42; n],
            &zmp,
            10,
            &mut w,
        );
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("0.42 m") && w[1].contains("220 mm"), "{w:?}");
        // Without a body height, only a gross error is flagged.
        let mut w = Vec::new();
        com_plausibility(&session(""), &vec![0.0; n], &vec![0.3; n], &zmp, 10, &mut w);
        assert_eq!(w.len(), 1, "{w:?}");
    }
}
