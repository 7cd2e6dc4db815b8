//! What `inspect`, `cop` and `convert` share: the options for text files, baselines and axes, and
//! the plates of a recording with their notes printed ([`comzmp_io::recording`] opens the files).

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use comzmp_io::c3d::C3d;
use comzmp_io::forceplate::{PlateOptions, ZeroPolicy};
use comzmp_io::recording::{Plates, plates_of};
use comzmp_io::table::{Delimiter, TextSpec};
use std::fmt::Write as _;

/// How to treat the `FORCE_PLATFORM:ZERO` baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ZeroArg {
    /// As as-specified, but skip a baseline whose frames carry a load (the subject stood on the
    /// plate while it was taken), with a note.
    Auto,
    /// Subtract the mean over the ZERO frames when the file gives a valid range.
    AsSpecified,
    /// Never subtract a baseline (as ezc3d does).
    Never,
}

impl From<ZeroArg> for ZeroPolicy {
    fn from(z: ZeroArg) -> Self {
        match z {
            ZeroArg::Auto => ZeroPolicy::Auto,
            ZeroArg::AsSpecified => ZeroPolicy::AsSpecified,
            ZeroArg::Never => ZeroPolicy::Never,
        }
    }
}

/// How to read delimited text (CSV, TSV, white space) files.
#[derive(Debug, Args, Clone, Default)]
pub struct TextArgs {
    /// Delimiter of a text file [default: detected from the header line].
    #[arg(long, value_enum)]
    pub delimiter: Option<Delimiter>,
    /// Name of the time column of a text file [default: the first whose name starts with "time"].
    #[arg(long, value_name = "NAME")]
    pub time_column: Option<String>,
    /// Unit of a text column, overriding its header (repeatable), e.g. --unit COPx=cm --unit Fz=N.
    #[arg(long = "unit", value_name = "COLUMN=UNIT")]
    pub units: Vec<String>,
    /// Lines to skip before the header line of a text file.
    #[arg(long, default_value_t = 0)]
    pub skip_lines: usize,
}

impl TextArgs {
    pub(crate) fn spec(&self) -> Result<TextSpec> {
        let units = self
            .units
            .iter()
            .map(|u| {
                u.split_once('=')
                    .map(|(c, v)| (c.trim().to_string(), v.trim().to_string()))
                    .with_context(|| format!("--unit {u:?}: write COLUMN=UNIT, e.g. COPx=cm"))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(TextSpec {
            delimiter: self.delimiter,
            time_column: self.time_column.clone(),
            units,
            skip_lines: self.skip_lines,
        })
    }
}

/// A lab axis (`as usize`: its index, 0 x, 1 y, 2 z).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Axis {
    /// x
    X = 0,
    /// y
    Y = 1,
    /// z
    Z = 2,
}

/// The plates `numbers` of `c` (empty: all, [`plates_of`]), their notes and warnings printed on
/// stderr.
pub(crate) fn plates(
    c: &C3d,
    name: &str,
    numbers: &[usize],
    opts: &PlateOptions,
) -> Result<Plates> {
    let p = plates_of(c, name, numbers, opts)?;
    for n in &p.notes {
        eprintln!("comzmp: note: {name}: {n}");
    }
    for w in &p.warnings {
        eprintln!("comzmp: warning: {name}: {w}");
    }
    Ok(p)
}

/// Print an inspect report with its warnings section.
pub(crate) fn print_report(mut o: String, warnings: &[String]) -> Result<()> {
    if warnings.is_empty() {
        writeln!(o, "warnings      none")?;
    } else {
        writeln!(o, "warnings      {}", warnings.len())?;
        for w in warnings {
            writeln!(o, "  - {w}")?;
        }
    }
    use std::io::Write;
    std::io::stdout()
        .lock()
        .write_all(comzmp_io::printable(&o).as_bytes())?;
    Ok(())
}
