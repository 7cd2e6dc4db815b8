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
use crate::process::{
    COM_HEIGHT_PER_BODY_HEIGHT, FORCE_INTEGRATION_MAX_FORCE_PER_WEIGHT, FORCE_INTEGRATION_MAX_GAP_S,
};
use crate::recording::{self, Kind, RecordingError, plates_of};
use crate::table::{Table, TextSpec};
use comzmp_core::com::com_from_force;
use comzmp_core::model::GRAVITY_M_S2;
use comzmp_core::signal::{Padding, butter_filtfilt};
use comzmp_core::sway::{
    AxisMeasures, MarginOfStability, SwayError, SwayMeasures, SwayOptions, extrapolated_com,
    margin_of_stability, prepare, sway_measures,
};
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
    /// The ground reaction on the subject, where the recording has it (for the COM).
    pub forces: Option<Forces>,
}

/// The ground reaction on the subject (N), sample by sample with the COP.
#[derive(Debug, Clone, PartialEq)]
pub struct Forces {
    /// Along the medio-lateral axis.
    pub ml_n: Vec<f64>,
    /// Along the antero-posterior axis.
    pub ap_n: Vec<f64>,
    /// The vertical load's magnitude.
    pub vertical_n: Vec<f64>,
}

/// A known layout: its name, the medio-lateral and antero-posterior columns, and the reference
/// that fixes the axes.
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// The force columns (medio-lateral, antero-posterior, vertical), their unit when the header
    /// gives none, and the sign that turns the horizontal ones into the reaction on the subject.
    pub forces: ([&'static str; 3], Option<&'static str>, f64),
}

/// The BDS data set's layout (Santos and Duarte 2016).
pub const BDS: Layout = Layout {
    name: "BDS",
    ml: "COPy",
    ap: "COPx",
    unit: None,
    reference: "Santos and Duarte (2016) PeerJ 4:e2648: x antero-posterior, y medio-lateral",
    // The plate's force on it (z down): the subject receives the opposite.
    forces: (["Fy", "Fx", "Fz"], None, -1.0),
};

/// The PDS data set's ground-reaction files (dos Santos et al. 2017).
pub const PDS: Layout = Layout {
    name: "PDS",
    ml: "COPNET_Z",
    ap: "COPNET_X",
    unit: Some("m"),
    reference: "dos Santos et al. (2017) PeerJ 5:e3626: lab X antero-posterior, Y vertical, Z medio-lateral, in m",
    // Ground reaction forces (on the subject), in N.
    forces: (["GRFNET_Z", "GRFNET_X", "GRFNET_Y"], Some("N"), 1.0),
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
            let total = |axis: usize| -> Vec<f64> {
                (0..cop.len())
                    .map(|i| refs.iter().map(|s| s.force_n[i][axis]).sum())
                    .collect()
            };
            let forces = Forces {
                ml_n: total(ml),
                ap_n: total(ap),
                vertical_n: total(vertical).iter().map(|v| v.abs()).collect(),
            };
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
                forces: Some(forces),
            })
        }
        Kind::Table(TableKind::Text) => match axes {
            SwayAxes::Named { ml, ap } => {
                let t = recording::read_table(path, TableKind::Text, spec)?;
                let rate_hz = t.rate_hz().ok_or_else(|| {
                    fail("fewer than two rows, or times that do not increase: no sample rate".into())
                })?;
                Ok(Trajectory {
                    ml_m: length_column(&t, ml).map_err(&fail)?,
                    ap_m: length_column(&t, ap).map_err(&fail)?,
                    rate_hz,
                    source: format!(
                        "columns {ml} (medio-lateral) and {ap} (antero-posterior), as given"
                    ),
                    forces: None,
                })
            }
            SwayAxes::Known => {
                let header = first_line(path).map_err(|e| fail(format!("cannot read: {e}")))?;
                let l = known_layout(&header).ok_or_else(|| {
                    fail("not a known data-set layout: name the COP columns with --ml COLUMN --ap COLUMN (and their unit with --unit COLUMN=UNIT where the header has none)".into())
                })?;
                let mut cols = crate::session::TextColumns::of_layout(&l.name.to_lowercase())
                    .ok_or_else(|| fail(format!("layout {} has no columns", l.name)))?;
                cols.units.extend(spec.units.iter().cloned());
                let mut tr = text_trajectory(path, &cols)?;
                tr.source = format!(
                    "{} layout: {} medio-lateral, {} antero-posterior ({})",
                    l.name, l.ml, l.ap, l.reference
                );
                Ok(tr)
            }
            SwayAxes::Lab { .. } => Err(fail(
                "a table's COP is two of its columns: name them with --ml COLUMN --ap COLUMN".into(),
            )),
        },
        Kind::Table(TableKind::Storage) => {
            let &SwayAxes::Lab { ml, ap } = axes else {
                return Err(fail(
                    "an OpenSim file's ground reactions lie in its ground frame: name its axes with --ml-axis and --ap-axis (x, y or z; OpenSim's vertical is y)".into(),
                ));
            };
            if ml == ap || ml > 2 || ap > 2 {
                return Err(fail(
                    "the medio-lateral and antero-posterior axes must be two different axes (x, y or z)".into(),
                ));
            }
            mot_trajectory(path, ml, 3 - ml - ap, plate_opts.min_fz_n)
        }
        Kind::Table(_) => Err(fail(
            "sway reads delimited text (a force-plate export), OpenSim .mot ground reactions and C3D files".into(),
        )),
    }
}

