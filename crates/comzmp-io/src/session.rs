//! The session manifest: a TOML file naming a subject, the lab's axes, the COM source, the plates,
//! the filter and the trials (files relative to the manifest).
//!
//! ```toml
//! [subject]
//! mass_kg = 70.0
//! height_m = 1.81
//! [lab]
//! lateral_axis = "x"        # "x", "-x", "y" or "-y": the lab axis along which the subject sways
//! vertical_axis = "z"
//! [com]
//! source = "point"          # "point" | "force-integration" | "segments"
//! point = "CentreOfMass"
//! [plates]
//! feet = [1, 2]             # 1-based force-platform numbers
//! assist = 3                # optional: the plate the subject leans on before a valid start
//! zero = "auto"             # FORCE_PLATFORM:ZERO: "auto" | "as-specified" | "never"
//! [filter]
//! order = 2
//! cutoff_hz = 2.0
//! [events]                      # optional
//! valid_start = "Valid start"     # the C3D event label of a valid start (default)
//! # valid_start_context = "General"
//! [[trial]]
//! file = "trials/d_left_03.c3d"   # relative to the manifest
//! motion = "d"                    # a | c | d | e | push | quiet
//! condition = "uncontrolled-height"
//! ```
//!
//! Unknown keys and bad values are errors that give the line and the fix.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III (the protocol and its measurements).

pub use comzmp_core::segments::Sex;

/// The lowest `[filter] cutoff_hz` accepted (Hz): its time scale, 10 s, already exceeds a trial;
/// lower ones only cost time and memory (the filter's response length grows as 1/cutoff).
pub const MIN_CUTOFF_HZ: f64 = 0.1;
use crate::forceplate::ZeroPolicy;
use comzmp_core::signal::Padding;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Errors reading a manifest.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// The file cannot be read.
    #[error("{path}: cannot read the session manifest: {message}")]
    Read {
        /// File.
        path: String,
        /// The cause.
        message: String,
    },
    /// TOML syntax, an unknown key or a value of the wrong type.
    #[error("{path}: line {line}: {message}")]
    Syntax {
        /// File.
        path: String,
        /// Line (1-based).
        line: usize,
        /// What the TOML reader says, with the fix where one is known.
        message: String,
    },
    /// A value that reads but is not allowed.
    #[error("{path}: line {line}: {message}")]
    Value {
        /// File.
        path: String,
        /// Line (1-based) of the key.
        line: usize,
        /// What is wrong and what to do.
        message: String,
    },
}

/// The lab axis along which the subject sways, with its sign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// 0 = x, 1 = y, 2 = z.
    pub index: usize,
    /// +1 or -1.
    pub sign: f64,
}

/// Where the COM comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ComSource {
    /// A named point (C3D) or column prefix (OpenSim .sto).
    Point(String),
    /// Double integration of the plates' horizontal force (quiet standing only).
    ForceIntegration,
    /// Segmental model from markers (de Leva 1996).
    Segments,
    /// Columns `{prefix}_X`, `_Y`, `_Z` of an OpenSim `.sto` per trial (e.g. BodyKinematics'
    /// `center_of_mass`), with the file's own lateral and vertical axes.
    OpenSim {
        /// Column prefix.
        prefix: String,
        /// The file's lateral axis (often "z" in OpenSim's ground frame).
        lateral: Axis,
        /// The file's vertical axis (OpenSim: "y").
        vertical: Axis,
    },
}

/// A motion type of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MotionType {
    /// (a)
    A,
    /// (c)
    C,
    /// (d)
    D,
    /// (e)
    E,
    /// Push-back.
    Push,
    /// Quiet standing.
    Quiet,
}

/// One trial of the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The file, resolved against the manifest's folder.
    pub file: PathBuf,
    /// The file as written.
    pub file_text: String,
    /// Motion type.
    pub motion: MotionType,
    /// Condition label (e.g. `uncontrolled-height`).
    pub condition: String,
    /// Line of the `[[trial]]` entry.
    pub line: usize,
    /// OpenSim `.sto` with the COM, resolved against the manifest's folder (`com_file`).
    pub com_file: Option<PathBuf>,
    /// The name of this trial's outputs (CSV, figures), unique in the session ([`trial_stems`]).
    pub output_stem: String,
}

