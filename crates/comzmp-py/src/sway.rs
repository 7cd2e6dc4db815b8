//! The sway measures (`comzmp sway`) of a recording or of arrays, as the CLI's JSON.

use crate::errors;
use comzmp_core::sway::{SwayOptions, sway_measures as core_measures};
use comzmp_io::forceplate::PlateOptions;
use comzmp_io::sway::{
    MarginSettings, SwayAxes, cop_trajectory, measures_json, sway_json, sway_report,
};
use comzmp_io::table::TextSpec;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use std::path::PathBuf;

fn options(
    cutoff_hz: f64,
    window_s: Option<(f64, f64)>,
    segment_s: f64,
    spectrum_max_hz: f64,
) -> SwayOptions {
    SwayOptions {
        cutoff_hz,
        window_s: window_s.map(|(a, b)| [a, b]),
        segment_s,
        spectrum_max_hz,
        ..SwayOptions::default()
    }
}

fn lab_axis(name: &str) -> PyResult<usize> {
    match name.to_ascii_lowercase().as_str() {
        "x" => Ok(0),
        "y" => Ok(1),
        "z" => Ok(2),
        _ => Err(errors::setting(format!("axis {name:?}: give x, y or z"))),
    }
}

/// The sway report of a recording as JSON text (see `comzmp.sway`).
#[pyfunction]
#[pyo3(signature = (path, ml = None, ap = None, ml_axis = None, ap_axis = None, units = Vec::new(), plates = Vec::new(), min_fz_n = 20.0, cutoff_hz = 10.0, window_s = None, segment_s = 20.0, spectrum_max_hz = 5.0, com_height_m = None, height_m = None, support_ml = None, support_ap = None, mos_threshold_m = 0.0))]
#[allow(clippy::too_many_arguments)]
pub fn sway(
    py: Python<'_>,
    path: PathBuf,
    ml: Option<String>,
    ap: Option<String>,
    ml_axis: Option<String>,
    ap_axis: Option<String>,
    units: Vec<(String, String)>,
    plates: Vec<usize>,
    min_fz_n: f64,
    cutoff_hz: f64,
    window_s: Option<(f64, f64)>,
    segment_s: f64,
    spectrum_max_hz: f64,
    com_height_m: Option<f64>,
    height_m: Option<f64>,
    support_ml: Option<(f64, f64)>,
    support_ap: Option<(f64, f64)>,
    mos_threshold_m: f64,
) -> PyResult<String> {
    let axes = match (ml, ap, ml_axis, ap_axis) {
        (Some(ml), Some(ap), None, None) => SwayAxes::Named { ml, ap },
        (None, None, Some(ml), Some(ap)) => SwayAxes::Lab {
            ml: lab_axis(&ml)?,
            ap: lab_axis(&ap)?,
        },
        (None, None, None, None) => SwayAxes::Known,
        _ => {
            return Err(errors::setting(
                "give ml and ap (columns of a text file) or ml_axis and ap_axis (lab axes of a C3D file), each pair whole",
            ));
        }
    };
    let opts = options(cutoff_hz, window_s, segment_s, spectrum_max_hz);
    let margin = MarginSettings {
        com_height_m,
        body_height_m: height_m,
        support_ml_m: support_ml.map(|(a, b)| [a, b]),
        support_ap_m: support_ap.map(|(a, b)| [a, b]),
        threshold_m: mos_threshold_m,
    };
    let spec = TextSpec {
        units,
        ..TextSpec::default()
    };
    let plate_opts = PlateOptions {
        min_fz_n,
        ..PlateOptions::default()
    };
    let name = path.display().to_string();
    py.detach(|| {
        let tr =
            cop_trajectory(&path, &axes, &spec, &plates, &plate_opts).map_err(errors::sway_file)?;
        let r = sway_report(&tr, &opts, &margin).map_err(|e| errors::sway(e, &name))?;
        Ok(sway_json(&name, &tr, &r, &opts, &margin).to_string())
    })
}

/// The sway measures of a trajectory given as arrays, as JSON text (see `comzmp.sway_measures`).
#[pyfunction]
#[pyo3(signature = (ml_m, ap_m, fs_hz, cutoff_hz = 10.0, window_s = None, segment_s = 20.0, spectrum_max_hz = 5.0))]
#[allow(clippy::too_many_arguments)]
pub fn sway_measures(
    py: Python<'_>,
    ml_m: PyReadonlyArray1<'_, f64>,
    ap_m: PyReadonlyArray1<'_, f64>,
    fs_hz: f64,
    cutoff_hz: f64,
    window_s: Option<(f64, f64)>,
    segment_s: f64,
    spectrum_max_hz: f64,
) -> PyResult<String> {
    let (ml, ap) = (ml_m.as_array().to_vec(), ap_m.as_array().to_vec());
    let opts = options(cutoff_hz, window_s, segment_s, spectrum_max_hz);
    py.detach(|| {
        let m =
            core_measures(&ml, &ap, fs_hz, &opts).map_err(|e| errors::sway(e, "sway_measures"))?;
        Ok(measures_json(&m).to_string())
    })
}
