//! `comzmp inspect`, `comzmp cop` and `comzmp convert`: recordings in, what a user needs out.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use comzmp_io::atomic::write_atomic;
use comzmp_io::c3d::{C3d, C3dWriter};
use comzmp_io::forceplate::{
    PlateOptions, PlateSignals, ZeroPolicy, net_cop, plate_count, plate_info, plate_signals,
    zero_window,
};
use comzmp_io::table::{
    Delimiter, Table, TextSpec, ground_reactions, net_cop_of, read_storage, read_text, read_trc,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const INSPECT_EXAMPLES: &str = "\
Examples:
  comzmp inspect trial.c3d
  comzmp inspect subject01_walk1_grf.mot
  comzmp inspect quiet.txt --time-column t --unit COPx=cm --unit COPy=cm";

pub const COP_EXAMPLES: &str = "\
Examples:
  # Net COP of the two foot plates (the ZMP), plates below 20 N masked
  comzmp cop trial.c3d --plates 1,2 -o cop.csv";

pub const CONVERT_EXAMPLES: &str = "\
Examples:
  comzmp convert trial.c3d --to csv -o points.csv     # points (m) at the point rate
  comzmp convert trial.c3d --to trc -o markers.trc    # OpenSim markers (mm)
  comzmp convert trial.c3d --to mot -o grf.mot        # OpenSim ground reactions (N, m, N m)
  comzmp convert trial.c3d --to c3d -o copy.c3d       # Intel float C3D
  comzmp convert markers.trc --to c3d -o markers.c3d  # OpenSim markers to C3D
  comzmp convert BDS00001.txt --to csv -o bds.csv     # text with units in the header, to SI";

/// How to treat the `FORCE_PLATFORM:ZERO` baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ZeroArg {
    /// Subtract the mean over the ZERO frames when the file gives a valid range.
    AsSpecified,
    /// Never subtract a baseline (as ezc3d does).
    Never,
}

impl From<ZeroArg> for ZeroPolicy {
    fn from(z: ZeroArg) -> Self {
        match z {
            ZeroArg::AsSpecified => ZeroPolicy::AsSpecified,
            ZeroArg::Never => ZeroPolicy::Never,
        }
    }
}

/// How to read delimited text (CSV, TSV, white space) files.
#[derive(Debug, Args, Clone, Default)]
pub struct TextArgs {
    /// Delimiter of a text file [default: detected from the header line].
    #[arg(long, value_enum)]
    pub delimiter: Option<DelimiterArg>,
    /// Name of the time column of a text file [default: the first whose name starts with "time"].
    #[arg(long, value_name = "NAME")]
    pub time_column: Option<String>,
    /// Unit of a text column, overriding its header (repeatable), e.g. --unit COPx=cm --unit Fz=N.
    #[arg(long = "unit", value_name = "COLUMN=UNIT")]
    pub units: Vec<String>,
    /// Lines to skip before the header line of a text file.
    #[arg(long, default_value_t = 0)]
    pub skip_lines: usize,
}

/// Delimiters of text files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DelimiterArg {
    /// ,
    Comma,
    /// tab
    Tab,
    /// ;
    Semicolon,
    /// runs of spaces or tabs
    Whitespace,
}

impl TextArgs {
    fn spec(&self) -> Result<TextSpec> {
        let units = self
            .units
            .iter()
            .map(|u| {
                u.split_once('=')
                    .map(|(c, v)| (c.trim().to_string(), v.trim().to_string()))
                    .with_context(|| format!("--unit {u:?}: write COLUMN=UNIT, e.g. COPx=cm"))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(TextSpec {
            delimiter: self.delimiter.map(|d| match d {
                DelimiterArg::Comma => Delimiter::Comma,
                DelimiterArg::Tab => Delimiter::Tab,
                DelimiterArg::Semicolon => Delimiter::Semicolon,
                DelimiterArg::Whitespace => Delimiter::Whitespace,
            }),
            time_column: self.time_column.clone(),
            units,
            skip_lines: self.skip_lines,
        })
    }
}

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
    #[arg(long, value_enum, default_value_t = ZeroArg::AsSpecified)]
    pub zero: ZeroArg,
    /// Output CSV (time_s, per plate fx_n,fy_n,fz_n,cop_x_m,cop_y_m, then net_cop_x_m,net_cop_y_m).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Vertical axis of an OpenSim .mot file's ground reactions (OpenSim's is y).
    #[arg(long, value_enum, default_value_t = Axis::Y)]
    pub vertical: Axis,
}

/// A lab axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Axis {
    /// x
    X,
    /// y
    Y,
    /// z
    Z,
}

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

fn load(path: &Path) -> Result<C3d> {
    Ok(C3d::from_path(path)?)
}

