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

/// A motion type of the protocol: the one vocabulary of core, (a), (c), (d), (e), push-back and
/// quiet standing.
pub use comzmp_core::protocol::Motion;

/// One trial of the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The file, resolved against the manifest's folder.
    pub file: PathBuf,
    /// The file as written.
    pub file_text: String,
    /// Motion type.
    pub motion: Motion,
    /// Condition label (e.g. `uncontrolled-height`).
    pub condition: String,
    /// Line of the `[[trial]]` entry.
    pub line: usize,
    /// OpenSim `.sto` with the COM, resolved against the manifest's folder (`com_file`).
    pub com_file: Option<PathBuf>,
    /// `com_file` as written.
    pub com_file_text: Option<String>,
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
    /// The subject's identifier (`[subject] id`), if given (batches label their rows with it).
    pub subject_id: Option<String>,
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
    /// How the columns of force-plate text exports map to the signals (`[text]`), for trials
    /// whose file is not a C3D file.
    pub text: Option<TextColumns>,
    /// Trials.
    pub trials: Vec<Trial>,
}

/// True when `path` names a C3D file (by its extension, as [`crate::recording::Kind::of`]).
pub fn is_c3d(path: &Path) -> bool {
    matches!(
        crate::recording::Kind::of(path),
        crate::recording::Kind::C3d
    )
}

/// True when `path` names an OpenSim `.mot` or `.sto` file (by its extension): a trial of ground
/// reactions.
pub fn is_mot(path: &Path) -> bool {
    matches!(
        crate::recording::Kind::of(path),
        crate::recording::Kind::Table(crate::inspect::TableKind::Storage)
    )
}

/// The columns of a force-plate text export (a trial whose file is not `.c3d`; `[text]`): the
/// trial's ZMP is its lateral COP column, its COM comes from force integration of its lateral
/// force (quiet standing only), its height from `[subject] height_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct TextColumns {
    /// The data-set layout named (`"bds"`, `"pds"`), whose columns the fields below are.
    pub layout: Option<String>,
    /// The lateral (medio-lateral) and antero-posterior COP columns.
    pub cop: [String; 2],
    /// The lateral, antero-posterior and vertical force columns.
    pub force: [String; 3],
    /// Whether the forces are the reaction on the subject (`true`) or the force on the plate.
    pub force_on_subject: bool,
    /// Units of columns whose header gives none (column, unit).
    pub units: Vec<(String, String)>,
}

impl TextColumns {
    /// The columns of a known data-set layout ([`crate::sway::known_layout`]'s): `"bds"` or `"pds"`.
    pub fn of_layout(name: &str) -> Option<Self> {
        let l = match name {
            "bds" => crate::sway::BDS,
            "pds" => crate::sway::PDS,
            _ => return None,
        };
        let (force, unit, sign) = l.forces;
        let mut units = Vec::new();
        if let Some(u) = l.unit {
            units.extend([l.ml, l.ap].map(|c| (c.to_string(), u.to_string())));
        }
        if let Some(u) = unit {
            units.extend(force.map(|c| (c.to_string(), u.to_string())));
        }
        Some(Self {
            layout: Some(name.to_string()),
            cop: [l.ml.to_string(), l.ap.to_string()],
            force: force.map(str::to_string),
            force_on_subject: sign > 0.0,
            units,
        })
    }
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

mod parse;
mod write;

impl Session {
    /// What processing needs of the session ([`comzmp_core::processing::process_raw`]).
    pub fn process_spec(&self) -> comzmp_core::processing::ProcessSpec {
        comzmp_core::processing::ProcessSpec {
            mass_kg: self.mass_kg,
            filter: comzmp_core::processing::FilterSpec {
                order: self.filter_order,
                cutoff_hz: self.cutoff_hz,
                padding: self.padding,
            },
            assist_plate: self.assist.is_some(),
            valid_start_label: self.valid_start_event.label.clone(),
            valid_start_context: self.valid_start_event.context.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn a_set_up_without_trials_reads_for_live_input_only() {
        let dir = std::env::temp_dir().join(format!("comzmp-setup-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("live.toml");
        let setup = GOOD.split("[[trial]]").next().unwrap();
        std::fs::write(&p, setup).unwrap();
        let s = Session::setup_from_path(&p).unwrap();
        assert!(s.trials.is_empty());
        assert_eq!(s.feet, vec![1, 2]);
        assert_eq!(
            s.lateral,
            Axis {
                index: 1,
                sign: -1.0
            }
        );
        assert!(
            Session::from_path(&p)
                .unwrap_err()
                .to_string()
                .contains("no [[trial]] entries")
        );
        // The trials it has are checked as always.
        std::fs::write(&p, format!("{setup}[[trial]]\nmotion = \"a\"\n")).unwrap();
        assert!(Session::setup_from_path(&p).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
        assert_eq!(s.trials[1].motion, Motion::A);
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