/// A condition label as the stem of its figures: ASCII letters and digits kept, anything else `_`
/// (`controlled-height` gives `controlled_height`). Two conditions of a session may not share one.
pub fn condition_stem(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// A file or folder name as part of an output name: ASCII letters, digits, `-` and `.` kept,
/// anything else `_`.
pub fn output_stem(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The output stems of trial files as written in the manifest: each path without its extension
/// and without the leading folders all of them share, its parts joined by `_` ([`output_stem`]
/// each); then `_2`, `_3`, ... for a stem taken already (case-insensitively) or equal to
/// `summary`. So `trials/d_left_03.c3d` gives `d_left_03`, and `s1/trial.c3d` beside
/// `s2/trial.c3d` gives `s1_trial` and `s2_trial`.
pub fn trial_stems(files: &[&str]) -> Vec<String> {
    let parts: Vec<Vec<String>> = files
        .iter()
        .map(|f| {
            Path::new(f)
                .with_extension("")
                .components()
                .filter_map(|c| match c {
                    std::path::Component::Normal(x) => Some(output_stem(&x.to_string_lossy())),
                    std::path::Component::ParentDir => Some("up".into()),
                    _ => None,
                })
                .collect()
        })
        .collect();
    // Folders shared by every trial (never the file name itself).
    let mut common = parts
        .iter()
        .map(|p| p.len().saturating_sub(1))
        .min()
        .unwrap_or(0);
    if let Some(first) = parts.first() {
        for p in &parts[1..] {
            common = common.min(first.iter().zip(p).take_while(|(a, b)| a == b).count());
        }
    }
    let mut out: Vec<String> = Vec::with_capacity(files.len());
    for p in &parts {
        let base = if p.len() > common {
            p[common..].join("_")
        } else {
            "trial".into()
        };
        let mut stem = base.clone();
        let mut k = 1;
        while stem.eq_ignore_ascii_case("summary")
            || out.iter().any(|u| u.eq_ignore_ascii_case(&stem))
        {
            k += 1;
            stem = format!("{base}_{k}");
        }
        out.push(stem);
    }
    out
}

/// A validated session manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    /// The manifest's path.
    pub path: PathBuf,
    /// Body mass (kg).
    pub mass_kg: f64,
    /// Body height (m), if given.
    pub height_m: Option<f64>,
    /// Sex, if given (needed by the segmental COM).
    pub sex: Option<Sex>,
    /// Lateral axis.
    pub lateral: Axis,
    /// Vertical axis.
    pub vertical: Axis,
    /// COM source.
    pub com: ComSource,
    /// Foot plates (1-based).
    pub feet: Vec<usize>,
    /// Assist plate (1-based), if any.
    pub assist: Option<usize>,
    /// Filter order.
    pub filter_order: usize,
    /// Filter design cutoff (Hz) of each pass.
    pub cutoff_hz: f64,
    /// Padding of the zero-phase filter.
    pub padding: Padding,
    /// The C3D event that marks a valid start where the assist plate shows no release.
    pub valid_start_event: EventName,
    /// What to do with the plates' `FORCE_PLATFORM:ZERO` baseline (`[plates] zero`).
    pub zero: ZeroPolicy,
    /// Trials.
    pub trials: Vec<Trial>,
}

/// A C3D event by label and, optionally, context (`EVENT:LABELS`, `EVENT:CONTEXTS`; Nexus writes
/// contexts `Left`, `Right` and `General`). Both compare without case and surrounding spaces.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EventName {
    /// The label, e.g. `Valid start`.
    pub label: String,
    /// The context the event must have, if any.
    pub context: Option<String>,
}

impl EventName {
    /// True when an event with `label` and `context` is this one.
    pub fn matches(&self, label: &str, context: &str) -> bool {
        label.trim().eq_ignore_ascii_case(self.label.trim())
            && self
                .context
                .as_ref()
                .is_none_or(|c| context.trim().eq_ignore_ascii_case(c.trim()))
    }
}

