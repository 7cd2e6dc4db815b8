//! The writers beside the readers: a C3D file's points as CSV (m) or as an OpenSim `.trc` (mm), its
//! plates' ground reactions as an OpenSim `.mot` (N, m, N m), any table as CSV in SI with the unit
//! in each column name, a `.trc` table's markers as a C3D file, and the COPs of plates or of a
//! `.mot` file's ground reactions as CSV.

use super::{GroundReaction, Table, net_cop_of};
use crate::c3d::{C3d, C3dWriter};
use crate::forceplate::{AXIS_NAMES, PlateSignals, horizontal_axes, net_cop};
use std::fmt::Write as _;

/// A number as text, `NaN` where it is not finite.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "NaN".into()
    }
}

/// The points of a C3D file as CSV: `time_s`, then `LABEL_x_m,LABEL_y_m,LABEL_z_m` per point.
pub fn points_csv(c: &C3d) -> String {
    let mut o = String::from("time_s");
    for p in &c.points.info {
        let label = crate::printable(&p.label).replace(',', "_");
        let _ = write!(o, ",{label}_x_m,{label}_y_m,{label}_z_m");
    }
    o.push('\n');
    let np = c.points.info.len();
    for f in 0..c.points.n_frames() {
        o.push_str(&num(f as f64 / c.points.rate_hz));
        for q in &c.points.positions_m[f * np..(f + 1) * np] {
            let _ = write!(o, ",{},{},{}", num(q[0]), num(q[1]), num(q[2]));
        }
        o.push('\n');
    }
    o
}

/// The points of a C3D file as an OpenSim marker file (`.trc`, mm); `file` is the name in its
/// header. Missing samples are empty cells, as OpenSim writes them.
pub fn trc_text(c: &C3d, file: &str) -> String {
    let np = c.points.info.len();
    let nf = c.points.n_frames();
    let mut o = String::new();
    let _ = writeln!(o, "PathFileType\t4\t(X/Y/Z)\t{file}");
    let _ = writeln!(
        o,
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    );
    let _ = writeln!(
        o,
        "{r}\t{r}\t{nf}\t{np}\tmm\t{r}\t{}\t{nf}",
        c.first_frame,
        r = c.points.rate_hz
    );
    o.push_str("Frame#\tTime");
    for p in &c.points.info {
        let _ = write!(o, "\t{}\t\t", crate::printable(&p.label));
    }
    o.push_str("\n\t");
    for k in 1..=np {
        let _ = write!(o, "\tX{k}\tY{k}\tZ{k}");
    }
    o.push_str("\n\n");
    for f in 0..nf {
        let _ = write!(o, "{}\t{}", f + 1, f as f64 / c.points.rate_hz);
        for q in &c.points.positions_m[f * np..(f + 1) * np] {
            if q[0].is_finite() {
                let _ = write!(o, "\t{}\t{}\t{}", q[0] * 1e3, q[1] * 1e3, q[2] * 1e3);
            } else {
                o.push_str("\t\t\t");
            }
        }
        o.push('\n');
    }
    o
}

/// The ground reactions of plates `(number, signals)` of a C3D file as an OpenSim `.mot` (force in
/// N, point of application in m, the free moment about the lab's vertical in N m) at the analog
/// rate; `name` is the header's first line. Where a plate is unloaded its force is written with the
/// point and torque at 0, as OpenSim needs a point of application.
pub fn mot_text(c: &C3d, name: &str, plates: &[(usize, PlateSignals)]) -> String {
    let n = plates.first().map(|s| s.1.force_n.len()).unwrap_or(0);
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{name}\nversion=1\nnRows={n}\nnColumns={}\ninDegrees=yes\nendheader",
        1 + 9 * plates.len()
    );
    o.push_str("time");
    for (k, _) in plates {
        let _ = write!(
            o,
            "\tground_force_{k}_vx\tground_force_{k}_vy\tground_force_{k}_vz\tground_force_{k}_px\tground_force_{k}_py\tground_force_{k}_pz\tground_torque_{k}_x\tground_torque_{k}_y\tground_torque_{k}_z"
        );
    }
    o.push('\n');
    for i in 0..n {
        o.push_str(&num(i as f64 / c.analog.rate_hz));
        for (_, s) in plates {
            let f = s.force_n[i];
            let p = s.cop_m[i];
            let (p, t) = if p[0].is_finite() {
                (p, s.free_moment_n_m[i])
            } else {
                ([0.0; 3], 0.0)
            };
            // The free moment acts about the lab's vertical (the plate's normal).
            let mut torque = [0.0; 3];
            torque[s.vertical_axis] = t;
            let _ = write!(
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
            );
        }
        o.push('\n');
    }
    o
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

