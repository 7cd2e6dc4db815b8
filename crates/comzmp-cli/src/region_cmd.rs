//! `comzmp region`: the exact stable region of a controller, or the classification of states.

use crate::params::{BoxArgs, LoopArgs};
use anyhow::{Context, Result};
use clap::Args;
use comzmp_core::region::{StableRegion, default_box};
use comzmp_io::phase_csv::{bounding_box, parse_states, write_classified};
use comzmp_io::region_file::{RegionSummary, summary_text};
use std::io::{Read, Write};
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  # Fig. 2A of the paper: share of the capture strip that is stable, in the paper's box
  comzmp region --omega 3.1305 --zmp-min -0.1 --zmp-max 0.1 --poles 0.2,0.6 \\
      --x-range -0.3,0.3 --xd-range -1.2,1.2
  # Table II of the paper (gains), as JSON with the boundary polylines
  comzmp region --omega 2.27 --zmp-min -0.22 --zmp-max 0.21 --gains 2.03,0.67 --json
  # Classify states (CSV with header x,xd in m, m/s): prints x,xd,stable (1 or 0) rows
  comzmp region --omega 2.27 --zmp-min -0.22 --zmp-max 0.21 --gains 2.03,0.67 --classify states.csv";

/// Arguments of `comzmp region`.
#[derive(Debug, Args)]
pub struct RegionArgs {
    #[command(flatten)]
    pub params: LoopArgs,
    /// Print a JSON summary (gains, poles, kind, strip share, boundary polylines).
    #[arg(long)]
    pub json: bool,
    /// Classify the states of a CSV file (header x,xd; "-" reads standard input) and print
    /// x,xd,stable rows in input order.
    #[arg(long, value_name = "STATES.csv", conflicts_with = "json")]
    pub classify: Option<PathBuf>,
    #[command(flatten)]
    pub bounds: BoxArgs,
    /// Scan lines for the area integration.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u32).range(10..=1_000_000))]
    pub rows: u32,
}

pub fn run(a: &RegionArgs) -> Result<()> {
    let cl = a.params.closed_loop()?;
    if let Some(path) = &a.classify {
        return classify(&cl, path);
    }
    let bx = a.bounds.phase_box(default_box(&cl))?;
    let region = StableRegion::new(&cl, bx)?;
    let share = region.area_share(&bx, a.rows as usize);
    let text = if a.json {
        RegionSummary::new(&cl, &region, &bx, &share).to_json_string() + "\n"
    } else {
        summary_text(&cl, &region, &bx, &share)
    };
    std::io::stdout().lock().write_all(text.as_bytes())?;
    Ok(())
}

fn classify(cl: &comzmp_core::ClosedLoop, path: &PathBuf) -> Result<()> {
    let (text, name) = if path.as_os_str() == "-" {
        let mut s = String::new();
        std::io::stdin()
            .read_to_string(&mut s)
            .context("reading states from standard input")?;
        (s, "<stdin>".to_string())
    } else {
        let s = std::fs::read_to_string(path).with_context(|| {
            format!(
                "{}: cannot read the states file; check the path (a CSV with header x,xd)",
                path.display()
            )
        })?;
        (s, path.display().to_string())
    };
    let rows = parse_states(&text, &name)?;
    let domain = bounding_box(&rows).unwrap_or_else(|| default_box(cl));
    let region = StableRegion::new(cl, domain)?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::with_capacity(1 << 16, stdout.lock());
    write_classified(&rows, &region, &mut out).context("writing to standard output")?;
    Ok(())
}
