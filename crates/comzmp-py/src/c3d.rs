//! `read_c3d` and `cop`: a C3D file's points, analogs, force plates and events, and the net COP
//! of some of its plates, as numpy arrays in SI units (time first).

use crate::arrays::{frames3, matrix, vec3, vector};
use crate::errors;
use comzmp_io::c3d::{C3d, ParamData};
use comzmp_io::forceplate::{
    AXIS_NAMES, Baseline, PlateInfo, PlateOptions, PlateSignals, ZeroPolicy, horizontal_axes,
    net_cop, plate_count, plate_info, plate_signals,
};
use comzmp_io::recording::{self, Kind};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};

/// The plate options of `zero` and `min_fz_n`, checked.
pub fn plate_options(zero: &str, min_fz_n: f64) -> PyResult<PlateOptions> {
    let zero = ZeroPolicy::from_label(zero).ok_or_else(|| {
        errors::setting(format!(
            "zero={zero:?}: use \"auto\" (subtract the FORCE_PLATFORM:ZERO baseline unless the subject stood on the plate then), \"as-specified\" or \"never\" (as ezc3d)"
        ))
    })?;
    if !(min_fz_n.is_finite() && min_fz_n >= 0.0) {
        return Err(errors::setting(format!(
            "min_fz_n={min_fz_n}: give the vertical load (N, 0 or more) below which a plate's COP is NaN, e.g. 20"
        )));
    }
    Ok(PlateOptions { min_fz_n, zero })
}

/// Read a C3D file (refusing a missing path, a folder or another format by name).
fn open(path: &Path) -> PyResult<C3d> {
    recording::check(path).map_err(errors::recording)?;
    if Kind::of(path) != Kind::C3d {
        return Err(errors::setting(format!(
            "{}: not a .c3d file; read OpenSim and text tables with the comzmp command line (`comzmp convert`)",
            path.display()
        )));
    }
    C3d::from_path(path).map_err(errors::c3d)
}

type PlateResult = Result<(PlateInfo, PlateSignals), String>;

/// Every plate of a file, or what keeps it from being read.
fn all_plates(c: &C3d, name: &str, opts: &PlateOptions) -> Vec<PlateResult> {
    (1..=plate_count(c))
        .map(|k| {
            let info = plate_info(c, k, name).map_err(|e| e.to_string())?;
            let s = plate_signals(c, &info, opts);
            Ok((info, s))
        })
        .collect()
}

fn baseline_label(b: &Baseline) -> (&'static str, Option<f64>) {
    match b {
        Baseline::None => ("none", None),
        Baseline::Subtracted => ("subtracted", None),
        Baseline::SkippedLoaded { window_fz_n } => ("skipped-loaded", Some(*window_fz_n)),
    }
}

fn plate_dict<'py>(
    py: Python<'py>,
    info: &PlateInfo,
    s: &PlateSignals,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("number", info.number)?;
    d.set_item("type", info.kind)?;
    d.set_item("channels", info.channels.clone())?;
    d.set_item("corners_m", vec3(py, &info.corners_m)?)?;
    d.set_item("centre_m", vector(py, info.centre_m.to_vec()))?;
    d.set_item("origin_m", vector(py, info.origin_stored_m.to_vec()))?;
    d.set_item("origin_used_m", vector(py, info.origin_used_m.to_vec()))?;
    // lab_from_plate is stored by columns (the plate's axes in the lab); numpy's rows.
    let r = info.lab_from_plate;
    let rows: Vec<f64> = (0..3).flat_map(|i| (0..3).map(move |j| r[j][i])).collect();
    d.set_item("lab_from_plate", matrix(py, rows, 3, 3)?)?;
    d.set_item("vertical_axis", AXIS_NAMES[info.vertical_axis])?;
    d.set_item("force_n", vec3(py, &s.force_n)?)?;
    d.set_item("moment_n_m", vec3(py, &s.moment_n_m)?)?;
    d.set_item("cop_m", vec3(py, &s.cop_m)?)?;
    d.set_item("free_moment_n_m", vector(py, s.free_moment_n_m.clone()))?;
    d.set_item("reaction_sign", s.sign)?;
    let (baseline, window) = baseline_label(&s.baseline);
    d.set_item("baseline", baseline)?;
    d.set_item("baseline_window_fz_n", window)?;
    let mut notes = info.notes.clone();
    notes.extend(
        s.baseline
            .skipped_note(info.number, "zero=\"as-specified\""),
    );
    d.set_item("notes", notes)?;
    Ok(d)
}