/// A table as CSV in SI: `time_s`, then each column with its unit in the name.
pub fn table_csv(t: &Table) -> String {
    let mut o = String::from("time_s");
    for c in &t.columns {
        let _ = write!(o, ",{}", with_unit(&c.name, &c.unit));
    }
    o.push('\n');
    for (i, time) in t.time_s.iter().enumerate() {
        o.push_str(&num(*time));
        for c in &t.columns {
            let _ = write!(o, ",{}", num(c.values[i]));
        }
        o.push('\n');
    }
    o
}

/// The markers of a `.trc` table as a C3D writer; the error (naming `name`) when its rate is
/// unknown.
pub fn trc_to_c3d(t: &Table, name: &str) -> Result<C3dWriter, String> {
    let rate = t
        .header_value("DataRate")
        .and_then(|v| v.parse::<f64>().ok())
        .or_else(|| t.rate_hz())
        .ok_or_else(|| {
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
    Ok(C3dWriter {
        point_rate_hz: rate,
        points: markers.into_iter().map(|m| (m, String::new())).collect(),
        positions_m: positions,
        n_frames: n,
        ..C3dWriter::default()
    })
}

/// The forces and COPs of plates `(number, signals)` sharing one vertical, and their net COP, as
/// CSV at `rate_hz`: `time_s`, per plate `pK_fx_n,pK_fy_n,pK_fz_n` (lab axes) and the COP along the
/// two lab axes across the vertical (`pK_cop_x_m,pK_cop_y_m` in a Z-up lab, `_x_m,_z_m` in a Y-up
/// one), then the net COP; NaN where unloaded.
pub fn cop_csv(sig: &[(usize, PlateSignals)], rate: f64) -> String {
    let refs: Vec<&PlateSignals> = sig.iter().map(|(_, s)| s).collect();
    let vertical = refs.first().map_or(2, |s| s.vertical_axis);
    let [ha, hb] = horizontal_axes(vertical);
    let (la, lb) = (AXIS_NAMES[ha], AXIS_NAMES[hb]);
    let net = net_cop(&refs);
    let mut out = String::with_capacity(net.len() * 64 * (sig.len() + 1));
    out.push_str("time_s");
    for (k, _) in sig {
        let _ = write!(
            out,
            ",p{k}_fx_n,p{k}_fy_n,p{k}_fz_n,p{k}_cop_{la}_m,p{k}_cop_{lb}_m"
        );
    }
    let _ = writeln!(out, ",net_cop_{la}_m,net_cop_{lb}_m");
    for (i, n) in net.iter().enumerate() {
        out.push_str(&num(i as f64 / rate));
        for (_, s) in sig {
            let f = s.force_n[i];
            let p = s.cop_m[i];
            let _ = write!(
                out,
                ",{},{},{},{},{}",
                num(f[0]),
                num(f[1]),
                num(f[2]),
                num(p[ha]),
                num(p[hb])
            );
        }
        let _ = writeln!(out, ",{},{}", num(n[ha]), num(n[hb]));
    }
    out
}

/// The ground reactions `grf` of an OpenSim `.mot` table and their net COP as CSV: `time_s`, per
/// reaction `gK_fx_n,gK_fy_n,gK_fz_n` and its point along the two lab axes across `vertical`
/// (`gK_cop_x_m,gK_cop_z_m` for OpenSim's y up), then the net COP; a point is NaN where its
/// vertical force is under `min_fz_n`.
pub fn ground_cop_csv(t: &Table, grf: &[GroundReaction], vertical: usize, min_fz_n: f64) -> String {
    let [ha, hb] = horizontal_axes(vertical);
    let (la, lb) = (AXIS_NAMES[ha], AXIS_NAMES[hb]);
    let net = net_cop_of(t, grf, vertical, min_fz_n);
    let mut out = String::from("time_s");
    for k in 1..=grf.len() {
        let _ = write!(
            out,
            ",g{k}_fx_n,g{k}_fy_n,g{k}_fz_n,g{k}_cop_{la}_m,g{k}_cop_{lb}_m"
        );
    }
    let _ = writeln!(out, ",net_cop_{la}_m,net_cop_{lb}_m");
    for (i, time) in t.time_s.iter().enumerate() {
        out.push_str(&num(*time));
        for g in grf {
            let f = |j: usize| t.columns[g.force[j]].values[i];
            let p = |j: usize| t.columns[g.point[j]].values[i];
            let (pa, pb) = if f(vertical).abs() >= min_fz_n {
                (p(ha), p(hb))
            } else {
                (f64::NAN, f64::NAN)
            };
            let _ = write!(
                out,
                ",{},{},{},{},{}",
                num(f(0)),
                num(f(1)),
                num(f(2)),
                num(pa),
                num(pb)
            );
        }
        let _ = writeln!(out, ",{},{}", num(net[i][0]), num(net[i][1]));
    }
    out
}
