//! Phase-plane CSV files: states (`x,xd`) and loci (`x,xd[,label][,trial]`).
//!
//! - The first non-empty line that is not a `#` comment is the header. Column names are matched
//!   case-insensitively: `x` or `x_m` (m), `xd` or `xd_m_s` (m/s), optional `label` (or `motion`,
//!   `type`) and `trial` (or `locus`). Other columns are ignored.
//! - The delimiter is a comma, or a tab or semicolon when the header has one and no comma.
//! - Every data row needs finite numbers in the `x` and `xd` columns; errors name the file, the line
//!   (1-based) and the fix.
//!
//! Parsing is hand-written over the whole text (split on lines and delimiters, `str::parse::<f64>`)
//! because the classification of a million states must take well under a second and the fields are
//! plain numbers; the general `csv` crate adds quoting rules these files never use.

use comzmp_core::geometry::{PhaseBox, Point};
use comzmp_core::region::StableRegion;
use std::io::Write;

/// Errors reading a phase-plane CSV file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CsvError {
    /// No header line.
    #[error(
        "{source_name}: the file is empty; it needs a header line such as `x,xd` and one state per line"
    )]
    Empty {
        /// File name (or `<stdin>`).
        source_name: String,
    },
    /// A required column is missing from the header.
    #[error(
        "{source_name}: line {line}: the header has no `{column}` column (found: {found}); name the columns `x,xd` (m, m/s)"
    )]
    MissingColumn {
        /// File name.
        source_name: String,
        /// Header line number.
        line: usize,
        /// The column looked for.
        column: &'static str,
        /// The header fields found.
        found: String,
    },
    /// A data row is malformed.
    #[error("{source_name}: line {line}: {problem}")]
    BadRow {
        /// File name.
        source_name: String,
        /// Line number (1-based).
        line: usize,
        /// What is wrong and what to do.
        problem: String,
    },
}

/// One state row: the parsed values and the original text of both fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateRow<'a> {
    /// Position, m.
    pub x: f64,
    /// Velocity, m/s.
    pub xd: f64,
    /// The `x` field as written.
    pub x_text: &'a str,
    /// The `xd` field as written.
    pub xd_text: &'a str,
}

/// One point of a locus file.
#[derive(Debug, Clone, PartialEq)]
pub struct LocusRow {
    /// Position, m.
    pub x: f64,
    /// Velocity, m/s.
    pub xd: f64,
    /// The label (colour group), empty when the file has no label column.
    pub label: String,
    /// The trial (polyline group), empty when the file has no trial column.
    pub trial: String,
}

/// A polyline of a locus file: consecutive rows with the same trial and label.
#[derive(Debug, Clone, PartialEq)]
pub struct Locus {
    /// Label (colour group).
    pub label: String,
    /// Trial name.
    pub trial: String,
    /// Points `[x, xd]`.
    pub points: Vec<Point>,
}

struct Header {
    delimiter: char,
    x: usize,
    xd: usize,
    label: Option<usize>,
    trial: Option<usize>,
}

fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        })
}

fn find(fields: &[&str], names: &[&str]) -> Option<usize> {
    fields
        .iter()
        .position(|f| names.iter().any(|n| f.trim().eq_ignore_ascii_case(n)))
}

fn header(source_name: &str, line: usize, text: &str) -> Result<Header, CsvError> {
    let delimiter = if text.contains(',') {
        ','
    } else if text.contains('\t') {
        '\t'
    } else if text.contains(';') {
        ';'
    } else {
        ','
    };
    let fields: Vec<&str> = text.split(delimiter).collect();
    let missing = |column| CsvError::MissingColumn {
        source_name: source_name.to_string(),
        line,
        column,
        found: fields
            .iter()
            .map(|f| format!("`{}`", f.trim()))
            .collect::<Vec<_>>()
            .join(", "),
    };
    Ok(Header {
        delimiter,
        x: find(&fields, &["x", "x_m"]).ok_or_else(|| missing("x"))?,
        xd: find(&fields, &["xd", "xd_m_s"]).ok_or_else(|| missing("xd"))?,
        label: find(&fields, &["label", "motion", "type"]),
        trial: find(&fields, &["trial", "locus"]),
    })
}

fn field<'a>(
    source_name: &str,
    line: usize,
    fields: &[&'a str],
    index: usize,
    name: &str,
) -> Result<&'a str, CsvError> {
    fields.get(index).map(|f| f.trim()).ok_or_else(|| CsvError::BadRow {
        source_name: source_name.to_string(),
        line,
        problem: format!(
            "only {} fields, but the header puts `{name}` in field {}; give every row all the header's fields",
            fields.len(),
            index + 1
        ),
    })
}

fn number(source_name: &str, line: usize, text: &str, name: &str) -> Result<f64, CsvError> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(CsvError::BadRow {
            source_name: source_name.to_string(),
            line,
            problem: format!(
                "`{name}` is `{text}`, not a finite number; write plain decimals such as 0.05"
            ),
        }),
    }
}

