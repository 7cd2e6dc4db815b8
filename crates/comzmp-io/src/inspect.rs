//! What a recording holds and what to watch out for (`comzmp inspect`): a C3D file's points,
//! analog channels with their units and ranges, events and force plates (type, channels, corners,
//! the lab's vertical, the load and the baseline), or a table's columns; with the warnings a user
//! should read before using it.

use crate::c3d::C3d;
use crate::forceplate::{
    PlateOptions, ZeroPolicy, plate_count, plate_info, plate_signals, zero_window,
};
use crate::table::{Table, ground_reactions};
use std::fmt::Write as _;

/// A number as text, `NaN` where it is not finite.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "NaN".into()
    }
}

/// A description: its lines and its warnings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Description {
    /// The lines, each ending in a newline.
    pub text: String,
    /// What to watch out for.
    pub warnings: Vec<String>,
}

/// Which kind of table a [`Table`] was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableKind {
    /// OpenSim markers (`.trc`).
    Trc,
    /// OpenSim storage (`.sto`, `.mot`).
    Storage,
    /// Delimited text.
    Text,
}

/// Describe a C3D file (`name` names it); plates count as loaded from `min_fz_n`.
pub fn describe_c3d(c: &C3d, name: &str, min_fz_n: f64) -> Description {
    let mut o = String::new();
    let _ = writeln!(o, "file          {name}");
    let _ = writeln!(
        o,
        "format        {}, {} storage",
        c.processor.label(),
        if c.float_storage { "float" } else { "integer" }
    );
    let _ = writeln!(
        o,
        "points        {} at {} Hz, {} frames ({:.3} s), first frame {}, units {:?} (read as m)",
        c.points.info.len(),
        c.points.rate_hz,
        c.points.n_frames(),
        c.duration_s(),
        c.first_frame,
        c.points.source_unit
    );
    if !c.points.info.is_empty() {
        let labels: Vec<&str> = c.points.info.iter().map(|p| p.label.as_str()).collect();
        let _ = writeln!(o, "  labels      {}", labels.join(", "));
    }
    let _ = writeln!(
        o,
        "analog        {} channels at {} Hz ({} per frame), {} samples",
        c.analog.channels.len(),
        c.analog.rate_hz,
        c.analog.samples_per_frame,
        c.analog.n_samples()
    );
    let mut warnings = c.warnings.clone();
    for (k, ch) in c.analog.channels.iter().enumerate() {
        let vals = c.analog.channel(k);
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        let _ = writeln!(
            o,
            "  {:>3} {:<16} {:<8} -> {:<6} range {} .. {}",
            k + 1,
            ch.label,
            format!("{:?}", ch.source_unit),
            ch.si_unit,
            num(lo),
            num(hi)
        );
        if !ch.unit_known && !ch.source_unit.is_empty() {
            warnings.push(format!(
                "analog channel {} ({}) has unit {:?}, not converted",
                k + 1,
                ch.label,
                ch.source_unit
            ));
        }
    }
    let _ = writeln!(o, "events        {}", c.events.len());
    for e in &c.events {
        let _ = writeln!(o, "  {:<8} {:<20} {:.4} s", e.context, e.label, e.time_s);
    }
    let np = plate_count(c);
    let _ = writeln!(o, "force plates  {np}");
    if let Some((lo, hi)) = zero_window(c, ZeroPolicy::Auto) {
        let _ = writeln!(
            o,
            "  baseline    FORCE_PLATFORM:ZERO: the mean of analog samples {lo}..{hi} is subtracted where that window is unloaded (cop --zero never keeps it, --zero as-specified always subtracts it)"
        );
    }
    let opts = PlateOptions {
        min_fz_n,
        zero: ZeroPolicy::Auto,
    };
    for k in 1..=np {
        let info = match plate_info(c, k, name) {
            Ok(i) => i,
            Err(e) => {
                let _ = writeln!(o, "  plate {k}     cannot be used: {e}");
                warnings.push(e.to_string());
                continue;
            }
        };
        let s = plate_signals(c, &info, &opts);
        let fz: Vec<f64> = (0..s.force_n.len()).map(|i| s.vertical_n(i)).collect();
        let max = fz.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = fz.iter().sum::<f64>() / fz.len().max(1) as f64;
        let loaded = s.cop_m.iter().filter(|c| c[0].is_finite()).count();
        let share = 100.0 * loaded as f64 / s.cop_m.len().max(1) as f64;
        let chans: Vec<String> = info.channels.iter().map(|c| (c + 1).to_string()).collect();
        let _ = writeln!(
            o,
            "  plate {k}     TYPE {}, analog channels {}",
            info.kind,
            chans.join(",")
        );
        let corners: Vec<String> = info
            .corners_m
            .iter()
            .map(|c| format!("({:.4}, {:.4}, {:.4})", c[0], c[1], c[2]))
            .collect();
        let _ = writeln!(o, "    corners   {} m (lab)", corners.join(" "));
        let _ = writeln!(
            o,
            "    centre    ({:.4}, {:.4}, {:.4}) m; ORIGIN stored ({:.4}, {:.4}, {:.4}) m, used ({:.4}, {:.4}, {:.4}) m",
            info.centre_m[0],
            info.centre_m[1],
            info.centre_m[2],
            info.origin_stored_m[0],
            info.origin_stored_m[1],
            info.origin_stored_m[2],
            info.origin_used_m[0],
            info.origin_used_m[1],
            info.origin_used_m[2]
        );
        let _ = writeln!(
            o,
            "    vertical  lab {} (the axis closest to the plate's normal)",
            crate::forceplate::AXIS_NAMES[info.vertical_axis]
        );
        let _ = writeln!(
            o,
            "    load      vertical reaction max {max:.1} N, mean {mean:.1} N; loaded (>= {} N) {loaded} of {} samples ({share:.1} %){}",
            min_fz_n,
            s.cop_m.len(),
            if s.sign < 0.0 {
                "; the file stores the action on the plate (sign reversed)"
            } else {
                ""
            }
        );
        for n in &info.notes {
            let _ = writeln!(o, "    note      {n}");
            warnings.push(format!("plate {k}: {n}"));
        }
        if loaded == 0 {
            warnings.push(format!(
                "plate {k} is never loaded above {} N: its COP is undefined throughout (leave it out of --plates)",
                min_fz_n
            ));
        }
    }
    Description { text: o, warnings }
}