/// The kinds of input file, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    C3d,
    Trc,
    Storage,
    Text,
}

fn kind_of(path: &Path) -> Kind {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("c3d") => Kind::C3d,
        Some("trc") => Kind::Trc,
        Some("mot") | Some("sto") => Kind::Storage,
        _ => Kind::Text,
    }
}

/// Read a table file (.trc, .mot, .sto or delimited text).
fn load_table(path: &Path, kind: Kind, spec: &TextSpec) -> Result<Table> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{name}: cannot read; check the path"))?;
    Ok(match kind {
        Kind::Trc => read_trc(&text, &name)?,
        Kind::Storage => read_storage(&text, &name)?,
        _ => read_text(&text, &name, spec)?,
    })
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
    if warnings.is_empty() {
        writeln!(o, "warnings      none")?;
    } else {
        writeln!(o, "warnings      {}", warnings.len())?;
        for w in &warnings {
            writeln!(o, "  - {w}")?;
        }
    }
    use std::io::Write;
    std::io::stdout().lock().write_all(o.as_bytes())?;
    Ok(())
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

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "NaN".into()
    }
}

pub fn inspect(a: &InspectArgs) -> Result<()> {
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
    if let Some((lo, hi)) = zero_window(&c, ZeroPolicy::AsSpecified) {
        writeln!(
            o,
            "  baseline    FORCE_PLATFORM:ZERO: analog samples {lo}..{hi} are subtracted (cop --zero never to keep them)"
        )?;
    }
    let opts = PlateOptions {
        min_fz_n: a.min_fz_n,
        zero: ZeroPolicy::AsSpecified,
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
        let fz: Vec<f64> = s.force_n.iter().map(|f| f[2]).collect();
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
    if warnings.is_empty() {
        writeln!(o, "warnings      none")?;
    } else {
        writeln!(o, "warnings      {}", warnings.len())?;
        for w in &warnings {
            writeln!(o, "  - {w}")?;
        }
    }
    use std::io::Write;
    std::io::stdout().lock().write_all(o.as_bytes())?;
    Ok(())
}

fn signals_of(
    c: &C3d,
    name: &str,
    plates: &[usize],
    opts: &PlateOptions,
) -> Result<Vec<(usize, PlateSignals)>> {
    let list: Vec<usize> = if plates.is_empty() {
        (1..=plate_count(c)).collect()
    } else {
        plates.to_vec()
    };
    if list.is_empty() {
        bail!("{name}: the file describes no force platforms");
    }
    list.iter()
        .map(|&k| {
            let info = plate_info(c, k, name)?;
            Ok((k, plate_signals(c, &info, opts)))
        })
        .collect()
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
    let letters = ["x", "y", "z"];
    let (ha, hb) = match v {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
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

pub fn cop(a: &CopArgs) -> Result<()> {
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
    let net = net_cop(&refs);
    let rate = c.analog.rate_hz;
    let mut out = String::with_capacity(net.len() * 64 * (sig.len() + 1));
    out.push_str("time_s");
    for (k, _) in &sig {
        write!(
            out,
            ",p{k}_fx_n,p{k}_fy_n,p{k}_fz_n,p{k}_cop_x_m,p{k}_cop_y_m"
        )?;
    }
    out.push_str(",net_cop_x_m,net_cop_y_m\n");
    for (i, n) in net.iter().enumerate() {
        out.push_str(&num(i as f64 / rate));
        for (_, s) in &sig {
            let f = s.force_n[i];
            let p = s.cop_m[i];
            write!(
                out,
                ",{},{},{},{},{}",
                num(f[0]),
                num(f[1]),
                num(f[2]),
                num(p[0]),
                num(p[1])
            )?;
        }
        writeln!(out, ",{},{}", num(n[0]), num(n[1]))?;
    }
    write_atomic(&a.output, out.as_bytes(), &[a.file.as_path()])?;
    Ok(())
}

pub fn convert(a: &ConvertArgs) -> Result<()> {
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
        write!(o, ",{0}_x_m,{0}_y_m,{0}_z_m", p.label.replace(',', "_"))?;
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
        write!(o, "\t{}\t\t", p.label)?;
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
        zero: ZeroPolicy::AsSpecified,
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
            write!(
                o,
                "\t{}\t{}\t{}\t{}\t{}\t{}\t0\t0\t{}",
                num(f[0]),
                num(f[1]),
                num(f[2]),
                num(p[0]),
                num(p[1]),
                num(p[2]),
                num(t)
            )?;
        }
        o.push('\n');
    }
    Ok(o)
}

fn to_c3d(c: &C3d, name: &str) -> Result<Vec<u8>> {
    Ok(C3dWriter::from_c3d(c, name)?.to_bytes()?)
}
