//! Sessions: a manifest read from a file or built from a dict, its trials processed into arrays,
//! and the identification of its conditions (`comzmp identify`).

use crate::arrays::vector;
use crate::errors;
use comzmp_core::identify::{Method, OmegaMode};
use comzmp_core::processing::ProcessedTrial as CoreTrial;
use comzmp_io::pipeline::{
    Choices, SessionResults, Silent, identify_session, process_trials, session_inputs,
};
use comzmp_io::session::Session as IoSession;
use pyo3::exceptions::PyImportError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;

/// A session manifest (docs/session.md): the subject, the lab's axes, the COM source, the plates,
/// the filter and the trials. Read one with `Session.load(path)`, or build one from a dict with the
/// manifest's sections (`Session.from_dict`).
#[pyclass(module = "comzmp", frozen)]
pub struct Session {
    pub(crate) inner: IoSession,
}

/// A Python value as a TOML value; `key` names it in errors.
fn toml_value(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract().map_err(|_| {
            errors::setting(format!("{key}: the integer does not fit in 64 bits"))
        })?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, item) in d.iter() {
            let name: String = k.extract().map_err(|_| {
                errors::setting(format!("{key}: the keys of a section must be strings"))
            })?;
            if item.is_none() {
                // None means "not given": the manifest's default applies.
                continue;
            }
            let path = if key.is_empty() {
                name.clone()
            } else {
                format!("{key}.{name}")
            };
            t.insert(name, toml_value(&item, &path)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            a.push(toml_value(&item?, &format!("{key}[{i}]"))?);
        }
        return Ok(toml::Value::Array(a));
    }
    // numpy arrays and scalars: as the Python values they hold.
    if v.hasattr("tolist")? {
        let plain = v.call_method0("tolist")?;
        if !plain.is(v) {
            return toml_value(&plain, key);
        }
    }
    // Other integers (with __index__), then other numbers.
    if let Ok(i) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    let type_name = v.get_type().name()?;
    Err(errors::setting(format!(
        "{key}: a value of type {type_name} has no place in a session manifest; give numbers, strings, lists or dicts"
    )))
}

/// A dict (or other mapping of sections) as TOML text; `what` names it in errors.
pub fn toml_text(v: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    if v.cast::<PyDict>().is_err() {
        return Err(errors::setting(format!(
            "{what}: give a dict of sections (or TOML text)"
        )));
    }
    toml::to_string(&toml_value(v, "")?).map_err(|e| errors::setting(format!("{what}: {e}")))
}

#[pymethods]
impl Session {
    /// Read and validate a manifest (TOML); its trial files are relative to its folder.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py
            .detach(|| IoSession::from_path(&path))
            .map_err(errors::session)?;
        Ok(Self { inner })
    }

    /// Build a session from a dict with the manifest's sections (`subject`, `lab`, `com`,
    /// `plates`, `filter`, `events` and `trial`, a list of dicts), validated as a manifest is;
    /// trial files are relative to `base_dir`. A key set to None is left out (its default applies).
    #[staticmethod]
    #[pyo3(signature = (manifest, base_dir = PathBuf::from(".")))]
    fn from_dict(manifest: &Bound<'_, PyAny>, base_dir: PathBuf) -> PyResult<Self> {
        let text = toml_text(manifest, "Session.from_dict")?;
        let path = base_dir.join("<session dict>");
        let inner =
            IoSession::parse(&text, &path).map_err(|e| errors::session_from_dict(&e, &text))?;
        Ok(Self { inner })
    }

    /// The manifest as TOML text (every setting written out): save it as `session.toml` beside
    /// the trial folder to run the same session from the command line.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The manifest's path (or `<session dict>` in `base_dir` for a session built from a dict).
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.path.clone()
    }

    /// Body mass (kg).
    #[getter]
    fn mass_kg(&self) -> f64 {
        self.inner.mass_kg
    }

    /// The trials: dicts with `file` (resolved), `file_text` (as written), `motion`, `condition`
    /// and `output_stem`.
    #[getter]
    fn trials<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for t in &self.inner.trials {
            let d = PyDict::new(py);
            d.set_item("file", t.file.clone())?;
            d.set_item("file_text", &t.file_text)?;
            d.set_item("motion", t.motion.label())?;
            d.set_item("condition", &t.condition)?;
            d.set_item("output_stem", &t.output_stem)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The condition labels, in manifest order.
    #[getter]
    fn conditions(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for t in &self.inner.trials {
            if !out.contains(&t.condition) {
                out.push(t.condition.clone());
            }
        }
        out
    }

    /// Process every trial (read, COM and ZMP, zero-phase filter, derivatives, valid start,
    /// trimming) on all cores: a list of `ProcessedTrial` in manifest order.
    fn process(&self, py: Python<'_>) -> PyResult<Vec<ProcessedTrial>> {
        let processed = py
            .detach(|| process_trials(&self.inner, &Silent))
            .map_err(errors::pipeline)?;
        Ok(self
            .inner
            .trials
            .iter()
            .zip(processed)
            .map(|(t, p)| ProcessedTrial {
                file: t.file.clone(),
                motion: t.motion.label(),
                condition: t.condition.clone(),
                output_stem: t.output_stem.clone(),
                inner: p,
            })
            .collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "Session({:?}, {} trials, conditions {:?})",
            self.inner.path.display().to_string(),
            self.inner.trials.len(),
            self.conditions()
        )
    }
}

