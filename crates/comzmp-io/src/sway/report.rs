//! The sway report of a trajectory: the COM by force integration, the extrapolated COM and the
//! margins of stability ([`sway_report`]), a session's trials ([`session_sway`]), and the outputs
//! (JSON, the text table, the per-sample series).

use super::*;
use crate::process::{
    COM_HEIGHT_PER_BODY_HEIGHT, FORCE_INTEGRATION_MAX_FORCE_PER_WEIGHT, FORCE_INTEGRATION_MAX_GAP_S,
};
use comzmp_core::com::com_from_force;
use comzmp_core::model::GRAVITY_M_S2;
use comzmp_core::signal::{Padding, butter_filtfilt};
use comzmp_core::sway::{
    AxisMeasures, MarginOfStability, SwayError, SwayMeasures, SwayOptions, extrapolated_com,
    margin_of_stability, prepare, prepared_measures,
};
use serde_json::{Value, json};

/// The COM of a trajectory by force integration.
#[derive(Debug, Clone, PartialEq)]
pub struct ComTrajectory {
    /// Medio-lateral COM (m).
    pub ml_m: Vec<f64>,
    /// Antero-posterior COM (m).
    pub ap_m: Vec<f64>,
    /// The body mass used: the mean vertical load over g (kg).
    pub mass_kg: f64,
}

/// How the COM of a quiet-standing trajectory is found, in words (for the outputs).
pub const COM_METHOD: &str = "force integration (Zatsiorsky and King 1998): the horizontal ground reaction, low-passed at 10 Hz and less its mean (a constant offset is no force on the COM), integrated twice between the zeros where the COM lies above the COP; body mass from the mean vertical load";

/// The COM of `tr` by force integration ([`COM_METHOD`]); `Err` says why not (no forces, not
/// quiet standing, a COP that is not defined throughout).
pub fn com_by_force_integration(tr: &Trajectory) -> Result<ComTrajectory, String> {
    let f = tr.forces.as_ref().ok_or_else(|| {
        "the recording gives no ground reaction with these COP columns (a C3D file's plates, or the BDS and PDS layouts, do)".to_string()
    })?;
    let n = tr.ml_m.len();
    if tr.ml_m.iter().chain(&tr.ap_m).any(|v| !v.is_finite()) {
        return Err("the COP is not defined throughout the recording (an unloaded plate): force integration needs it everywhere".into());
    }
    let weight_n = f.vertical_n.iter().sum::<f64>() / n.max(1) as f64;
    if !(weight_n.is_finite() && weight_n > 0.0) {
        return Err("no vertical load: the plates carry nobody".into());
    }
    let mass_kg = weight_n / GRAVITY_M_S2;
    let axis = |force: &[f64], cop: &[f64], name: &str| -> Result<Vec<f64>, String> {
        let lp = butter_filtfilt(
            force,
            2,
            10.0_f64.min(0.4 * tr.rate_hz),
            tr.rate_hz,
            Padding::Seconds(1.0),
        )
        .map_err(|e| e.to_string())?;
        let mean = lp.iter().sum::<f64>() / lp.len().max(1) as f64;
        let lp: Vec<f64> = lp.iter().map(|v| v - mean).collect();
        let peak = lp.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if peak > FORCE_INTEGRATION_MAX_FORCE_PER_WEIGHT * weight_n {
            return Err(format!(
                "the {name} force reaches {:.1} % of body weight: force integration assumes quiet standing (under {:.0} %)",
                100.0 * peak / weight_n,
                100.0 * FORCE_INTEGRATION_MAX_FORCE_PER_WEIGHT
            ));
        }
        com_from_force(
            &lp,
            cop,
            mass_kg,
            1.0 / tr.rate_hz,
            FORCE_INTEGRATION_MAX_GAP_S,
        )
        .map_err(|e| format!("{name}: {e}"))
    };
    Ok(ComTrajectory {
        ml_m: axis(&f.ml_n, &tr.ml_m, "medio-lateral")?,
        ap_m: axis(&f.ap_n, &tr.ap_m, "antero-posterior")?,
        mass_kg,
    })
}

