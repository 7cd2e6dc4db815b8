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
//! Reading is here, one function per COM source ([`read_raw_trial`] to a [`RawTrial`]); the maths on
//! the arrays (filters, derivatives, valid start, trimming, noise estimates) is
//! [`comzmp_core::processing`], which [`process_raw`] calls with the session's spec.
//! [`process_session`] runs the trials on all cores (rayon).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III; `../shared/notes/science.md` section 4.

use crate::c3d::C3d;
use crate::forceplate::{
    AXIS_NAMES, PlateOptions, common_vertical_axis, net_cop_along, plate_info, plate_loads_along,
};
use crate::session::{Axis, ComSource, Session, Sex, Trial};
use crate::table::read_storage;
use comzmp_core::com::com_from_force;
use comzmp_core::model::GRAVITY_M_S2;
use comzmp_core::segments::{DeLeva, PIG_MARKERS, pig_com};
use comzmp_core::signal::{Padding, butter_filtfilt};

mod raw;
/// The pure maths, in core: the raw and processed trial, the spec, the constants of the guards.
pub use comzmp_core::processing::{
    FILTER_EDGE_S, FilterSpec, LEVEL_GUARD_S, ProcessSpec, ProcessedTrial, ProcessingError,
    RawTrial, ZMP_JUMP_M, noise_sd_from_second_differences,
};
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

impl From<ProcessingError> for ProcessError {
    fn from(e: ProcessingError) -> Self {
        match e {
            ProcessingError::Filter { file, source } => ProcessError::Filter { file, source },
            ProcessingError::Data { file, problem } => ProcessError::Data { file, problem },
        }
    }
}

/// Process a trial's raw signals with the session's settings ([`comzmp_core::processing::process_raw`]:
/// filter, derivatives, valid start, trimming).
pub fn process_raw(session: &Session, raw: RawTrial) -> Result<ProcessedTrial, ProcessError> {
    Ok(comzmp_core::processing::process_raw(
        &session.process_spec(),
        raw,
    )?)
}

/// Process one trial of a session: [`read_raw_trial`], then [`process_raw`].
pub fn process_trial(session: &Session, trial: &Trial) -> Result<ProcessedTrial, ProcessError> {
    process_raw(session, read_raw_trial(session, trial)?)
}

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

/// The per-trial CSV: the series of [`ProcessedTrial::SERIES`] (`time_s,x_m,xd_m_s,xdd_m_s2,z_m,
/// zd_m_s,zdd_m_s2,zmp_m,fz_n,omega2_phys,assist_n,fx_feet_n,zmp_lp20_m`), then `valid` (1 from the
/// valid start to the trim).
pub fn trial_csv(t: &ProcessedTrial) -> String {
    use std::fmt::Write as _;
    let series = ProcessedTrial::SERIES;
    let mut o: String = series.iter().map(|(name, _)| format!("{name},")).collect();
    o.push_str("valid\n");
    let columns: Vec<&Vec<f64>> = series.iter().map(|(_, s)| s(t)).collect();
    for i in 0..t.time_s.len() {
        for c in &columns {
            let _ = write!(o, "{},", c[i]);
        }
        let _ = writeln!(o, "{}", u8::from(i >= t.valid_start && i < t.valid_end));
    }
    o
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