/// One processed trial: time series in SI units at the point rate, lateral axis as the session
/// says, and the valid span used by the identification.
#[pyclass(module = "comzmp", frozen)]
pub struct ProcessedTrial {
    inner: CoreTrial,
    file: PathBuf,
    motion: &'static str,
    condition: String,
    output_stem: String,
}

#[pymethods]
impl ProcessedTrial {
    /// The time series as a dict of 1-D arrays (the columns of the `process` CSV files): `time_s`,
    /// `x_m`, `xd_m_s`, `xdd_m_s2` (lateral COM), `z_m`, `zd_m_s`, `zdd_m_s2` (COM height),
    /// `zmp_m`, `fz_n`, `omega2_phys`, `assist_n`, `fx_feet_n`, `zmp_lp20_m`, and `valid` (bool:
    /// from the valid start to the trim).
    #[getter]
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, series) in CoreTrial::SERIES {
            d.set_item(name, vector(py, series(&self.inner).clone()))?;
        }
        let t = &self.inner;
        let valid: Vec<bool> = (0..t.time_s.len())
            .map(|i| i >= t.valid_start && i < t.valid_end)
            .collect();
        d.set_item("valid", numpy::PyArray1::from_vec(py, valid))?;
        Ok(d)
    }

    /// The arrays as a pandas DataFrame (pandas is not a dependency of comzmp: install it to use this).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pandas = py.import("pandas").map_err(|_| {
            PyImportError::new_err("ProcessedTrial.to_pandas needs pandas: pip install pandas")
        })?;
        pandas.call_method1("DataFrame", (self.arrays(py)?,))
    }

    /// The trial's file.
    #[getter]
    fn file(&self) -> PathBuf {
        self.file.clone()
    }
    /// Motion type (a, c, d, e, push, quiet).
    #[getter]
    fn motion(&self) -> &'static str {
        self.motion
    }
    /// Condition label.
    #[getter]
    fn condition(&self) -> String {
        self.condition.clone()
    }
    /// The name of this trial's outputs.
    #[getter]
    fn output_stem(&self) -> String {
        self.output_stem.clone()
    }
    /// Point rate (Hz).
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.inner.rate_hz
    }
    /// Index of the valid start.
    #[getter]
    fn valid_start(&self) -> usize {
        self.inner.valid_start
    }
    /// One past the last valid sample.
    #[getter]
    fn valid_end(&self) -> usize {
        self.inner.valid_end
    }
    /// The valid start (s).
    #[getter]
    fn valid_start_s(&self) -> f64 {
        self.inner.valid_start_s()
    }
    /// What processing found worth knowing (a short trial, a late valid start, ...).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }
    /// Number of samples.
    fn __len__(&self) -> usize {
        self.inner.time_s.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "ProcessedTrial({:?}, motion {:?}, condition {:?}, {} samples at {} Hz, valid {}..{})",
            self.file.display().to_string(),
            self.motion,
            self.condition,
            self.inner.time_s.len(),
            self.inner.rate_hz,
            self.inner.valid_start,
            self.inner.valid_end
        )
    }
}

