//! The centre-of-pressure trajectory of a recording for the sway measures
//! ([`comzmp_core::sway`]), and the measures as JSON.
//!
//! Which axis is medio-lateral is never assumed:
//! - a delimited-text table names its two COP columns ([`SwayAxes::Named`]); the layouts of the
//!   public data sets of Santos and Duarte are known by their exact headers and carry their own
//!   documented axes ([`known_layout`]): BDS (`COPx[cm]` antero-posterior, `COPy[cm]`
//!   medio-lateral; Santos and Duarte 2016) and PDS (`COPNET_X` antero-posterior, `COPNET_Z`
//!   medio-lateral, in m, lab Y vertical; dos Santos et al. 2017);
//! - a C3D file gives the net COP of its plates (the summed wrench,
//!   [`crate::forceplate::net_cop_wrench`]) in the lab frame, and the caller names the lab axes
//!   ([`SwayAxes::Lab`]).

use crate::c3d::C3d;
use crate::forceplate::{PlateOptions, net_cop_wrench};
use crate::inspect::TableKind;
use crate::recording::{self, Kind, RecordingError, plates_of};
use crate::table::{Table, TextSpec};
use comzmp_core::sway::{AxisMeasures, SwayMeasures, SwayOptions};
use serde_json::{Value, json};
use std::path::Path;

/// Which samples are the medio-lateral and antero-posterior COP.
#[derive(Debug, Clone, PartialEq)]
pub enum SwayAxes {
    /// Those of a known data-set layout ([`known_layout`]); refused for other files.
    Known,
    /// Two columns of a table, by name (medio-lateral, antero-posterior).
    Named {
        /// The medio-lateral column.
        ml: String,
        /// The antero-posterior column.
        ap: String,
    },
    /// Two lab axes of a C3D file's net COP (0 x, 1 y, 2 z: medio-lateral, antero-posterior).
    Lab {
        /// The medio-lateral axis.
        ml: usize,
        /// The antero-posterior axis.
        ap: usize,
    },
}

/// A COP trajectory with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Medio-lateral COP (m).
    pub ml_m: Vec<f64>,
    /// Antero-posterior COP (m).
    pub ap_m: Vec<f64>,
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// What the two series are, in words (the columns or axes, and why).
    pub source: String,
}

/// A known layout: its name, the medio-lateral and antero-posterior columns, and the reference
/// that fixes the axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// The data set.
    pub name: &'static str,
    /// Medio-lateral column.
    pub ml: &'static str,
    /// Antero-posterior column.
    pub ap: &'static str,
    /// The unit of both columns when the header gives none.
    pub unit: Option<&'static str>,
    /// Where the axes are documented.
    pub reference: &'static str,
}

const BDS: Layout = Layout {
    name: "BDS",
    ml: "COPy",
    ap: "COPx",
    unit: None,
    reference: "Santos and Duarte (2016) PeerJ 4:e2648: x antero-posterior, y medio-lateral",
};

const PDS: Layout = Layout {
    name: "PDS",
    ml: "COPNET_Z",
    ap: "COPNET_X",
    unit: Some("m"),
    reference: "dos Santos et al. (2017) PeerJ 5:e3626: lab X antero-posterior, Y vertical, Z medio-lateral, in m",
};

/// The layout whose header line is `header` (its first line, exactly, up to the delimiter):
/// BDS (`Time[s] Fx[N] Fy[N] Fz[N] Mx[Nm] My[Nm] Mz[Nm] COPx[cm] COPy[cm]`) or PDS (the grf files:
/// `Time RGRF_X ... COPNET_X COPNET_Y COPNET_Z RFREEMOMENT_Y LFREEMOMENT_Y`).
pub fn known_layout(header: &str) -> Option<Layout> {
    let fields: Vec<&str> = header
        .split(['\t', ',', ';', ' '])
        .filter(|f| !f.is_empty())
        .collect();
    const BDS_HEADER: [&str; 9] = [
        "Time[s]", "Fx[N]", "Fy[N]", "Fz[N]", "Mx[Nm]", "My[Nm]", "Mz[Nm]", "COPx[cm]", "COPy[cm]",
    ];
    if fields == BDS_HEADER {
        return Some(BDS);
    }
    let pds = [
        "Time",
        "RGRF_X",
        "RGRF_Y",
        "RGRF_Z",
        "LGRF_X",
        "LGRF_Y",
        "LGRF_Z",
        "GRFNET_X",
        "GRFNET_Y",
        "GRFNET_Z",
        "RCOP_X",
        "RCOP_Y",
        "RCOP_Z",
        "LCOP_X",
        "LCOP_Y",
        "LCOP_Z",
        "COPNET_X",
        "COPNET_Y",
        "COPNET_Z",
        "RFREEMOMENT_Y",
        "LFREEMOMENT_Y",
    ];
    (fields == pds).then_some(PDS)
}

