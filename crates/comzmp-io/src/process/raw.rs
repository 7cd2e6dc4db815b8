//! A trial's raw signals: the COM from each source (a point, Plug-in Gait segments, an OpenSim
//! file, force integration), the feet's ZMP and forces and the assist force, with the checks that
//! the COM is plausible.

use super::*;

/// Fill NaN gaps by linear interpolation (ends by the nearest value); returns the number filled.
pub(super) fn fill_gaps(v: &mut [f64]) -> usize {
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

/// Linear interpolation of `v` sampled at increasing `times` at `t`; NaN outside the span.
pub(super) fn interpolate(times: &[f64], v: &[f64], t: f64) -> f64 {
    let n = times.len().min(v.len());
    if n == 0 || t < times[0] - 1e-9 || t > times[n - 1] + 1e-9 {
        return f64::NAN;
    }
    let k = times[..n].partition_point(|&x| x <= t);
    if k == 0 {
        return v[0];
    }
    if k >= n {
        return v[n - 1];
    }
    let (a, b) = (times[k - 1], times[k]);
    let f = if b > a { (t - a) / (b - a) } else { 0.0 };
    v[k - 1] + f * (v[k] - v[k - 1])
}

/// Labels of a frame's markers, `Subject:` prefixes allowed; the missing ones named in the error.
pub(super) fn pig_markers(c: &C3d) -> Result<Vec<usize>, String> {
    let mut found = Vec::with_capacity(PIG_MARKERS.len());
    let mut missing = Vec::new();
    for name in PIG_MARKERS {
        match c.points.find(name) {
            Some(p) => found.push(p),
            None => missing.push(name),
        }
    }
    if missing.is_empty() {
        Ok(found)
    } else {
        Err(format!(
            "[com] source = \"segments\" needs the Plug-in Gait full-body markers; missing {}",
            missing.join(", ")
        ))
    }
}

/// Whole-body COM (m, lab frame) per frame from the Plug-in Gait markers (de Leva 1996); NaN where a
/// marker is missing. A marker stored at exactly (0, 0, 0) counts as missing: some systems write
/// unlabelled or gap frames so, with a valid residual (the upper body of a real static trial read
/// so put the COM 0.42 m high).
pub fn segmental_com(c: &C3d, sex: Sex) -> Result<Vec<[f64; 3]>, String> {
    let idx = pig_markers(c)?;
    let table = DeLeva::for_sex(sex);
    let np = c.points.info.len();
    Ok((0..c.points.n_frames())
        .map(|f| {
            let mut m = [[0.0; 3]; PIG_MARKERS.len()];
            for (slot, &p) in m.iter_mut().zip(&idx) {
                let q = c.points.positions_m[f * np + p];
                *slot = if q.iter().all(|v| *v == 0.0) {
                    [f64::NAN; 3]
                } else {
                    q
                };
            }
            pig_com(&m, &table)
        })
        .collect())
}

/// A standing adult's COM sits at 0.50 to 0.60 of the body height; a COM outside this band of
/// the body height is flagged. The band is wide on purpose: it catches markers stored as zeros
/// (0.23 on a real static trial), a wrong vertical axis or a model output in other units, and
/// lets through the paper's own omega (2.27 1/s is a COM at 1.9 m, 1.05 of the subject's 1.81 m,
/// which `comzmp simulate` reproduces).
pub const COM_HEIGHT_BAND: (f64, f64) = (0.3, 1.1);

/// The median distance (m) between the lateral COM and the feet's COP above which the COM is
/// flagged: the subject stands on the plates, so over a trial the two stay within centimetres
/// (leans and falls are a part of a trial, not its median).
pub const COM_COP_MEDIAN_MAX_M: f64 = 0.15;

/// Checks of a COM against the body and the plates, as warnings: its median height against the
/// body height (or 0.4 to 2 m without one), and its median lateral distance from the COP.
pub(super) fn com_plausibility(
    session: &Session,
    x: &[f64],
    z: &[f64],
    zmp_a: &[f64],
    spf: usize,
    warnings: &mut Vec<String>,
) {
    let median = |mut v: Vec<f64>| -> Option<f64> {
        v.retain(|a| a.is_finite());
        comzmp_core::processing::upper_median(&mut v)
    };
    if let Some(h) = median(z.to_vec()) {
        match session.height_m {
            Some(body) if !(COM_HEIGHT_BAND.0 * body..=COM_HEIGHT_BAND.1 * body).contains(&h) => {
                warnings.push(format!(
                    "the COM's median height is {h:.2} m, {:.2} of the body height {body:.2} m (a standing adult's is about 0.55): check the COM source, the markers (zeros?) and [lab] vertical_axis",
                    h / body
                ));
            }
            None if !(0.4..=2.0).contains(&h) => {
                warnings.push(format!(
                    "the COM's median height is {h:.2} m (a standing adult's is 0.8 to 1.1 m): check the COM source, the markers (zeros?) and [lab] vertical_axis"
                ));
            }
            _ => {}
        }
    }
    let d: Vec<f64> = x
        .iter()
        .enumerate()
        .filter_map(|(f, xv)| zmp_a.get(f * spf.max(1)).map(|zv| (xv - zv).abs()))
        .collect();
    if let Some(m) = median(d).filter(|m| *m > COM_COP_MEDIAN_MAX_M) {
        warnings.push(format!(
            "the COM lies a median {:.0} mm from the feet's COP along the lateral axis (a standing subject's stay within centimetres): check the COM source, the markers and [lab] lateral_axis",
            1e3 * m
        ));
    }
}

/// Force integration is refused where the horizontal force keeps its sign this long (s): in quiet
/// standing it crosses zero every second or two; in a long lean or fall it does not.
pub const FORCE_INTEGRATION_MAX_GAP_S: f64 = 3.0;

/// Force integration is refused where the horizontal force exceeds this fraction of body weight: then
/// the COM is $F/(m \omega^2)$, centimetres, away from the COP (quiet standing stays near 1 %), as in
/// falls, pushes and leans, and the zero-point method's quasi-static premise fails.
pub const FORCE_INTEGRATION_MAX_FORCE_PER_WEIGHT: f64 = 0.05;

/// Fraction of the body height at which a standing adult's COM sits (used when only force plates
/// give the COM).
pub const COM_HEIGHT_PER_BODY_HEIGHT: f64 = 0.55;

/// Read one trial's raw signals (see [`RawTrial`]); the same checks as [`process_trial`].
pub fn read_raw_trial(session: &Session, trial: &Trial) -> Result<RawTrial, ProcessError> {
    if matches!(
        crate::recording::Kind::of(&trial.file),
        crate::recording::Kind::Table(crate::inspect::TableKind::Storage)
    ) {
        return raw_trial_from_mot(session, trial);
    }
    if !crate::session::is_c3d(&trial.file) {
        return raw_trial_from_text(session, trial);
    }
    let c = C3d::from_path(&trial.file)?;
    raw_trial_from_c3d(session, trial, &c)
}

/// [`read_raw_trial`] of a force-plate text export (`[text]` names its columns): the ZMP is the
/// lateral COP column, the COM comes from force integration of the lateral force
/// ([`crate::sway::com_by_force_integration`]: quiet standing only), at 0.55 of the body height;
/// the file's rate is both the frame and the analog rate; no assist plate, no events.
pub fn raw_trial_from_text(session: &Session, trial: &Trial) -> Result<RawTrial, ProcessError> {
    let file = trial.file.display().to_string();
    let data = |problem: String| ProcessError::Data {
        file: file.clone(),
        problem,
    };
    let cols = session.text.as_ref().ok_or_else(|| {
        data(
            "a force-plate text export needs a [text] section naming its columns (docs/session.md)"
                .into(),
        )
    })?;
    let height = session.height_m.ok_or_else(|| {
        data("a text trial's COM comes from force integration: add [subject] height_m (the COM is taken at 0.55 of it)".into())
    })?;
    let tr = crate::sway::text_trajectory(&trial.file, cols)
        .map_err(|e| data(crate::sway::error_text(&e)))?;
    raw_trial_of_trajectory(trial, tr, height, "the text export's")
}

/// [`read_raw_trial`] of an OpenSim `.mot` file's ground reactions
/// ([`crate::sway::mot_trajectory`] along the session's `[lab]` axes): as a text export, the ZMP
/// their net lateral COP and the COM by force integration.
pub fn raw_trial_from_mot(session: &Session, trial: &Trial) -> Result<RawTrial, ProcessError> {
    let file = trial.file.display().to_string();
    let data = |problem: String| ProcessError::Data {
        file: file.clone(),
        problem,
    };
    let height = session.height_m.ok_or_else(|| {
        data("a .mot trial's COM comes from force integration: add [subject] height_m (the COM is taken at 0.55 of it)".into())
    })?;
    let mut tr = crate::sway::mot_trajectory(
        &trial.file,
        session.lateral.index,
        session.vertical.index,
        crate::forceplate::PlateOptions::default().min_fz_n,
    )
    .map_err(|e| data(crate::sway::error_text(&e)))?;
    // A flipped lateral axis ("-z") flips the lateral COP and force, as for a C3D trial.
    let sign = session.lateral.sign;
    tr.ml_m.iter_mut().for_each(|v| *v *= sign);
    if let Some(f) = tr.forces.as_mut() {
        f.ml_n.iter_mut().for_each(|v| *v *= sign);
    }
    raw_trial_of_trajectory(trial, tr, height, "the ground reactions'")
}

/// The raw trial of a COP trajectory with its ground reaction: the ZMP its medio-lateral COP, the
/// COM by force integration at 0.55 of `height` (m).
fn raw_trial_of_trajectory(
    trial: &Trial,
    tr: crate::sway::Trajectory,
    height: f64,
    whose: &str,
) -> Result<RawTrial, ProcessError> {
    let file = trial.file.display().to_string();
    let data = |problem: String| ProcessError::Data {
        file: file.clone(),
        problem,
    };
    let rate_hz = tr.rate_hz;
    let com = crate::sway::com_by_force_integration(&tr).map_err(data)?;
    let n = tr.ml_m.len();
    let forces = tr.forces.unwrap_or_else(|| crate::sway::Forces {
        ml_n: vec![0.0; n],
        ap_n: vec![0.0; n],
        vertical_n: vec![0.0; n],
    });
    Ok(RawTrial {
        file: file.clone(),
        rate_hz,
        analog_rate_hz: rate_hz,
        samples_per_frame: 1,
        first_frame: 1,
        x_m: com.ml_m,
        z_m: vec![COM_HEIGHT_PER_BODY_HEIGHT * height; n],
        zmp_analog_m: tr.ml_m,
        fz_analog_n: forces.vertical_n,
        assist_analog_n: vec![0.0; n],
        fx_feet_analog_n: forces.ml_n,
        valid_start_event_s: None,
        warnings: vec![format!(
            "COM by force integration of {whose} lateral force (body mass from its vertical load: {:.1} kg); its height is constant ({:.3} m = 0.55 x height_m)",
            com.mass_kg,
            COM_HEIGHT_PER_BODY_HEIGHT * height
        )],
    })
}

/// [`read_raw_trial`] of a C3D file already read (`trial` names it and gives its COM file).
pub fn raw_trial_from_c3d(
    session: &Session,
    trial: &Trial,
    c: &C3d,
) -> Result<RawTrial, ProcessError> {
    let file = trial.file.display().to_string();
    let data = |problem: String| ProcessError::Data {
        file: file.clone(),
        problem,
    };
    let spf = c.analog.samples_per_frame.max(1);
    let lat = session.lateral;
    let mut warnings = Vec::new();
    let opts = PlateOptions {
        zero: session.zero,
        ..PlateOptions::default()
    };
    // The foot plates fix the lab's vertical (the ZMP is their net COP in the floor); the assist
    // plate gives only its lateral force and may be mounted otherwise (on the ladder, a wall).
    let feet_info: Vec<_> = session
        .feet
        .iter()
        .map(|&k| Ok((k, plate_info(c, k, &file)?)))
        .collect::<Result<_, ProcessError>>()?;
    let plate_vertical =
        common_vertical_axis(feet_info.iter().map(|(k, p)| (*k, p.vertical_axis))).map_err(data)?;
    if plate_vertical != session.vertical.index {
        return Err(data(format!(
            "the foot plates' normals lie along lab {} but [lab] vertical_axis is {:?}: set vertical_axis = \"{}\" (the plates' FORCE_PLATFORM:CORNERS fix the lab's vertical)",
            AXIS_NAMES[plate_vertical],
            AXIS_NAMES[session.vertical.index],
            AXIS_NAMES[plate_vertical]
        )));
    }
    let feet: Vec<_> = feet_info
        .iter()
        .map(|(_, info)| plate_loads_along(c, info, &opts, lat.index))
        .collect();
    for (k, s) in session.feet.iter().zip(&feet) {
        warnings.extend(
            s.baseline
                .skipped_note(*k, "[plates] zero = \"as-specified\""),
        );
    }
    let refs: Vec<_> = feet.iter().collect();
    let mut zmp_a: Vec<f64> = net_cop_along(&refs, opts.min_fz_n)
        .iter()
        .map(|q| lat.sign * q)
        .collect();
    let unloaded = fill_gaps(&mut zmp_a);
    if unloaded > 0 {
        warnings.push(format!(
            "{unloaded} analog samples with no loaded foot plate: ZMP interpolated there"
        ));
    }
    let n_analog = zmp_a.len();
    let fz_a: Vec<f64> = (0..n_analog)
        .map(|i| feet.iter().map(|s| s.samples[i].vertical_n).sum())
        .collect();
    let assist_a: Vec<f64> = match session.assist {
        Some(k) => {
            let s = plate_loads_along(c, &plate_info(c, k, &file)?, &opts, lat.index);
            s.samples
                .iter()
                .map(|q| lat.sign * q.force_along_n)
                .collect()
        }
        None => vec![0.0; n_analog],
    };
    let analog_rate = c.analog.rate_hz;
    let rate = c.points.rate_hz;
    // The COM (lateral x, height z) at the point rate.
    let (mut x, mut z): (Vec<f64>, Vec<f64>) = match &session.com {
        ComSource::Point(name) => {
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
            c.points
                .trajectory(p)
                .iter()
                .map(|q| {
                    (
                        lat.sign * q[lat.index],
                        session.vertical.sign * q[session.vertical.index],
                    )
                })
                .unzip()
        }
        ComSource::Segments => {
            let sex = session.sex.ok_or_else(|| {
                data("segments need [subject] sex = \"male\" or \"female\"".into())
            })?;
            segmental_com(c, sex)
                .map_err(data)?
                .iter()
                .map(|q| {
                    (
                        lat.sign * q[lat.index],
                        session.vertical.sign * q[session.vertical.index],
                    )
                })
                .unzip()
        }
        ComSource::OpenSim {
            prefix,
            lateral: fl,
            vertical: fv,
        } => {
            let path = trial.com_file.as_ref().ok_or_else(|| {
                data("[com] source = \"opensim\": add com_file to this [[trial]]".into())
            })?;
            let name = path.display().to_string();
            let text = crate::read_input_text(path).map_err(|e| {
                data(format!(
                    "{name}: cannot read the COM file ({e}); check com_file"
                ))
            })?;
            let t = read_storage(&text, &name).map_err(|e| data(e.to_string()))?;
            let axes = ["X", "Y", "Z"];
            let column = |axis: Axis| {
                let key = format!("{prefix}_{}", axes[axis.index]);
                t.column(&key)
                    .map(|c| (axis.sign, c.values.clone()))
                    .ok_or_else(|| {
                        data(format!(
                            "{name}: no column {key:?}; set [com] point to the column prefix (e.g. \"center_of_mass\")"
                        ))
                    })
            };
            let (ls, lv) = column(*fl)?;
            let (vs, vv) = column(*fv)?;
            // The C3D's frame times; outside the file's time span the samples are missing.
            let t0 = (f64::from(c.first_frame) - 1.0) / rate;
            let frames = c.points.n_frames().max(n_analog / spf);
            let at = |v: &[f64], time: f64| -> f64 { interpolate(&t.time_s, v, time) };
            let pairs: Vec<(f64, f64)> = (0..frames)
                .map(|k| {
                    let time = t0 + k as f64 / rate;
                    (ls * at(&lv, time), vs * at(&vv, time))
                })
                .collect();
            let covered = pairs.iter().filter(|p| p.0.is_finite()).count();
            if covered * 2 < frames {
                return Err(data(format!(
                    "{name}: its times ({:.3} to {:.3} s) cover {covered} of the {frames} frames of the C3D; the COM file must be of the same trial",
                    t.time_s.first().copied().unwrap_or(f64::NAN),
                    t.time_s.last().copied().unwrap_or(f64::NAN)
                )));
            }
            pairs.into_iter().unzip()
        }
        ComSource::ForceIntegration => {
            let height = session.height_m.ok_or_else(|| {
                data("force integration gives no COM height: add [subject] height_m (the COM is taken at 0.55 of it)".into())
            })?;
            // Horizontal force on the subject (feet and assist), low-passed at 10 Hz so that its
            // zeros are the force's, not the noise's.
            let f: Vec<f64> = (0..n_analog)
                .map(|i| {
                    feet.iter()
                        .map(|s| lat.sign * s.samples[i].force_along_n)
                        .sum::<f64>()
                        + assist_a[i]
                })
                .collect();
            let f_lp = butter_filtfilt(
                &f,
                2,
                10.0_f64.min(0.4 * analog_rate),
                analog_rate,
                Padding::Seconds(1.0),
            )
            .map_err(|source| ProcessError::Filter {
                file: file.clone(),
                source,
            })?;
            let peak = f_lp.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let weight = session.mass_kg * GRAVITY_M_S2;
            if peak > FORCE_INTEGRATION_MAX_FORCE_PER_WEIGHT * weight {
                return Err(data(format!(
                    "the horizontal force reaches {:.1} % of body weight ({peak:.0} N): force integration assumes quiet standing (under {:.0} %); use a COM point or segments for this trial",
                    100.0 * peak / weight,
                    100.0 * FORCE_INTEGRATION_MAX_FORCE_PER_WEIGHT
                )));
            }
            let com = com_from_force(
                &f_lp,
                &zmp_a,
                session.mass_kg,
                1.0 / analog_rate,
                FORCE_INTEGRATION_MAX_GAP_S,
            )
            .map_err(|e| data(format!("{e}")))?;
            warnings.push(format!(
                "COM by force integration; its height is constant ({:.3} m = 0.55 x height_m)",
                COM_HEIGHT_PER_BODY_HEIGHT * height
            ));
            (0..n_analog / spf)
                .map(|fr| (com[fr * spf], COM_HEIGHT_PER_BODY_HEIGHT * height))
                .unzip()
        }
    };
    let valid_x = x.iter().filter(|v| v.is_finite()).count();
    if valid_x * 2 < x.len() {
        return Err(data(format!(
            "the COM is missing in {} of {} frames: check the COM source ([com]) and the markers (missing, or stored as (0, 0, 0), which counts as missing)",
            x.len() - valid_x,
            x.len()
        )));
    }
    com_plausibility(session, &x, &z, &zmp_a, spf, &mut warnings);
    let gaps = fill_gaps(&mut x) + fill_gaps(&mut z);
    if gaps > 0 {
        warnings.push(format!(
            "{gaps} missing COM samples filled by interpolation"
        ));
    }
    let fx_feet_analog_n: Vec<f64> = (0..n_analog)
        .map(|i| {
            feet.iter()
                .map(|s| lat.sign * s.samples[i].force_along_n)
                .sum::<f64>()
        })
        .collect();
    let valid_start_event_s = c
        .events
        .iter()
        .find(|e| session.valid_start_event.matches(&e.label, &e.context))
        .map(|e| e.time_s);
    Ok(RawTrial {
        file,
        rate_hz: rate,
        analog_rate_hz: analog_rate,
        samples_per_frame: spf,
        first_frame: c.first_frame,
        x_m: x,
        z_m: z,
        zmp_analog_m: zmp_a,
        fz_analog_n: fz_a,
        assist_analog_n: assist_a,
        fx_feet_analog_n,
        valid_start_event_s,
        warnings,
    })
}
