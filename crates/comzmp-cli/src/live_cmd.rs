//! `comzmp live`: the realtime display server (paper Fig. 7): the arguments as
//! [`LiveOptions`], checked and set up by the library, served until Ctrl-C or `--duration-s`.

use anyhow::Result;
use clap::{Args, ValueEnum};
use comzmp_core::protocol::Subject;
use comzmp_live::launch::{LiveOptions, serve_until};
use std::io::Write as _;
use std::net::SocketAddr;
use std::path::PathBuf;

/// The library's defaults, which the arguments show.
fn defaults() -> LiveOptions {
    LiveOptions::new("sim")
}

/// Examples shown by `comzmp live --help`.
pub const EXAMPLES: &str = "\
Examples:
  comzmp live --source sim
      the simulated subject (paper Table III controller) in real time; open
      http://127.0.0.1:8080/subject and http://127.0.0.1:8080/experimenter
  comzmp live --source udp:9000 --params out/results.json --condition controlled-height
      lines 't_s, x_m [, z_m [, zmp_m [, fz_n]]]' on UDP port 9000 (loopback), with the
      stable region of an identified controller
  comzmp live --source replay:trials/s01_d_left_03.c3d --session session.toml --speed 2
      a recorded trial at twice real speed
  comzmp live --source sim --push-every-s 3 --record rec --duration-s 30
      30 s of pushes, each trial written to rec/ as it ends; then
      comzmp run rec/session.toml --out rec-run identifies them offline

Keys in both views: Left/Right move the reference by 1 cm, Up/Down the height reference,
',' and '.' push left / right (sim), s / v / e start a trial, mark its valid start, end it.
The UDP line protocol: docs/live.md.";

/// Which controller the simulated subject has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimSubject {
    /// Paper Table II (uncontrolled COM height).
    TableIi,
    /// Paper Table III (controlled COM height).
    TableIii,
}

/// The motion types of recorded trials (session.toml's `motion`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RecordMotion {
    /// Push-back trials: the valid start at the push's release.
    Push,
    /// (a) regulation from an offset rest.
    A,
    /// (c) divergence after a far reference.
    C,
    /// (d) regulation from a distance after a push off the ladder.
    D,
    /// (e) a fall after a push off the ladder too weak.
    E,
    /// Quiet standing.
    Quiet,
}

impl RecordMotion {
    fn motion(self) -> comzmp_io::session::Motion {
        use comzmp_io::session::Motion;
        match self {
            RecordMotion::Push => Motion::Push,
            RecordMotion::A => Motion::A,
            RecordMotion::C => Motion::C,
            RecordMotion::D => Motion::D,
            RecordMotion::E => Motion::E,
            RecordMotion::Quiet => Motion::Quiet,
        }
    }
}

