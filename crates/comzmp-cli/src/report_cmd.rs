//! `comzmp demo` (the main job on embedded defaults), `comzmp report` and `comzmp run`: a session to
//! an HTML report with the identified controllers, their stable regions with the measured loci,
//! per-trial time series, and the tables.

use crate::identify_cmd::{FitArgs, Settings, print_conditions};
use crate::process_cmd::{Bars, processed_trials};
use anyhow::Result;
use clap::Args;
use comzmp_io::pipeline::{Results, identify_processed, write_processed};
use comzmp_io::process::ProcessedTrial;
use comzmp_io::session::Session;
use comzmp_io::simulated::session::{SimulationSpec, write_session};
use comzmp_io::simulated::truth::Truth;
use comzmp_report::session::{Provenance, truth_table, write_session_report};
use std::path::{Path, PathBuf};

pub const DEMO_EXAMPLES: &str = "\
Examples:
  # The paper's second experiment simulated, processed, identified and reported (a few seconds)
  comzmp demo
  # Elsewhere, another seed, more bootstrap replicates
  comzmp demo --out /tmp/demo --seed 7 --bootstrap 1000";

pub const REPORT_EXAMPLES: &str = "\
Examples:
  comzmp simulate --out session/ && comzmp report session/session.toml -o report.html
  comzmp report lab/session.toml -o lab/report.html --method robust --omega physical";

/// Arguments of `comzmp demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder: session/ (the simulated C3D files, manifest and truth), report.html,
    /// results.json, table.txt and figures/.
    #[arg(long, default_value = "comzmp-demo")]
    pub out: PathBuf,
    /// Random seed of the simulation and the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Bootstrap replicates for the 95 % intervals.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
}

/// Arguments of `comzmp report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The session manifest (docs/session.md).
    pub session: PathBuf,
    /// The HTML report to write. Beside it go results.json, results.csv, table.txt,
    /// switches.csv and a figures/ folder (existing files of those names are replaced).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub fit: FitArgs,
}

/// Identify the processed trials of a session (warnings to stderr) and write its report at
/// `html_path` ([`write_session_report`]); returns the results file and its table.
fn write_report(
    session: &Session,
    processed: &[ProcessedTrial],
    st: &Settings,
    truth: Option<&Truth>,
    html_path: &Path,
) -> Result<(Results, String)> {
    let identified = identify_processed(session, processed, st, &Bars::default())?;
    print_conditions(&identified);
    let provenance = Provenance {
        command: command_line(),
        git_commit: env!("COMZMP_GIT_COMMIT").into(),
    };
    let results = write_session_report(
        session,
        processed,
        &identified,
        truth,
        &provenance,
        html_path,
    )?;
    let table = results.table();
    Ok((results, table))
}

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

pub fn demo(a: &DemoArgs) -> Result<()> {
    let session_dir = a.out.join("session");
    let written = write_session(&session_dir, &SimulationSpec::paper(a.seed), false)?;
    eprintln!(
        "comzmp simulate: {} trials written to {} (session.toml, truth.json, truth_loci.csv, trials/)",
        written.trials,
        session_dir.display()
    );
    let manifest = session_dir.join("session.toml");
    let truth = &written.truth;
    let html = a.out.join("report.html");
    let session = Session::from_path(&manifest)?;
    let (results, _) = write_report(
        &session,
        &processed_trials(&session)?,
        &Settings::defaults(a.bootstrap, a.seed),
        Some(truth),
        &html,
    )?;
    println!(
        "comzmp demo: the paper's second experiment, simulated (128 trials), processed and identified\n"
    );
    print!("{}", truth_table(&results, truth));
    println!("\nreport: {}", html.display());
    Ok(())
}

/// Arguments of `comzmp run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The session manifest (docs/session.md).
    pub session: PathBuf,
    /// Output folder: processed/ (one CSV per trial and summary.csv), report.html, results.json,
    /// table.txt, switches.csv and figures/.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub fit: FitArgs,
}

pub const RUN_EXAMPLES: &str = "\
Examples:
  # Process, identify and report a lab session in one go
  comzmp run lab/session.toml --out lab/results/
  comzmp run lab/session.toml --out lab/robust/ --method robust --bootstrap 1000";

pub fn run(a: &RunArgs) -> Result<()> {
    let st = a.fit.settings()?;
    let session = Session::from_path(&a.session)?;
    // Processed once: the CSVs and the identification share it.
    let processed = processed_trials(&session)?;
    write_processed(&session, &processed, &a.out.join("processed"))?;
    let html = a.out.join("report.html");
    let (_, table) = write_report(&session, &processed, &st, None, &html)?;
    print!("{table}");
    eprintln!("comzmp run: {}", html.display());
    Ok(())
}

pub fn report(a: &ReportArgs) -> Result<()> {
    let st = a.fit.settings()?;
    let session = Session::from_path(&a.session)?;
    write_report(&session, &processed_trials(&session)?, &st, None, &a.output)?;
    let dir = a
        .output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    eprintln!(
        "comzmp report: {} (and results.json, results.csv, table.txt, switches.csv, figures/ in {})",
        a.output.display(),
        dir.display()
    );
    Ok(())
}