/// Where the margin of stability is taken.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MarginSettings {
    /// The inverted pendulum's length: the COM height (m); `None` takes
    /// [`COM_HEIGHT_PER_BODY_HEIGHT`] of `body_height_m`.
    pub com_height_m: Option<f64>,
    /// The body height (m).
    pub body_height_m: Option<f64>,
    /// The support's medio-lateral edges (m, the COP's frame).
    pub support_ml_m: Option<[f64; 2]>,
    /// The support's antero-posterior edges (m, the COP's frame).
    pub support_ap_m: Option<[f64; 2]>,
    /// Margins under this count as time below (m).
    pub threshold_m: f64,
}

/// The COM part of a sway report: its measures, extrapolated COM and margins, or why not.
#[derive(Debug, Clone, PartialEq)]
pub struct ComReport {
    /// The COM (whole recording).
    pub com: ComTrajectory,
    /// Its sway measures (the same processing as the COP's).
    pub measures: SwayMeasures,
    /// The pendulum length used for the extrapolated COM (m), or why there is none.
    pub com_height_m: Result<f64, String>,
    /// The COM in the window, as measured (medio-lateral, antero-posterior; m).
    pub window_m: [Vec<f64>; 2],
    /// The extrapolated COM in the window (medio-lateral, antero-posterior; m), where the height
    /// is known.
    pub xcom_m: Option<[Vec<f64>; 2]>,
    /// The margins of stability along each axis (medio-lateral, antero-posterior), or why not.
    pub margins: [Result<MarginOfStability, String>; 2],
}

/// Every output of `comzmp sway` for one trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct SwayReport {
    /// The COP's measures.
    pub cop: SwayMeasures,
    /// The COP in the window, as measured (medio-lateral, antero-posterior; m).
    pub cop_window_m: [Vec<f64>; 2],
    /// The COM's, or why there is none.
    pub com: Result<ComReport, String>,
}

/// The sway report of `tr`: the COP's measures, and the COM's with the extrapolated COM and the
/// margins of stability where the recording and `margin` allow.
pub fn sway_report(
    tr: &Trajectory,
    opts: &SwayOptions,
    margin: &MarginSettings,
) -> Result<SwayReport, SwayError> {
    let cop_window_m = prepare(&tr.ml_m, &tr.ap_m, tr.rate_hz, opts)?;
    let cop = prepared_measures(&cop_window_m[0], &cop_window_m[1], tr.rate_hz, opts)?;
    let com = com_by_force_integration(tr).and_then(|com| {
        let window_m = prepare(&com.ml_m, &com.ap_m, tr.rate_hz, opts)
            .map_err(|e| format!("the COM: {e}"))?;
        let measures = prepared_measures(&window_m[0], &window_m[1], tr.rate_hz, opts)
            .map_err(|e| format!("the COM's measures: {e}"))?;
        let com_height_m = match (margin.com_height_m, margin.body_height_m) {
            (Some(h), _) if h.is_finite() && h > 0.0 => Ok(h),
            (Some(h), _) => Err(format!("COM height {h} m: it must be a positive length")),
            (None, Some(b)) if b.is_finite() && b > 0.0 => Ok(COM_HEIGHT_PER_BODY_HEIGHT * b),
            (None, Some(b)) => Err(format!("body height {b} m: it must be a positive length")),
            (None, None) => Err(
                "no pendulum length: give --com-height-m (or --height-m, the COM taken at 0.55 of it)"
                    .into(),
            ),
        };
        let xcom_m = com_height_m.as_ref().ok().map(|&h| {
            [
                extrapolated_com(&window_m[0], tr.rate_hz, h),
                extrapolated_com(&window_m[1], tr.rate_hz, h),
            ]
        });
        let margins = [(margin.support_ml_m, 0, "--support-ml"), (margin.support_ap_m, 1, "--support-ap")]
            .map(|(edges, k, flag)| match (&xcom_m, edges, &com_height_m) {
                (_, _, Err(why)) => Err(why.clone()),
                (_, None, _) => Err(format!("no support edges: give {flag} LOWER,UPPER (m, the COP's frame)")),
                (Some(x), Some(e), _) => margin_of_stability(&x[k], tr.rate_hz, e, margin.threshold_m)
                    .map_err(|e| e.to_string()),
                (None, Some(_), _) => Err("no extrapolated COM".into()),
            });
        Ok(ComReport {
            com,
            measures,
            com_height_m,
            window_m,
            xcom_m,
            margins,
        })
    });
    Ok(SwayReport {
        cop,
        cop_window_m,
        com,
    })
}

