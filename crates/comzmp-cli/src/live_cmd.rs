//! `comzmp live`: the realtime display server (paper Fig. 7): validated arguments, then
//! [`comzmp_live::server::start`] on a tokio runtime until Ctrl-C or `--duration-s`.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use comzmp_core::geometry::PhaseBox;
use comzmp_core::protocol::Subject;
use comzmp_io::session::Session;
use comzmp_live::hub::{HubConfig, Params};
use comzmp_live::server::{LiveSource, ServeOptions, start};
use comzmp_live::sim::LiveSim;
use comzmp_live::source::{SourceSpec, load_recording, parse_source};
use std::io::Write as _;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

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

/// Arguments of `comzmp live`.
#[derive(Debug, Args)]
pub struct LiveArgs {
    /// Where samples come from: `sim`, `replay:FILE` (C3D or CSV) or `udp:PORT` / `udp:HOST:PORT`.
    #[arg(long)]
    pub source: String,
    /// Web address to serve on (loopback unless you give another; port 0 picks a free one).
    #[arg(long, default_value = "127.0.0.1:8080")]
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
    #[arg(long, default_value_t = 2)]
    pub order: usize,
    /// Causal low-pass design cutoff (Hz); 2 Hz (the paper's) delays by about 0.11 s.
    #[arg(long, default_value_t = 2.0)]
    pub cutoff_hz: f64,
    /// Frames per second sent to the views.
    #[arg(long, default_value_t = 60.0)]
    pub display_hz: f64,
    /// Initial reference position (m).
    #[arg(long, default_value_t = 0.0)]
    pub reference_m: f64,
    /// Initial COM-height reference (m); none shown until set.
    #[arg(long)]
    pub height_reference_m: Option<f64>,
    /// Samples this long after a valid start do not feed the running estimate (s): the causal
    /// filter still carries the push or the hold before it.
    #[arg(long, default_value_t = 0.3)]
    pub estimate_guard_s: f64,
    /// Length of the phase-plane trail (s).
    #[arg(long, default_value_t = 5.0)]
    pub trail_s: f64,
    /// Lateral range shown, MIN,MAX (m); default the support widened by half its width.
    #[arg(long, value_parser = crate::params::parse_pair, allow_hyphen_values = true)]
    pub view_m: Option<(f64, f64)>,
    /// Replay speed (times real time).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Replay: start again at the end.
    #[arg(long = "loop")]
    pub looped: bool,
    /// Simulated subject's controller.
    #[arg(long, value_enum, default_value_t = SimSubject::TableIii)]
    pub subject: SimSubject,
    /// Simulated sample rate (Hz).
    #[arg(long, default_value_t = 200.0)]
    pub sim_rate_hz: f64,
    /// Strength of a simulated push (lateral acceleration for 0.2 s, m/s²).
    #[arg(long, default_value_t = 1.5)]
    pub push_m_s2: f64,
    /// Simulator seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Allow a --bind or udp: address other than loopback. The views and their commands (the
    /// reference the subject follows, trial start and stop) and the UDP input have no
    /// authentication: anyone who can reach the address can use them.
    #[arg(long)]
    pub allow_network: bool,
}

