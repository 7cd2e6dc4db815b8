//! Batches of sessions (`comzmp batch`): every session processed, identified and (for its quiet
//! trials) measured, each into its own folder, and one long table of them all.
//!
//! Each session's folder under the batch's output is named by [`session_key`] (the manifest's
//! folder and name, and a hash of its full path, so two `session.toml` in different folders do not
//! meet). A session is finished when its `rows.csv` is written (last, atomically) with the
//! [`fingerprint`] of its manifest and the settings in `fingerprint.txt` beside it; a rerun skips
//! finished sessions whose fingerprint is unchanged, and rebuilds the long table from every
//! session's `rows.csv`. A session that fails writes no `rows.csv`: it is reported, and tried again
//! on the next run.
//!
//! The long table (`batch.csv`): `subject,session,condition,trial,quantity,value,ci95_lo,ci95_hi,status`,
//! one row per identified parameter of each condition (`trial` empty; `status` the parameter's; the
//! values of results.json, so the limits relative to the condition's reference) and
//! one per sway measure of each quiet trial (`condition` the trial's, `quantity` the JSON key, with
//! a `com_` prefix for the COM's; `status` `measured`). Values are SI, as the keys say.

use crate::pipeline::{
    Results, SessionResults, Settings, Silent, identify_session, session_inputs,
};
use crate::session::{Motion, Session};
use crate::sway::{MarginSettings, TrialSway, measures_json, session_sway};
use comzmp_core::identify::Param;
use comzmp_core::sway::SwayOptions;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The header of `batch.csv` and of each session's `rows.csv`.
pub const ROWS_HEADER: &str =
    "subject,session,condition,trial,quantity,value,ci95_lo,ci95_hi,status";

/// One row of the long table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The subject (`[subject] id`, else the manifest's folder).
    pub subject: String,
    /// The session (the manifest's path as given).
    pub session: String,
    /// The condition.
    pub condition: String,
    /// The trial's file as the manifest names it, for per-trial quantities.
    pub trial: String,
    /// The quantity (a JSON key of results.json or of the sway measures).
    pub quantity: String,
    /// Its value (SI).
    pub value: f64,
    /// Its 95 % interval, where there is one.
    pub ci95: Option<[f64; 2]>,
    /// Its status.
    pub status: String,
}

/// A CSV field, quoted where it must be.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn number(v: f64) -> String {
    if v.is_finite() {
        v.to_string()
    } else {
        String::new()
    }
}

/// Rows as CSV lines (no header).
pub fn rows_csv(rows: &[Row]) -> String {
    let mut s = String::new();
    for r in rows {
        let (lo, hi) = r.ci95.map_or((String::new(), String::new()), |[a, b]| {
            (number(a), number(b))
        });
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{lo},{hi},{}",
            field(&r.subject),
            field(&r.session),
            field(&r.condition),
            field(&r.trial),
            field(&r.quantity),
            number(r.value),
            field(&r.status)
        );
    }
    s
}

/// The subject of a session: `[subject] id`, else the name of the manifest's folder.
pub fn subject_of(session: &Session) -> String {
    session.subject_id.clone().unwrap_or_else(|| {
        session
            .path
            .parent()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    })
}

/// The rows of an identified session: each condition's parameters.
pub fn identification_rows(subject: &str, session: &str, results: &Results) -> Vec<Row> {
    let mut rows = Vec::new();
    for (label, c) in &results.conditions {
        for p in Param::ALL {
            let r = c.param(p);
            rows.push(Row {
                subject: subject.to_string(),
                session: session.to_string(),
                condition: label.clone(),
                trial: String::new(),
                quantity: p.key().to_string(),
                value: r.value,
                ci95: r.ci95,
                status: r.status.clone(),
            });
        }
    }
    rows
}

/// The rows of a session's sway: each measured trial's COP measures, and its COM's (prefixed
/// `com_`) where estimated.
pub fn sway_rows(subject: &str, session: &Session, trials: &[TrialSway]) -> Vec<Row> {
    let name = session.path.display().to_string();
    let mut rows = Vec::new();
    for t in trials {
        let Ok((_, r)) = &t.result else { continue };
        let trial = &session.trials[t.trial];
        let mut add = |prefix: &str, m: &comzmp_core::sway::SwayMeasures| {
            if let serde_json::Value::Object(o) = measures_json(m) {
                for (k, v) in o {
                    rows.push(Row {
                        subject: subject.to_string(),
                        session: name.clone(),
                        condition: trial.condition.clone(),
                        trial: trial.file_text.clone(),
                        quantity: format!("{prefix}{k}"),
                        value: v.as_f64().unwrap_or(f64::NAN),
                        ci95: None,
                        status: "measured".into(),
                    });
                }
            }
        };
        add("", &r.cop);
        if let Ok(c) = &r.com {
            add("com_", &c.measures);
        }
    }
    rows
}

/// A stable 64-bit FNV-1a hash, as 16 hex digits.
fn fnv(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The folder name of a session in a batch: its manifest's folder and stem and a hash of the
/// manifest's full path (only letters, digits, `-` and `_`).
pub fn session_key(manifest: &Path) -> String {
    let full = crate::file_identity(manifest);
    let clean = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    let stem = manifest
        .file_stem()
        .map(|s| clean(&s.to_string_lossy()))
        .unwrap_or_default();
    let folder = full
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| clean(&s.to_string_lossy()))
        .unwrap_or_default();
    format!(
        "{folder}-{stem}-{}",
        &fnv(full.to_string_lossy().as_bytes())[..8]
    )
}

