//! `comzmp inspect`: what a recording holds and what to watch out for.

use crate::recordings::*;
use anyhow::Result;
use clap::Args;
use comzmp_io::inspect::{TableKind, describe_c3d, describe_table};
use comzmp_io::table::TextSpec;
use std::path::{Path, PathBuf};

pub const INSPECT_EXAMPLES: &str = "\
Examples:
  comzmp inspect trial.c3d
  comzmp inspect subject01_walk1_grf.mot
  comzmp inspect quiet.txt --time-column t --unit COPx=cm --unit COPy=cm";

/// Arguments of `comzmp inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The recording: .c3d, .trc, .mot, .sto, or delimited text.
    pub file: PathBuf,
    #[command(flatten)]
    pub text: TextArgs,
    /// Vertical load (N) from which a plate counts as loaded.
    #[arg(long, default_value_t = 20.0)]
    pub min_fz_n: f64,
}

pub fn inspect(a: &InspectArgs) -> Result<()> {
    crate::recordings::check_input(&a.file)?;
    let kind = kind_of(&a.file);
    if kind != Kind::C3d {
        return inspect_table(&a.file, kind, &a.text.spec()?);
    }
    let c = load(&a.file)?;
    let d = describe_c3d(&c, &a.file.display().to_string(), a.min_fz_n);
    print_report(d.text, &d.warnings)
}

fn inspect_table(path: &Path, kind: Kind, spec: &TextSpec) -> Result<()> {
    let t = load_table(path, kind, spec)?;
    let kind = match kind {
        Kind::Trc => TableKind::Trc,
        Kind::Storage => TableKind::Storage,
        _ => TableKind::Text,
    };
    let d = describe_table(&t, &path.display().to_string(), kind);
    print_report(d.text, &d.warnings)
}
