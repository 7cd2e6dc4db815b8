//! Tables of time series: OpenSim storage files (`.sto`, `.mot`), OpenSim marker files (`.trc`) and
//! delimited text (CSV, TSV, whitespace), all read into SI units.
//!
//! # Formats
//! - `.sto` / `.mot`: header lines (`key=value`, free text) up to `endheader`, then a line of column
//!   names and rows of numbers separated by tabs or spaces. `inDegrees=yes` marks angles in degrees;
//!   they are converted to rad. Column units follow OpenSim's conventions (SI, angles aside): a column
//!   is an angle unless its name marks it as a translation (`_tx`, `_ty`, `_tz`), a position
//!   (`_X`, `_Y`, `_Z`, `_px`, `_py`, `_pz`), a force (`_vx`, `_vy`, `_vz`) or a torque (`torque`).
//! - `.trc`: three header lines (with `DataRate`, `NumFrames`, `NumMarkers`, `Units`), marker names,
//!   `X1 Y1 Z1 ...`, then `Frame# Time x y z ...`; empty fields (missing markers) become NaN. Positions
//!   are converted from `Units` to m.
//! - Delimited text: a header line of column names, optionally with units as `Name[unit]` or
//!   `Name (unit)` (the quiet-standing files in `../shared/data/balance` use both), and rows of numbers;
//!   the delimiter is a comma, tab, semicolon or white space (detected from the header unless given).
//!   Units may also be given per column in a [`TextSpec`]; known units convert to SI (cm -> m, N mm ->
//!   N m, deg -> rad, ...). The time column is the first whose name starts with `time` unless named.
//!
//! Written by hand: no crate reads these formats (see the project's notes); they are simple text.
//!
//! ## Reference
//! OpenSim documentation, "Storage (.sto) files", "Motion (.mot) files", "Marker (.trc) files".

use crate::c3d::{analog_unit, length_unit};

/// Errors reading a table; each names the file, the line and the fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableError {
    /// Something is wrong at a line.
    #[error("{file}: line {line}: {problem}")]
    Line {
        /// File.
        file: String,
        /// Line number (1-based).
        line: usize,
        /// What is wrong and what to do.
        problem: String,
    },
    /// The file as a whole is unusable.
    #[error("{file}: {problem}")]
    File {
        /// File.
        file: String,
        /// What is wrong and what to do.
        problem: String,
    },
}

mod write;
pub use write::{cop_csv, ground_cop_csv, mot_text, points_csv, table_csv, trc_text, trc_to_c3d};

/// One column of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Name as in the file, without a unit suffix.
    pub name: String,
    /// Unit as written in the file (or assumed from the format), empty if none.
    pub source_unit: String,
    /// Unit of [`Column::values`] (SI where the source unit is known).
    pub unit: String,
    /// Values (SI), one per row; NaN where the field is empty.
    pub values: Vec<f64>,
}

/// A table of time series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Header entries `key=value` (OpenSim), or `DataRate` etc. (TRC).
    pub header: Vec<(String, String)>,
    /// Time (s) of each row.
    pub time_s: Vec<f64>,
    /// The other columns.
    pub columns: Vec<Column>,
}

impl Table {
    /// A column by name (exact, then case-insensitive).
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name).or_else(|| {
            self.columns
                .iter()
                .find(|c| c.name.eq_ignore_ascii_case(name))
        })
    }
    /// Sample rate (Hz), if the table has two rows or more: from the whole time span where the
    /// steps are even (times written with few decimals make single steps uneven: a 600 Hz file
    /// with millisecond times has steps of 1 and 2 ms, and its median step read 588 Hz), else
    /// from the median step (a table with gaps).
    pub fn rate_hz(&self) -> Option<f64> {
        let mut d: Vec<f64> = self.time_s.windows(2).map(|w| w[1] - w[0]).collect();
        if d.is_empty() {
            return None;
        }
        d.sort_by(f64::total_cmp);
        let median = d[d.len() / 2];
        let span = self.time_s[self.time_s.len() - 1] - self.time_s[0];
        let mean = span / d.len() as f64;
        if mean > 0.0 && (median - mean).abs() <= 0.5 * mean {
            return Some(1.0 / mean);
        }
        (median > 0.0).then(|| 1.0 / median)
    }
    /// A header value by key (case-insensitive).
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| v.as_str())
    }
}