/// Arguments of `comzmp live`.
#[derive(Debug, Args)]
pub struct LiveArgs {
    /// Where samples come from: `sim`, `replay:FILE` (C3D or CSV), `udp:PORT` / `udp:HOST:PORT`,
    /// or `qtm:HOST[:PORT]` (Qualisys Track Manager's real-time server, port 22223 by default;
    /// needs --session for the lab axes and foot plates, and --qtm-com).
    #[arg(long)]
    pub source: String,
    /// With `--source qtm:`: the marker label or 6D body name whose position is the COM.
    #[arg(long, value_name = "MARKER|BODY")]
    pub qtm_com: Option<String>,
    /// Web address to serve on (loopback unless you give another; port 0 picks a free one).
    #[arg(long, default_value_t = defaults().bind)]
    pub bind: SocketAddr,
    /// A controller to show the stable region of: results.json of `comzmp identify --out` or
    /// `comzmp run` (its lab limits `zmp_limits_lab_m`), or a flat JSON object of omega, zmp_min_m,
    /// zmp_max_m (lab), k1, k2, reference_m.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// The condition of --params to use, when it has several.
    #[arg(long)]
    pub condition: Option<String>,
    /// Session manifest: lab axes, COM source and plates of a C3D replay, and the mass.
    #[arg(long)]
    pub session: Option<PathBuf>,
    /// Body mass (kg), for F_z / (m z); default the session's, else 70.
    #[arg(long)]
    pub mass_kg: Option<f64>,
    /// Causal low-pass order.
    #[arg(long, default_value_t = defaults().order)]
    pub order: usize,
    /// Causal low-pass design cutoff (Hz); 2 Hz (the paper's) delays by about 0.11 s.
    #[arg(long, default_value_t = defaults().cutoff_hz)]
    pub cutoff_hz: f64,
    /// Frames per second sent to the views.
    #[arg(long, default_value_t = defaults().display_hz)]
    pub display_hz: f64,
    /// Initial reference position (m).
    #[arg(long, default_value_t = defaults().reference_m)]
    pub reference_m: f64,
    /// Initial COM-height reference (m); none shown until set.
    #[arg(long)]
    pub height_reference_m: Option<f64>,
    /// Samples this long after a valid start do not feed the running estimate (s): the causal
    /// filter still carries the push or the hold before it.
    #[arg(long, default_value_t = defaults().estimate_guard_s)]
    pub estimate_guard_s: f64,
    /// Length of the phase-plane trail (s).
    #[arg(long, default_value_t = defaults().trail_s)]
    pub trail_s: f64,
    /// Lateral range shown, MIN,MAX (m); default the support widened by half its width.
    #[arg(long, value_parser = crate::params::parse_pair, allow_hyphen_values = true)]
    pub view_m: Option<(f64, f64)>,
    /// Replay speed (times real time).
    #[arg(long, default_value_t = defaults().speed)]
    pub speed: f64,
    /// Replay: start again at the end.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Simulated subject's controller.
    #[arg(long, value_enum, default_value_t = SimSubject::TableIii)]
    pub subject: SimSubject,
    /// Simulated sample rate (Hz).
    #[arg(long, default_value_t = defaults().sim_rate_hz)]
    pub sim_rate_hz: f64,
    /// Strength of a simulated push (lateral acceleration for 0.2 s, m/s²).
    #[arg(long, default_value_t = defaults().push_m_s2)]
    pub push_m_s2: f64,
    /// Simulator seed.
    #[arg(long, default_value_t = defaults().seed)]
    pub seed: u64,
    /// Push the simulated subject every this many seconds, right and left in turn (besides the
    /// keys).
    #[arg(long, value_name = "S")]
    pub push_every_s: Option<f64>,
    /// Write each trial as it ends into DIR (a new or empty folder): trial_NNN.c3d, its running
    /// estimate as trial_NNN_estimate.json, and a session.toml that `comzmp run DIR/session.toml`
    /// accepts (docs/live.md, "Recording").
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// The motion type the recorded trials are listed with in session.toml.
    #[arg(long, value_enum, default_value_t = RecordMotion::Push)]
    pub record_motion: RecordMotion,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Allow a --bind or udp: address other than loopback. The views and their commands (the
    /// reference the subject follows, trial start and stop) and the UDP input have no
    /// authentication: anyone who can reach the address can use them.
    #[arg(long)]
    pub allow_network: bool,
}

impl LiveArgs {
    /// The library's options of these arguments.
    pub fn options(&self) -> LiveOptions {
        LiveOptions {
            source: self.source.clone(),
            bind: self.bind,
            params: self.params.clone(),
            condition: self.condition.clone(),
            session: self.session.clone(),
            mass_kg: self.mass_kg,
            order: self.order,
            cutoff_hz: self.cutoff_hz,
            display_hz: self.display_hz,
            reference_m: self.reference_m,
            height_reference_m: self.height_reference_m,
            estimate_guard_s: self.estimate_guard_s,
            trail_s: self.trail_s,
            view_m: self.view_m,
            speed: self.speed,
            looped: self.looped,
            subject: match self.subject {
                SimSubject::TableIi => Subject::table_ii(),
                SimSubject::TableIii => Subject::table_iii(),
            },
            sim_rate_hz: self.sim_rate_hz,
            push_m_s2: self.push_m_s2,
            seed: self.seed,
            allow_network: self.allow_network,
            qtm_com: self.qtm_com.clone(),
            push_every_s: self.push_every_s,
            record: self.record.clone(),
            record_motion: self.record_motion.motion(),
        }
    }
}

/// Run `comzmp live`.
pub fn run(a: &LiveArgs) -> Result<()> {
    let prepared = a.options().prepare()?;
    for w in &prepared.warnings {
        eprintln!("comzmp live: warning: {w}");
    }
    let stats = serve_until(prepared, a.duration_s, |serving| {
        let mut out = std::io::stdout().lock();
        write!(out, "{serving}")?;
        out.flush()
    })?;
    eprintln!("comzmp live: stopped; {stats}");
    Ok(())
}