pub use crate::error_text;

/// The COP trajectory (with the ground reaction) of a force-plate text export whose columns `cols`
/// names: the lateral COP column is medio-lateral.
pub fn text_trajectory(
    path: &Path,
    cols: &crate::session::TextColumns,
) -> Result<Trajectory, SwayFileError> {
    recording::check(path).map_err(SwayFileError::from)?;
    let file = path.display().to_string();
    let fail = |problem: String| SwayFileError::Axes {
        file: file.clone(),
        problem,
    };
    let spec = TextSpec {
        units: cols.units.clone(),
        ..TextSpec::default()
    };
    let t = recording::read_table(path, TableKind::Text, &spec)?;
    let rate_hz = t.rate_hz().ok_or_else(|| {
        fail("fewer than two rows, or times that do not increase: no sample rate".into())
    })?;
    let sign = if cols.force_on_subject { 1.0 } else { -1.0 };
    let force = |name: &str, f: &dyn Fn(f64) -> f64| -> Result<Vec<f64>, SwayFileError> {
        let c = t
            .column(name)
            .ok_or_else(|| fail(format!("no column {name:?}; check [text] force")))?;
        if c.unit != "N" {
            return Err(fail(if c.source_unit.is_empty() {
                format!(
                    "column {name} has no unit in the header: give it under [text] units, e.g. units = {{ {name} = \"N\" }}"
                )
            } else {
                format!(
                    "column {name} is in {:?}, not a force: check [text] force",
                    c.source_unit
                )
            }));
        }
        Ok(c.values.iter().map(|v| f(*v)).collect())
    };
    let source = match &cols.layout {
        Some(l) => format!(
            "{} layout: {} medio-lateral, {} antero-posterior",
            l.to_uppercase(),
            cols.cop[0],
            cols.cop[1]
        ),
        None => format!(
            "columns {} (medio-lateral) and {} (antero-posterior), as the manifest's [text] names them",
            cols.cop[0], cols.cop[1]
        ),
    };
    Ok(Trajectory {
        ml_m: length_column(&t, &cols.cop[0]).map_err(&fail)?,
        ap_m: length_column(&t, &cols.cop[1]).map_err(&fail)?,
        rate_hz,
        source,
        forces: Some(Forces {
            ml_n: force(&cols.force[0], &|v| sign * v)?,
            ap_n: force(&cols.force[1], &|v| sign * v)?,
            vertical_n: force(&cols.force[2], &f64::abs)?,
        }),
    })
}

