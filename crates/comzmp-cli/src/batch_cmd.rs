//! `comzmp batch`: many sessions, each processed, identified and (its quiet trials) measured, and
//! one long table of them all.

use crate::identify_cmd::FitArgs;
use crate::process_cmd::progress_bar;
use anyhow::{Context, Result, bail};
use clap::Args;
use comzmp_core::sway::SwayOptions;
use comzmp_io::batch::{BatchSettings, Outcome, run_session, session_key, write_batch};
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  # Every subject of a study: one folder per session, batch.csv with every parameter and measure
  comzmp batch study/*/session.toml --out study-results
  # Again after adding subjects: the finished sessions are skipped (--force redoes them)
  comzmp batch study/*/session.toml --out study-results --bootstrap 500";

/// Arguments of `comzmp batch`.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// The session manifests (docs/session.md).
    #[arg(required = true)]
    pub manifests: Vec<PathBuf>,
    /// The output folder: one folder per session, batch.csv and failures.txt.
    #[arg(long)]
    pub out: PathBuf,
    /// Redo the sessions an earlier run finished with the same manifest and settings.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub fit: FitArgs,
    /// Skip the leave-one-trial-out prediction error (one refit per trial).
    #[arg(long)]
    pub no_loto: bool,
    /// Low-pass cutoff (Hz) of the sway measures of quiet trials; 0 for the raw COP.
    #[arg(long, default_value_t = 10.0)]
    pub sway_cutoff_hz: f64,
}

pub fn run(a: &BatchArgs) -> Result<()> {
    let mut identify = a.fit.settings()?;
    identify.loto = !a.no_loto;
    let st = BatchSettings {
        identify,
        sway: SwayOptions {
            cutoff_hz: a.sway_cutoff_hz,
            ..SwayOptions::default()
        },
        force: a.force,
    };
    // Two manifests in one folder of results would overwrite each other: refuse them first.
    let mut keys = std::collections::HashMap::new();
    for m in &a.manifests {
        if let Some(other) = keys.insert(session_key(m), m) {
            bail!(
                "{} and {} are the same manifest: list each session once",
                other.display(),
                m.display()
            );
        }
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create the output folder", a.out.display()))?;
    let bar = progress_bar(a.manifests.len(), "sessions");
    let mut outcomes = Vec::with_capacity(a.manifests.len());
    for m in &a.manifests {
        let o = run_session(m, &a.out, &st);
        match &o {
            Outcome::Failed(message) => bar.suspend(|| {
                eprintln!(
                    "comzmp batch: skipped {}: {}",
                    m.display(),
                    message
                        .strip_prefix(&format!("{}: ", m.display()))
                        .unwrap_or(message)
                )
            }),
            Outcome::Skipped(_) => bar.suspend(|| {
                eprintln!(
                    "comzmp batch: {}: finished by an earlier run (--force redoes it)",
                    m.display()
                )
            }),
            Outcome::Done(_) => {}
        }
        bar.inc(1);
        outcomes.push((m.clone(), o));
    }
    bar.finish_and_clear();
    let inputs: Vec<&std::path::Path> = a.manifests.iter().map(PathBuf::as_path).collect();
    write_batch(&a.out, &outcomes, &inputs)?;
    let count = |f: fn(&Outcome) -> bool| outcomes.iter().filter(|(_, o)| f(o)).count();
    let (done, skipped, failed) = (
        count(|o| matches!(o, Outcome::Done(_))),
        count(|o| matches!(o, Outcome::Skipped(_))),
        count(|o| matches!(o, Outcome::Failed(_))),
    );
    eprintln!(
        "comzmp batch: {done} sessions done, {skipped} already finished, {failed} failed; {} ({} rows)",
        a.out.join("batch.csv").display(),
        outcomes
            .iter()
            .map(|(_, o)| match o {
                Outcome::Done(r) | Outcome::Skipped(r) => r.len(),
                Outcome::Failed(_) => 0,
            })
            .sum::<usize>()
    );
    if failed > 0 && failed == outcomes.len() {
        bail!("no session of the batch could be run (failures.txt says why)");
    }
    Ok(())
}
