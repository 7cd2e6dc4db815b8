//! `comzmp process`: a session of recordings to per-trial COM/ZMP state trajectories.

use anyhow::Result;
use clap::Args;
use comzmp_io::pipeline::{Progress, process_trials, write_processed};
use comzmp_io::process::ProcessedTrial;
use comzmp_io::session::Session;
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

/// A progress bar on stderr when it is a terminal (hidden when piped).
pub fn progress_bar(len: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

/// Progress bars on stderr for the pipeline's stages (hidden when stderr is not a terminal).
#[derive(Default)]
pub struct Bars(std::sync::Mutex<Option<indicatif::ProgressBar>>);

impl Progress for Bars {
    fn begin(&self, what: &str, len: usize) {
        if let Ok(mut b) = self.0.lock() {
            *b = Some(progress_bar(len, what));
        }
    }
    fn step(&self) {
        if let Ok(b) = self.0.lock() {
            if let Some(b) = b.as_ref() {
                b.inc(1);
            }
        }
    }
    fn end(&self) {
        if let Ok(mut b) = self.0.lock() {
            if let Some(b) = b.take() {
                b.finish_and_clear();
            }
        }
    }
}

/// Process every trial of a session on all cores, with a progress bar, and print the processing
/// warnings on stderr (they also go to summary.csv and results.json); the first failing trial is
/// the error, naming the manifest line.
pub fn processed_trials(session: &Session) -> Result<Vec<ProcessedTrial>> {
    let trials = process_trials(session, &Bars::default())?;
    for (trial, t) in session.trials.iter().zip(&trials) {
        for w in &t.warnings {
            eprintln!(
                "comzmp: warning: {}: {}",
                trial.file_text,
                comzmp_io::printable(w)
            );
        }
    }
    Ok(trials)
}

pub fn run(a: &ProcessArgs) -> Result<()> {
    let session = Session::from_path(&a.session)?;
    let trials = processed_trials(&session)?;
    write_processed(&session, &trials, &a.out)?;
    eprintln!(
        "comzmp process: {} trials processed into {}",
        session.trials.len(),
        a.out.display()
    );
    Ok(())
}