/// Why a trajectory cannot be read; each names the file and the fix.
#[derive(Debug, thiserror::Error)]
pub enum SwayFileError {
    /// The recording cannot be read.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// The file does not say which samples to use.
    #[error("{file}: {problem}")]
    Axes {
        /// File.
        file: String,
        /// What is missing and the fix.
        problem: String,
    },
}

/// The COP trajectory of `path` with `axes`; `spec` reads delimited text, `plates` (1-based,
/// empty: all) and `plate_opts` a C3D file's plates.
pub fn cop_trajectory(
    path: &Path,
    axes: &SwayAxes,
    spec: &TextSpec,
    plates: &[usize],
    plate_opts: &PlateOptions,
) -> Result<Trajectory, SwayFileError> {
    recording::check(path).map_err(SwayFileError::from)?;
    let file = path.display().to_string();
    let fail = |problem: String| SwayFileError::Axes {
        file: file.clone(),
        problem,
    };
    match Kind::of(path) {
        Kind::C3d => {
            let &SwayAxes::Lab { ml, ap } = axes else {
                return Err(fail(
                    "a C3D file's COP lies in the lab frame: name its axes with --ml-axis and --ap-axis (x, y or z)".into(),
                ));
            };
            let c = C3d::from_path(path).map_err(RecordingError::from)?;
            let p = plates_of(&c, &file, plates, plate_opts)?;
            let vertical = p.vertical_axis(&file)?;
            if ml == ap || ml == vertical || ap == vertical || ml > 2 || ap > 2 {
                return Err(fail(format!(
                    "the medio-lateral and antero-posterior axes must be two different lab axes across the plates' normal (lab {}); check --ml-axis and --ap-axis",
                    crate::forceplate::AXIS_NAMES[vertical]
                )));
            }
            let refs: Vec<_> = p.signals.iter().map(|(_, s)| s).collect();
            let cop = net_cop_wrench(&refs, plate_opts.min_fz_n);
            let names = crate::forceplate::AXIS_NAMES;
            Ok(Trajectory {
                ml_m: cop.iter().map(|q| q[ml]).collect(),
                ap_m: cop.iter().map(|q| q[ap]).collect(),
                rate_hz: c.analog.rate_hz,
                source: format!(
                    "net COP of plates {} (lab {} medio-lateral, lab {} antero-posterior, as given)",
                    p.signals
                        .iter()
                        .map(|(k, _)| k.to_string())
                        .collect::<Vec<_>>()
                        .join(","),
                    names[ml],
                    names[ap]
                ),
            })
        }
        Kind::Table(TableKind::Text) => {
            let header = first_line(path).map_err(|e| fail(format!("cannot read: {e}")))?;
            let layout = known_layout(&header);
            let (ml, ap, source) = match (axes, layout) {
                (SwayAxes::Named { ml, ap }, _) => (
                    ml.clone(),
                    ap.clone(),
                    format!("columns {ml} (medio-lateral) and {ap} (antero-posterior), as given"),
                ),
                (SwayAxes::Known, Some(l)) => (
                    l.ml.to_string(),
                    l.ap.to_string(),
                    format!(
                        "{} layout: {} medio-lateral, {} antero-posterior ({})",
                        l.name, l.ml, l.ap, l.reference
                    ),
                ),
                (SwayAxes::Known, None) => {
                    return Err(fail(
                        "not a known data-set layout: name the COP columns with --ml COLUMN --ap COLUMN (and their unit with --unit COLUMN=UNIT where the header has none)".into(),
                    ));
                }
                (SwayAxes::Lab { .. }, _) => {
                    return Err(fail(
                        "a table's COP is two of its columns: name them with --ml COLUMN --ap COLUMN".into(),
                    ));
                }
            };
            let mut spec = spec.clone();
            if let Some(unit) = layout.and_then(|l| l.unit) {
                for c in [&ml, &ap] {
                    if !spec.units.iter().any(|(n, _)| n == c) {
                        spec.units.push((c.clone(), unit.to_string()));
                    }
                }
            }
            let t = recording::read_table(path, TableKind::Text, &spec)?;
            let rate_hz = t.rate_hz().ok_or_else(|| {
                fail("fewer than two rows, or times that do not increase: no sample rate".into())
            })?;
            Ok(Trajectory {
                ml_m: length_column(&t, &ml).map_err(&fail)?,
                ap_m: length_column(&t, &ap).map_err(&fail)?,
                rate_hz,
                source,
            })
        }
        Kind::Table(_) => Err(fail(
            "sway reads delimited text (a force-plate export) and C3D files; for an OpenSim file, export the COP columns as text".into(),
        )),
    }
}