/// Split a line on a delimiter (`None`: runs of white space).
fn split(line: &str, delim: Option<char>) -> Vec<&str> {
    match delim {
        Some(d) => line.split(d).map(str::trim).collect(),
        None => line.split_whitespace().collect(),
    }
}

/// Multiply by a unit factor, dividing by its integer inverse where it has one (1e-3, 1e-2, ...), so
/// that decimal inputs convert to the nearest double: 13 mm gives 0.013 m, not 0.013000000000000001.
fn scale(v: f64, factor: f64) -> f64 {
    let inv = 1.0 / factor;
    if factor < 1.0 && (inv - inv.round()).abs() < 1e-9 * inv {
        v / inv.round()
    } else {
        v * factor
    }
}

fn parse_field(file: &str, line: usize, s: &str, col: &str) -> Result<f64, TableError> {
    if s.is_empty() {
        return Ok(f64::NAN);
    }
    s.parse::<f64>().map_err(|_| TableError::Line {
        file: file.into(),
        line,
        problem: format!(
            "column `{col}` holds `{s}`, not a number; the rows must be plain numbers"
        ),
    })
}

/// SI conversion of a unit string: (factor, SI unit), or `None` when unknown.
pub fn si_unit(u: &str) -> Option<(f64, String)> {
    let t = u.trim();
    if t.is_empty() {
        return None;
    }
    if let Some(f) = length_unit(t) {
        return Some((f, "m".into()));
    }
    match t.to_ascii_lowercase().as_str() {
        "s" | "sec" => return Some((1.0, "s".into())),
        "ms" => return Some((1e-3, "s".into())),
        "degrees" => return Some((std::f64::consts::PI / 180.0, "rad".into())),
        "deg/s" => return Some((std::f64::consts::PI / 180.0, "rad/s".into())),
        "deg/s^2" => return Some((std::f64::consts::PI / 180.0, "rad/s^2".into())),
        "rad/s" | "rad/s^2" | "n m" => return Some((1.0, t.to_string())),
        "kg" => return Some((1.0, "kg".into())),
        _ => {}
    }
    analog_unit(t).map(|(f, u)| (f, u.to_string()))
}

/// Split `Name[unit]` or `Name (unit)` into the name and the unit.
fn name_and_unit(h: &str) -> (String, String) {
    let h = h.trim();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if let (Some(a), true) = (h.rfind(open), h.ends_with(close)) {
            return (
                h[..a].trim().to_string(),
                h[a + 1..h.len() - 1].trim().to_string(),
            );
        }
    }
    (h.to_string(), String::new())
}

/// Options for delimited text.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TextSpec {
    /// Delimiter; `None` detects it from the header line.
    pub delimiter: Option<Delimiter>,
    /// The time column's name; `None` takes the first column whose name starts with `time`.
    pub time_column: Option<String>,
    /// Units per column name, overriding those in the header (the last one given for a column wins).
    pub units: Vec<(String, String)>,
    /// Lines to skip before the header.
    pub skip_lines: usize,
}

/// A delimiter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Delimiter {
    /// , (comma)
    Comma,
    /// tab
    Tab,
    /// ; (semicolon)
    Semicolon,
    /// runs of spaces or tabs
    Whitespace,
}

impl Delimiter {
    fn char(self) -> Option<char> {
        match self {
            Delimiter::Comma => Some(','),
            Delimiter::Tab => Some('\t'),
            Delimiter::Semicolon => Some(';'),
            Delimiter::Whitespace => None,
        }
    }
    fn detect(header: &str) -> Self {
        if header.contains('\t') {
            Delimiter::Tab
        } else if header.contains(',') {
            Delimiter::Comma
        } else if header.contains(';') {
            Delimiter::Semicolon
        } else {
            Delimiter::Whitespace
        }
    }
}

