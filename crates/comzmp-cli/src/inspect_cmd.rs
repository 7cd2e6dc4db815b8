//! `comzmp inspect`: what a recording holds and what to watch out for.

use crate::recordings::*;
use anyhow::Result;
use clap::Args;
use comzmp_io::c3d::C3d;
use comzmp_io::inspect::{describe_c3d, describe_table};
use comzmp_io::recording::{self, Kind};
use std::path::PathBuf;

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
    recording::check(&a.file)?;
    let name = a.file.display().to_string();
    let d = match Kind::of(&a.file) {
        Kind::C3d => describe_c3d(&C3d::from_path(&a.file)?, &name, a.min_fz_n),
        Kind::Table(kind) => {
            let t = recording::read_table(&a.file, kind, &a.text.spec()?)?;
            describe_table(&t, &name, kind)
        }
    };
    print_report(d.text, &d.warnings)
}
