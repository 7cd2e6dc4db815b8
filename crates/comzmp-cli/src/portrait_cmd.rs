//! `comzmp portrait`: a phase portrait as SVG or PNG.

use crate::params::{BoxArgs, LoopArgs};
use anyhow::{Context, Result, bail};
use clap::Args;
use comzmp_core::region::{StableRegion, default_box};
use comzmp_io::atomic::write_atomic;
use comzmp_io::phase_csv::{group_loci, parse_loci};
use comzmp_report::portrait::{PortraitOptions, portrait_png, portrait_svg};
use std::path::{Path, PathBuf};

pub const EXAMPLES: &str = "\
Examples:
  # Fig. 2A of the paper
  comzmp portrait --omega 3.1305 --zmp-min -0.1 --zmp-max 0.1 --poles 0.2,0.6 \\
      --x-range -0.3,0.3 --xd-range -1.2,1.2 --title '(A) q1 = 0.2, q2 = 0.6' -o fig2a.svg
  # Table II controller with measured loci (CSV header x,xd[,label][,trial]) coloured by label
  comzmp portrait --omega 2.27 --zmp-min -0.22 --zmp-max 0.21 --gains 2.03,0.67 \\
      --loci loci.csv -o table2.png";

/// Arguments of `comzmp portrait`.
#[derive(Debug, Args)]
pub struct PortraitArgs {
    #[command(flatten)]
    pub params: LoopArgs,
    /// Output file: .svg or .png (written atomically; never over an input).
    #[arg(short, long, value_name = "FILE.svg|FILE.png")]
    pub output: PathBuf,
    /// Measured loci to overlay: CSV with header x,xd and optional label and trial columns.
    #[arg(long, value_name = "FILE.csv")]
    pub loci: Option<PathBuf>,
    /// The plotted box.
    #[command(flatten)]
    pub bounds: BoxArgs,
    /// Title line above the parameters.
    #[arg(long)]
    pub title: Option<String>,
    /// Width in pixels.
    #[arg(long, default_value_t = 900, value_parser = clap::value_parser!(u32).range(200..=8000))]
    pub width: u32,
    /// Height in pixels.
    #[arg(long, default_value_t = 760, value_parser = clap::value_parser!(u32).range(200..=8000))]
    pub height: u32,
    /// Leave out the streamlines.
    #[arg(long)]
    pub no_streamlines: bool,
}

enum Format {
    Svg,
    Png,
}

fn format_of(path: &Path) -> Result<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        _ => bail!("{}: the output must end in .svg or .png", path.display()),
    }
}

pub fn run(a: &PortraitArgs) -> Result<()> {
    let format = format_of(&a.output)?;
    let cl = a.params.closed_loop()?;
    let bx = a.bounds.phase_box(default_box(&cl))?;
    let region = StableRegion::new(&cl, bx)?;
    let loci = match &a.loci {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| {
                format!("{}: cannot read the loci file; check the path", p.display())
            })?;
            group_loci(&parse_loci(&text, &p.display().to_string())?)
        }
        None => Vec::new(),
    };
    let mut opts = PortraitOptions::new(bx);
    opts.width_px = a.width;
    opts.height_px = a.height;
    opts.title = a.title.clone();
    opts.streamlines = !a.no_streamlines;
    opts.strip_share = Some(region.area_share(&bx, 1000).strip_share);
    let bytes = match format {
        Format::Svg => portrait_svg(&region, &loci, &opts)?.into_bytes(),
        Format::Png => portrait_png(&region, &loci, &opts)?,
    };
    let inputs: Vec<&Path> = a.loci.iter().map(PathBuf::as_path).collect();
    write_atomic(&a.output, &bytes, &inputs)?;
    Ok(())
}
