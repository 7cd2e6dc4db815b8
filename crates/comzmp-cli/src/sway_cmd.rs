//! `comzmp sway`: the standard sway measures of a recording's centre of pressure.

use crate::recordings::*;
use anyhow::{Context, Result, bail};
use clap::Args;
use comzmp_core::sway::SwayOptions;
use comzmp_io::atomic::write_atomic;
use comzmp_io::forceplate::PlateOptions;
use comzmp_io::session::Session;
use comzmp_io::sway::{
    MarginSettings, SwayAxes, cop_trajectory, session_sway, session_sway_json, sway_json_string,
    sway_report, sway_series_csv, sway_table,
};
use std::path::PathBuf;

pub const EXAMPLES: &str = "\
Examples:
  # A BDS trial (Santos and Duarte 2016): the data set's axes are known
  comzmp sway BDS00001.txt --json
  # Any force-plate export: name the COP columns and their unit
  comzmp sway quiet.txt --ml CoPy --ap CoPx --unit CoPx=mm --unit CoPy=mm
  # The net COP of a C3D file's plates, 10 s to 50 s, on the raw COP
  comzmp sway quiet.c3d --ml-axis x --ap-axis y --window-s 10,50 --cutoff-hz 0
  # With the margin of stability: the COM height and the feet's lateral edges
  comzmp sway BDS00001.txt --com-height-m 0.87 --support-ml -0.1,0.12";

/// Arguments of `comzmp sway`.
#[derive(Debug, Args)]
pub struct SwayArgs {
    /// The recording (delimited text with COP columns, or a C3D file with force plates), or a
    /// session manifest (.toml): every trial, by the manifest's lab axes and `[text]` columns.
    pub file: PathBuf,
    /// Print the measures as JSON (SI, the unit in each key).
    #[arg(long)]
    pub json: bool,
    /// Also write sway.json, sway.txt and sway_series.csv (the window's COP, COM, extrapolated
    /// COM and margins, per sample) into this folder.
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
    /// The COM height (m): the inverted pendulum's length for the extrapolated COM.
    #[arg(long)]
    pub com_height_m: Option<f64>,
    /// The body height (m), for the COM height (0.55 of it) where --com-height-m is not given.
    #[arg(long)]
    pub height_m: Option<f64>,
    /// The support's medio-lateral edges LOWER,UPPER (m, the COP's frame), for the margin of
    /// stability.
    #[arg(long, value_parser = crate::params::parse_pair, allow_hyphen_values = true, value_name = "LOWER,UPPER")]
    pub support_ml: Option<(f64, f64)>,
    /// The support's antero-posterior edges LOWER,UPPER (m, the COP's frame).
    #[arg(long, value_parser = crate::params::parse_pair, allow_hyphen_values = true, value_name = "LOWER,UPPER")]
    pub support_ap: Option<(f64, f64)>,
    /// Margins of stability under this (m) count as time below the threshold.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub mos_threshold_m: f64,
    #[command(flatten)]
    pub text: TextArgs,
}

pub fn run(a: &SwayArgs) -> Result<()> {
    if a.file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
    {
        return run_session(a);
    }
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
    let (opts, margin) = settings(a);
    let plate_opts = PlateOptions {
        min_fz_n: a.min_fz_n,
        ..PlateOptions::default()
    };
    let tr = cop_trajectory(&a.file, &axes, &a.text.spec()?, &a.plates, &plate_opts)?;
    let name = a.file.display().to_string();
    let r =
        sway_report(&tr, &opts, &margin).with_context(|| format!("{name}: the sway measures"))?;
    let json = sway_json_string(&name, &tr, &r, &opts, &margin);
    let table = sway_table(&name, &tr, &r);
    if let Some(dir) = &a.out {
        let series = sway_series_csv(&r, tr.rate_hz);
        write_outputs(
            dir,
            &[
                ("sway.json", &format!("{json}\n")),
                ("sway.txt", &table),
                ("sway_series.csv", &series),
            ],
            &[a.file.as_path()],
        )?;
    }
    if a.json {
        println!("{json}");
    } else {
        print!("{table}");
    }
    Ok(())
}

/// The measures' settings and the margin's from the arguments.
fn settings(a: &SwayArgs) -> (SwayOptions, MarginSettings) {
    let window_s = a.window_s.map(|(lo, hi)| [lo, hi]);
    let opts = SwayOptions {
        cutoff_hz: a.cutoff_hz,
        window_s,
        segment_s: a.segment_s,
        spectrum_max_hz: a.spectrum_max_hz,
        ..SwayOptions::default()
    };
    let margin = MarginSettings {
        com_height_m: a.com_height_m,
        body_height_m: a.height_m,
        support_ml_m: a.support_ml.map(|(lo, hi)| [lo, hi]),
        support_ap_m: a.support_ap.map(|(lo, hi)| [lo, hi]),
        threshold_m: a.mos_threshold_m,
    };
    (opts, margin)
}

/// `comzmp sway SESSION.toml`: every trial's report; a trial that cannot give one is reported
/// (on stderr and in the JSON) and the others go on.
fn run_session(a: &SwayArgs) -> Result<()> {
    if a.ml.is_some() || a.ml_axis.is_some() || !a.plates.is_empty() {
        bail!(
            "{}: a session's trials take their axes and columns from the manifest ([lab], [plates], [text]): leave out --ml, --ml-axis and --plates",
            a.file.display()
        );
    }
    let session = Session::from_path(&a.file)?;
    let (opts, margin) = settings(a);
    let trials = session_sway(&session, &opts, &margin);
    let mut table = String::new();
    let mut failed = 0;
    for t in &trials {
        let trial = &session.trials[t.trial];
        let name = trial.file.display().to_string();
        match &t.result {
            Ok((tr, r)) => {
                table.push_str(&sway_table(&name, tr, r));
                table.push('\n');
            }
            Err(message) => {
                failed += 1;
                eprintln!("comzmp sway: warning: {message}");
                table.push_str(&format!("file        {name}\nfailed      {message}\n\n"));
            }
        }
    }
    let json = session_sway_json(&session, &trials, &opts, &margin);
    if let Some(dir) = &a.out {
        write_outputs(
            dir,
            &[("sway.json", &format!("{json}\n")), ("sway.txt", &table)],
            &comzmp_io::pipeline::session_inputs(&session),
        )?;
    }
    if a.json {
        println!("{json}");
    } else {
        print!("{table}");
    }
    if failed > 0 && failed == trials.len() {
        bail!(
            "{}: no trial gave sway measures ({failed} failed)",
            a.file.display()
        );
    }
    Ok(())
}

/// Write `files` (name, text) into `dir` (created), atomically and never over an input.
fn write_outputs(
    dir: &std::path::Path,
    files: &[(&str, &str)],
    inputs: &[&std::path::Path],
) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the output folder", dir.display()))?;
    for (name, text) in files {
        write_atomic(&dir.join(name), text.as_bytes(), inputs)?;
    }
    Ok(())
}