/// Read delimited text with a header line.
pub fn read_text(text: &str, file: &str, spec: &TextSpec) -> Result<Table, TableError> {
    let mut lines = text
        .lines()
        .enumerate()
        .skip(spec.skip_lines)
        .filter(|(_, l)| !l.trim().is_empty());
    let (hl, header) = lines.next().ok_or_else(|| TableError::File {
        file: file.into(),
        problem: "empty: a header line of column names is needed".into(),
    })?;
    let delim = spec.delimiter.unwrap_or_else(|| Delimiter::detect(header));
    let heads: Vec<(String, String)> = split(header.trim_end_matches('\r'), delim.char())
        .into_iter()
        .map(name_and_unit)
        .collect();
    let rows: Vec<(usize, &str)> = lines.map(|(i, l)| (i + 1, l)).collect();
    build(file, hl + 1, heads, &rows, delim.char(), spec, Vec::new())
}

fn build(
    file: &str,
    header_line: usize,
    heads: Vec<(String, String)>,
    rows: &[(usize, &str)],
    delim: Option<char>,
    spec: &TextSpec,
    header: Vec<(String, String)>,
) -> Result<Table, TableError> {
    let time_idx = match &spec.time_column {
        Some(t) => heads
            .iter()
            .position(|(n, _)| n.eq_ignore_ascii_case(t))
            .ok_or_else(|| TableError::Line {
                file: file.into(),
                line: header_line,
                problem: format!(
                    "no column named `{t}` for the time; the columns are: {}",
                    heads.iter().map(|h| h.0.as_str()).collect::<Vec<_>>().join(", ")
                ),
            })?,
        None => heads
            .iter()
            .position(|(n, _)| n.to_ascii_lowercase().starts_with("time"))
            .ok_or_else(|| TableError::Line {
                file: file.into(),
                line: header_line,
                problem: "no time column (a name starting with `time`); name it with the time-column option".into(),
            })?,
    };
    let (_, time_unit) = &heads[time_idx];
    let time_factor = si_unit(time_unit).map(|u| u.0).unwrap_or(1.0);
    let mut columns: Vec<Column> = Vec::new();
    let mut factors = Vec::new();
    for (i, (name, unit)) in heads.iter().enumerate() {
        if i == time_idx {
            continue;
        }
        // The last unit given for a column wins (a manifest's over its layout's).
        let unit = spec
            .units
            .iter()
            .rev()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, u)| u.clone())
            .unwrap_or_else(|| unit.clone());
        let (f, si) = si_unit(&unit).unwrap_or((1.0, unit.clone()));
        factors.push((i, f));
        columns.push(Column {
            name: name.clone(),
            source_unit: unit,
            unit: si,
            values: Vec::with_capacity(rows.len()),
        });
    }
    let mut time_s = Vec::with_capacity(rows.len());
    for &(line, text) in rows {
        let f = split(text.trim_end_matches('\r'), delim);
        if f.len() < heads.len() {
            return Err(TableError::Line {
                file: file.into(),
                line,
                problem: format!(
                    "{} fields, but the header names {}; give every row all the columns",
                    f.len(),
                    heads.len()
                ),
            });
        }
        let t = parse_field(
            file,
            line,
            f.get(time_idx).copied().unwrap_or(""),
            &heads[time_idx].0,
        )?;
        time_s.push(scale(t, time_factor));
        for (col, &(i, fac)) in columns.iter_mut().zip(&factors) {
            let v = parse_field(file, line, f.get(i).copied().unwrap_or(""), &col.name)?;
            col.values.push(scale(v, fac));
        }
    }
    Ok(Table {
        header,
        time_s,
        columns,
    })
}