/// The COP trajectory (with the ground reaction) of an OpenSim `.mot` file's ground reactions
/// (every `*_vx ... *_pz` group, [`crate::table::ground_reactions`]): the net COP of the reactions
/// carrying `min_fz_n` or more ([`crate::table::net_cop_of`]) along the `lateral` axis
/// (medio-lateral) and the remaining horizontal one (antero-posterior), `vertical` the ground
/// frame's vertical axis; the reactions summed.
pub fn mot_trajectory(
    path: &Path,
    lateral: usize,
    vertical: usize,
    min_fz_n: f64,
) -> Result<Trajectory, SwayFileError> {
    recording::check(path).map_err(SwayFileError::from)?;
    let file = path.display().to_string();
    let fail = |problem: String| SwayFileError::Axes {
        file: file.clone(),
        problem,
    };
    if lateral == vertical || lateral > 2 || vertical > 2 {
        return Err(fail(
            "the lateral and vertical axes must be two different axes".into(),
        ));
    }
    let t = recording::read_table(path, TableKind::Storage, &TextSpec::default())?;
    let grf = crate::table::ground_reactions(&t);
    if grf.is_empty() {
        return Err(fail(
            "no ground reaction columns (names ending in force_vx, force_vy, force_vz, force_px, ...)".into(),
        ));
    }
    let rate_hz = t.rate_hz().ok_or_else(|| {
        fail("fewer than two rows, or times that do not increase: no sample rate".into())
    })?;
    let ap = 3 - lateral - vertical;
    // net_cop_of gives the two horizontal axes in increasing order.
    let (first, _) = match vertical {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let cop = crate::table::net_cop_of(&t, &grf, vertical, min_fz_n);
    let pick = |axis: usize| -> Vec<f64> {
        cop.iter()
            .map(|c| if axis == first { c[0] } else { c[1] })
            .collect()
    };
    let total = |axis: usize| -> Vec<f64> {
        (0..t.time_s.len())
            .map(|i| grf.iter().map(|g| t.columns[g.force[axis]].values[i]).sum())
            .collect()
    };
    let names = crate::forceplate::AXIS_NAMES;
    Ok(Trajectory {
        ml_m: pick(lateral),
        ap_m: pick(ap),
        rate_hz,
        source: format!(
            "net COP of the ground reactions {} (ground {} medio-lateral, {} antero-posterior, {} vertical, as given)",
            grf.iter()
                .map(|g| g.prefix.trim_end_matches('_'))
                .collect::<Vec<_>>()
                .join(", "),
            names[lateral],
            names[ap],
            names[vertical]
        ),
        forces: Some(Forces {
            ml_n: total(lateral),
            ap_n: total(ap),
            vertical_n: total(vertical).iter().map(|v| v.abs()).collect(),
        }),
    })
}

/// The COP trajectory of a session's trial: an OpenSim `.mot` file by its ground reactions along
/// the session's `[lab]` axes ([`mot_trajectory`]), a text export by the session's `[text]`
/// columns ([`text_trajectory`]), a C3D file by the net COP of its foot plates along the lab's lateral
/// axis (medio-lateral) and the remaining horizontal axis (antero-posterior), in the lab frame.
pub fn trial_trajectory(
    session: &crate::session::Session,
    trial: &crate::session::Trial,
) -> Result<Trajectory, SwayFileError> {
    if matches!(Kind::of(&trial.file), Kind::Table(TableKind::Storage)) {
        return mot_trajectory(
            &trial.file,
            session.lateral.index,
            session.vertical.index,
            PlateOptions::default().min_fz_n,
        );
    }
    if !crate::session::is_c3d(&trial.file) {
        let cols = session.text.as_ref().ok_or_else(|| SwayFileError::Axes {
            file: trial.file.display().to_string(),
            problem: "a force-plate text export needs the session's [text] section".into(),
        })?;
        return text_trajectory(&trial.file, cols);
    }
    let (ml, v) = (session.lateral.index, session.vertical.index);
    let ap = 3 - ml - v;
    let opts = PlateOptions {
        zero: session.zero,
        ..PlateOptions::default()
    };
    cop_trajectory(
        &trial.file,
        &SwayAxes::Lab { ml, ap },
        &TextSpec::default(),
        &session.feet,
        &opts,
    )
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
                "column {name} has no unit in the header: give it with --unit {name}=UNIT (e.g. mm, cm or m), or in a manifest under [text] units"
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
    let cop = sway_measures(&tr.ml_m, &tr.ap_m, tr.rate_hz, opts)?;
    let cop_window_m = prepare(&tr.ml_m, &tr.ap_m, tr.rate_hz, opts)?;
    let com = com_by_force_integration(tr).and_then(|com| {
        let measures = sway_measures(&com.ml_m, &com.ap_m, tr.rate_hz, opts)
            .map_err(|e| format!("the COM's measures: {e}"))?;
        let window_m = prepare(&com.ml_m, &com.ap_m, tr.rate_hz, opts)
            .map_err(|e| format!("the COM: {e}"))?;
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
