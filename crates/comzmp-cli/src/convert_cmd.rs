//! `comzmp convert`: a recording to CSV, OpenSim .trc/.mot, or C3D.

use crate::recordings::*;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use comzmp_io::atomic::write_atomic;
use comzmp_io::c3d::{C3d, C3dWriter};
use comzmp_io::forceplate::{PlateOptions, ZeroPolicy};
use comzmp_io::table::Table;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const CONVERT_EXAMPLES: &str = "\
Examples:
  comzmp convert trial.c3d --to csv -o points.csv     # points (m) at the point rate
  comzmp convert trial.c3d --to trc -o markers.trc    # OpenSim markers (mm)
  comzmp convert trial.c3d --to mot -o grf.mot        # OpenSim ground reactions (N, m, N m)
  comzmp convert trial.c3d --to c3d -o copy.c3d       # Intel float C3D
  comzmp convert markers.trc --to c3d -o markers.c3d  # OpenSim markers to C3D
  comzmp convert BDS00001.txt --to csv -o bds.csv     # text with units in the header, to SI";

/// Output formats of `comzmp convert`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConvertTo {
    /// Points (m) at the point rate.
    Csv,
    /// OpenSim marker file (mm).
    Trc,
    /// OpenSim ground reactions of every plate (N, m, N m) at the analog rate.
    Mot,
    /// C3D, Intel float.
    C3d,
}

/// Arguments of `comzmp convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The recording: .c3d (to any format), .trc (to csv or c3d), .mot, .sto or text (to csv).
    pub file: PathBuf,
    #[command(flatten)]
    pub text: TextArgs,
    /// Output format.
    #[arg(long, value_enum)]
    pub to: ConvertTo,
    /// Output file (written atomically; never over the input).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Vertical load (N) below which a plate's COP is undefined (for --to mot).
    #[arg(long, default_value_t = 20.0)]
    pub min_fz_n: f64,
}

pub fn convert(a: &ConvertArgs) -> Result<()> {
    crate::recordings::check_input(&a.file)?;
    let name = a.file.display().to_string();
    let kind = kind_of(&a.file);
    if kind != Kind::C3d {
        let t = load_table(&a.file, kind, &a.text.spec()?)?;
        let bytes = match (kind, a.to) {
            (_, ConvertTo::Csv) => table_csv(&t)?.into_bytes(),
            (Kind::Trc, ConvertTo::C3d) => trc_to_c3d(&t, &name)?,
            (_, to) => bail!(
                "{name}: converting this kind of file to {to:?} is not supported; from .trc, .mot, .sto and text files comzmp writes csv (and c3d from .trc)"
            ),
        };
        write_atomic(&a.output, &bytes, &[a.file.as_path()])
            .with_context(|| format!("converting {name}"))?;
        return Ok(());
    }
    let c = load(&a.file)?;
    let bytes = match a.to {
        ConvertTo::Csv => points_csv(&c)?.into_bytes(),
        ConvertTo::Trc => trc(&c, &a.file)?.into_bytes(),
        ConvertTo::Mot => mot(&c, &name, a.min_fz_n)?.into_bytes(),
        ConvertTo::C3d => to_c3d(&c, &name)?,
    };
    write_atomic(&a.output, &bytes, &[a.file.as_path()])
        .with_context(|| format!("converting {name}"))?;
    Ok(())
}

fn points_csv(c: &C3d) -> Result<String> {
    let mut o = String::from("time_s");
    for p in &c.points.info {
        let label = comzmp_io::printable(&p.label).replace(',', "_");
        write!(o, ",{label}_x_m,{label}_y_m,{label}_z_m")?;
    }
    o.push('\n');
    let np = c.points.info.len();
    for f in 0..c.points.n_frames() {
        o.push_str(&num(f as f64 / c.points.rate_hz));
        for q in &c.points.positions_m[f * np..(f + 1) * np] {
            write!(o, ",{},{},{}", num(q[0]), num(q[1]), num(q[2]))?;
        }
        o.push('\n');
    }
    Ok(o)
}

fn trc(c: &C3d, path: &Path) -> Result<String> {
    let np = c.points.info.len();
    let nf = c.points.n_frames();
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    let mut o = String::new();
    writeln!(o, "PathFileType\t4\t(X/Y/Z)\t{file}")?;
    writeln!(
        o,
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    )?;
    writeln!(
        o,
        "{r}\t{r}\t{nf}\t{np}\tmm\t{r}\t{}\t{nf}",
        c.first_frame,
        r = c.points.rate_hz
    )?;
    o.push_str("Frame#\tTime");
    for p in &c.points.info {
        write!(o, "\t{}\t\t", comzmp_io::printable(&p.label))?;
    }
    o.push_str("\n\t");
    for k in 1..=np {
        write!(o, "\tX{k}\tY{k}\tZ{k}")?;
    }
    o.push_str("\n\n");
    for f in 0..nf {
        write!(o, "{}\t{}", f + 1, f as f64 / c.points.rate_hz)?;
        for q in &c.points.positions_m[f * np..(f + 1) * np] {
            if q[0].is_finite() {
                write!(o, "\t{}\t{}\t{}", q[0] * 1e3, q[1] * 1e3, q[2] * 1e3)?;
            } else {
                o.push_str("\t\t\t");
            }
        }
        o.push('\n');
    }
    Ok(o)
}