/// The default valid-start event label (what `comzmp simulate` writes).
pub const DEFAULT_VALID_START_EVENT: &str = "Valid start";

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    subject: RawSubject,
    lab: Option<RawLab>,
    com: Option<RawCom>,
    plates: RawPlates,
    filter: Option<RawFilter>,
    events: Option<RawEvents>,
    #[serde(default)]
    trial: Vec<RawTrial>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEvents {
    valid_start: Option<String>,
    valid_start_context: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSubject {
    mass_kg: f64,
    height_m: Option<f64>,
    sex: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLab {
    lateral_axis: Option<String>,
    vertical_axis: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCom {
    source: Option<String>,
    point: Option<String>,
    file_lateral_axis: Option<String>,
    file_vertical_axis: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlates {
    feet: Vec<i64>,
    assist: Option<i64>,
    zero: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFilter {
    order: Option<i64>,
    cutoff_hz: Option<f64>,
    padding: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrial {
    file: String,
    motion: String,
    condition: Option<String>,
    com_file: Option<String>,
}

fn com_needs_sex(raw: &Raw) -> bool {
    raw.com
        .as_ref()
        .and_then(|c| c.source.as_deref())
        .is_some_and(|s| s == "segments")
}

/// The 1-based line of byte offset `at`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].matches('\n').count() + 1
}

/// The line of the first `key =` after the line `after` (or anywhere), for value errors.
fn key_line(text: &str, section: &str, key: &str, nth: usize) -> usize {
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
        if in_section && is_key && (!t.is_empty()) && (section != "trial" || seen == nth + 1) {
            return i + 1;
        }
    }
    1
}

fn parse_axis(s: &str) -> Option<Axis> {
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
        let p = path.display().to_string();
        let raw: Raw = toml::from_str(text).map_err(|e| SessionError::Syntax {
            path: p.clone(),
            line: e.span().map(|s| line_of(text, s.start)).unwrap_or(1),
            message: format!(
                "{}; see the manifest schema in docs/session.md",
                e.message().trim_end_matches('\n')
            ),
        })?;
        let value = |section: &str, key: &str, nth: usize, message: String| SessionError::Value {
            path: p.clone(),
            line: key_line(text, section, key, nth),
            message,
        };
        let s = &raw.subject;
        if !(s.mass_kg.is_finite() && s.mass_kg > 0.0 && s.mass_kg < 500.0) {
            return Err(value(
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
                return Err(value(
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
                return Err(value(
                    "subject",
                    "sex",
                    0,
                    format!("sex = {other:?}: use \"male\" or \"female\" (de Leva's tables)"),
                ));
            }
        };
        if com_needs_sex(&raw) && sex.is_none() {
            return Err(value(
                "com",
                "source",
                0,
                "source = \"segments\" needs the subject's sex for de Leva's tables: add sex = \"male\" or \"female\" under [subject]".into(),
            ));
        }
        let lab = raw.lab.as_ref();
        let lat_text = lab
            .and_then(|l| l.lateral_axis.clone())
            .unwrap_or_else(|| "x".into());
        let lateral = parse_axis(&lat_text).ok_or_else(|| {
            value(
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
                value(
                    "lab",
                    "vertical_axis",
                    0,
                    format!("vertical_axis = {ver_text:?}: use \"z\" (or \"y\" for Y-up labs), not the lateral axis"),
                )
            })?;
        let com_raw = raw.com.as_ref();
        let source = com_raw
            .and_then(|c| c.source.clone())
            .unwrap_or_else(|| "point".into());
        let com = match source.as_str() {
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
                        value(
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
                return Err(value(
                    "com",
                    "source",
                    0,
                    format!(
                        "source = {other:?}: use \"point\", \"force-integration\", \"segments\" or \"opensim\""
                    ),
                ));
            }
        };
        let plate = |v: i64, key: &str| -> Result<usize, SessionError> {
            if (1..=64).contains(&v) {
                Ok(v as usize)
            } else {
                Err(value(
                    "plates",
                    key,
                    0,
                    format!("{key}: plate {v} is not a force-platform number; they count from 1"),
                ))
            }
        };
        if raw.plates.feet.is_empty() {
            return Err(value(
                "plates",
                "feet",
                0,
                "feet = []: name the foot plates, e.g. feet = [1, 2]".into(),
            ));
        }
        let feet = raw
            .plates
            .feet
            .iter()
            .map(|&v| plate(v, "feet"))
            .collect::<Result<Vec<_>, _>>()?;
        let assist = raw.plates.assist.map(|v| plate(v, "assist")).transpose()?;
        if let Some(a) = assist {
            if feet.contains(&a) {
                return Err(value(
                    "plates",
                    "assist",
                    0,
                    format!(
                        "assist = {a} is also a foot plate: the assist plate is never part of the ZMP"
                    ),
                ));
            }
        }
        let filter = raw.filter.as_ref();
        let order = filter.and_then(|f| f.order).unwrap_or(2);
        if !(1..=4).contains(&order) {
            return Err(value(
                "filter",
                "order",
                0,
                format!("order = {order}: use 1 to 4 (the paper uses 2)"),
            ));
        }
        let cutoff_hz = filter.and_then(|f| f.cutoff_hz).unwrap_or(2.0);
        if !(cutoff_hz.is_finite() && cutoff_hz >= MIN_CUTOFF_HZ) {
            return Err(value(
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
                return Err(value(
                    "filter",
                    "padding",
                    0,
                    format!(
                        "padding = {other:?}: use \"odd-1s\" (default: 1 s of odd padding) or \"scipy\" (scipy filtfilt's 3 (order + 1) samples, for comparison)"
                    ),
                ));
            }
        };
        let zero = match raw.plates.zero.as_deref() {
            None | Some("auto") => ZeroPolicy::Auto,
            Some("as-specified") => ZeroPolicy::AsSpecified,
            Some("never") => ZeroPolicy::Never,
            Some(other) => {
                return Err(value(
                    "plates",
                    "zero",
                    0,
                    format!(
                        "zero = {other:?}: use \"auto\" (default: subtract the FORCE_PLATFORM:ZERO baseline unless the subject stood on the plate then), \"as-specified\" or \"never\""
                    ),
                ));
            }
        };
        let events = raw.events.as_ref();
        let valid_start_event = EventName {
            label: events
                .and_then(|e| e.valid_start.clone())
                .unwrap_or_else(|| DEFAULT_VALID_START_EVENT.into()),
            context: events.and_then(|e| e.valid_start_context.clone()),
        };
        if valid_start_event.label.trim().is_empty() {
            return Err(value(
                "events",
                "valid_start",
                0,
                "valid_start = \"\": give the label of the C3D event that marks a valid start (default \"Valid start\")".into(),
            ));
        }
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut trials = Vec::with_capacity(raw.trial.len());
        let mut seen: std::collections::HashMap<PathBuf, usize> =
            std::collections::HashMap::with_capacity(raw.trial.len());
        for (i, t) in raw.trial.iter().enumerate() {
            let motion = match t.motion.as_str() {
                "a" => MotionType::A,
                "c" => MotionType::C,
                "d" => MotionType::D,
                "e" => MotionType::E,
                "push" => MotionType::Push,
                "quiet" => MotionType::Quiet,
                other => {
                    return Err(value(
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
            if let Some(&k) = seen.get(&crate::file_identity(&file)) {
                return Err(value(
                    "trial",
                    "file",
                    i,
                    format!(
                        "file = {:?} is listed already (trial {} of the manifest, file = {:?}): list each recording once",
                        t.file,
                        k + 1,
                        raw.trial[k].file
                    ),
                ));
            }
            seen.insert(crate::file_identity(&file), i);
            let com_file = t.com_file.as_ref().map(|f| dir.join(f));
            if matches!(com, ComSource::OpenSim { .. }) && com_file.is_none() {
                return Err(value(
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
                output_stem: String::new(),
                file,
                file_text: t.file.clone(),
                motion,
                condition: t.condition.clone().unwrap_or_else(|| "default".into()),
                line: key_line(text, "trial", "file", i),
            });
        }
        // Output names: the paths without the folders every trial shares, made unique.
        let texts: Vec<&str> = raw.trial.iter().map(|t| t.file.as_str()).collect();
        for (t, stem) in trials.iter_mut().zip(trial_stems(&texts)) {
            t.output_stem = stem;
        }
        // Conditions name their figures: two that map to one file name would share them.
        let mut stems: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
        for (i, t) in trials.iter().enumerate() {
            let key = condition_stem(&t.condition).to_ascii_lowercase();
            let first = *stems.entry(key).or_insert(i);
            if let Some(u) = Some(&trials[first]).filter(|u| u.condition != t.condition) {
                return Err(value(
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
        if trials.is_empty() {
            return Err(SessionError::Value {
                path: p,
                line: line_of(text, text.len()),
                message: "no [[trial]] entries: add one per recording, with file and motion".into(),
            });
        }
        Ok(Session {
            path: path.to_path_buf(),
            mass_kg: s.mass_kg,
            height_m: s.height_m,
            sex,
            lateral,
            vertical,
            com,
            feet,
            assist,
            filter_order: order as usize,
            cutoff_hz,
            padding,
            valid_start_event,
            zero,
            trials,
        })
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn output_stems_drop_the_shared_folders_and_never_collide() {
        assert_eq!(
            trial_stems(&["trials/a_left_01.c3d", "trials/push_02.c3d"]),
            ["a_left_01", "push_02"]
        );
        assert_eq!(
            trial_stems(&[
                "s1/trial.c3d",
                "s2/trial.c3d",
                "summary.c3d",
                "S1_Trial.c3d"
            ]),
            ["s1_trial", "s2_trial", "summary_2", "S1_Trial_2"]
        );
        assert_eq!(trial_stems(&["../up/x y.c3d"]), ["x_y"]);
    }
    use super::*;

    const GOOD: &str = r#"
[subject]
mass_kg = 70.0
height_m = 1.81
[lab]
lateral_axis = "-y"
vertical_axis = "z"
[com]
source = "point"
point = "CentreOfMass"
[plates]
feet = [1, 2]
assist = 3
[filter]
order = 2
cutoff_hz = 2.0
[[trial]]
file = "trials/d_left_03.c3d"
motion = "d"
condition = "uncontrolled-height"
[[trial]]
file = "trials/a_right_01.c3d"
motion = "a"
condition = "controlled-height"
"#;

    #[test]
    fn the_documented_example_reads() {
        let s = Session::parse(GOOD, Path::new("/lab/session.toml")).unwrap();
        assert_eq!(
            s.lateral,
            Axis {
                index: 1,
                sign: -1.0
            }
        );
        assert_eq!(s.feet, vec![1, 2]);
        assert_eq!(s.assist, Some(3));
        assert_eq!(s.trials.len(), 2);
        assert_eq!(s.trials[0].file, Path::new("/lab/trials/d_left_03.c3d"));
        assert_eq!(s.trials[1].motion, MotionType::A);
        assert_eq!(s.trials[1].line, 22);
        assert_eq!(s.com, ComSource::Point("CentreOfMass".into()));
    }

    #[test]
    fn sex_and_padding_read_and_segments_need_the_sex() {
        let s = Session::parse(
            &GOOD
                .replace("height_m = 1.81", "height_m = 1.81\nsex = \"female\"")
                .replace("cutoff_hz = 2.0", "cutoff_hz = 2.0\npadding = \"scipy\""),
            Path::new("s.toml"),
        )
        .unwrap();
        assert_eq!(s.sex, Some(Sex::Female));
        assert_eq!(s.padding, Padding::Scipy);
        let d = Session::parse(GOOD, Path::new("s.toml")).unwrap();
        assert_eq!((d.sex, d.padding), (None, Padding::Seconds(1.0)));
        let e = Session::parse(
            &GOOD.replace("source = \"point\"", "source = \"segments\""),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 9") && e.contains("sex = \"male\""), "{e}");
        let e = Session::parse(
            &GOOD.replace("height_m = 1.81", "height_m = 1.81\nsex = \"m\""),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 5") && e.contains("\"female\""), "{e}");
        let e = Session::parse(
            &GOOD.replace("cutoff_hz = 2.0", "cutoff_hz = 2.0\npadding = \"even\""),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 17") && e.contains("odd-1s"), "{e}");
    }

    #[test]
    fn errors_give_the_line_and_the_fix() {
        let e = Session::parse(
            &GOOD.replace("cutoff_hz = 2.0", "cutof_hz = 2.0"),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("s.toml: line 16") && e.contains("cutof_hz"),
            "{e}"
        );
        let e = Session::parse(
            &GOOD.replace("motion = \"a\"", "motion = \"b\""),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 23") && e.contains("\"a\", \"c\""), "{e}");
        let e = Session::parse(
            &GOOD.replace("lateral_axis = \"-y\"", "lateral_axis = \"z\""),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        // A lateral z in a Z-up lab is the vertical: refused at vertical_axis (line 7).
        assert!(
            e.contains("line 7") && e.contains("not the lateral axis"),
            "{e}"
        );
        let y_up = Session::parse(
            &GOOD.replace(
                "lateral_axis = \"-y\"\nvertical_axis = \"z\"",
                "lateral_axis = \"z\"\nvertical_axis = \"y\"",
            ),
            Path::new("s.toml"),
        )
        .expect("a Y-up lab with z lateral");
        assert_eq!((y_up.lateral.index, y_up.vertical.index), (2, 1));
        let e = Session::parse(
            &GOOD.replace("assist = 3", "assist = 2"),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("never part of the ZMP"), "{e}");
        let e = Session::parse(
            &GOOD.replace("mass_kg = 70.0", "mass_kg = \"70\""),
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("line 3"), "{e}");
    }
}
