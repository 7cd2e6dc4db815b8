//! `comzmp sway`: the standard sway measures of a recording's centre of pressure.

use crate::recordings::*;
use anyhow::{Context, Result, bail};
use clap::Args;
use comzmp_core::sway::{SwayOptions, sway_measures};
use comzmp_io::atomic::write_atomic;
use comzmp_io::forceplate::PlateOptions;
use comzmp_io::sway::{SwayAxes, cop_trajectory, sway_json_string, sway_table};
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  # A BDS trial (Santos and Duarte 2016): the data set's axes are known
  comzmp sway BDS00001.txt --json
  # Any force-plate export: name the COP columns and their unit
  comzmp sway quiet.txt --ml CoPy --ap CoPx --unit CoPx=mm --unit CoPy=mm
  # The net COP of a C3D file's plates, 10 s to 50 s, on the raw COP
  comzmp sway quiet.c3d --ml-axis x --ap-axis y --window-s 10,50 --cutoff-hz 0";

/// Arguments of `comzmp sway`.
#[derive(Debug, Args)]
pub struct SwayArgs {
    /// The recording: delimited text with COP columns, or a C3D file with force plates.
    pub file: PathBuf,
    /// Print the measures as JSON (SI, the unit in each key).
    #[arg(long)]
    pub json: bool,
    /// Also write sway.json and sway.txt into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Low-pass cutoff (Hz) before the measures (zero-phase Butterworth); 0 for the raw COP.
    #[arg(long, default_value_t = 10.0)]
    pub cutoff_hz: f64,
    /// Analysis window A,B (s from the first sample) [default: the whole recording].
    #[arg(long, value_parser = crate::params::parse_pair, value_name = "A,B")]
    pub window_s: Option<(f64, f64)>,
    /// Welch segment length (s) of the spectra.
    #[arg(long, default_value_t = 20.0)]
    pub segment_s: f64,
    /// Highest frequency (Hz) of the spectral measures.
    #[arg(long, default_value_t = 5.0)]
    pub spectrum_max_hz: f64,
    /// The medio-lateral COP column of a text file [default: the known data-set layout's].
    #[arg(long, value_name = "COLUMN", requires = "ap")]
    pub ml: Option<String>,
    /// The antero-posterior COP column of a text file.
    #[arg(long, value_name = "COLUMN", requires = "ml")]
    pub ap: Option<String>,
    /// The lab axis of a C3D file that is medio-lateral.
    #[arg(long, value_enum, requires = "ap_axis")]
    pub ml_axis: Option<Axis>,
    /// The lab axis of a C3D file that is antero-posterior.
    #[arg(long, value_enum, requires = "ml_axis")]
    pub ap_axis: Option<Axis>,
    /// Plates (1-based) of a C3D file's net COP [default: all].
    #[arg(long, value_delimiter = ',')]
    pub plates: Vec<usize>,
    /// Vertical load (N) below which the plates together give no COP.
    #[arg(long, default_value_t = 20.0)]
    pub min_fz_n: f64,
    #[command(flatten)]
    pub text: TextArgs,
}

pub fn run(a: &SwayArgs) -> Result<()> {
    let axes = match (&a.ml, &a.ap, a.ml_axis, a.ap_axis) {
        (Some(ml), Some(ap), None, None) => SwayAxes::Named {
            ml: ml.clone(),
            ap: ap.clone(),
        },
        (None, None, Some(ml), Some(ap)) => SwayAxes::Lab {
            ml: ml as usize,
            ap: ap as usize,
        },
        (None, None, None, None) => SwayAxes::Known,
        _ => bail!(
            "give either --ml and --ap (columns of a text file) or --ml-axis and --ap-axis (lab axes of a C3D file), not both"
        ),
    };
    let window_s = a.window_s.map(|(lo, hi)| [lo, hi]);
    let opts = SwayOptions {
        cutoff_hz: a.cutoff_hz,
        window_s,
        segment_s: a.segment_s,
        spectrum_max_hz: a.spectrum_max_hz,
        ..SwayOptions::default()
    };
    let plate_opts = PlateOptions {
        min_fz_n: a.min_fz_n,
        ..PlateOptions::default()
    };
    let tr = cop_trajectory(&a.file, &axes, &a.text.spec()?, &a.plates, &plate_opts)?;
    let name = a.file.display().to_string();
    let m = sway_measures(&tr.ml_m, &tr.ap_m, tr.rate_hz, &opts)
        .with_context(|| format!("{name}: the sway measures"))?;
    let json = sway_json_string(&name, &tr, &m, &opts);
    let table = sway_table(&name, &tr, &m);
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the output folder", dir.display()))?;
        let inputs = [a.file.as_path()];
        write_atomic(
            &dir.join("sway.json"),
            format!("{json}\n").as_bytes(),
            &inputs,
        )?;
        write_atomic(&dir.join("sway.txt"), table.as_bytes(), &inputs)?;
    }
    if a.json {
        println!("{json}");
    } else {
        print!("{table}");
    }
    Ok(())
}