fn mot(c: &C3d, name: &str, min_fz_n: f64) -> Result<String> {
    let opts = PlateOptions {
        min_fz_n,
        zero: ZeroPolicy::Auto,
    };
    let sig = signals_of(c, name, &[], &opts)?;
    let n = sig.first().map(|s| s.1.force_n.len()).unwrap_or(0);
    let mut o = String::new();
    writeln!(
        o,
        "{name}\nversion=1\nnRows={n}\nnColumns={}\ninDegrees=yes\nendheader",
        1 + 9 * sig.len()
    )?;
    o.push_str("time");
    for (k, _) in &sig {
        write!(
            o,
            "\tground_force_{k}_vx\tground_force_{k}_vy\tground_force_{k}_vz\tground_force_{k}_px\tground_force_{k}_py\tground_force_{k}_pz\tground_torque_{k}_x\tground_torque_{k}_y\tground_torque_{k}_z"
        )?;
    }
    o.push('\n');
    for i in 0..n {
        o.push_str(&num(i as f64 / c.analog.rate_hz));
        for (_, s) in &sig {
            let f = s.force_n[i];
            let p = s.cop_m[i];
            // OpenSim wants a point of application; where the plate is unloaded, zero force at 0.
            let (p, t) = if p[0].is_finite() {
                (p, s.free_moment_n_m[i])
            } else {
                ([0.0; 3], 0.0)
            };
            // The free moment acts about the lab's vertical (the plate's normal).
            let mut torque = [0.0; 3];
            torque[s.vertical_axis] = t;
            write!(
                o,
                "\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
                num(f[0]),
                num(f[1]),
                num(f[2]),
                num(p[0]),
                num(p[1]),
                num(p[2]),
                num(torque[0]),
                num(torque[1]),
                num(torque[2])
            )?;
        }
        o.push('\n');
    }
    Ok(o)
}

fn to_c3d(c: &C3d, name: &str) -> Result<Vec<u8>> {
    Ok(C3dWriter::from_c3d(c, name)?.to_bytes()?)
}

/// A column name with its unit as a suffix: `COPx` in m gives `COPx_m`.
fn with_unit(name: &str, unit: &str) -> String {
    let u: String = unit
        .chars()
        .map(|c| match c {
            ' ' => '_',
            '/' => '_',
            '^' => '\0',
            c => c.to_ascii_lowercase(),
        })
        .filter(|&c| c != '\0')
        .collect();
    let n = name.replace([',', ' '], "_");
    if u.is_empty() { n } else { format!("{n}_{u}") }
}

fn table_csv(t: &Table) -> Result<String> {
    let mut o = String::from("time_s");
    for c in &t.columns {
        write!(o, ",{}", with_unit(&c.name, &c.unit))?;
    }
    o.push('\n');
    for (i, time) in t.time_s.iter().enumerate() {
        o.push_str(&num(*time));
        for c in &t.columns {
            write!(o, ",{}", num(c.values[i]))?;
        }
        o.push('\n');
    }
    Ok(o)
}

/// The points of a .trc table as a C3D file.
fn trc_to_c3d(t: &Table, name: &str) -> Result<Vec<u8>> {
    let rate = t
        .header_value("DataRate")
        .and_then(|v| v.parse::<f64>().ok())
        .or_else(|| t.rate_hz())
        .with_context(|| {
            format!("{name}: no DataRate and fewer than two rows: the rate is unknown")
        })?;
    let markers: Vec<String> = t
        .columns
        .iter()
        .step_by(3)
        .map(|c| c.name.trim_end_matches("_x").to_string())
        .collect();
    let n = t.time_s.len();
    let mut positions = Vec::with_capacity(n * markers.len());
    for i in 0..n {
        for m in 0..markers.len() {
            positions.push([
                t.columns[3 * m].values[i],
                t.columns[3 * m + 1].values[i],
                t.columns[3 * m + 2].values[i],
            ]);
        }
    }
    let w = C3dWriter {
        point_rate_hz: rate,
        points: markers.into_iter().map(|m| (m, String::new())).collect(),
        positions_m: positions,
        n_frames: n,
        ..C3dWriter::default()
    };
    Ok(w.to_bytes()?)
}
