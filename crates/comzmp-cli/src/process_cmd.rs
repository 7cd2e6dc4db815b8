//! `comzmp process`: a session of recordings to per-trial COM/ZMP state trajectories.

use anyhow::{Context, Result};
use clap::Args;
use comzmp_io::atomic::write_atomic;
use comzmp_io::process::{process_trial, trial_csv};
use comzmp_io::session::{MotionType, Session};
use std::fmt::Write as _;
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  comzmp simulate --out session/ && comzmp process session/session.toml --out processed/";

/// Arguments of `comzmp process`.
#[derive(Debug, Args)]
pub struct ProcessArgs {
    /// The session manifest (docs/session.md).
    pub session: PathBuf,
    /// Output folder: one CSV per trial and summary.csv.
    #[arg(long)]
    pub out: PathBuf,
}

fn motion_label(m: MotionType) -> &'static str {
    match m {
        MotionType::A => "a",
        MotionType::C => "c",
        MotionType::D => "d",
        MotionType::E => "e",
        MotionType::Push => "push",
        MotionType::Quiet => "quiet",
    }
}

pub fn run(a: &ProcessArgs) -> Result<()> {
    let session = Session::from_path(&a.session)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the output folder", a.out.display()))?;
    let mut summary =
        String::from("file,motion,condition,valid_start_s,duration_s,samples,output,warnings\n");
    let inputs: Vec<&std::path::Path> = session.trials.iter().map(|t| t.file.as_path()).collect();
    for trial in &session.trials {
        let t = process_trial(&session, trial)
            .with_context(|| format!("{} (line {})", a.session.display(), trial.line))?;
        let stem = trial
            .file
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "trial".into());
        let name = format!("{stem}.csv");
        write_atomic(&a.out.join(&name), trial_csv(&t).as_bytes(), &inputs)?;
        let duration = (t.time_s.len().saturating_sub(1 + t.valid_start)) as f64 / t.rate_hz;
        writeln!(
            summary,
            "{},{},{},{},{},{},{},{}",
            trial.file_text,
            motion_label(trial.motion),
            trial.condition,
            t.valid_start_s(),
            duration,
            t.time_s.len() - t.valid_start,
            name,
            t.warnings.join("; ").replace(',', ";")
        )?;
    }
    write_atomic(&a.out.join("summary.csv"), summary.as_bytes(), &inputs)?;
    eprintln!(
        "comzmp process: {} trials processed into {}",
        session.trials.len(),
        a.out.display()
    );
    Ok(())
}