/// Unit of an OpenSim storage column by OpenSim's naming conventions; `order` 0, 1 or 2 for files of
/// positions, velocities or accelerations (the first header line of BodyKinematics output).
fn opensim_unit(name: &str, in_degrees: bool, order: usize) -> &'static str {
    let n = name.to_ascii_lowercase();
    let ends = |s: &[&str]| s.iter().any(|e| n.ends_with(e));
    if n.contains("torque") || n.contains("moment") {
        "N m"
    } else if ends(&["_vx", "_vy", "_vz", "_fx", "_fy", "_fz"])
        || n.contains("force") && ends(&["_x", "_y", "_z"])
    {
        "N"
    } else if ends(&["_tx", "_ty", "_tz", "_px", "_py", "_pz", "_x", "_y", "_z"]) {
        ["m", "m/s", "m/s^2"][order]
    } else {
        match (in_degrees, order) {
            (true, 0) => "deg",
            (true, 1) => "deg/s",
            (true, _) => "deg/s^2",
            (false, 0) => "rad",
            (false, 1) => "rad/s",
            (false, _) => "rad/s^2",
        }
    }
}

/// Read an OpenSim `.sto` or `.mot` file.
pub fn read_storage(text: &str, file: &str) -> Result<Table, TableError> {
    let all: Vec<&str> = text.lines().collect();
    let end = all
        .iter()
        .position(|l| l.trim().eq_ignore_ascii_case("endheader"))
        .ok_or_else(|| TableError::File {
            file: file.into(),
            problem: "no `endheader` line: not an OpenSim storage file (.sto/.mot)".into(),
        })?;
    let mut header = Vec::new();
    for l in &all[..end] {
        if let Some((k, v)) = l.split_once('=') {
            header.push((k.trim().to_string(), v.trim().to_string()));
        }
    }
    let in_degrees = header
        .iter()
        .any(|(k, v)| k.eq_ignore_ascii_case("inDegrees") && v.eq_ignore_ascii_case("yes"));
    let order = match all.first().map(|l| l.trim().to_ascii_lowercase()) {
        Some(k) if k.starts_with("velocit") => 1,
        Some(k) if k.starts_with("acceleration") => 2,
        _ => 0,
    };
    let mut rest = all
        .iter()
        .enumerate()
        .skip(end + 1)
        .filter(|(_, l)| !l.trim().is_empty());
    let (hl, names) = rest.next().ok_or_else(|| TableError::File {
        file: file.into(),
        problem: "no column names after `endheader`".into(),
    })?;
    let delim = if names.contains('\t') {
        Some('\t')
    } else {
        None
    };
    let heads: Vec<(String, String)> = split(names.trim_end_matches('\r'), delim)
        .into_iter()
        .map(|n| {
            let u = if n.eq_ignore_ascii_case("time") {
                "s"
            } else {
                opensim_unit(n, in_degrees, order)
            };
            (n.to_string(), u.to_string())
        })
        .collect();
    // Data rows may pad with spaces: split on white space (numbers never contain any).
    let rows: Vec<(usize, &str)> = rest.map(|(i, l)| (i + 1, *l)).collect();
    let spec = TextSpec {
        time_column: Some("time".into()),
        ..TextSpec::default()
    };
    let t = build(file, hl + 1, heads, &rows, None, &spec, header)?;
    if let Some(n) = t
        .header_value("nRows")
        .and_then(|v| v.parse::<usize>().ok())
    {
        if n != t.time_s.len() {
            return Err(TableError::File {
                file: file.into(),
                problem: format!(
                    "the header says nRows={n} but {} rows follow; the file is truncated or edited",
                    t.time_s.len()
                ),
            });
        }
    }
    Ok(t)
}

