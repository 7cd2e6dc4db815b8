//! From a trial's recording to the COM/ZMP state trajectory (paper section III).
//!
//! For each trial of a [`Session`]: the COM from a named point (lab frame, along the configured lateral
//! and vertical axes, at the point rate); the ZMP as the net COP of the foot plates (the assist plate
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
//! Filtering runs over the whole recording with about 1 s of odd padding, and trials are cut at the
//! valid start afterwards, so no guard interval is lost to the filter's start transient.
//!
//! Not yet here: COM by force integration or from segments, trimming of falls, parallel processing.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III; `../shared/notes/science.md` section 4.

use crate::c3d::C3d;
use crate::forceplate::{PlateOptions, net_cop, plate_info, plate_signals};
use crate::session::{ComSource, Session, Trial};
use comzmp_core::model::GRAVITY_M_S2;
use comzmp_core::signal::{Padding, butter_filtfilt, derivative};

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
    /// Vertical force of the feet (N).
    pub fz_n: Vec<f64>,
    /// Physical $\omega^2 = F_z/(m z)$ (1/s²).
    pub omega2_phys: Vec<f64>,
    /// Lateral force of the assist plate on the subject (N), 0 without an assist plate.
    pub assist_n: Vec<f64>,
    /// Index of the valid start.
    pub valid_start: usize,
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

/// Fill NaN gaps by linear interpolation (ends by the nearest value); returns the number filled.
fn fill_gaps(v: &mut [f64]) -> usize {
    let n = v.len();
    let mut filled = 0;
    let mut i = 0;
    while i < n {
        if v[i].is_finite() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && !v[i].is_finite() {
            i += 1;
        }
        let left = (start > 0).then(|| v[start - 1]);
        let right = (i < n).then(|| v[i]);
        for (k, slot) in v[start..i].iter_mut().enumerate() {
            *slot = match (left, right) {
                (Some(a), Some(b)) => a + (b - a) * (k + 1) as f64 / (i - start + 1) as f64,
                (Some(a), None) => a,
                (None, Some(b)) => b,
                (None, None) => 0.0,
            };
        }
        filled += i - start;
    }
    filled
}

