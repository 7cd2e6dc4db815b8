//! `comzmp convert`: a recording to CSV, OpenSim .trc/.mot, or C3D.

use crate::recordings::*;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use comzmp_io::atomic::write_atomic;
use comzmp_io::c3d::{C3d, C3dWriter};
use comzmp_io::forceplate::{PlateOptions, ZeroPolicy};
use comzmp_io::inspect::TableKind;
use comzmp_io::recording::{self, Kind};
use comzmp_io::table::{mot_text, points_csv, table_csv, trc_text, trc_to_c3d};
use std::path::{Path, PathBuf};

pub const CONVERT_EXAMPLES: &str = "\
Examples:
  comzmp convert trial.c3d --to csv -o points.csv     # points (m) at the point rate
  comzmp convert trial.c3d --to trc -o markers.trc    # OpenSim markers (mm)
  comzmp convert trial.c3d --to mot -o grf.mot        # OpenSim ground reactions (N, m, N m)
  comzmp convert trial.c3d --to c3d -o copy.c3d       # Intel float C3D
  comzmp convert markers.trc --to c3d -o markers.c3d  # OpenSim markers to C3D
  comzmp convert BDS00001.txt --to csv -o bds.csv     # text with units in the header, to SI";

/// Output formats of `comzmp convert`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConvertTo {
    /// Points (m) at the point rate.
    Csv,
    /// OpenSim marker file (mm).
    Trc,
    /// OpenSim ground reactions of every plate (N, m, N m) at the analog rate.
    Mot,
    /// C3D, Intel float.
    C3d,
}

/// Arguments of `comzmp convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The recording: .c3d (to any format), .trc (to csv or c3d), .mot, .sto or text (to csv).
    pub file: PathBuf,
    #[command(flatten)]
    pub text: TextArgs,
    /// Output format.
    #[arg(long, value_enum)]
    pub to: ConvertTo,
    /// Output file (written atomically; never over the input).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Vertical load (N) below which a plate's COP is undefined (for --to mot).
    #[arg(long, default_value_t = 20.0)]
    pub min_fz_n: f64,
}

pub fn convert(a: &ConvertArgs) -> Result<()> {
    recording::check(&a.file)?;
    let name = a.file.display().to_string();
    if let Kind::Table(kind) = Kind::of(&a.file) {
        let t = recording::read_table(&a.file, kind, &a.text.spec()?)?;
        let bytes = match (kind, a.to) {
            (_, ConvertTo::Csv) => table_csv(&t).into_bytes(),
            (TableKind::Trc, ConvertTo::C3d) => trc_to_c3d(&t, &name)
                .map_err(anyhow::Error::msg)?
                .to_bytes()?,
            (_, to) => bail!(
                "{name}: converting this kind of file to {to:?} is not supported; from .trc, .mot, .sto and text files comzmp writes csv (and c3d from .trc)"
            ),
        };
        write_atomic(&a.output, &bytes, &[a.file.as_path()])
            .with_context(|| format!("converting {name}"))?;
        return Ok(());
    }
    let c = C3d::from_path(&a.file)?;
    let bytes = match a.to {
        ConvertTo::Csv => points_csv(&c).into_bytes(),
        ConvertTo::Trc => trc(&c, &a.file).into_bytes(),
        ConvertTo::Mot => mot(&c, &name, a.min_fz_n)?.into_bytes(),
        ConvertTo::C3d => C3dWriter::from_c3d(&c, &name)?.to_bytes()?,
    };
    write_atomic(&a.output, &bytes, &[a.file.as_path()])
        .with_context(|| format!("converting {name}"))?;
    Ok(())
}

fn trc(c: &C3d, path: &Path) -> String {
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    trc_text(c, &file)
}

fn mot(c: &C3d, name: &str, min_fz_n: f64) -> Result<String> {
    let opts = PlateOptions {
        min_fz_n,
        zero: ZeroPolicy::Auto,
    };
    Ok(mot_text(c, name, &plates(c, name, &[], &opts)?.signals))
}