/// Describe a table read from `name`.
pub fn describe_table(t: &Table, name: &str, kind: TableKind) -> Description {
    let mut o = String::new();
    let _ = writeln!(o, "file          {name}");
    let format = match kind {
        TableKind::Trc => "OpenSim markers (.trc)",
        TableKind::Storage => "OpenSim storage (.sto/.mot)",
        TableKind::Text => "delimited text",
    };
    let _ = writeln!(o, "format        {format}");
    let (t0, t1) = (
        t.time_s.first().copied().unwrap_or(f64::NAN),
        t.time_s.last().copied().unwrap_or(f64::NAN),
    );
    let _ = writeln!(
        o,
        "rows          {} from {} s to {} s, rate {}",
        t.time_s.len(),
        num(t0),
        num(t1),
        t.rate_hz()
            .map(|r| format!("{r:.3} Hz"))
            .unwrap_or_else(|| "unknown".into())
    );
    for (k, v) in &t.header {
        let _ = writeln!(o, "  header      {k} = {v}");
    }
    let _ = writeln!(o, "columns       {}", t.columns.len());
    let mut warnings = Vec::new();
    for c in &t.columns {
        let (lo, hi) = c
            .values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        let missing = c.values.iter().filter(|v| !v.is_finite()).count();
        let _ = writeln!(
            o,
            "  {:<28} {:>8} -> {:<8} range {} .. {}{}",
            c.name,
            format!("{:?}", c.source_unit),
            c.unit,
            num(lo),
            num(hi),
            if missing > 0 {
                format!(", {missing} missing")
            } else {
                String::new()
            }
        );
        if c.source_unit.is_empty() && kind == TableKind::Text {
            warnings.push(format!(
                "column {} has no unit in the header: read as is (give one with --unit {}=UNIT)",
                c.name, c.name
            ));
        }
    }
    if kind == TableKind::Storage {
        for g in ground_reactions(t) {
            let _ = writeln!(
                o,
                "ground force  {}v*, point {}p* (net COP with `comzmp cop FILE --vertical y`)",
                g.prefix, g.prefix
            );
        }
    }
    Description { text: o, warnings }
}