/// Run `comzmp live`.
pub fn run(a: &LiveArgs) -> Result<()> {
    let spec = parse_source(&a.source).map_err(anyhow::Error::msg)?;
    let udp_ip = match &spec {
        SourceSpec::Udp(u) => Some(u.ip()),
        _ => None,
    };
    for (what, ip) in [("--bind", Some(a.bind.ip())), ("--source udp:", udp_ip)] {
        if let Some(ip) = ip.filter(|ip| !ip.is_loopback()) {
            if !a.allow_network {
                bail!(
                    "{what} {ip} is not loopback: anyone on the network could {} (no authentication); use a loopback address, or add --allow-network on a network you trust",
                    if what == "--bind" {
                        "open the views, move the reference and start or stop trials"
                    } else {
                        "send samples as the subject's COM"
                    }
                );
            }
            eprintln!(
                "comzmp live: warning: {what} {ip} (not loopback, --allow-network): anyone on the network can reach it, without authentication"
            );
        }
    }
    for (name, v, ok) in [
        ("--cutoff-hz", a.cutoff_hz, a.cutoff_hz > 0.0),
        (
            "--display-hz",
            a.display_hz,
            (1.0..=500.0).contains(&a.display_hz),
        ),
        ("--speed", a.speed, a.speed > 0.0 && a.speed <= 100.0),
        ("--trail-s", a.trail_s, a.trail_s > 0.0 && a.trail_s <= 60.0),
        (
            "--estimate-guard-s",
            a.estimate_guard_s,
            (0.0..=5.0).contains(&a.estimate_guard_s),
        ),
        (
            "--sim-rate-hz",
            a.sim_rate_hz,
            (20.0..=2000.0).contains(&a.sim_rate_hz),
        ),
        (
            "--push-m-s2",
            a.push_m_s2,
            a.push_m_s2 > 0.0 && a.push_m_s2 < 50.0,
        ),
    ] {
        if !(v.is_finite() && ok) {
            bail!("{name} {v} is out of range; see comzmp live --help");
        }
    }
    if !(1..=8).contains(&a.order) {
        bail!("--order {} is out of range: 1 to 8", a.order);
    }
    let session = match &a.session {
        Some(p) => Some(Session::from_path(p).with_context(|| format!("reading {}", p.display()))?),
        None => None,
    };
    let params = match &a.params {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("{}: cannot read the --params file", p.display()))?;
            Some(
                Params::from_json_text(&text, a.condition.as_deref())
                    .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?,
            )
        }
        None => None,
    };
    let mass_kg = a
        .mass_kg
        .or(session.as_ref().map(|s| s.mass_kg))
        .unwrap_or(70.0);
    if !(mass_kg.is_finite() && mass_kg > 1.0) {
        bail!("--mass-kg {mass_kg} is out of range");
    }
    let subject = match a.subject {
        SimSubject::TableIi => Subject::table_ii(),
        SimSubject::TableIii => Subject::table_iii(),
    };
    let (source, name, can_push, auto_trial_s, support, omega) = match &spec {
        SourceSpec::Sim => {
            let sim = LiveSim::new(subject, a.sim_rate_hz, a.seed);
            let sup = (
                subject.centre_m + subject.zmp_min_m,
                subject.centre_m + subject.zmp_max_m,
            );
            (
                LiveSource::Sim {
                    sim: Box::new(sim),
                    push_m_s2: a.push_m_s2,
                },
                "sim".to_string(),
                true,
                Some(3.5),
                Some(sup),
                Some(subject.omega),
            )
        }
        SourceSpec::Replay(path) => {
            let rec = load_recording(path, session.as_ref()).map_err(anyhow::Error::msg)?;
            let (lo, hi) = rec
                .samples
                .iter()
                .flat_map(|s| [Some(s.x_m), s.zmp_m].into_iter().flatten())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
            let name = format!("replay of {}", rec.name);
            (
                LiveSource::Replay {
                    recording: rec,
                    speed: a.speed,
                    looped: a.looped,
                },
                name,
                false,
                None,
                Some((lo, hi)).filter(|(l, h)| h > l),
                None,
            )
        }
        SourceSpec::Udp(addr) => (
            LiveSource::Udp(*addr),
            format!("udp {addr}"),
            false,
            None,
            None,
            None,
        ),
    };
    let support = params.map(|p| (p.zmp_min_m, p.zmp_max_m)).or(support);
    let view_m = a.view_m.unwrap_or_else(|| match support {
        Some((lo, hi)) => {
            let pad = 0.5 * (hi - lo);
            (lo - pad, hi + pad)
        }
        None => (-0.3, 0.3),
    });
    if view_m.0 >= view_m.1 || !view_m.0.is_finite() || !view_m.1.is_finite() {
        bail!("--view-m {},{}: MIN must be below MAX", view_m.0, view_m.1);
    }
    // The capture strip spans omega * (x_Z - x) in xd: omega times the view's half-width covers it,
    // a third more leaves room.
    let omega = params.map(|p| p.omega).or(omega).unwrap_or(3.0);
    let xd = 4.0 / 3.0 * omega * 0.5 * (view_m.1 - view_m.0);
    let cfg = HubConfig {
        source: name.clone(),
        can_push,
        order: a.order,
        cutoff_hz: a.cutoff_hz,
        mass_kg,
        params,
        reference_m: a.reference_m,
        height_reference_m: a.height_reference_m,
        trail_s: a.trail_s,
        view_range_m: view_m,
        auto_trial_s,
        estimate_guard_s: a.estimate_guard_s,
    };
    let opts = ServeOptions {
        bind: a.bind,
        display_hz: a.display_hz,
        phase_view: PhaseBox {
            x: view_m,
            xd: (-xd, xd),
        },
        header_timeout: comzmp_live::server::HEADER_TIMEOUT,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    rt.block_on(async {
        let running = start(opts, cfg, source).await?;
        let url = format!("http://{}/", running.addr);
        let mut out = std::io::stdout().lock();
        writeln!(out, "comzmp live: {name}, serving {url}")?;
        writeln!(out, "  subject view      {url}subject")?;
        writeln!(out, "  experimenter view {url}experimenter")?;
        if let Some(u) = running.udp_addr {
            writeln!(out, "  receiving UDP lines on {u} (t_s, x_m [, z_m [, zmp_m [, fz_n]]])")?;
        }
        writeln!(out, "  Ctrl-C stops")?;
        out.flush()?;
        drop(out);
        let stopper = running.stopper();
        let duration = a.duration_s.filter(|d| d.is_finite() && *d > 0.0);
        tokio::spawn(async move {
            match duration {
                Some(d) => tokio::time::sleep(Duration::from_secs_f64(d)).await,
                None => {
                    let _ = tokio::signal::ctrl_c().await;
                }
            }
            let _ = stopper.send(true);
        });
        let s = running.wait().await?;
        eprintln!(
            "comzmp live: stopped; {} samples; UDP lines accepted {}, dropped {} (malformed {}, non-finite {}, out of range {}, out of order {}); commands {}, malformed messages {}; frames sent {}, skipped {}, oldest at sending {:.1} ms; sample to frame leaving: median {:.2} ms, p99 {:.2} ms",
            s.samples,
            s.udp_accepted,
            s.udp_malformed + s.udp_non_finite + s.udp_out_of_range + s.udp_out_of_order,
            s.udp_malformed,
            s.udp_non_finite,
            s.udp_out_of_range,
            s.udp_out_of_order,
            s.ws_commands,
            s.ws_malformed,
            s.frames_sent,
            s.frames_skipped,
            s.max_send_age_us as f64 / 1000.0,
            s.latency_p50_us as f64 / 1000.0,
            s.latency_p99_us as f64 / 1000.0
        );
        anyhow::Ok(())
    })
}