/// What decides whether a finished session is still current: its manifest's text and the
/// settings, hashed.
pub fn fingerprint(manifest_text: &str, settings: &str) -> String {
    fnv(format!(
        "{manifest_text}\u{0}{settings}\u{0}{}",
        env!("CARGO_PKG_VERSION")
    )
    .as_bytes())
}

/// How one session of a batch ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Processed now; its rows.
    Done(Vec<Row>),
    /// Finished by an earlier run with the same manifest and settings; its rows, read back.
    Skipped(Vec<Row>),
    /// Failed: the message.
    Failed(String),
}

/// The settings of a batch.
#[derive(Debug, Clone)]
pub struct BatchSettings {
    /// Identification.
    pub identify: Settings,
    /// The sway measures of the quiet trials.
    pub sway: SwayOptions,
    /// Rerun finished sessions too.
    pub force: bool,
}

/// Run one session of a batch into `out/<session_key>/`.
pub fn run_session(manifest: &Path, out: &Path, st: &BatchSettings) -> Outcome {
    match try_session(manifest, out, st) {
        Ok(o) => o,
        Err(message) => Outcome::Failed(message),
    }
}

fn try_session(manifest: &Path, out: &Path, st: &BatchSettings) -> Result<Outcome, String> {
    let text = crate::read_input_text(manifest)
        .map_err(|e| format!("{}: cannot read: {e}", manifest.display()))?;
    let print = format!("{:?}|{:?}", st.identify, st.sway);
    let stamp = fingerprint(&text, &print);
    let dir = out.join(session_key(manifest));
    let rows_path = dir.join("rows.csv");
    let stamp_path = dir.join("fingerprint.txt");
    if !st.force {
        let same = std::fs::read_to_string(&stamp_path).is_ok_and(|s| s.trim() == stamp);
        if same {
            if let Ok(rows) = read_rows(&rows_path) {
                return Ok(Outcome::Skipped(rows));
            }
        }
    }
    let session = Session::parse(&text, manifest).map_err(|e| crate::sway::error_text(&e))?;
    let subject = subject_of(&session);
    let name = manifest.display().to_string();
    let results = identify_session(&session, &st.identify, &Silent)
        .map_err(|e| crate::sway::error_text(&e))?;
    let mut rows = identification_rows(&subject, &name, &results.results());
    let quiet = session
        .trials
        .iter()
        .any(|t| matches!(t.motion, Motion::Quiet));
    let mut sway_failures = Vec::new();
    if quiet {
        let mut quiet_only = session.clone();
        quiet_only
            .trials
            .retain(|t| matches!(t.motion, Motion::Quiet));
        let trials = session_sway(&quiet_only, &st.sway, &MarginSettings::default());
        sway_failures.extend(
            trials
                .iter()
                .filter_map(|t| t.result.as_ref().err().cloned()),
        );
        rows.extend(sway_rows(&subject, &quiet_only, &trials));
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| format!("{}: cannot create the output folder: {e}", dir.display()))?;
    let inputs = session_inputs(&session);
    write_results(&results, &dir, &inputs)?;
    let write = |p: &Path, s: &str| {
        crate::atomic::write_atomic(p, s.as_bytes(), &inputs).map_err(|e| e.to_string())
    };
    if !sway_failures.is_empty() {
        write(
            &dir.join("sway_failures.txt"),
            &(sway_failures.join("\n") + "\n"),
        )?;
    }
    write(&stamp_path, &format!("{stamp}\n"))?;
    // Last: the rows mark the session finished.
    write(&rows_path, &format!("{ROWS_HEADER}\n{}", rows_csv(&rows)))?;
    Ok(Outcome::Done(rows))
}

fn write_results(results: &SessionResults, dir: &Path, inputs: &[&Path]) -> Result<(), String> {
    results.write(dir, inputs).map_err(|e| e.to_string())
}

/// Rows read back from a `rows.csv` this module wrote.
pub fn read_rows(path: &Path) -> Result<Vec<Row>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut r = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        let get = |k: usize| rec.get(k).unwrap_or("").to_string();
        let num = |k: usize| rec.get(k).and_then(|v| v.parse::<f64>().ok());
        let ci95 = match (num(6), num(7)) {
            (Some(a), Some(b)) => Some([a, b]),
            _ => None,
        };
        rows.push(Row {
            subject: get(0),
            session: get(1),
            condition: get(2),
            trial: get(3),
            quantity: get(4),
            value: num(5).unwrap_or(f64::NAN),
            ci95,
            status: get(8),
        });
    }
    Ok(rows)
}

/// The outputs of a batch: `batch.csv` (every finished session's rows, in the order given) and
/// `failures.txt` (one line per failed session), written into `out`.
pub fn write_batch(
    out: &Path,
    outcomes: &[(PathBuf, Outcome)],
    inputs: &[&Path],
) -> Result<(), crate::atomic::WriteError> {
    let mut table = format!("{ROWS_HEADER}\n");
    let mut failures = String::new();
    for (manifest, o) in outcomes {
        match o {
            Outcome::Done(rows) | Outcome::Skipped(rows) => table.push_str(&rows_csv(rows)),
            Outcome::Failed(m) => {
                let m = m.replace('\n', " ");
                let name = manifest.display().to_string();
                // Most messages name the manifest already.
                if m.starts_with(&name) {
                    let _ = writeln!(failures, "{m}");
                } else {
                    let _ = writeln!(failures, "{name}: {m}");
                }
            }
        }
    }
    crate::atomic::write_atomic(&out.join("batch.csv"), table.as_bytes(), inputs)?;
    crate::atomic::write_atomic(&out.join("failures.txt"), failures.as_bytes(), inputs)
}