/// One trajectory's measures as a JSON object: SI values with the unit in each key, per axis with
/// `_ml`/`_ap`.
pub fn measures_json(m: &SwayMeasures) -> Value {
    let axis = |a: &AxisMeasures, s: &str| {
        json!({
            format!("range_{s}_m"): a.range_m,
            format!("rms_{s}_m"): a.rms_m,
            format!("path_length_{s}_m"): a.path_length_m,
            format!("mean_velocity_{s}_m_s"): a.mean_velocity_m_s,
            format!("total_power_{s}_m2"): a.spectrum.total_power_m2,
            format!("f50_{s}_hz"): a.spectrum.f50_hz,
            format!("f95_{s}_hz"): a.spectrum.f95_hz,
            format!("centroid_frequency_{s}_hz"): a.spectrum.centroid_hz,
            format!("frequency_dispersion_{s}"): a.spectrum.dispersion,
        })
    };
    let mut measures = json!({
        "samples": m.samples,
        "duration_s": m.duration_s,
        "path_length_m": m.plane.path_length_m,
        "mean_velocity_m_s": m.plane.mean_velocity_m_s,
        "mean_distance_m": m.plane.mean_distance_m,
        "rms_distance_m": m.plane.rms_distance_m,
        "ellipse95_area_m2": m.plane.ellipse95.area_m2,
        "ellipse95_semi_major_m": m.plane.ellipse95.semi_major_m,
        "ellipse95_semi_minor_m": m.plane.ellipse95.semi_minor_m,
        "ellipse95_angle_rad": m.plane.ellipse95.angle_rad,
        "sway_area_per_s_m2_s": m.plane.sway_area_per_s_m2_s,
        "spectral_resolution_hz": m.ml.spectrum.resolution_hz,
    });
    for (a, s) in [(&m.ml, "ml"), (&m.ap, "ap")] {
        if let (Some(out), Value::Object(add)) = (measures.as_object_mut(), axis(a, s)) {
            out.extend(add);
        }
    }
    measures
}

fn not_estimated(reason: &str) -> Value {
    json!({ "status": "not_estimated", "reason": reason })
}

fn margin_json(m: &Result<MarginOfStability, String>) -> Value {
    match m {
        Err(why) => not_estimated(why),
        Ok(m) => json!({
            "status": "estimated",
            "lower_edge_m": m.lower.edge_m,
            "upper_edge_m": m.upper.edge_m,
            "min_to_lower_m": m.lower.min_m,
            "min_to_lower_at_s": m.lower.at_s,
            "time_below_threshold_lower_s": m.lower.time_below_s,
            "min_to_upper_m": m.upper.min_m,
            "min_to_upper_at_s": m.upper.at_s,
            "time_below_threshold_upper_s": m.upper.time_below_s,
            "min_m": m.lower.min_m.min(m.upper.min_m),
        }),
    }
}

/// The report as JSON: the COP's measures ([`measures_json`]), the COM's (with how it was found)
/// and the margins of stability, each with `status` and `reason` where it is not estimated, and
/// the settings and the trajectory's source.
pub fn sway_json(
    file: &str,
    tr: &Trajectory,
    r: &SwayReport,
    opts: &SwayOptions,
    margin: &MarginSettings,
) -> Value {
    let (com, mos) = match &r.com {
        Err(why) => (not_estimated(why), not_estimated(&format!("no COM: {why}"))),
        Ok(c) => (
            json!({
                "status": "estimated",
                "method": COM_METHOD,
                "mass_kg": c.com.mass_kg,
                "measures": measures_json(&c.measures),
            }),
            json!({
                "definition": "Hof et al. 2005: the extrapolated COM x + v / sqrt(g / l) against each support edge, positive inside",
                "com_height_m": c.com_height_m.as_ref().ok(),
                "threshold_m": margin.threshold_m,
                "ml": margin_json(&c.margins[0]),
                "ap": margin_json(&c.margins[1]),
            }),
        ),
    };
    json!({
        "comzmp_version": env!("CARGO_PKG_VERSION"),
        "file": file,
        "signal": "cop",
        "source": tr.source,
        "rate_hz": tr.rate_hz,
        "settings": {
            "cutoff_hz": opts.cutoff_hz,
            "filter": if opts.cutoff_hz > 0.0 {
                format!("Butterworth order {} at {} Hz, forwards and backwards (zero phase), scipy's odd padding", opts.filter_order, opts.cutoff_hz)
            } else {
                "none (raw)".to_string()
            },
            "window_s": opts.window_s,
            "welch_segment_s": opts.segment_s,
            "welch": "periodic Hann window, 50 % overlap, each segment's mean removed, one-sided density",
            "spectrum_max_hz": opts.spectrum_max_hz,
            "ellipse": "95 % prediction ellipse: chi-square 2 dof (5.9915) times the sample covariance",
        },
        "measures": measures_json(&r.cop),
        "com": com,
        "margin_of_stability": mos,
    })
}

