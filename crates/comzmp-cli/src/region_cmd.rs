//! `comzmp region`: the exact stable region of a controller, or the classification of states.

use crate::params::{BoxArgs, LoopArgs};
use anyhow::{Context, Result};
use clap::Args;
use comzmp_core::region::{RegionKind, StableRegion, default_box};
use comzmp_io::phase_csv::{bounding_box, parse_states, write_classified};
use comzmp_io::region_file::RegionSummary;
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
    let mut out = std::io::stdout().lock();
    if a.json {
        let summary = RegionSummary::new(&cl, &region, &bx, &share);
        writeln!(out, "{}", summary.to_json_string())?;
    } else {
        let (g, q) = (cl.gains(), cl.poles());
        let nf = cl.natural_frequency_and_damping();
        let qs = if q.is_complex() {
            format!("{:.4} ± {:.4}i", q.q1.re, q.q1.im.abs())
        } else {
            format!("{:.4}, {:.4}", q.q1.re, q.q2.re)
        };
        writeln!(out, "kind          {}", region.kind().label())?;
        if let RegionKind::Degenerate { reason } = region.kind() {
            writeln!(out, "reason        {reason}")?;
        }
        writeln!(out, "k1, k2        {:.6}, {:.6} s", g.k1, g.k2)?;
        writeln!(out, "q1, q2        {qs}  (poles -ω q)")?;
        if let Some((wn, z)) = nf {
            writeln!(out, "ωn, ζ         {wn:.4} rad/s, {z:.4}")?;
        }
        writeln!(
            out,
            "box           x {:.4}..{:.4} m, ẋ {:.4}..{:.4} m/s",
            bx.x.0, bx.x.1, bx.xd.0, bx.xd.1
        )?;
        writeln!(
            out,
            "strip share   {:.2} % (stable {:.5} of strip {:.5} m²/s)",
            100.0 * share.strip_share,
            share.stable_area,
            share.strip_area
        )?;
        for m in region.manifolds() {
            writeln!(
                out,
                "saddle {:<3}    ({:.4} m, 0), tangency point ({:.4} m, {:.4} m/s)",
                m.edge.label(),
                m.saddle[0],
                m.tangency[0],
                m.tangency[1]
            )?;
        }
    }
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