fn parameter_value<'py>(
    py: Python<'py>,
    p: &comzmp_io::c3d::Parameter,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match &p.data {
        ParamData::Char(_) => p
            .strings()
            .unwrap_or_default()
            .into_pyobject(py)?
            .into_any(),
        ParamData::Float(v) => v
            .iter()
            .map(|&x| f64::from(x))
            .collect::<Vec<f64>>()
            .into_pyobject(py)?
            .into_any(),
        ParamData::Int(v) => v.clone().into_pyobject(py)?.into_any(),
        ParamData::Byte(v) => v
            .iter()
            .map(|&x| i64::from(x))
            .collect::<Vec<i64>>()
            .into_pyobject(py)?
            .into_any(),
    })
}

/// Every parameter of a C3D file, turned into Python values when asked for (most callers never
/// read them, and a file holds hundreds).
#[pyclass(module = "comzmp", frozen)]
pub struct C3dParameters {
    inner: comzmp_io::c3d::Parameters,
}

#[pymethods]
impl C3dParameters {
    /// `{group: {name: values}}`: numbers as a flat list in file order (first dimension
    /// fastest), text as a list of strings.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let params = PyDict::new(py);
        for p in &self.inner.list {
            let group = match params.get_item(&p.group)? {
                Some(g) => g.cast_into::<PyDict>()?,
                None => {
                    let g = PyDict::new(py);
                    params.set_item(&p.group, &g)?;
                    g
                }
            };
            group.set_item(&p.name, parameter_value(py, p)?)?;
        }
        Ok(params)
    }
}

/// Read a C3D file: points, analogs, force plates, events and parameters (a dict the Python layer
/// wraps; see `comzmp.read_c3d`).
#[pyfunction]
#[pyo3(signature = (path, zero = "auto", min_fz_n = 20.0))]
pub fn read_c3d<'py>(
    py: Python<'py>,
    path: PathBuf,
    zero: &str,
    min_fz_n: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = plate_options(zero, min_fz_n)?;
    let name = path.display().to_string();
    let (c, plates) = py.detach(|| -> PyResult<_> {
        let c = open(&path)?;
        let plates = all_plates(&c, &name, &opts);
        Ok((c, plates))
    })?;
    let d = PyDict::new(py);
    d.set_item("path", &name)?;
    d.set_item("processor", c.processor.label())?;
    d.set_item("float_storage", c.float_storage)?;
    d.set_item("first_frame", c.first_frame)?;

    let p = &c.points;
    let points = PyDict::new(py);
    let (frames, n) = (p.n_frames(), p.info.len());
    points.set_item("positions_m", frames3(py, &p.positions_m, frames, n)?)?;
    points.set_item("residuals_m", matrix(py, p.residuals_m.clone(), frames, n)?)?;
    points.set_item(
        "labels",
        p.info.iter().map(|i| i.label.clone()).collect::<Vec<_>>(),
    )?;
    points.set_item(
        "descriptions",
        p.info
            .iter()
            .map(|i| i.description.clone())
            .collect::<Vec<_>>(),
    )?;
    points.set_item("rate_hz", p.rate_hz)?;
    points.set_item("source_unit", &p.source_unit)?;
    points.set_item("to_m", p.to_m)?;
    d.set_item("points", points)?;

    let a = &c.analog;
    let analogs = PyDict::new(py);
    analogs.set_item(
        "values",
        matrix(py, a.values.clone(), a.n_samples(), a.channels.len())?,
    )?;
    let col = |f: fn(&comzmp_io::c3d::AnalogChannel) -> String| -> Vec<String> {
        a.channels.iter().map(f).collect()
    };
    analogs.set_item("labels", col(|c| c.label.clone()))?;
    analogs.set_item("descriptions", col(|c| c.description.clone()))?;
    analogs.set_item("units", col(|c| c.si_unit.clone()))?;
    analogs.set_item("source_units", col(|c| c.source_unit.clone()))?;
    analogs.set_item(
        "si_factors",
        a.channels.iter().map(|c| c.si_factor).collect::<Vec<_>>(),
    )?;
    analogs.set_item("rate_hz", a.rate_hz)?;
    analogs.set_item("samples_per_frame", a.samples_per_frame)?;
    d.set_item("analogs", analogs)?;

    let mut warnings = c.warnings.clone();
    let list = PyList::empty(py);
    for (k, r) in plates.iter().enumerate() {
        match r {
            Ok((info, s)) => list.append(plate_dict(py, info, s)?)?,
            Err(problem) => {
                warnings.push(format!("force platform {}: not computed: {problem}", k + 1))
            }
        }
    }
    d.set_item("plates", list)?;
    d.set_item("zero", opts.zero.label())?;
    d.set_item("min_fz_n", opts.min_fz_n)?;

    let events = PyList::empty(py);
    for e in &c.events {
        let ev = PyDict::new(py);
        ev.set_item("label", &e.label)?;
        ev.set_item("context", &e.context)?;
        ev.set_item("time_s", e.time_s)?;
        events.append(ev)?;
    }
    d.set_item("events", events)?;

    d.set_item(
        "parameters",
        C3dParameters {
            inner: c.parameters,
        },
    )?;
    d.set_item("warnings", warnings)?;
    Ok(d)
}