/// One trial of a session's sway: its report, or why it has none.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSway {
    /// The trial (its index in the manifest).
    pub trial: usize,
    /// The trajectory and its report, or the error's message (naming the file).
    pub result: Result<(Trajectory, SwayReport), String>,
}

/// The sway of every trial of `session` (on all cores, in the manifest's order): a trial that
/// cannot give a report is one with its message, the others go on. The margin's body height is
/// the session's where `margin` gives none.
pub fn session_sway(
    session: &crate::session::Session,
    opts: &SwayOptions,
    margin: &MarginSettings,
) -> Vec<TrialSway> {
    use rayon::prelude::*;
    let mut margin = *margin;
    margin.body_height_m = margin.body_height_m.or(session.height_m);
    session
        .trials
        .par_iter()
        .enumerate()
        .map(|(k, trial)| TrialSway {
            trial: k,
            result: trial_trajectory(session, trial)
                .map_err(|e| error_text(&e))
                .and_then(|tr| {
                    let r = sway_report(&tr, opts, &margin)
                        .map_err(|e| format!("{}: {}", trial.file.display(), error_text(&e)))?;
                    Ok((tr, r))
                }),
        })
        .collect()
}

/// A session's sway as JSON: per trial its file, motion, condition and `status` (`measured`, with
/// the [`sway_json`] report, or `failed`, with the error).
pub fn session_sway_json(
    session: &crate::session::Session,
    trials: &[TrialSway],
    opts: &SwayOptions,
    margin: &MarginSettings,
) -> String {
    let mut margin = *margin;
    margin.body_height_m = margin.body_height_m.or(session.height_m);
    let entries: Vec<Value> = trials
        .iter()
        .map(|t| {
            let trial = &session.trials[t.trial];
            let mut e = json!({
                "file": trial.file_text,
                "motion": trial.motion.label(),
                "condition": trial.condition,
            });
            if let Some(o) = e.as_object_mut() {
                match &t.result {
                    Ok((tr, r)) => {
                        o.insert("status".into(), "measured".into());
                        let name = trial.file.display().to_string();
                        o.insert("report".into(), sway_json(&name, tr, r, opts, &margin));
                    }
                    Err(message) => {
                        o.insert("status".into(), "failed".into());
                        o.insert("error".into(), message.clone().into());
                    }
                }
            }
            e
        })
        .collect();
    let v = json!({
        "comzmp_version": env!("CARGO_PKG_VERSION"),
        "session": session.path.display().to_string(),
        "trials": entries,
    });
    serde_json::to_string_pretty(&v).unwrap_or_else(|_| v.to_string())
}

/// [`sway_json`], pretty-printed.
pub fn sway_json_string(
    file: &str,
    tr: &Trajectory,
    r: &SwayReport,
    opts: &SwayOptions,
    margin: &MarginSettings,
) -> String {
    let v = sway_json(file, tr, r, opts, margin);
    serde_json::to_string_pretty(&v).unwrap_or_else(|_| v.to_string())
}

/// The window's series as CSV: time (s from the window's start), the COP, and where estimated the
/// COM, the extrapolated COM and the margins of stability to each edge (m; empty fields where not
/// estimated).
pub fn sway_series_csv(r: &SwayReport, rate_hz: f64) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "time_s,cop_ml_m,cop_ap_m,com_ml_m,com_ap_m,xcom_ml_m,xcom_ap_m,mos_ml_lower_m,mos_ml_upper_m,mos_ap_lower_m,mos_ap_upper_m\n",
    );
    let com = r.com.as_ref().ok();
    let field = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for i in 0..r.cop_window_m[0].len() {
        let c = |k: usize| com.map(|c| c.window_m[k][i]);
        let x = |k: usize| com.and_then(|c| c.xcom_m.as_ref()).map(|x| x[k][i]);
        let m = |k: usize, e: usize| {
            com.and_then(|c| c.margins[k].as_ref().ok())
                .map(|m| m.per_sample_m[i][e])
        };
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            i as f64 / rate_hz,
            r.cop_window_m[0][i],
            r.cop_window_m[1][i],
            field(c(0)),
            field(c(1)),
            field(x(0)),
            field(x(1)),
            field(m(0, 0)),
            field(m(0, 1)),
            field(m(1, 0)),
            field(m(1, 1)),
        );
    }
    s
}

