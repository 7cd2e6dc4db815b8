//! The controller parameters shared by `region` and `portrait`, and the parsers of their values.

use anyhow::{Context, Result, bail};
use clap::Args;
use comzmp_core::geometry::PhaseBox;
use comzmp_core::model::{ClosedLoop, Gains, PoleFactors};

/// The closed loop on the command line (paper eqs. 3-8).
#[derive(Debug, Args, Clone)]
#[command(group(clap::ArgGroup::new("controller").required(true).args(["poles", "gains"])))]
pub struct LoopArgs {
    /// ω = sqrt((z̈ + g)/z) in 1/s (rad/s), > 0; e.g. 3.13 for a COM height of 1 m.
    #[arg(long, value_name = "W", allow_hyphen_values = true)]
    pub omega: f64,
    /// Position of the lower support edge x_Zmin (m), same frame as x.
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    pub zmp_min: f64,
    /// Position of the upper support edge x_Zmax (m), same frame as x.
    #[arg(long, value_name = "B", allow_hyphen_values = true)]
    pub zmp_max: f64,
    /// Pole factors "Q1,Q2": the S2 poles are -ω q1, -ω q2. Complex as "0.76+0.67i,0.76-0.67i" or
    /// the pair shorthand "0.76+-0.67i".
    #[arg(
        long,
        value_name = "Q1,Q2",
        allow_hyphen_values = true,
        conflicts_with = "gains"
    )]
    pub poles: Option<String>,
    /// Feedback gains "K1,K2" (k1 dimensionless, k2 in s).
    #[arg(long, value_name = "K1,K2", allow_hyphen_values = true)]
    pub gains: Option<String>,
    /// Reference position of the COM, dx (m), same frame as x.
    #[arg(
        long,
        value_name = "D",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub reference: f64,
}

impl LoopArgs {
    /// The validated closed loop.
    pub fn closed_loop(&self) -> Result<ClosedLoop> {
        if !(self.omega.is_finite() && self.omega > 0.0) {
            bail!(
                "--omega {} must be a positive number (1/s); for a COM height z use sqrt(9.8/z), e.g. 3.13",
                self.omega
            );
        }
        if self.zmp_min.is_nan() || self.zmp_max.is_nan() || self.zmp_min >= self.zmp_max {
            bail!(
                "--zmp-min {} must be smaller than --zmp-max {} (positions of the support edges, m)",
                self.zmp_min,
                self.zmp_max
            );
        }
        let gains = match (&self.poles, &self.gains) {
            (Some(p), _) => p
                .parse::<PoleFactors>()
                .with_context(|| format!("--poles {p:?}"))?
                .to_gains(self.omega),
            (None, Some(g)) => {
                let (k1, k2) = parse_pair(g).with_context(|| format!("--gains {g:?}"))?;
                Gains { k1, k2 }
            }
            (None, None) => bail!("give --poles Q1,Q2 or --gains K1,K2"),
        };
        Ok(ClosedLoop::from_parts(
            self.omega,
            self.zmp_min,
            self.zmp_max,
            gains,
            self.reference,
        )?)
    }
}

/// Parse "A,B" into two finite numbers.
pub fn parse_pair(s: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        bail!("expected two numbers separated by a comma, such as -0.3,0.3");
    }
    let num = |t: &str| -> Result<f64> {
        let v: f64 = t
            .parse()
            .with_context(|| format!("`{t}` is not a number"))?;
        if !v.is_finite() {
            bail!("`{t}` is not finite");
        }
        Ok(v)
    };
    Ok((num(parts[0])?, num(parts[1])?))
}

/// Parse a range "A,B" with A < B.
pub fn parse_range(s: &str, flag: &str) -> Result<(f64, f64)> {
    let (a, b) = parse_pair(s).with_context(|| format!("{flag} {s:?}"))?;
    if a >= b {
        bail!("{flag} {s:?}: the first number must be smaller than the second");
    }
    Ok((a, b))
}

/// The phase-plane box of `region` and `portrait`.
#[derive(Debug, Args, Clone)]
pub struct BoxArgs {
    /// x range (m) [default: support centre ± 3 half-widths].
    #[arg(long, value_name = "A,B", allow_hyphen_values = true)]
    pub x_range: Option<String>,
    /// ẋ range (m/s) [default: ± 4 ω (half-width)].
    #[arg(long, value_name = "A,B", allow_hyphen_values = true)]
    pub xd_range: Option<String>,
}

impl BoxArgs {
    /// The box from `--x-range`/`--xd-range`, each falling back to `default`.
    pub fn phase_box(&self, default: PhaseBox) -> Result<PhaseBox> {
        Ok(PhaseBox {
            x: match &self.x_range {
                Some(s) => parse_range(s, "--x-range")?,
                None => default.x,
            },
            xd: match &self.xd_range {
                Some(s) => parse_range(s, "--xd-range")?,
                None => default.xd,
            },
        })
    }
}