/// Parse a states file (`x,xd`, m and m/s). `source_name` names the file in errors.
pub fn parse_states<'a>(text: &'a str, source_name: &str) -> Result<Vec<StateRow<'a>>, CsvError> {
    let mut it = lines(text);
    let (hl, ht) = it.next().ok_or_else(|| CsvError::Empty {
        source_name: source_name.to_string(),
    })?;
    let h = header(source_name, hl, ht)?;
    let mut rows = Vec::with_capacity(text.len() / 24);
    let mut fields: Vec<&str> = Vec::with_capacity(8);
    for (line, l) in it {
        fields.clear();
        fields.extend(l.split(h.delimiter));
        let x_text = field(source_name, line, &fields, h.x, "x")?;
        let xd_text = field(source_name, line, &fields, h.xd, "xd")?;
        rows.push(StateRow {
            x: number(source_name, line, x_text, "x")?,
            xd: number(source_name, line, xd_text, "xd")?,
            x_text,
            xd_text,
        });
    }
    Ok(rows)
}

/// Parse a loci file (`x,xd[,label][,trial]`).
pub fn parse_loci(text: &str, source_name: &str) -> Result<Vec<LocusRow>, CsvError> {
    let mut it = lines(text);
    let (hl, ht) = it.next().ok_or_else(|| CsvError::Empty {
        source_name: source_name.to_string(),
    })?;
    let h = header(source_name, hl, ht)?;
    let mut rows = Vec::new();
    for (line, l) in it {
        let fields: Vec<&str> = l.split(h.delimiter).collect();
        let x = number(
            source_name,
            line,
            field(source_name, line, &fields, h.x, "x")?,
            "x",
        )?;
        let xd = number(
            source_name,
            line,
            field(source_name, line, &fields, h.xd, "xd")?,
            "xd",
        )?;
        let label = match h.label {
            Some(i) => field(source_name, line, &fields, i, "label")?.to_string(),
            None => String::new(),
        };
        let trial = match h.trial {
            Some(i) => field(source_name, line, &fields, i, "trial")?.to_string(),
            None => String::new(),
        };
        rows.push(LocusRow {
            x,
            xd,
            label,
            trial,
        });
    }
    Ok(rows)
}

/// Group loci rows into polylines: a new polyline starts wherever the trial or the label changes.
pub fn group_loci(rows: &[LocusRow]) -> Vec<Locus> {
    let mut out: Vec<Locus> = Vec::new();
    for r in rows {
        match out.last_mut() {
            Some(l) if l.trial == r.trial && l.label == r.label => l.points.push([r.x, r.xd]),
            _ => out.push(Locus {
                label: r.label.clone(),
                trial: r.trial.clone(),
                points: vec![[r.x, r.xd]],
            }),
        }
    }
    out
}

/// The smallest box holding every state, grown by 5 % (and never empty): [`PhaseBox::around`].
pub fn bounding_box(rows: &[StateRow<'_>]) -> Option<PhaseBox> {
    PhaseBox::around(rows.iter().map(|r| [r.x, r.xd]))
}

/// Write `x,xd,stable` rows (1 or 0) in input order, echoing the input fields as written.
pub fn write_classified(
    rows: &[StateRow<'_>],
    region: &StableRegion,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let mut buf = Vec::with_capacity(1 << 16);
    buf.extend_from_slice(b"x,xd,stable\n");
    for r in rows {
        buf.extend_from_slice(r.x_text.as_bytes());
        buf.push(b',');
        buf.extend_from_slice(r.xd_text.as_bytes());
        buf.extend_from_slice(if region.contains([r.x, r.xd]) {
            b",1\n"
        } else {
            b",0\n"
        });
        if buf.len() >= (1 << 16) - 128 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    out.write_all(&buf)?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_states_with_extra_columns_and_crlf() {
        let t = "# comment\r\nt, X ,xd\r\n0,0.01,-0.2\r\n\r\n1,1e-3, 0.5\r\n";
        let rows = parse_states(t, "a.csv").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].x_text, "1e-3");
        assert!((rows[1].xd - 0.5).abs() < 1e-15);
    }

    #[test]
    fn errors_name_file_line_and_fix() {
        let e = parse_states("x,xd\n0.1,0.2\n0.1,abc\n", "s.csv").unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("s.csv") && m.contains("line 3") && m.contains("abc"),
            "{m}"
        );
        let e = parse_states("x,v\n0.1,0.2\n", "s.csv").unwrap_err();
        assert!(e.to_string().contains("no `xd` column"), "{e}");
        let e = parse_states("x,xd\n0.1\n", "s.csv").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = parse_states("x,xd\nnan,0\n", "s.csv").unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
        assert!(matches!(
            parse_states("\n\n", "s.csv"),
            Err(CsvError::Empty { .. })
        ));
    }

    #[test]
    fn loci_group_by_trial_and_label() {
        let t = "x\txd\tlabel\ttrial\n0\t0\ta\t1\n0.1\t0\ta\t1\n0\t0\tc\t2\n0\t0.1\tc\t2\n0\t0.2\tc\t3\n";
        let rows = parse_loci(t, "l.tsv").unwrap();
        let g = group_loci(&rows);
        assert_eq!(g.len(), 3);
        assert_eq!(g[1].points.len(), 2);
        assert_eq!(g[2].trial, "3");
    }
}
