//! The centre-of-pressure trajectory of a recording for the sway measures
//! ([`comzmp_core::sway`]): of a file ([`cop_trajectory`]) or a session's trial
//! ([`trial_trajectory`]); the report on it and its outputs are in `report` (re-exported here).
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
use std::path::Path;

mod report;
pub use report::*;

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
    let fail = checked(path)?;
    let file = path.display().to_string();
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
                let rate_hz = table_rate(&t, &fail)?;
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
    let fail = checked(path)?;
    let spec = TextSpec {
        units: cols.units.clone(),
        ..TextSpec::default()
    };
    let t = recording::read_table(path, TableKind::Text, &spec)?;
    let rate_hz = table_rate(&t, &fail)?;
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
    let fail = checked(path)?;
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
    let rate_hz = table_rate(&t, &fail)?;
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

/// `path` checked as an input ([`recording::check`]), and the error of a problem with it.
fn checked(path: &Path) -> Result<impl Fn(String) -> SwayFileError, SwayFileError> {
    recording::check(path)?;
    let file = path.display().to_string();
    Ok(move |problem| SwayFileError::Axes {
        file: file.clone(),
        problem,
    })
}

/// A table's sample rate, or why it has none.
fn table_rate(t: &Table, fail: &dyn Fn(String) -> SwayFileError) -> Result<f64, SwayFileError> {
    t.rate_hz().ok_or_else(|| {
        fail("fewer than two rows, or times that do not increase: no sample rate".into())
    })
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
