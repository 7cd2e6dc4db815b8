//! `comzmp cop`: per-plate force and COP and the net COP of a C3D file, or of the ground reactions
//! of an OpenSim .mot file.

use crate::recordings::*;
use anyhow::{Context, Result, bail};
use clap::Args;
use comzmp_io::atomic::write_atomic;
use comzmp_io::c3d::C3d;
use comzmp_io::forceplate::{AXIS_NAMES, PlateOptions};
use comzmp_io::inspect::TableKind;
use comzmp_io::recording::{self, Kind};
use comzmp_io::table::{TextSpec, cop_csv, ground_cop_csv, ground_reactions};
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
    recording::check(&a.file)?;
    let name = a.file.display().to_string();
    let out = match Kind::of(&a.file) {
        Kind::C3d => {
            let c = C3d::from_path(&a.file)?;
            let opts = PlateOptions {
                min_fz_n: a.min_fz_n,
                zero: a.zero.into(),
            };
            let p = plates(&c, &name, &a.plates, &opts)?;
            let vertical = p.vertical_axis(&name)?;
            if vertical != 2 {
                eprintln!(
                    "comzmp: note: {name}: the plates' normals lie along lab {}: the COP columns are named by the lab axes across it",
                    AXIS_NAMES[vertical]
                );
            }
            cop_csv(&p.signals, c.analog.rate_hz)
        }
        Kind::Table(TableKind::Storage) => mot_cop(a, &name)?,
        Kind::Table(_) => bail!(
            "{name}: `cop` reads C3D files (force plates) and OpenSim .mot files (ground reactions)"
        ),
    };
    write_atomic(&a.output, out.as_bytes(), &[a.file.as_path()])?;
    Ok(())
}

/// The COP CSV of the ground reactions of an OpenSim .mot file.
fn mot_cop(a: &CopArgs, name: &str) -> Result<String> {
    let t = recording::read_table(&a.file, TableKind::Storage, &TextSpec::default())?;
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
    Ok(ground_cop_csv(&t, &grf, a.vertical as usize, a.min_fz_n))
}
