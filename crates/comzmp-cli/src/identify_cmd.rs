//! `comzmp identify`: process a session and identify the controller of each condition, with bootstrap
//! intervals, diagnostics, and a table like the paper's Tables II and III (or `--json`).

use crate::process_cmd::Bars;
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use comzmp_core::identify::{Method, OmegaMode};
pub use comzmp_io::pipeline::Settings;
use comzmp_io::pipeline::{Choices, SessionResults, identify_session, session_inputs};
use comzmp_io::session::Session;
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  # The default fit (structured, omega fitted) of a simulated session, as a table
  comzmp simulate --out session/ && comzmp identify session/session.toml
  # The paper's method with 95 % intervals from 1000 trial-level bootstrap replicates, as JSON
  comzmp identify session/session.toml --method paper --bootstrap 1000 --seed 7 --json
  # Per-trial references and a feedback delay, physical omega; results and switch times to a folder
  comzmp identify session/session.toml --method robust --omega physical --out results/";

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OmegaArg {
    /// The plates' physical omega where the session has it, else fitted (default)
    Auto,
    /// Regress the acceleration on x - xZ
    Fit,
    /// Fz/(m z) per sample from the plates and the COM height
    Physical,
    /// (zdd + g)/z per sample (varying COM height)
    Varying,
}

/// The identification settings shared by `identify`, `report` and `run`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Identification method.
    #[arg(long, value_enum, default_value_t = Method::Structured)]
    pub method: Method,
    /// Where omega comes from.
    #[arg(long, value_enum, default_value_t = OmegaArg::Auto)]
    pub omega: OmegaArg,
    /// Bootstrap replicates for the 95 % intervals (0 = none); whole trials are resampled within
    /// (motion type, side) strata and the whole fit rerun.
    #[arg(long, default_value_t = 200)]
    pub bootstrap: usize,
    /// Random seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Samples this long after each valid start are not used (s): the zero-phase filter still mixes
    /// in the preparatory phase there (its ringing after the ZMP's jump at a reference change biases
    /// k1 by 0.6 % at 0.5 s). Default 0.5, and 0 with --method paper (the paper's pipeline uses the
    /// whole locus from the valid start).
    #[arg(long)]
    pub start_guard_s: Option<f64>,
    /// Samples this much longer after a valid start where the ZMP jumps by over 2 cm (a reference
    /// change: k1 within 0.05 % at 0.8 s). Default 0.3, and 0 with --method paper.
    #[arg(long)]
    pub jump_guard_s: Option<f64>,
    /// Samples this long before each trial's end or trim are not used (s): the filter's padding
    /// bends the derivatives of a fall there. Default 0.5, and 0 with --method paper.
    #[arg(long)]
    pub end_guard_s: Option<f64>,
    /// Largest feedback delay --method robust looks for (s; its lag scan runs in steps of 10 ms; 0:
    /// no delay). Human delays plus the ZMP's lag reach about 0.25 s.
    #[arg(long, default_value_t = 0.3)]
    pub max_delay_s: f64,
    /// Samples this close to a mode switch are not fitted (s): the filter rounds the corners of the
    /// saturation.
    #[arg(long, default_value_t = 0.1)]
    pub switch_guard_s: f64,
}

impl FitArgs {
    /// The settings, every interval checked.
    pub fn settings(&self) -> Result<Settings> {
        Ok(Choices {
            method: self.method,
            omega: self.omega.mode(),
            bootstrap: self.bootstrap,
            seed: self.seed,
            loto: true,
            max_delay_s: self.max_delay_s,
            switch_guard_s: self.switch_guard_s,
            start_guard_s: self.start_guard_s,
            jump_guard_s: self.jump_guard_s,
            end_guard_s: self.end_guard_s,
        }
        .settings()?)
    }
}

/// Arguments of `comzmp identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The session manifest (docs/session.md).
    pub session: PathBuf,
    #[command(flatten)]
    pub fit: FitArgs,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Also write results.json, table.txt and switches.csv into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Skip the leave-one-trial-out prediction error (one refit per trial).
    #[arg(long)]
    pub no_loto: bool,
    /// Exit with code 3 (after writing every output) when any parameter is not `identified`, for
    /// batch pipelines.
    #[arg(long)]
    pub strict: bool,
}

/// `--strict` found parameters that are not identified (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("--strict: {0} parameter(s) are not identified (see the warnings above)")]
pub struct StrictFailure(pub usize);

impl OmegaArg {
    pub fn mode(self) -> OmegaMode {
        match self {
            OmegaArg::Auto => OmegaMode::Auto,
            OmegaArg::Fit => OmegaMode::Fit,
            OmegaArg::Physical => OmegaMode::Physical,
            OmegaArg::Varying => OmegaMode::Varying,
        }
    }
}

/// Print the processing warnings of every trial on stderr (manifest order).
pub fn print_processing_warnings(results: &SessionResults) {
    for t in &results.processing_warnings {
        for w in &t.warnings {
            eprintln!("comzmp: warning: {}: {}", t.file, comzmp_io::printable(w));
        }
    }
}

/// Print the notes and warnings of every condition on stderr.
pub fn print_conditions(results: &SessionResults) {
    for r in &results.conditions {
        for n in &r.notes {
            eprintln!("comzmp identify: note: {n}");
        }
        for w in &r.assessment.warnings {
            eprintln!("comzmp: warning: {}: {w}", r.label);
        }
    }
}

/// Run `comzmp identify`.
pub fn run(a: &IdentifyArgs) -> Result<()> {
    let mut st = a.fit.settings()?;
    st.loto = !a.no_loto;
    let session = Session::from_path(&a.session)?;
    // Processed and identified trial by trial: the processed series are not kept.
    let results = identify_session(&session, &st, &Bars::default())?;
    print_processing_warnings(&results);
    print_conditions(&results);
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the output folder", dir.display()))?;
        results.write(dir, &session_inputs(&session))?;
    }
    if a.json {
        println!("{}", results.to_json_string());
    } else {
        print!("{}", results.table());
    }
    strict_check(a.strict, &results)
}

/// With `--strict`, the [`StrictFailure`] of parameters that are not identified.
pub fn strict_check(strict: bool, results: &SessionResults) -> Result<()> {
    let n = results.not_identified();
    if strict && n > 0 {
        return Err(StrictFailure(n).into());
    }
    Ok(())
}