fn first_line(path: &Path) -> std::io::Result<String> {
    let text = crate::read_input_text(path)?;
    Ok(text.lines().next().unwrap_or("").trim_end().to_string())
}

/// The values of column `name` of `t`, which must be a length (m after the conversion on read).
fn length_column(t: &Table, name: &str) -> Result<Vec<f64>, String> {
    let c = t.column(name).ok_or_else(|| {
        format!(
            "no column {name:?} (columns: {}); check --ml and --ap",
            t.columns
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    if c.unit != "m" {
        return Err(if c.source_unit.is_empty() {
            format!(
                "column {name} has no unit in the header: give it with --unit {name}=UNIT (e.g. mm, cm or m)"
            )
        } else {
            format!(
                "column {name} is in {:?}, not a length: name the COP columns with --ml and --ap",
                c.source_unit
            )
        });
    }
    Ok(c.values.clone())
}

/// The measures as JSON: SI values with the unit in each key, per axis with `_ml`/`_ap`, and the
/// settings and the trajectory's source.
pub fn sway_json(file: &str, tr: &Trajectory, m: &SwayMeasures, opts: &SwayOptions) -> Value {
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
        "measures": measures,
    })
}

/// [`sway_json`], pretty-printed.
pub fn sway_json_string(
    file: &str,
    tr: &Trajectory,
    m: &SwayMeasures,
    opts: &SwayOptions,
) -> String {
    let v = sway_json(file, tr, m, opts);
    serde_json::to_string_pretty(&v).unwrap_or_else(|_| v.to_string())
}

/// The measures as a plain-text table (mm and mm/s for reading; the JSON is SI).
pub fn sway_table(file: &str, tr: &Trajectory, m: &SwayMeasures) -> String {
    use std::fmt::Write as _;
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
    let _ = writeln!(
        s,
        "{:<28}{:>12.4}",
        "path length (mm)",
        1e3 * p.path_length_m
    );
    let _ = writeln!(
        s,
        "{:<28}{:>12.4}",
        "mean velocity (mm/s)",
        1e3 * p.mean_velocity_m_s
    );
    let _ = writeln!(
        s,
        "{:<28}{:>12.4}",
        "mean distance (mm)",
        1e3 * p.mean_distance_m
    );
    let _ = writeln!(
        s,
        "{:<28}{:>12.4}",
        "RMS distance (mm)",
        1e3 * p.rms_distance_m
    );
    let _ = writeln!(
        s,
        "{:<28}{:>12.4}",
        "95% ellipse area (mm^2)",
        1e6 * p.ellipse95.area_m2
    );
    let _ = writeln!(
        s,
        "{:<28}{:>12.2}",
        "95% ellipse angle (deg)",
        p.ellipse95.angle_rad.to_degrees()
    );
    let _ = writeln!(
        s,
        "{:<28}{:>12.4}",
        "sway area (mm^2/s)",
        1e6 * p.sway_area_per_s_m2_s
    );
    s
}