/// Process one trial of a session.
pub fn process_trial(session: &Session, trial: &Trial) -> Result<ProcessedTrial, ProcessError> {
    let file = trial.file.display().to_string();
    let data = |problem: String| ProcessError::Data {
        file: file.clone(),
        problem,
    };
    let c = C3d::from_path(&trial.file)?;
    let ComSource::Point(name) = &session.com else {
        return Err(data(
            "only [com] source = \"point\" is processed so far; force integration and segments are not implemented yet".into(),
        ));
    };
    if session.vertical.index != 2 {
        return Err(data(
            "force plates need a Z-up lab: set [lab] vertical_axis = \"z\"".into(),
        ));
    }
    let p = c.points.find(name).ok_or_else(|| {
        let names: Vec<&str> = c
            .points
            .info
            .iter()
            .take(20)
            .map(|p| p.label.as_str())
            .collect();
        data(format!(
            "no point named {name:?} for the COM; the file has {} (set [com] point)",
            names.join(", ")
        ))
    })?;
    let rate = c.points.rate_hz;
    let spf = c.analog.samples_per_frame.max(1);
    let traj = c.points.trajectory(p);
    let lat = session.lateral;
    let mut x: Vec<f64> = traj.iter().map(|q| lat.sign * q[lat.index]).collect();
    let mut z: Vec<f64> = traj.iter().map(|q| session.vertical.sign * q[2]).collect();
    let mut warnings = Vec::new();
    let gaps = fill_gaps(&mut x) + fill_gaps(&mut z);
    if gaps > 0 {
        warnings.push(format!(
            "{gaps} missing COM samples filled by interpolation"
        ));
    }
    let opts = PlateOptions::default();
    let feet: Vec<_> = session
        .feet
        .iter()
        .map(|&k| Ok(plate_signals(&c, &plate_info(&c, k, &file)?, &opts)))
        .collect::<Result<_, ProcessError>>()?;
    let refs: Vec<_> = feet.iter().collect();
    let mut zmp_a: Vec<f64> = net_cop(&refs)
        .iter()
        .map(|q| lat.sign * q[lat.index])
        .collect();
    let unloaded = fill_gaps(&mut zmp_a);
    if unloaded > 0 {
        warnings.push(format!(
            "{unloaded} analog samples with no loaded foot plate: ZMP interpolated there"
        ));
    }
    let fz_a: Vec<f64> = (0..zmp_a.len())
        .map(|i| feet.iter().map(|s| s.force_n[i][2]).sum())
        .collect();
    let assist_a: Vec<f64> = match session.assist {
        Some(k) => {
            let s = plate_signals(&c, &plate_info(&c, k, &file)?, &opts);
            s.force_n.iter().map(|f| lat.sign * f[lat.index]).collect()
        }
        None => vec![0.0; zmp_a.len()],
    };
    let analog_rate = c.analog.rate_hz;
    let filt = |v: &[f64], fs: f64| {
        butter_filtfilt(
            v,
            session.filter_order,
            session.cutoff_hz,
            fs,
            Padding::Seconds(1.0),
        )
        .map_err(|source| ProcessError::Filter {
            file: file.clone(),
            source,
        })
    };
    let n = x.len();
    if n < 10 || zmp_a.len() < (n - 1) * spf + 1 {
        return Err(data(format!(
            "{n} COM frames and {} analog samples: too short, or the plates do not cover the frames",
            zmp_a.len()
        )));
    }
    let at_frames = |v: Vec<f64>| -> Vec<f64> { (0..n).map(|f| v[f * spf]).collect() };
    let xf = filt(&x, rate)?;
    let zf = filt(&z, rate)?;
    let zmp = at_frames(filt(&zmp_a, analog_rate)?);
    let fz = at_frames(filt(&fz_a, analog_rate)?);
    let assist = at_frames(filt(&assist_a, analog_rate)?);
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
    // Valid start: after the last sample where the assist force (20 Hz low-pass) exceeds the threshold.
    let valid_start = if session.assist.is_some() && analog_rate > 40.0 {
        let lp = butter_filtfilt(&assist_a, 2, 20.0, analog_rate, Padding::Seconds(0.2)).map_err(
            |source| ProcessError::Filter {
                file: file.clone(),
                source,
            },
        )?;
        // Noise SD of the low-passed signal's last fifth (after the release), by the median absolute
        // deviation.
        let tail = &lp[lp.len() * 4 / 5..];
        let mut med: Vec<f64> = tail.to_vec();
        med.sort_by(f64::total_cmp);
        let m = med[med.len() / 2];
        let mut dev: Vec<f64> = tail.iter().map(|v| (v - m).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let sd = 1.4826 * dev[dev.len() / 2];
        let threshold = (0.005 * session.mass_kg * GRAVITY_M_S2).max(5.0 * sd);
        // From the largest assist force on, the first sample after which the force stays below the
        // threshold for 0.2 s (a noise spike at the end of the recording does not move it).
        let dev: Vec<f64> = lp.iter().map(|v| (v - m).abs()).collect();
        let peak = dev
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .unwrap_or(0);
        if dev[peak] <= threshold {
            0
        } else {
            let hold = ((0.2 * analog_rate) as usize).max(1);
            let mut quiet_since = None;
            let mut found = dev.len();
            for (i, d) in dev.iter().enumerate().skip(peak) {
                if *d > threshold {
                    quiet_since = None;
                } else if quiet_since.is_none() {
                    quiet_since = Some(i);
                }
                if let Some(q) = quiet_since {
                    if i + 1 - q >= hold {
                        found = q;
                        break;
                    }
                }
            }
            if found == dev.len() {
                found = quiet_since.unwrap_or(dev.len() - 1);
            }
            (found / spf + usize::from(found % spf != 0)).min(n - 1)
        }
    } else {
        0
    };
    Ok(ProcessedTrial {
        time_s: (0..n).map(|i| i as f64 * dt).collect(),
        x_m: xf,
        xd_m_s: xd,
        xdd_m_s2: xdd,
        z_m: zf,
        zd_m_s: zd,
        zdd_m_s2: zdd,
        zmp_m: zmp,
        fz_n: fz,
        omega2_phys: omega2,
        assist_n: assist,
        valid_start,
        rate_hz: rate,
        warnings,
    })
}

/// The per-trial CSV: `time_s,x_m,xd_m_s,xdd_m_s2,z_m,zd_m_s,zdd_m_s2,zmp_m,fz_n,omega2_phys,
/// assist_n,valid` (valid = 1 from the valid start on).
pub fn trial_csv(t: &ProcessedTrial) -> String {
    use std::fmt::Write as _;
    let mut o = String::from(
        "time_s,x_m,xd_m_s,xdd_m_s2,z_m,zd_m_s,zdd_m_s2,zmp_m,fz_n,omega2_phys,assist_n,valid\n",
    );
    for i in 0..t.time_s.len() {
        let _ = writeln!(
            o,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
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
            u8::from(i >= t.valid_start)
        );
    }
    o
}
