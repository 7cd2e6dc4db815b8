//! `comzmp simulate`: synthetic lab sessions with known truth, written as a lab would write them
//! ([`comzmp_io::simulated::session::write_session`]: one C3D per trial, a `session.toml`, a
//! `truth.json` and `truth_loci.csv`).

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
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

/// Which protocol to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProtocolArg {
    /// Motion types (a), (c), (d), (e) on both sides.
    Paper,
    /// Push-back trials while standing (unmeasured pushes).
    Push,
    /// The paper's redesigned protocol: (a), (c), (d), (e) and the push-back test of Fig. 7B. The
    /// motions fix the support limits, the pushes the feedback delay.
    Full,
    /// Quiet standing.
    Quiet,
}

/// COM-height conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConditionArg {
    /// Subject sees the reference height (paper Table III controller).
    Controlled,
    /// Height free (paper Table II controller; P2 applies here only).
    Uncontrolled,
    /// Both.
    Both,
}

/// Effects to switch on (their sizes come from `[effects]` of --params or the defaults).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EffectArg {
    /// OU acceleration offset (torque about the COM).
    P1,
    /// COM height varying with lateral position (uncontrolled condition only).
    P2,
    /// Per-trial reference offsets.
    P3,
    /// Feedback delay and ZMP lag.
    P4,
}

/// Arguments of `comzmp simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Protocol.
    #[arg(long, value_enum, default_value_t = ProtocolArg::Paper)]
    pub protocol: ProtocolArg,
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
    #[arg(long, value_enum, default_value_t = ConditionArg::Both)]
    pub condition: ConditionArg,
    /// Effects to switch on, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub effects: Vec<EffectArg>,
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
            protocol: match self.protocol {
                ProtocolArg::Paper => Protocol::Paper,
                ProtocolArg::Push => Protocol::Push,
                ProtocolArg::Full => Protocol::Full,
                ProtocolArg::Quiet => Protocol::Quiet,
            },
            seed: self.seed,
            trials_per_type: self.trials_per_type as usize,
            conditions: match self.condition {
                ConditionArg::Controlled => Conditions::Controlled,
                ConditionArg::Uncontrolled => Conditions::Uncontrolled,
                ConditionArg::Both => Conditions::Both,
            },
            effects: self
                .effects
                .iter()
                .map(|e| match e {
                    EffectArg::P1 => Effect::P1,
                    EffectArg::P2 => Effect::P2,
                    EffectArg::P3 => Effect::P3,
                    EffectArg::P4 => Effect::P4,
                })
                .collect(),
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