/// Read an OpenSim `.trc` marker file: columns `<marker>_x`, `_y`, `_z` in m.
pub fn read_trc(text: &str, file: &str) -> Result<Table, TableError> {
    let lines: Vec<&str> = text.lines().collect();
    let bad = |line: usize, problem: &str| TableError::Line {
        file: file.into(),
        line,
        problem: problem.into(),
    };
    if lines.len() < 5 || !lines[0].starts_with("PathFileType") {
        return Err(bad(
            1,
            "not a TRC file: the first line must start with PathFileType",
        ));
    }
    let keys: Vec<&str> = lines[1].split('\t').map(str::trim).collect();
    let vals: Vec<&str> = lines[2].split('\t').map(str::trim).collect();
    let header: Vec<(String, String)> = keys
        .iter()
        .zip(&vals)
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let get = |k: &str| header.iter().find(|(a, _)| a == k).map(|(_, v)| v.as_str());
    let units = get("Units").unwrap_or("mm").to_string();
    let to_m = length_unit(&units).ok_or_else(|| {
        bad(
            3,
            &format!("Units `{units}` is not a length unit (mm, cm, m)"),
        )
    })?;
    let n_markers: usize = get("NumMarkers")
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| bad(3, "NumMarkers is missing or not a number"))?;
    let names: Vec<&str> = lines[3]
        .split('\t')
        .skip(2)
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    if names.len() != n_markers {
        return Err(bad(
            4,
            &format!(
                "{} marker names, but NumMarkers is {n_markers}",
                names.len()
            ),
        ));
    }
    let mut columns: Vec<Column> = names
        .iter()
        .flat_map(|n| ["x", "y", "z"].map(|a| format!("{n}_{a}")))
        .map(|name| Column {
            name,
            source_unit: units.clone(),
            unit: "m".into(),
            values: Vec::new(),
        })
        .collect();
    let mut time_s = Vec::new();
    for (i, l) in lines.iter().enumerate().skip(5) {
        if l.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = l
            .trim_end_matches('\r')
            .split('\t')
            .map(str::trim)
            .collect();
        if f.len() < 2 {
            return Err(bad(i + 1, "a row needs Frame#, Time and the coordinates"));
        }
        time_s.push(parse_field(file, i + 1, f[1], "Time")?);
        for (k, c) in columns.iter_mut().enumerate() {
            let v = parse_field(file, i + 1, f.get(k + 2).copied().unwrap_or(""), &c.name)?;
            c.values.push(scale(v, to_m));
        }
    }
    Ok(Table {
        header,
        time_s,
        columns,
    })
}

/// The ground reactions of an OpenSim `.mot`: for each applied force, the columns of its force
/// (`...force_vx`), point (`...force_px`) and, where present, torque.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundReaction {
    /// The common prefix, e.g. `ground_force_` or `1_ground_force_`.
    pub prefix: String,
    /// Column indices of vx, vy, vz.
    pub force: [usize; 3],
    /// Column indices of px, py, pz.
    pub point: [usize; 3],
}

/// Find the ground reactions of a `.mot` table.
pub fn ground_reactions(t: &Table) -> Vec<GroundReaction> {
    let idx = |n: &str| t.columns.iter().position(|c| c.name == n);
    t.columns
        .iter()
        .filter_map(|c| c.name.strip_suffix("vx").map(|p| p.to_string()))
        .filter_map(|p| {
            let f = [
                idx(&format!("{p}vx"))?,
                idx(&format!("{p}vy"))?,
                idx(&format!("{p}vz"))?,
            ];
            let q = [
                idx(&format!("{p}px"))?,
                idx(&format!("{p}py"))?,
                idx(&format!("{p}pz"))?,
            ];
            Some(GroundReaction {
                prefix: p,
                force: f,
                point: q,
            })
        })
        .collect()
}

