//! What `inspect`, `cop` and `convert` share: the kinds of recording, how to load them, the
//! options for text files, baselines and axes.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use comzmp_io::c3d::C3d;
use comzmp_io::forceplate::{
    PlateOptions, PlateSignals, ZeroPolicy, plate_count, plate_info, plate_signals,
};
use comzmp_io::table::{Delimiter, Table, TextSpec, read_storage, read_text, read_trc};
use std::fmt::Write as _;
use std::path::Path;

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
    pub delimiter: Option<DelimiterArg>,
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

/// Delimiters of text files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DelimiterArg {
    /// ,
    Comma,
    /// tab
    Tab,
    /// ;
    Semicolon,
    /// runs of spaces or tabs
    Whitespace,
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
            delimiter: self.delimiter.map(|d| match d {
                DelimiterArg::Comma => Delimiter::Comma,
                DelimiterArg::Tab => Delimiter::Tab,
                DelimiterArg::Semicolon => Delimiter::Semicolon,
                DelimiterArg::Whitespace => Delimiter::Whitespace,
            }),
            time_column: self.time_column.clone(),
            units,
            skip_lines: self.skip_lines,
        })
    }
}

/// A lab axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Axis {
    /// x
    X,
    /// y
    Y,
    /// z
    Z,
}

pub(crate) fn load(path: &Path) -> Result<C3d> {
    Ok(C3d::from_path(path)?)
}

/// The kinds of input file, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    C3d,
    Trc,
    Storage,
    Text,
}

/// Refuse at once what cannot be a recording: a missing path, a folder, a device, a FIFO or a file
/// too large ([`comzmp_io::check_input`], the readers' own check).
pub(crate) fn check_input(path: &Path) -> Result<()> {
    let name = path.display();
    match comzmp_io::check_input(path) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            bail!("{name}: no such file; check the path")
        }
        Err(e) if e.kind() == std::io::ErrorKind::InvalidInput => bail!("{name}: {e}"),
        Err(e) => bail!("{name}: cannot read: {e}"),
    }
}

pub(crate) fn kind_of(path: &Path) -> Kind {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("c3d") => Kind::C3d,
        Some("trc") => Kind::Trc,
        Some("mot") | Some("sto") => Kind::Storage,
        _ => Kind::Text,
    }
}

/// Read a table file (.trc, .mot, .sto or delimited text).
pub(crate) fn load_table(path: &Path, kind: Kind, spec: &TextSpec) -> Result<Table> {
    let name = path.display().to_string();
    let text = comzmp_io::read_input_text(path)
        .with_context(|| format!("{name}: cannot read; check the path"))?;
    Ok(match kind {
        Kind::Trc => read_trc(&text, &name)?,
        Kind::Storage => read_storage(&text, &name)?,
        _ => read_text(&text, &name, spec)?,
    })
}

pub(crate) fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "NaN".into()
    }
}

pub(crate) fn signals_of(
    c: &C3d,
    name: &str,
    plates: &[usize],
    opts: &PlateOptions,
) -> Result<Vec<(usize, PlateSignals)>> {
    let list: Vec<usize> = if plates.is_empty() {
        (1..=plate_count(c)).collect()
    } else {
        plates.to_vec()
    };
    if list.is_empty() {
        bail!("{name}: the file describes no force platforms");
    }
    list.iter()
        .map(|&k| {
            let info = plate_info(c, k, name)?;
            let s = plate_signals(c, &info, opts);
            if let Some(note) = s.baseline.skipped_note(k, "--zero as-specified") {
                eprintln!("comzmp: note: {name}: {note}");
            }
            if !s.cop_m.iter().any(|p| p[0].is_finite()) {
                eprintln!(
                    "comzmp: warning: {name}: plate {k} never carries {} N or more: its COP is NaN throughout (check --plates, or lower --min-fz-n)",
                    opts.min_fz_n
                );
            }
            Ok((k, s))
        })
        .collect()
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
