//! Reading a manifest: the TOML sections into a [`Session`], every value checked, errors with
//! the line and the fix.

use super::*;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Raw {
    subject: RawSubject,
    lab: Option<RawLab>,
    com: Option<RawCom>,
    plates: Option<RawPlates>,
    filter: Option<RawFilter>,
    events: Option<RawEvents>,
    text: Option<RawText>,
    #[serde(default)]
    trial: Vec<RawTrial>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEvents {
    valid_start: Option<String>,
    valid_start_context: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSubject {
    id: Option<String>,
    mass_kg: f64,
    height_m: Option<f64>,
    sex: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLab {
    lateral_axis: Option<String>,
    vertical_axis: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCom {
    source: Option<String>,
    point: Option<String>,
    file_lateral_axis: Option<String>,
    file_vertical_axis: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPlates {
    feet: Vec<i64>,
    assist: Option<i64>,
    zero: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawText {
    layout: Option<String>,
    cop: Option<Vec<String>>,
    force: Option<Vec<String>>,
    force_on: Option<String>,
    #[serde(default)]
    units: std::collections::BTreeMap<String, String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFilter {
    order: Option<i64>,
    cutoff_hz: Option<f64>,
    padding: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTrial {
    file: String,
    motion: String,
    condition: Option<String>,
    com_file: Option<String>,
}

pub(super) fn com_needs_sex(raw: &Raw) -> bool {
    raw.com
        .as_ref()
        .and_then(|c| c.source.as_deref())
        .is_some_and(|s| s == "segments")
}

/// The 1-based line of byte offset `at`.
pub(super) fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].matches('\n').count() + 1
}

/// The line of the first `key =` in `[section]` (in the `nth` `[[trial]]` for `section =
/// "trial"), for value errors; 1 where there is none.
pub(super) fn key_line(text: &str, section: &str, key: &str, nth: usize) -> usize {
    let mut found = 1;
    key_lines(text, section, key, |seen, line| {
        let hit = section != "trial" || seen == nth + 1;
        if hit {
            found = line;
        }
        hit
    });
    found
}

/// The line of `key =` in each `[[trial]]` in order (1 where a trial has none): one scan of the
/// text, where [`key_line`] per trial would scan it once per trial.
pub(super) fn trial_key_lines(text: &str, key: &str, trials: usize) -> Vec<usize> {
    let mut lines = vec![1; trials];
    key_lines(text, "trial", key, |seen, line| {
        if let Some(slot) = seen.checked_sub(1).and_then(|k| lines.get_mut(k)) {
            if *slot == 1 {
                *slot = line;
            }
        }
        false
    });
    lines
}

/// Call `hit(tables of [[section]] seen so far, line)` at each `key =` line inside `[section]`
/// or `[[section]]` until it returns true.
fn key_lines(text: &str, section: &str, key: &str, mut hit: impl FnMut(usize, usize) -> bool) {
    let mut in_section = false;
    let mut seen = 0usize;
    for (i, l) in text.lines().enumerate() {
        let t = l.trim();
        if t.starts_with('[') {
            let name = t.trim_matches(|c| c == '[' || c == ']').trim();
            in_section = name == section;
            if in_section && t.starts_with("[[") {
                seen += 1;
            }
            continue;
        }
        let is_key = t.split('=').next().is_some_and(|k| k.trim() == key);
        if in_section && is_key && !t.is_empty() && hit(seen, i + 1) {
            return;
        }
    }
}

pub(super) fn parse_axis(s: &str) -> Option<Axis> {
    let (sign, rest) = match s.trim().strip_prefix('-') {
        Some(r) => (-1.0, r),
        None => (1.0, s.trim().trim_start_matches('+')),
    };
    let index = match rest.to_ascii_lowercase().as_str() {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        _ => return None,
    };
    Some(Axis { index, sign })
}

impl Session {
    /// Read and validate a manifest.
    pub fn from_path(path: &Path) -> Result<Self, SessionError> {
        let text = crate::read_input_text(path).map_err(|e| SessionError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&text, path)
    }

    /// Parse a manifest's text; `path` names it and anchors the trial files.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SessionError> {
        Self::parse_with(text, path, true)
    }

    /// Read a manifest for its set-up alone (`[subject]`, `[lab]`, `[plates]`, ...): its `[[trial]]`
    /// entries may be none (the live display's input from a capture system needs the lab's axes,
    /// the foot plates and the mass, not recordings); those it has are checked as always.
    pub fn setup_from_path(path: &Path) -> Result<Self, SessionError> {
        let text = crate::read_input_text(path).map_err(|e| SessionError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse_with(&text, path, false)
    }

    fn parse_with(text: &str, path: &Path, need_trials: bool) -> Result<Self, SessionError> {
        let m = Manifest {
            text,
            path: path.display().to_string(),
        };
        let raw: Raw = toml::from_str(text).map_err(|e| SessionError::Syntax {
            path: m.path.clone(),
            line: e.span().map(|s| line_of(text, s.start)).unwrap_or(1),
            message: format!(
                "{}; see the manifest schema in docs/session.md",
                e.message().trim_end_matches('\n')
            ),
        })?;
        let sex = m.subject(&raw)?;
        let (lateral, vertical) = m.lab(raw.lab.as_ref())?;
        let com = m.com(raw.com.as_ref())?;
        let (feet, assist, zero) = match &raw.plates {
            Some(p) => m.plates(p)?,
            None => (Vec::new(), None, ZeroPolicy::Auto),
        };
        let (order, cutoff_hz, padding) = m.filter(raw.filter.as_ref())?;
        let valid_start_event = m.events(raw.events.as_ref())?;
        let text_columns = m.text(raw.text.as_ref())?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let trials = m.trials(&raw.trial, &com, &dir, need_trials)?;
        let c3d_trials = trials.iter().filter(|t| is_c3d(&t.file)).count();
        if c3d_trials > 0 && feet.is_empty() {
            return Err(m.value(
                "plates",
                "feet",
                0,
                format!("{c3d_trials} trials are C3D files: name their foot plates under [plates], e.g. feet = [1, 2]"),
            ));
        }
        let is_text = |t: &Trial| !is_c3d(&t.file) && !is_mot(&t.file);
        if trials.iter().any(is_text) && text_columns.is_none() {
            let first = trials.iter().position(is_text).unwrap_or(0);
            return Err(m.value(
                "trial",
                "file",
                first,
                format!(
                    "file = {:?} is no C3D file: a force-plate text export needs a [text] section naming its columns (layout = \"bds\" or \"pds\", or cop = [LATERAL, AP] and force = [LATERAL, AP, VERTICAL]; docs/session.md)",
                    trials[first].file_text
                ),
            ));
        }
        if c3d_trials < trials.len() && raw.subject.height_m.is_none() {
            return Err(m.value(
                "subject",
                "mass_kg",
                0,
                "text and .mot trials take their COM from force integration, whose height is 0.55 of the body's: add height_m under [subject]".into(),
            ));
        }
        Ok(Session {
            path: path.to_path_buf(),
            subject_id: raw.subject.id.clone(),
            mass_kg: raw.subject.mass_kg,
            height_m: raw.subject.height_m,
            sex,
            lateral,
            vertical,
            com,
            feet,
            assist,
            filter_order: order,
            cutoff_hz,
            padding,
            valid_start_event,
            zero,
            text: text_columns,
            trials,
        })
    }
}

/// The manifest being read, section by section: its text (for the lines of errors) and its path
/// as written.
struct Manifest<'a> {
    text: &'a str,
    path: String,
}

impl Manifest<'_> {
    /// A value error at `key` of the `nth` `[section]` (or `[[section]]`).
    fn value(&self, section: &str, key: &str, nth: usize, message: String) -> SessionError {
        SessionError::Value {
            path: self.path.clone(),
            line: key_line(self.text, section, key, nth),
            message,
        }
    }

    /// `[subject]`: the mass and height checked; the sex (needed by the segmental COM).
    fn subject(&self, raw: &Raw) -> Result<Option<Sex>, SessionError> {
        let s = &raw.subject;
        if !(s.mass_kg.is_finite() && s.mass_kg > 0.0 && s.mass_kg < 500.0) {
            return Err(self.value(
                "subject",
                "mass_kg",
                0,
                format!(
                    "mass_kg = {} is not a body mass: give kilograms, e.g. 70.0",
                    s.mass_kg
                ),
            ));
        }
        if let Some(h) = s.height_m {
            if !(h.is_finite() && h > 0.3 && h < 3.0) {
                return Err(self.value(
                    "subject",
                    "height_m",
                    0,
                    format!("height_m = {h} is not a body height: give metres, e.g. 1.81"),
                ));
            }
        }
        let sex = match s.sex.as_deref() {
            None => None,
            Some("male") => Some(Sex::Male),
            Some("female") => Some(Sex::Female),
            Some(other) => {
                return Err(self.value(
                    "subject",
                    "sex",
                    0,
                    format!("sex = {other:?}: use \"male\" or \"female\" (de Leva's tables)"),
                ));
            }
        };
        if com_needs_sex(raw) && sex.is_none() {
            return Err(self.value(
                "com",
                "source",
                0,
                "source = \"segments\" needs the subject's sex for de Leva's tables: add sex = \"male\" or \"female\" under [subject]".into(),
            ));
        }
        Ok(sex)
    }

    /// `[lab]`: the lateral and vertical axes (x and z by default).
    fn lab(&self, lab: Option<&RawLab>) -> Result<(Axis, Axis), SessionError> {
        let lat_text = lab
            .and_then(|l| l.lateral_axis.clone())
            .unwrap_or_else(|| "x".into());
        let lateral = parse_axis(&lat_text).ok_or_else(|| {
            self.value(
                "lab",
                "lateral_axis",
                0,
                format!("lateral_axis = {lat_text:?}: use \"x\", \"y\" or \"z\" (a horizontal lab axis), with \"-\" to flip"),
            )
        })?;
        let ver_text = lab
            .and_then(|l| l.vertical_axis.clone())
            .unwrap_or_else(|| "z".into());
        let vertical = parse_axis(&ver_text)
            .filter(|a| a.index != lateral.index)
            .ok_or_else(|| {
                self.value(
                    "lab",
                    "vertical_axis",
                    0,
                    format!("vertical_axis = {ver_text:?}: use \"z\" (or \"y\" for Y-up labs), not the lateral axis"),
                )
            })?;
        Ok((lateral, vertical))
    }

    /// `[com]`: where the COM comes from.
    fn com(&self, com_raw: Option<&RawCom>) -> Result<ComSource, SessionError> {
        let source = com_raw
            .and_then(|c| c.source.clone())
            .unwrap_or_else(|| "point".into());
        Ok(match source.as_str() {
            "point" => ComSource::Point(
                com_raw
                    .and_then(|c| c.point.clone())
                    .unwrap_or_else(|| "CentreOfMass".into()),
            ),
            "force-integration" => ComSource::ForceIntegration,
            "segments" => ComSource::Segments,
            "opensim" => {
                let axis = |key: &str, v: Option<String>, default: &str| {
                    let text = v.unwrap_or_else(|| default.into());
                    parse_axis(&text).ok_or_else(|| {
                        self.value(
                            "com",
                            key,
                            0,
                            format!(
                                "{key} = {text:?}: use \"x\", \"y\" or \"z\", with \"-\" to flip"
                            ),
                        )
                    })
                };
                ComSource::OpenSim {
                    prefix: com_raw
                        .and_then(|c| c.point.clone())
                        .unwrap_or_else(|| "center_of_mass".into()),
                    lateral: axis(
                        "file_lateral_axis",
                        com_raw.and_then(|c| c.file_lateral_axis.clone()),
                        "z",
                    )?,
                    vertical: axis(
                        "file_vertical_axis",
                        com_raw.and_then(|c| c.file_vertical_axis.clone()),
                        "y",
                    )?,
                }
            }
            other => {
                return Err(self.value(
                    "com",
                    "source",
                    0,
                    format!(
                        "source = {other:?}: use \"point\", \"force-integration\", \"segments\" or \"opensim\""
                    ),
                ));
            }
        })
    }

    /// `[plates]`: the foot plates, the assist plate and the baseline policy.
    fn plates(
        &self,
        plates: &RawPlates,
    ) -> Result<(Vec<usize>, Option<usize>, ZeroPolicy), SessionError> {
        let plate = |v: i64, key: &str| -> Result<usize, SessionError> {
            if (1..=64).contains(&v) {
                Ok(v as usize)
            } else {
                Err(self.value(
                    "plates",
                    key,
                    0,
                    format!("{key}: plate {v} is not a force-platform number; they count from 1"),
                ))
            }
        };
        if plates.feet.is_empty() {
            return Err(self.value(
                "plates",
                "feet",
                0,
                "feet = []: name the foot plates, e.g. feet = [1, 2]".into(),
            ));
        }
        let feet = plates
            .feet
            .iter()
            .map(|&v| plate(v, "feet"))
            .collect::<Result<Vec<_>, _>>()?;
        let assist = plates.assist.map(|v| plate(v, "assist")).transpose()?;
        if let Some(a) = assist {
            if feet.contains(&a) {
                return Err(self.value(
                    "plates",
                    "assist",
                    0,
                    format!(
                        "assist = {a} is also a foot plate: the assist plate is never part of the ZMP"
                    ),
                ));
            }
        }
        let zero = match plates
            .zero
            .as_deref()
            .map(|l| (l, ZeroPolicy::from_label(l)))
        {
            None => ZeroPolicy::Auto,
            Some((_, Some(zero))) => zero,
            Some((other, None)) => {
                return Err(self.value(
                    "plates",
                    "zero",
                    0,
                    format!(
                        "zero = {other:?}: use \"auto\" (default: subtract the FORCE_PLATFORM:ZERO baseline unless the subject stood on the plate then), \"as-specified\" or \"never\""
                    ),
                ));
            }
        };
        Ok((feet, assist, zero))
    }

    /// `[text]`: the columns of force-plate text exports.
    fn text(&self, raw: Option<&RawText>) -> Result<Option<TextColumns>, SessionError> {
        let Some(t) = raw else { return Ok(None) };
        let units: Vec<(String, String)> = t
            .units
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let mut columns = match (&t.layout, &t.cop, &t.force) {
            (Some(name), None, None) => TextColumns::of_layout(name).ok_or_else(|| {
                self.value(
                    "text",
                    "layout",
                    0,
                    format!("layout = {name:?}: use \"bds\" or \"pds\", or name the columns with cop and force instead"),
                )
            })?,
            (Some(_), _, _) => {
                return Err(self.value(
                    "text",
                    "layout",
                    0,
                    "give either layout or cop and force, not both".into(),
                ));
            }
            (None, Some(cop), Some(force)) => {
                let (Ok(cop), Ok(force)) = (
                    <[String; 2]>::try_from(cop.clone()),
                    <[String; 3]>::try_from(force.clone()),
                ) else {
                    return Err(self.value(
                        "text",
                        "cop",
                        0,
                        "cop = [LATERAL, ANTERO_POSTERIOR] and force = [LATERAL, ANTERO_POSTERIOR, VERTICAL]: column names".into(),
                    ));
                };
                let force_on_subject = match t.force_on.as_deref() {
                    Some("subject") => true,
                    Some("plate") => false,
                    other => {
                        return Err(self.value(
                            "text",
                            "force_on",
                            0,
                            format!("force_on = {other:?}: say whether the force columns are the reaction on the subject (\"subject\") or the force on the plate (\"plate\")"),
                        ));
                    }
                };
                TextColumns {
                    layout: None,
                    cop,
                    force,
                    force_on_subject,
                    units: Vec::new(),
                }
            }
            _ => {
                return Err(self.value(
                    "text",
                    "cop",
                    0,
                    "name the columns: layout = \"bds\" or \"pds\", or cop = [LATERAL, AP] and force = [LATERAL, AP, VERTICAL] with force_on".into(),
                ));
            }
        };
        if t.layout.is_some() && t.force_on.is_some() {
            return Err(self.value(
                "text",
                "force_on",
                0,
                "a layout fixes force_on: leave it out".into(),
            ));
        }
        // The manifest's units come after the layout's: they win.
        columns.units.extend(units);
        Ok(Some(columns))
    }

    /// `[filter]`: order, cutoff and padding of the zero-phase filter.
    fn filter(&self, filter: Option<&RawFilter>) -> Result<(usize, f64, Padding), SessionError> {
        let order = filter.and_then(|f| f.order).unwrap_or(2);
        if !(1..=4).contains(&order) {
            return Err(self.value(
                "filter",
                "order",
                0,
                format!("order = {order}: use 1 to 4 (the paper uses 2)"),
            ));
        }
        let cutoff_hz = filter.and_then(|f| f.cutoff_hz).unwrap_or(2.0);
        if !(cutoff_hz.is_finite() && cutoff_hz >= MIN_CUTOFF_HZ) {
            return Err(self.value(
                "filter",
                "cutoff_hz",
                0,
                format!(
                    "cutoff_hz = {cutoff_hz}: give a frequency of at least {MIN_CUTOFF_HZ} Hz (the paper uses 2.0; a lower cutoff smooths over more than a trial lasts)"
                ),
            ));
        }
        let padding = match filter.and_then(|f| f.padding.as_deref()) {
            None | Some("odd-1s") => Padding::Seconds(1.0),
            Some("scipy") => Padding::Scipy,
            Some(other) => {
                return Err(self.value(
                    "filter",
                    "padding",
                    0,
                    format!(
                        "padding = {other:?}: use \"odd-1s\" (default: 1 s of odd padding) or \"scipy\" (scipy filtfilt's 3 (order + 1) samples, for comparison)"
                    ),
                ));
            }
        };
        Ok((order as usize, cutoff_hz, padding))
    }

    /// `[events]`: the label of the event that marks a valid start.
    fn events(&self, events: Option<&RawEvents>) -> Result<EventName, SessionError> {
        let valid_start_event = EventName {
            label: events
                .and_then(|e| e.valid_start.clone())
                .unwrap_or_else(|| DEFAULT_VALID_START_EVENT.into()),
            context: events.and_then(|e| e.valid_start_context.clone()),
        };
        if valid_start_event.label.trim().is_empty() {
            return Err(self.value(
                "events",
                "valid_start",
                0,
                "valid_start = \"\": give the label of the C3D event that marks a valid start (default \"Valid start\")".into(),
            ));
        }
        Ok(valid_start_event)
    }

    /// `[[trial]]`: the trials (files relative to `dir`, the manifest's folder), each listed once,
    /// with output names that do not collide.
    fn trials(
        &self,
        raw_trials: &[RawTrial],
        com: &ComSource,
        dir: &Path,
        need_trials: bool,
    ) -> Result<Vec<Trial>, SessionError> {
        let mut trials = Vec::with_capacity(raw_trials.len());
        let mut seen: std::collections::HashMap<PathBuf, usize> =
            std::collections::HashMap::with_capacity(raw_trials.len());
        let file_lines = trial_key_lines(self.text, "file", raw_trials.len());
        for (i, t) in raw_trials.iter().enumerate() {
            let motion = match t.motion.as_str() {
                "a" => Motion::A,
                "c" => Motion::C,
                "d" => Motion::D,
                "e" => Motion::E,
                "push" => Motion::Push,
                "quiet" => Motion::Quiet,
                other => {
                    return Err(self.value(
                        "trial",
                        "motion",
                        i,
                        format!(
                            "motion = {other:?}: use \"a\", \"c\", \"d\", \"e\", \"push\" or \"quiet\""
                        ),
                    ));
                }
            };
            // A trial listed twice would count twice (and write one output over the other).
            let file = dir.join(&t.file);
            let identity = crate::file_identity(&file);
            if let Some(&k) = seen.get(&identity) {
                return Err(self.value(
                    "trial",
                    "file",
                    i,
                    format!(
                        "file = {:?} is listed already (trial {} of the manifest, file = {:?}): list each recording once",
                        t.file,
                        k + 1,
                        raw_trials[k].file
                    ),
                ));
            }
            seen.insert(identity, i);
            let com_file = t.com_file.as_ref().map(|f| dir.join(f));
            if matches!(*com, ComSource::OpenSim { .. }) && com_file.is_none() {
                return Err(self.value(
                    "trial",
                    "file",
                    i,
                    format!(
                        "[com] source = \"opensim\" needs com_file = \"....sto\" in every [[trial]] (the OpenSim file with the COM of {})",
                        t.file
                    ),
                ));
            }
            trials.push(Trial {
                com_file,
                com_file_text: t.com_file.clone(),
                output_stem: String::new(),
                file,
                file_text: t.file.clone(),
                motion,
                condition: t.condition.clone().unwrap_or_else(|| "default".into()),
                line: file_lines[i],
            });
        }
        // Output names: the paths without the folders every trial shares, made unique.
        let texts: Vec<&str> = raw_trials.iter().map(|t| t.file.as_str()).collect();
        for (t, stem) in trials.iter_mut().zip(trial_stems(&texts)) {
            t.output_stem = stem;
        }
        self.condition_stems(&trials)?;
        if trials.is_empty() && need_trials {
            return Err(SessionError::Value {
                path: self.path.clone(),
                line: line_of(self.text, self.text.len()),
                message: "no [[trial]] entries: add one per recording, with file and motion".into(),
            });
        }
        Ok(trials)
    }

    /// Conditions name their figures: two that map to one file name would share them.
    fn condition_stems(&self, trials: &[Trial]) -> Result<(), SessionError> {
        let mut stems: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
        for (i, t) in trials.iter().enumerate() {
            let key = condition_stem(&t.condition).to_ascii_lowercase();
            let first = *stems.entry(key).or_insert(i);
            if let Some(u) = Some(&trials[first]).filter(|u| u.condition != t.condition) {
                return Err(self.value(
                    "trial",
                    "condition",
                    i,
                    format!(
                        "condition = {:?} and {:?} (line {}) would share their output files ({}): rename one",
                        t.condition,
                        u.condition,
                        u.line,
                        condition_stem(&t.condition)
                    ),
                ));
            }
        }
        Ok(())
    }
}