/// The identification of every condition of a session (what `comzmp identify` computes).
#[pyclass(module = "comzmp", frozen)]
pub struct NativeResults {
    inner: SessionResults,
    inputs: Vec<PathBuf>,
}

#[pymethods]
impl NativeResults {
    /// results.json as text (what `comzmp identify --json` prints).
    fn to_json(&self) -> String {
        self.inner.to_json_string()
    }
    /// The tables of `comzmp identify` (like the paper's Tables II and III).
    fn table(&self) -> String {
        self.inner.table()
    }
    /// Parameters whose status is not `identified`.
    fn not_identified(&self) -> usize {
        self.inner.not_identified()
    }
    /// Write results.json, table.txt and switches.csv into `folder` (created), atomically.
    fn write(&self, py: Python<'_>, folder: PathBuf) -> PyResult<()> {
        py.detach(|| -> PyResult<()> {
            std::fs::create_dir_all(&folder).map_err(|e| {
                errors::file(format!(
                    "{}: cannot create the output folder ({e})",
                    folder.display()
                ))
            })?;
            let inputs: Vec<&std::path::Path> = self.inputs.iter().map(PathBuf::as_path).collect();
            self.inner.write(&folder, &inputs).map_err(errors::write)
        })
    }
}

/// The session of a `Session` or of a manifest's path.
fn session_of(py: Python<'_>, session: &Bound<'_, PyAny>) -> PyResult<IoSession> {
    if let Ok(s) = session.cast::<Session>() {
        return Ok(s.get().inner.clone());
    }
    let path: PathBuf = session.extract().map_err(|_| {
        errors::setting("identify: give a comzmp.Session or the path of a session manifest")
    })?;
    py.detach(|| IoSession::from_path(&path))
        .map_err(errors::session)
}

/// Identify every condition of a session (see `comzmp.identify`).
#[pyfunction]
#[pyo3(signature = (session, method = "structured", omega = "auto", bootstrap = 200, seed = 1, loto = true, max_delay_s = 0.3, switch_guard_s = 0.1, start_guard_s = None, jump_guard_s = None, end_guard_s = None))]
#[allow(clippy::too_many_arguments)]
pub fn identify(
    py: Python<'_>,
    session: &Bound<'_, PyAny>,
    method: &str,
    omega: &str,
    bootstrap: usize,
    seed: u64,
    loto: bool,
    max_delay_s: f64,
    switch_guard_s: f64,
    start_guard_s: Option<f64>,
    jump_guard_s: Option<f64>,
    end_guard_s: Option<f64>,
) -> PyResult<NativeResults> {
    let method = Method::from_label(method).ok_or_else(|| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.label()).collect();
        errors::setting(format!(
            "method={method:?}: use one of {}",
            names.join(", ")
        ))
    })?;
    let omega = OmegaMode::from_label(omega).ok_or_else(|| {
        let names: Vec<&str> = OmegaMode::ALL.iter().map(|m| m.label()).collect();
        errors::setting(format!("omega={omega:?}: use one of {}", names.join(", ")))
    })?;
    let session = session_of(py, session)?;
    let settings = Choices {
        method,
        omega,
        bootstrap,
        seed,
        loto,
        max_delay_s,
        switch_guard_s,
        start_guard_s,
        jump_guard_s,
        end_guard_s,
    }
    .settings()
    .map_err(errors::pipeline)?;
    let inner = py
        .detach(|| identify_session(&session, &settings, &Silent))
        .map_err(errors::pipeline)?;
    let inputs = session_inputs(&session)
        .into_iter()
        .map(PathBuf::from)
        .collect();
    Ok(NativeResults { inner, inputs })
}
