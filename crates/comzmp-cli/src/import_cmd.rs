//! `comzmp import`: session manifests from a public data set's own metadata.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use comzmp_io::atomic::write_atomic;
use comzmp_io::import::bds_manifests;
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  # One manifest per subject of the BDS data set, then the whole cohort
  comzmp import bds BDS/BDSinfo.txt BDS/data --out bds-sessions
  comzmp batch bds-sessions/*/session.toml --out bds-results";

/// Arguments of `comzmp import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    #[command(subcommand)]
    pub what: ImportWhat,
}

/// The data sets `comzmp import` reads.
#[derive(Debug, Subcommand)]
pub enum ImportWhat {
    /// The BDS data set (Santos and Duarte 2016): BDSinfo.txt and the folder of its trial files.
    Bds {
        /// The metadata, BDSinfo.txt.
        info: PathBuf,
        /// The folder of the trial files (BDS00001.txt, ...).
        data_dir: PathBuf,
        /// The output folder: one bds-subject-NNN/session.toml per subject.
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(a: &ImportArgs) -> Result<()> {
    let ImportWhat::Bds {
        info,
        data_dir,
        out,
    } = &a.what;
    let text = comzmp_io::read_input_text(info)
        .with_context(|| format!("{}: cannot read the BDS metadata", info.display()))?;
    let subjects = bds_manifests(&text, &info.display().to_string(), data_dir)?;
    if subjects.is_empty() {
        bail!(
            "{}: none of the trials of {} are there: give the folder of the BDS trial files (BDS00001.txt, ...)",
            data_dir.display(),
            info.display()
        );
    }
    let (mut listed, mut missing) = (0, 0);
    for s in &subjects {
        let path = out.join(&s.path);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
        }
        write_atomic(&path, s.manifest.as_bytes(), &[info.as_path()])?;
        listed += s.trials;
        missing += s.missing;
    }
    eprintln!(
        "comzmp import bds: {} subjects, {listed} trials into {}{}",
        subjects.len(),
        out.display(),
        if missing > 0 {
            format!(
                " ({missing} trials of these subjects are not in {}: left out)",
                data_dir.display()
            )
        } else {
            String::new()
        }
    );
    Ok(())
}