/// Net COP of several ground reactions, weighted by the vertical force (axis 0, 1 or 2 of the
/// columns; OpenSim's vertical is Y = 1), over those with a vertical force of at least `min_n`:
/// `[horizontal a, horizontal b]` in the order of the two other axes; NaN where none is loaded.
pub fn net_cop_of(t: &Table, grf: &[GroundReaction], vertical: usize, min_n: f64) -> Vec<[f64; 2]> {
    let (a, b) = match vertical {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    (0..t.time_s.len())
        .map(|i| {
            let (mut sa, mut sb, mut sw) = (0.0, 0.0, 0.0);
            for g in grf {
                let fv = t.columns[g.force[vertical]].values[i];
                if fv.abs() >= min_n {
                    sa += fv * t.columns[g.point[a]].values[i];
                    sb += fv * t.columns[g.point[b]].values[i];
                    sw += fv;
                }
            }
            if sw != 0.0 {
                [sa / sw, sb / sw]
            } else {
                [f64::NAN; 2]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Of two units given for one column, the last wins (a manifest's over its layout's).
    #[test]
    fn the_last_unit_given_wins() {
        let spec = TextSpec {
            units: vec![("a".into(), "m".into()), ("A".into(), "mm".into())],
            ..TextSpec::default()
        };
        let t = read_text("time,a\n0,1000\n0.01,2000\n", "u.csv", &spec).unwrap();
        assert!((t.column("a").unwrap().values[0] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn text_with_units_in_brackets_and_parentheses() {
        let t = read_text(
            "Time[s]\tFx[N]\tCOPx[cm]\tMz[Nmm]\n0.01\t1\t-7.5\t1000\n0.02\t2\t-7.4\t2000\n",
            "a.txt",
            &TextSpec::default(),
        )
        .unwrap();
        assert_eq!(t.time_s, vec![0.01, 0.02]);
        let c = t.column("COPx").unwrap();
        assert_eq!(c.unit, "m");
        assert!((c.values[0] + 0.075).abs() < 1e-12);
        assert!((t.column("Mz").unwrap().values[1] - 2.0).abs() < 1e-12);
        assert!((t.rate_hz().unwrap() - 100.0).abs() < 1e-9);
        // 600 Hz with times in whole milliseconds: 600 Hz, not the 588 Hz of a 1.7 ms median step.
        let times: Vec<f64> = (0..601)
            .map(|i| (i as f64 / 600.0 * 1e3).round() / 1e3)
            .collect();
        let text = format!(
            "time,fx\n{}",
            times.iter().map(|t| format!("{t},1\n")).collect::<String>()
        );
        let t600 = read_text(&text, "600.csv", &TextSpec::default()).unwrap();
        assert!(
            (t600.rate_hz().unwrap() - 600.0).abs() < 1e-6,
            "{:?}",
            t600.rate_hz()
        );
        let t = read_text("Time (s),x (mm)\n0,5\n", "b.csv", &TextSpec::default()).unwrap();
        assert!((t.column("x").unwrap().values[0] - 0.005).abs() < 1e-15);
    }

    #[test]
    fn text_errors_name_the_line() {
        let e = read_text("Time,x\n0,1\n0.1,oops\n", "c.csv", &TextSpec::default()).unwrap_err();
        assert!(e.to_string().contains("c.csv: line 3"), "{e}");
        let e = read_text("t,x\n0,1\n", "d.csv", &TextSpec::default()).unwrap_err();
        assert!(e.to_string().contains("time"), "{e}");
        let spec = TextSpec {
            time_column: Some("t".into()),
            units: vec![("x".into(), "cm".into())],
            ..TextSpec::default()
        };
        let t = read_text("t,x\n0,1\n", "d.csv", &spec).unwrap();
        assert!((t.column("x").unwrap().values[0] - 0.01).abs() < 1e-15);
    }

    #[test]
    fn storage_converts_degrees_and_checks_rows() {
        let s = "Coordinates\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\nendheader\ntime\tpelvis_tilt\tpelvis_tx\n 0.0\t 90\t 0.5\n 0.1\t 180\t 0.6\n";
        let t = read_storage(s, "ik.mot").unwrap();
        let tilt = t.column("pelvis_tilt").unwrap();
        assert_eq!(tilt.unit, "rad");
        assert!((tilt.values[1] - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(t.column("pelvis_tx").unwrap().unit, "m");
        let cut = s.replace(" 0.1\t 180\t 0.6\n", "");
        assert!(
            read_storage(&cut, "ik.mot")
                .unwrap_err()
                .to_string()
                .contains("nRows=2")
        );
        assert!(read_storage("time\tx\n0\t1\n", "x.sto").is_err());
    }
}