/// The net COP of some plates of a C3D file, with each plate's force and COP: the arrays of
/// `comzmp cop` (a dict the Python layer wraps; see `comzmp.cop`).
#[pyfunction]
#[pyo3(signature = (path, plates = None, min_fz_n = 20.0, zero = "auto"))]
pub fn cop<'py>(
    py: Python<'py>,
    path: PathBuf,
    plates: Option<Vec<usize>>,
    min_fz_n: f64,
    zero: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = plate_options(zero, min_fz_n)?;
    let name = path.display().to_string();
    let numbers = plates.unwrap_or_default();
    let (rate_hz, p, vertical, net) = py.detach(|| -> PyResult<_> {
        let c = open(&path)?;
        let p = recording::plates_of(&c, &name, &numbers, &opts).map_err(errors::recording)?;
        let vertical = p.vertical_axis(&name).map_err(errors::recording)?;
        let refs: Vec<&PlateSignals> = p.signals.iter().map(|(_, s)| s).collect();
        let net = net_cop(&refs);
        Ok((c.analog.rate_hz, p, vertical, net))
    })?;
    let n = net.len();
    let d = PyDict::new(py);
    d.set_item(
        "time_s",
        vector(py, (0..n).map(|i| i as f64 / rate_hz).collect()),
    )?;
    d.set_item("rate_hz", rate_hz)?;
    d.set_item(
        "plates",
        p.signals.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
    )?;
    // Time first: sample i, plate k at i * plates + k.
    let m = p.signals.len();
    let time_first = |f: fn(&PlateSignals) -> &Vec<[f64; 3]>| -> Vec<[f64; 3]> {
        (0..n)
            .flat_map(|i| p.signals.iter().map(move |(_, s)| f(s)[i]))
            .collect()
    };
    d.set_item("force_n", frames3(py, &time_first(|s| &s.force_n), n, m)?)?;
    d.set_item("cop_m", frames3(py, &time_first(|s| &s.cop_m), n, m)?)?;
    d.set_item("net_cop_m", vec3(py, &net)?)?;
    d.set_item("vertical_axis", AXIS_NAMES[vertical])?;
    let [ha, hb] = horizontal_axes(vertical);
    d.set_item("horizontal_axes", (AXIS_NAMES[ha], AXIS_NAMES[hb]))?;
    d.set_item("notes", p.notes)?;
    d.set_item("warnings", p.warnings)?;
    Ok(d)
}