/// The measures as a plain-text table (mm and mm/s for reading; the JSON is SI).
pub fn sway_table(file: &str, tr: &Trajectory, r: &SwayReport) -> String {
    use std::fmt::Write as _;
    let m = &r.cop;
    let mut s = String::new();
    let _ = writeln!(s, "file        {file}");
    let _ = writeln!(s, "signal      COP: {}", tr.source);
    let _ = writeln!(
        s,
        "window      {} samples, {:.2} s at {:.3} Hz",
        m.samples, m.duration_s, tr.rate_hz
    );
    let _ = writeln!(s, "\n{:<28}{:>12}{:>12}", "per axis", "ML", "AP");
    let row = |s: &mut String, name: &str, f: &dyn Fn(&AxisMeasures) -> f64| {
        let _ = writeln!(s, "{name:<28}{:>12.4}{:>12.4}", f(&m.ml), f(&m.ap));
    };
    row(&mut s, "range (mm)", &|a| 1e3 * a.range_m);
    row(&mut s, "RMS (mm)", &|a| 1e3 * a.rms_m);
    row(&mut s, "path length (mm)", &|a| 1e3 * a.path_length_m);
    row(&mut s, "mean velocity (mm/s)", &|a| {
        1e3 * a.mean_velocity_m_s
    });
    row(&mut s, "total power (mm^2)", &|a| {
        1e6 * a.spectrum.total_power_m2
    });
    row(&mut s, "F50 (Hz)", &|a| a.spectrum.f50_hz);
    row(&mut s, "F95 (Hz)", &|a| a.spectrum.f95_hz);
    row(&mut s, "centroid frequency (Hz)", &|a| {
        a.spectrum.centroid_hz
    });
    row(&mut s, "frequency dispersion", &|a| a.spectrum.dispersion);
    let p = &m.plane;
    let _ = writeln!(s, "\nin the plane");
    for (name, v) in [
        ("path length (mm)", 1e3 * p.path_length_m),
        ("mean velocity (mm/s)", 1e3 * p.mean_velocity_m_s),
        ("mean distance (mm)", 1e3 * p.mean_distance_m),
        ("RMS distance (mm)", 1e3 * p.rms_distance_m),
        ("95% ellipse area (mm^2)", 1e6 * p.ellipse95.area_m2),
        (
            "95% ellipse angle (deg)",
            p.ellipse95.angle_rad.to_degrees(),
        ),
        ("sway area (mm^2/s)", 1e6 * p.sway_area_per_s_m2_s),
    ] {
        let _ = writeln!(s, "{name:<28}{v:>12.4}");
    }
    match &r.com {
        Err(why) => {
            let _ = writeln!(s, "\nCOM         not estimated: {why}");
        }
        Ok(c) => {
            let _ = writeln!(
                s,
                "\nCOM         by force integration (mass {:.1} kg): RMS ML {:.4} mm, AP {:.4} mm; path length {:.4} mm",
                c.com.mass_kg,
                1e3 * c.measures.ml.rms_m,
                1e3 * c.measures.ap.rms_m,
                1e3 * c.measures.plane.path_length_m
            );
            for (k, name) in [(0, "ML"), (1, "AP")] {
                match &c.margins[k] {
                    Err(why) => {
                        let _ = writeln!(s, "MoS {name}      not estimated: {why}");
                    }
                    Ok(m) => {
                        let _ = writeln!(
                            s,
                            "MoS {name}      min {:.4} mm to the lower edge (at {:.2} s), {:.4} mm to the upper (at {:.2} s); below {} mm for {:.2} s and {:.2} s",
                            1e3 * m.lower.min_m,
                            m.lower.at_s,
                            1e3 * m.upper.min_m,
                            m.upper.at_s,
                            1e3 * m.threshold_m,
                            m.lower.time_below_s,
                            m.upper.time_below_s
                        );
                    }
                }
            }
        }
    }
    s
}
