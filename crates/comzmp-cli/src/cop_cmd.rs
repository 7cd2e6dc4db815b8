//! `comzmp cop`: per-plate force and COP and the net COP of a C3D file, or of the ground reactions
//! of an OpenSim .mot file.

use crate::recordings::*;
use anyhow::{Context, Result, bail};
use clap::Args;
use comzmp_io::atomic::write_atomic;
use comzmp_io::forceplate::{AXIS_NAMES, PlateOptions, PlateSignals, horizontal_axes};
use comzmp_io::table::{TextSpec, cop_csv, ground_reactions, net_cop_of};
use std::fmt::Write as _;
use std::path::PathBuf;

pub const COP_EXAMPLES: &str = "\
Examples:
  # Net COP of the two foot plates (the ZMP), plates below 20 N masked
  comzmp cop trial.c3d --plates 1,2 -o cop.csv";

/// Arguments of `comzmp cop`.
#[derive(Debug, Args)]
pub struct CopArgs {
    /// The C3D file.
    pub file: PathBuf,
    /// Plates (1-based) for the net COP [default: all].
    #[arg(long, value_delimiter = ',')]
    pub plates: Vec<usize>,
    /// Vertical load (N) below which a plate's COP is undefined (NaN) and left out of the net COP.
    #[arg(long, default_value_t = 20.0)]
    pub min_fz_n: f64,
    /// Baseline (FORCE_PLATFORM:ZERO) handling.
    #[arg(long, value_enum, default_value_t = ZeroArg::Auto)]
    pub zero: ZeroArg,
    /// Output CSV (time_s, per plate fx_n,fy_n,fz_n,cop_x_m,cop_y_m, then net_cop_x_m,net_cop_y_m;
    /// forces along the lab axes, the COP columns named by the two lab axes across the plates' normal:
    /// cop_x_m,cop_z_m in a Y-up lab).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Vertical axis of an OpenSim .mot file's ground reactions (OpenSim's is y).
    #[arg(long, value_enum, default_value_t = Axis::Y)]
    pub vertical: Axis,
}

pub fn cop(a: &CopArgs) -> Result<()> {
    crate::recordings::check_input(&a.file)?;
    match kind_of(&a.file) {
        Kind::C3d => {}
        Kind::Storage => return cop_from_mot(a),
        _ => bail!(
            "{}: `cop` reads C3D files (force plates) and OpenSim .mot files (ground reactions)",
            a.file.display()
        ),
    }
    let c = load(&a.file)?;
    let name = a.file.display().to_string();
    let opts = PlateOptions {
        min_fz_n: a.min_fz_n,
        zero: a.zero.into(),
    };
    let sig = signals_of(&c, &name, &a.plates, &opts)?;
    let refs: Vec<&PlateSignals> = sig.iter().map(|(_, s)| s).collect();
    if let Some(w) = refs
        .windows(2)
        .find(|w| w[0].vertical_axis != w[1].vertical_axis)
    {
        bail!(
            "{name}: the plates lie in different planes (normals along lab {} and {}); check FORCE_PLATFORM:CORNERS or choose --plates of one floor",
            AXIS_NAMES[w[0].vertical_axis],
            AXIS_NAMES[w[1].vertical_axis]
        );
    }
    let vertical = refs.first().map_or(2, |s| s.vertical_axis);
    if vertical != 2 {
        eprintln!(
            "comzmp: note: {name}: the plates' normals lie along lab {}: the COP columns are named by the lab axes across it",
            AXIS_NAMES[vertical]
        );
    }
    let out = cop_csv(&sig, c.analog.rate_hz);
    write_atomic(&a.output, out.as_bytes(), &[a.file.as_path()])?;
    Ok(())
}

/// Net COP of the ground reactions of an OpenSim .mot file.
fn cop_from_mot(a: &CopArgs) -> Result<()> {
    let name = a.file.display().to_string();
    let t = load_table(&a.file, Kind::Storage, &TextSpec::default())?;
    let all = ground_reactions(&t);
    if all.is_empty() {
        bail!(
            "{name}: no ground reaction columns (names ending in force_vx, force_vy, force_vz, force_px, ...)"
        );
    }
    let grf: Vec<_> = if a.plates.is_empty() {
        all
    } else {
        a.plates
            .iter()
            .map(|&k| {
                all.get(k.wrapping_sub(1)).cloned().with_context(|| {
                    format!(
                        "{name}: there is no ground reaction {k}; the file has {}",
                        all.len()
                    )
                })
            })
            .collect::<Result<_>>()?
    };
    let v = match a.vertical {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    };
    let letters = AXIS_NAMES;
    let [ha, hb] = horizontal_axes(v);
    let net = net_cop_of(&t, &grf, v, a.min_fz_n);
    let mut out = String::from("time_s");
    for k in 1..=grf.len() {
        write!(
            out,
            ",g{k}_fx_n,g{k}_fy_n,g{k}_fz_n,g{k}_cop_{}_m,g{k}_cop_{}_m",
            letters[ha], letters[hb]
        )?;
    }
    writeln!(out, ",net_cop_{}_m,net_cop_{}_m", letters[ha], letters[hb])?;
    for (i, time) in t.time_s.iter().enumerate() {
        out.push_str(&num(*time));
        for g in &grf {
            let f = |j: usize| t.columns[g.force[j]].values[i];
            let p = |j: usize| t.columns[g.point[j]].values[i];
            let loaded = f(v).abs() >= a.min_fz_n;
            let (pa, pb) = if loaded {
                (p(ha), p(hb))
            } else {
                (f64::NAN, f64::NAN)
            };
            write!(
                out,
                ",{},{},{},{},{}",
                num(f(0)),
                num(f(1)),
                num(f(2)),
                num(pa),
                num(pb)
            )?;
        }
        writeln!(out, ",{},{}", num(net[i][0]), num(net[i][1]))?;
    }
    write_atomic(&a.output, out.as_bytes(), &[a.file.as_path()])?;
    Ok(())
}
