//! `comzmp inspect`: what a recording holds and what to watch out for.

use crate::recordings::*;
use anyhow::Result;
use clap::Args;
use comzmp_io::forceplate::{
    PlateOptions, ZeroPolicy, plate_count, plate_info, plate_signals, zero_window,
};
use comzmp_io::table::{TextSpec, ground_reactions};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const INSPECT_EXAMPLES: &str = "\
Examples:
  comzmp inspect trial.c3d
  comzmp inspect subject01_walk1_grf.mot
  comzmp inspect quiet.txt --time-column t --unit COPx=cm --unit COPy=cm";

/// Arguments of `comzmp inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The recording: .c3d, .trc, .mot, .sto, or delimited text.
    pub file: PathBuf,
    #[command(flatten)]
    pub text: TextArgs,
    /// Vertical load (N) from which a plate counts as loaded.
    #[arg(long, default_value_t = 20.0)]
    pub min_fz_n: f64,
}

pub fn inspect(a: &InspectArgs) -> Result<()> {
    crate::recordings::check_input(&a.file)?;
    let kind = kind_of(&a.file);
    if kind != Kind::C3d {
        return inspect_table(&a.file, kind, &a.text.spec()?);
    }
    let c = load(&a.file)?;
    let name = a.file.display().to_string();
    let mut o = String::new();
    writeln!(o, "file          {name}")?;
    writeln!(
        o,
        "format        {}, {} storage",
        c.processor.label(),
        if c.float_storage { "float" } else { "integer" }
    )?;
    writeln!(
        o,
        "points        {} at {} Hz, {} frames ({:.3} s), first frame {}, units {:?} (read as m)",
        c.points.info.len(),
        c.points.rate_hz,
        c.points.n_frames(),
        c.duration_s(),
        c.first_frame,
        c.points.source_unit
    )?;
    if !c.points.info.is_empty() {
        let labels: Vec<&str> = c.points.info.iter().map(|p| p.label.as_str()).collect();
        writeln!(o, "  labels      {}", labels.join(", "))?;
    }
    writeln!(
        o,
        "analog        {} channels at {} Hz ({} per frame), {} samples",
        c.analog.channels.len(),
        c.analog.rate_hz,
        c.analog.samples_per_frame,
        c.analog.n_samples()
    )?;
    let mut warnings = c.warnings.clone();
    for (k, ch) in c.analog.channels.iter().enumerate() {
        let vals = c.analog.channel(k);
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        writeln!(
            o,
            "  {:>3} {:<16} {:<8} -> {:<6} range {} .. {}",
            k + 1,
            ch.label,
            format!("{:?}", ch.source_unit),
            ch.si_unit,
            num(lo),
            num(hi)
        )?;
        if !ch.unit_known && !ch.source_unit.is_empty() {
            warnings.push(format!(
                "analog channel {} ({}) has unit {:?}, not converted",
                k + 1,
                ch.label,
                ch.source_unit
            ));
        }
    }
    writeln!(o, "events        {}", c.events.len())?;
    for e in &c.events {
        writeln!(o, "  {:<8} {:<20} {:.4} s", e.context, e.label, e.time_s)?;
    }
    let np = plate_count(&c);
    writeln!(o, "force plates  {np}")?;
    if let Some((lo, hi)) = zero_window(&c, ZeroPolicy::Auto) {
        writeln!(
            o,
            "  baseline    FORCE_PLATFORM:ZERO: the mean of analog samples {lo}..{hi} is subtracted where that window is unloaded (cop --zero never keeps it, --zero as-specified always subtracts it)"
        )?;
    }
    let opts = PlateOptions {
        min_fz_n: a.min_fz_n,
        zero: ZeroPolicy::Auto,
    };
    for k in 1..=np {
        let info = match plate_info(&c, k, &name) {
            Ok(i) => i,
            Err(e) => {
                writeln!(o, "  plate {k}     cannot be used: {e}")?;
                warnings.push(e.to_string());
                continue;
            }
        };
        let s = plate_signals(&c, &info, &opts);
        let fz: Vec<f64> = (0..s.force_n.len()).map(|i| s.vertical_n(i)).collect();
        let max = fz.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = fz.iter().sum::<f64>() / fz.len().max(1) as f64;
        let loaded = s.cop_m.iter().filter(|c| c[0].is_finite()).count();
        let share = 100.0 * loaded as f64 / s.cop_m.len().max(1) as f64;
        let chans: Vec<String> = info.channels.iter().map(|c| (c + 1).to_string()).collect();
        writeln!(
            o,
            "  plate {k}     TYPE {}, analog channels {}",
            info.kind,
            chans.join(",")
        )?;
        let corners: Vec<String> = info
            .corners_m
            .iter()
            .map(|c| format!("({:.4}, {:.4}, {:.4})", c[0], c[1], c[2]))
            .collect();
        writeln!(o, "    corners   {} m (lab)", corners.join(" "))?;
        writeln!(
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
        )?;
        writeln!(
            o,
            "    vertical  lab {} (the axis closest to the plate's normal)",
            comzmp_io::forceplate::AXIS_NAMES[info.vertical_axis]
        )?;
        writeln!(
            o,
            "    load      vertical reaction max {max:.1} N, mean {mean:.1} N; loaded (>= {} N) {loaded} of {} samples ({share:.1} %){}",
            a.min_fz_n,
            s.cop_m.len(),
            if s.sign < 0.0 {
                "; the file stores the action on the plate (sign reversed)"
            } else {
                ""
            }
        )?;
        for n in &info.notes {
            writeln!(o, "    note      {n}")?;
            warnings.push(format!("plate {k}: {n}"));
        }
        if loaded == 0 {
            warnings.push(format!(
                "plate {k} is never loaded above {} N: its COP is undefined throughout (leave it out of --plates)",
                a.min_fz_n
            ));
        }
    }
    print_report(o, &warnings)
}

fn inspect_table(path: &Path, kind: Kind, spec: &TextSpec) -> Result<()> {
    let t = load_table(path, kind, spec)?;
    let mut o = String::new();
    writeln!(o, "file          {}", path.display())?;
    let format = match kind {
        Kind::Trc => "OpenSim markers (.trc)",
        Kind::Storage => "OpenSim storage (.sto/.mot)",
        _ => "delimited text",
    };
    writeln!(o, "format        {format}")?;
    let (t0, t1) = (
        t.time_s.first().copied().unwrap_or(f64::NAN),
        t.time_s.last().copied().unwrap_or(f64::NAN),
    );
    writeln!(
        o,
        "rows          {} from {} s to {} s, rate {}",
        t.time_s.len(),
        num(t0),
        num(t1),
        t.rate_hz()
            .map(|r| format!("{r:.3} Hz"))
            .unwrap_or_else(|| "unknown".into())
    )?;
    for (k, v) in &t.header {
        writeln!(o, "  header      {k} = {v}")?;
    }
    writeln!(o, "columns       {}", t.columns.len())?;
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
        writeln!(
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
        )?;
        if c.source_unit.is_empty() && kind == Kind::Text {
            warnings.push(format!(
                "column {} has no unit in the header: read as is (give one with --unit {}=UNIT)",
                c.name, c.name
            ));
        }
    }
    if kind == Kind::Storage {
        for g in ground_reactions(&t) {
            writeln!(
                o,
                "ground force  {}v*, point {}p* (net COP with `comzmp cop FILE --vertical y`)",
                g.prefix, g.prefix
            )?;
        }
    }
    print_report(o, &warnings)
}
