//! `comzmp simulate`: synthetic lab sessions with known truth, written as a lab would write them
//! ([`comzmp_io::simulated::session::write_session`]: one C3D per trial, a `session.toml`, a
//! `truth.json` and `truth_loci.csv`).

use anyhow::{Context, Result};
use clap::Args;
use comzmp_io::simulated::session::{
    Conditions, Effect, Protocol, SimParams, SimulationSpec, write_session,
};
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  # The paper's second experiment: both conditions, 16 trials of each of (a) (c) (d) (e): 128 loci
  comzmp simulate --out session/
  # Push-back trials with reference spread and feedback delay, from a parameter file
  comzmp simulate --protocol push --effects p3,p4 --params subject.toml --out push/";

/// Arguments of `comzmp simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Protocol.
    #[arg(long, value_enum, default_value_t = Protocol::Paper)]
    pub protocol: Protocol,
    /// Output folder (created; it must be empty, new, or an earlier simulation's, unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Random seed (the same seed gives the same files).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// TOML file with `[uncontrolled]`, `[controlled]`, `[effects]`, `[sensors]` and `[plates]` settings.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Trials per motion type and condition, sides alternating (the paper: 8 per side, 16 per type,
    /// 128 loci over both conditions).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub trials_per_type: u32,
    /// COM-height condition(s).
    #[arg(long, value_enum, default_value_t = Conditions::Both)]
    pub condition: Conditions,
    /// Effects to switch on, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub effects: Vec<Effect>,
    /// Write into a folder that holds other files than an earlier simulation's (its session.toml,
    /// truth.json, truth_loci.csv and trials/ are replaced).
    #[arg(long)]
    pub force: bool,
}

impl SimulateArgs {
    /// The library's simulation spec of these arguments (the parameter file read).
    pub fn spec(&self) -> Result<SimulationSpec> {
        let params = match &self.params {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("{}: cannot read the parameter file", p.display()))?;
                SimParams::parse(&text, p)?
            }
            None => SimParams::default(),
        };
        Ok(SimulationSpec {
            protocol: self.protocol,
            seed: self.seed,
            trials_per_type: self.trials_per_type as usize,
            conditions: self.condition,
            effects: self.effects.clone(),
            params,
        })
    }
}

pub fn run(a: &SimulateArgs) -> Result<()> {
    let written = write_session(&a.out, &a.spec()?, a.force)?;
    eprintln!(
        "comzmp simulate: {} trials written to {} (session.toml, truth.json, truth_loci.csv, trials/)",
        written.trials,
        a.out.display()
    );
    Ok(())
}
