//! `comzmp live` as library calls: [`LiveOptions`] (what the command line asks for, with its
//! defaults), [`LiveOptions::prepare`] (every option checked, the session and `--params` files read,
//! the source, the hub and the server set up: the support, the lateral view and the phase box),
//! [`serve_until`] (the server on a tokio runtime until Ctrl-C or a duration) and the summary of its
//! counters ([`Stats`]'s `Display`).

use crate::hub::{HubConfig, Stats, params_from_json_text};
use crate::server::{HEADER_TIMEOUT, LiveError, LiveSource, ServeOptions, start};
use crate::sim::LiveSim;
use crate::source::{SourceSpec, load_recording, parse_source};
use comzmp_core::geometry::PhaseBox;
use comzmp_core::protocol::Subject;
use comzmp_io::session::{Motion, Session};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// What the live display is asked for; [`LiveOptions::new`] gives the defaults of `comzmp live`.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// `sim`, `replay:FILE` (C3D or CSV), `udp:PORT` / `udp:HOST:PORT` or `qtm:HOST[:PORT]`.
    pub source: String,
    /// Web address to serve on (port 0 picks a free one).
    pub bind: SocketAddr,
    /// A controller to draw the stable region of: a results.json or a flat JSON object
    /// ([`params_from_json_text`]).
    pub params: Option<PathBuf>,
    /// The condition of `params` to use, when it has several.
    pub condition: Option<String>,
    /// Session manifest: lab axes, COM source and plates of a C3D replay, and the mass.
    pub session: Option<PathBuf>,
    /// Body mass (kg); default the session's, else 70.
    pub mass_kg: Option<f64>,
    /// Causal low-pass order (1 to 8).
    pub order: usize,
    /// Causal low-pass design cutoff (Hz).
    pub cutoff_hz: f64,
    /// Frames per second sent to the views.
    pub display_hz: f64,
    /// Initial reference position (m).
    pub reference_m: f64,
    /// Initial COM-height reference (m).
    pub height_reference_m: Option<f64>,
    /// Samples this long after a valid start do not feed the running estimate (s).
    pub estimate_guard_s: f64,
    /// Length of the phase-plane trail (s).
    pub trail_s: f64,
    /// Lateral range shown (m); default the support widened by half its width.
    pub view_m: Option<(f64, f64)>,
    /// Replay speed (times real time).
    pub speed: f64,
    /// Replay: start again at the end.
    pub looped: bool,
    /// The simulated subject.
    pub subject: Subject,
    /// Simulated sample rate (Hz).
    pub sim_rate_hz: f64,
    /// Strength of a simulated push (lateral acceleration for 0.2 s, m/s²).
    pub push_m_s2: f64,
    /// Simulator seed.
    pub seed: u64,
    /// Allow a bind or UDP address other than loopback (no authentication on either).
    pub allow_network: bool,
    /// QTM: the marker label or 6D body name of the COM.
    pub qtm_com: Option<String>,
    /// The simulated subject is pushed every this many seconds, right and left in turn (none: only
    /// on the experimenter's key).
    pub push_every_s: Option<f64>,
    /// Write each trial as it ends into this folder (new or empty): C3D, the estimate's JSON and a
    /// `session.toml` for `comzmp run` ([`crate::record`]).
    pub record: Option<PathBuf>,
    /// The motion type the recorded trials are listed with (default `push`).
    pub record_motion: Motion,
}

/// Why the live display cannot start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// An option or an input file is unusable; the message says which and what to do.
    #[error("{0}")]
    Invalid(String),
    /// The server failed.
    #[error(transparent)]
    Server(#[from] LiveError),
    /// The async runtime or standard output failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

fn invalid(s: impl Into<String>) -> LaunchError {
    LaunchError::Invalid(s.into())
}

/// Everything the server needs, checked.
#[derive(Debug)]
pub struct Prepared {
    /// The source, ready to run.
    pub source: LiveSource,
    /// The hub's setup.
    pub config: HubConfig,
    /// The server's setup.
    pub serve: ServeOptions,
    /// What the user should know before it starts (a non-loopback address).
    pub warnings: Vec<String>,
}

impl LiveOptions {
    /// The defaults for `source`: loopback port 8080, the paper's filter (2nd order, 2 Hz), 60
    /// frames per second, reference 0, the estimate from 0.3 s after a valid start, a 5 s trail,
    /// real speed, the paper's Table III subject at 200 Hz with pushes of 1.5 m/s², seed 1.
    pub fn new(source: &str) -> Self {
        Self {
            source: source.to_string(),
            bind: SocketAddr::from(([127, 0, 0, 1], 8080)),
            params: None,
            condition: None,
            session: None,
            mass_kg: None,
            order: 2,
            cutoff_hz: 2.0,
            display_hz: 60.0,
            reference_m: 0.0,
            height_reference_m: None,
            estimate_guard_s: 0.3,
            trail_s: 5.0,
            view_m: None,
            speed: 1.0,
            looped: false,
            subject: Subject::table_iii(),
            sim_rate_hz: 200.0,
            push_m_s2: 1.5,
            seed: 1,
            allow_network: false,
            qtm_com: None,
            push_every_s: None,
            record: None,
            record_motion: Motion::Push,
        }
    }

    /// Check every option, read the session and the controller files, and set up the source, the
    /// hub and the server.
    pub fn prepare(&self) -> Result<Prepared, LaunchError> {
        let spec = parse_source(&self.source).map_err(invalid)?;
        let warnings = self.check_addresses(&spec)?;
        self.check_ranges()?;
        // A recording's replay needs the session's trials; live input its set-up alone.
        let read = |p: &std::path::Path| match spec {
            SourceSpec::Replay(_) => Session::from_path(p),
            _ => Session::setup_from_path(p),
        };
        let session = match &self.session {
            Some(p) => Some(read(p).map_err(|e| invalid(format!("reading {}: {e}", p.display())))?),
            None => None,
        };
        let params = match &self.params {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| {
                    invalid(format!(
                        "{}: cannot read the --params file: {e}",
                        p.display()
                    ))
                })?;
                Some(
                    params_from_json_text(&text, self.condition.as_deref())
                        .map_err(|e| invalid(format!("{}: {e}", p.display())))?,
                )
            }
            None => None,
        };
        let mass_kg = self
            .mass_kg
            .or(session.as_ref().map(|s| s.mass_kg))
            .unwrap_or(70.0);
        if !(mass_kg.is_finite() && mass_kg > 1.0) {
            return Err(invalid(format!("--mass-kg {mass_kg} is out of range")));
        }
        let s = self.subject;
        let (source, name, can_push, auto_trial_s, support, omega) = match &spec {
            SourceSpec::Sim => (
                LiveSource::Sim {
                    sim: Box::new(LiveSim::new(s, self.sim_rate_hz, self.seed)),
                    push_m_s2: self.push_m_s2,
                    push_every_s: self.push_every_s,
                },
                "sim".to_string(),
                true,
                Some(3.5),
                Some((s.centre_m + s.zmp_min_m, s.centre_m + s.zmp_max_m)),
                Some(s.omega),
            ),
            SourceSpec::Replay(path) => {
                let rec = load_recording(path, session.as_ref()).map_err(invalid)?;
                // The range the recording covers stands in for the support.
                let (lo, hi) = rec
                    .samples
                    .iter()
                    .flat_map(|s| [Some(s.x_m), s.zmp_m].into_iter().flatten())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                        (l.min(v), h.max(v))
                    });
                let name = format!("replay of {}", rec.name);
                let source = LiveSource::Replay {
                    recording: rec,
                    speed: self.speed,
                    looped: self.looped,
                };
                (
                    source,
                    name,
                    false,
                    None,
                    Some((lo, hi)).filter(|(l, h)| h > l),
                    None,
                )
            }
            SourceSpec::Qtm(addr) => {
                let session = session.as_ref().ok_or_else(|| {
                    invalid(format!("qtm:{addr} needs --session SESSION.toml for the lab's axes and the foot plates (QTM's force plate ids; docs/session.md)"))
                })?;
                let com = self.qtm_com.clone().ok_or_else(|| {
                    invalid(format!("qtm:{addr} needs --qtm-com NAME: the marker label (e.g. a model's COM as a virtual marker) or the 6D body that gives the COM"))
                })?;
                let feet = session
                    .feet
                    .iter()
                    .map(|&p| u32::try_from(p).unwrap_or(u32::MAX))
                    .collect();
                (
                    LiveSource::Qtm(crate::qtm::client::QtmOptions {
                        addr: addr.clone(),
                        com,
                        lateral: session.lateral,
                        vertical: session.vertical,
                        feet,
                        min_fz_n: 20.0,
                    }),
                    format!("qtm {addr}"),
                    false,
                    None,
                    None,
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
        let view_m = self.view_m.unwrap_or_else(|| match support {
            Some((lo, hi)) => (lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo)),
            None => (-0.3, 0.3),
        });
        if !(view_m.0.is_finite() && view_m.1.is_finite() && view_m.0 < view_m.1) {
            return Err(invalid(format!(
                "--view-m {},{}: MIN must be below MAX",
                view_m.0, view_m.1
            )));
        }
        // The capture strip spans omega * (x_Z - x) in xd: omega times the view's half-width
        // covers it, a third more leaves room.
        let omega = params.map(|p| p.omega).or(omega).unwrap_or(3.0);
        let xd = 4.0 / 3.0 * omega * 0.5 * (view_m.1 - view_m.0);
        let record = match &self.record {
            Some(dir) => Some(self.recorder(dir, &name, mass_kg, &spec)?),
            None => None,
        };
        let config = HubConfig {
            source: name,
            can_push,
            order: self.order,
            cutoff_hz: self.cutoff_hz,
            mass_kg,
            params,
            reference_m: self.reference_m,
            height_reference_m: self.height_reference_m,
            trail_s: self.trail_s,
            view_range_m: view_m,
            auto_trial_s,
            estimate_guard_s: self.estimate_guard_s,
            record: record.is_some(),
        };
        let serve = ServeOptions {
            bind: self.bind,
            display_hz: self.display_hz,
            phase_view: PhaseBox {
                x: view_m,
                xd: (-xd, xd),
            },
            header_timeout: HEADER_TIMEOUT,
            record,
        };
        Ok(Prepared {
            source,
            config,
            serve,
            warnings,
        })
    }

    /// The recorder into `dir` (new or empty); with the simulator, its subject's controller is
    /// written there first (`sim_subject.json`: the truth to compare `comzmp run` with).
    fn recorder(
        &self,
        dir: &std::path::Path,
        source: &str,
        mass_kg: f64,
        spec: &SourceSpec,
    ) -> Result<crate::record::Recorder, LaunchError> {
        let rec = crate::record::Recorder::create(crate::record::RecordSpec {
            dir: dir.to_path_buf(),
            source: source.to_string(),
            mass_kg,
            order: self.order,
            cutoff_hz: self.cutoff_hz,
            motion: self.record_motion,
            condition: "live".into(),
        })
        .map_err(invalid)?;
        if *spec == SourceSpec::Sim {
            let s = &self.subject;
            let truth = serde_json::json!({
                "generator": format!("comzmp {} live --source sim", env!("CARGO_PKG_VERSION")),
                "note": "the simulated subject's controller (lab frame) while the reference stays at its start; the sway disturbance is an OU process (0.02 m/s^2, 0.5 s)",
                "controller": s.controller(s.centre_m),
                "mass_kg": s.mass_kg,
                "com_height_m": s.com_height_m(),
                "push_m_s2": self.push_m_s2,
                "push_s": crate::sim::PUSH_DURATION_S,
                "push_every_s": self.push_every_s,
                "rate_hz": self.sim_rate_hz,
                "seed": self.seed,
            });
            let text = serde_json::to_string_pretty(&truth).unwrap_or_default();
            rec.write_file("sim_subject.json", text.as_bytes())
                .map_err(invalid)?;
        }
        Ok(rec)
    }

    /// A bind or UDP address other than loopback only with `allow_network`, and then a warning.
    fn check_addresses(&self, spec: &SourceSpec) -> Result<Vec<String>, LaunchError> {
        let udp_ip = match spec {
            SourceSpec::Udp(u) => Some(u.ip()),
            _ => None,
        };
        let mut warnings = vec![];
        for (what, ip) in [("--bind", Some(self.bind.ip())), ("--source udp:", udp_ip)] {
            let Some(ip) = ip.filter(|ip| !ip.is_loopback()) else {
                continue;
            };
            if !self.allow_network {
                let could = if what == "--bind" {
                    "open the views, move the reference and start or stop trials"
                } else {
                    "send samples as the subject's COM"
                };
                return Err(invalid(format!(
                    "{what} {ip} is not loopback: anyone on the network could {could} (no authentication); use a loopback address, or add --allow-network on a network you trust"
                )));
            }
            warnings.push(format!(
                "{what} {ip} (not loopback, --allow-network): anyone on the network can reach it, without authentication"
            ));
        }
        Ok(warnings)
    }

    fn check_ranges(&self) -> Result<(), LaunchError> {
        let within = |v: f64, lo: f64, hi: f64| (lo..=hi).contains(&v);
        for (name, v, ok) in [
            ("--cutoff-hz", self.cutoff_hz, self.cutoff_hz > 0.0),
            (
                "--display-hz",
                self.display_hz,
                within(self.display_hz, 1.0, 500.0),
            ),
            (
                "--speed",
                self.speed,
                self.speed > 0.0 && self.speed <= 100.0,
            ),
            (
                "--trail-s",
                self.trail_s,
                self.trail_s > 0.0 && self.trail_s <= 60.0,
            ),
            (
                "--estimate-guard-s",
                self.estimate_guard_s,
                within(self.estimate_guard_s, 0.0, 5.0),
            ),
            (
                "--sim-rate-hz",
                self.sim_rate_hz,
                within(self.sim_rate_hz, 20.0, 2000.0),
            ),
            (
                "--push-m-s2",
                self.push_m_s2,
                self.push_m_s2 > 0.0 && self.push_m_s2 < 50.0,
            ),
        ] {
            if !(v.is_finite() && ok) {
                return Err(invalid(format!(
                    "{name} {v} is out of range; see comzmp live --help"
                )));
            }
        }
        if let Some(p) = self.push_every_s {
            if !(p.is_finite() && (0.5..=600.0).contains(&p)) {
                return Err(invalid(format!(
                    "--push-every-s {p} is out of range: 0.5 to 600 s"
                )));
            }
            if !self.source.trim().eq("sim") {
                return Err(invalid(
                    "--push-every-s pushes the simulated subject: it needs --source sim",
                ));
            }
        }
        if !(1..=8).contains(&self.order) {
            return Err(invalid(format!(
                "--order {} is out of range: 1 to 8",
                self.order
            )));
        }
        Ok(())
    }
}

/// Where a started server listens.
#[derive(Debug, Clone)]
pub struct Serving {
    /// The source's name.
    pub source: String,
    /// The web address bound.
    pub addr: SocketAddr,
    /// The UDP address bound (udp source).
    pub udp_addr: Option<SocketAddr>,
}

impl std::fmt::Display for Serving {
    /// The lines `comzmp live` prints once it serves: the views' addresses and how to stop.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let url = format!("http://{}/", self.addr);
        writeln!(f, "comzmp live: {}, serving {url}", self.source)?;
        writeln!(f, "  subject view      {url}subject")?;
        writeln!(f, "  experimenter view {url}experimenter")?;
        if let Some(u) = self.udp_addr {
            writeln!(
                f,
                "  receiving UDP lines on {u} (t_s, x_m [, z_m [, zmp_m [, fz_n]]])"
            )?;
        }
        writeln!(f, "  Ctrl-C stops")
    }
}

/// Serve `p` on a two-thread tokio runtime until Ctrl-C, or for `duration_s` when given;
/// `on_start` is told where it listens. The counters at the stop.
pub fn serve_until(
    p: Prepared,
    duration_s: Option<f64>,
    on_start: impl FnOnce(&Serving) -> std::io::Result<()>,
) -> Result<Stats, LaunchError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    rt.block_on(async {
        let source = p.config.source.clone();
        let running = start(p.serve, p.config, p.source).await?;
        on_start(&Serving {
            source,
            addr: running.addr,
            udp_addr: running.udp_addr,
        })?;
        let stopper = running.stopper();
        let duration = duration_s.filter(|d| d.is_finite() && *d > 0.0);
        tokio::spawn(async move {
            match duration {
                Some(d) => tokio::time::sleep(Duration::from_secs_f64(d)).await,
                None => {
                    let _ = tokio::signal::ctrl_c().await;
                }
            }
            let _ = stopper.send(true);
        });
        Ok(running.wait().await?)
    })
}

impl std::fmt::Display for Stats {
    /// The counters as `comzmp live` reports them at the stop.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self;
        if s.qtm_connections > 0 {
            write!(
                f,
                "QTM frames {}, malformed {}, without the COM {}, connections {}; ",
                s.qtm_frames, s.qtm_malformed, s.qtm_no_com, s.qtm_connections
            )?;
        }
        write!(
            f,
            "{} samples; UDP lines accepted {}, dropped {} (malformed {}, non-finite {}, out of range {}, out of order {}); commands {}, malformed messages {}; frames sent {}, skipped {}, oldest at sending {:.1} ms; sample to frame leaving: median {:.2} ms, p99 {:.2} ms",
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
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_sim_view_is_the_support_widened_by_half_its_width_and_its_phase_box_covers_the_strip() {
        let p = LiveOptions::new("sim").prepare().unwrap();
        let s = Subject::table_iii();
        let (lo, hi) = (s.zmp_min_m, s.zmp_max_m);
        let (a, b) = p.config.view_range_m;
        assert_relative_eq!(a, lo - 0.5 * (hi - lo));
        assert_relative_eq!(b, hi + 0.5 * (hi - lo));
        assert_relative_eq!(p.serve.phase_view.xd.1, 4.0 / 3.0 * s.omega * 0.5 * (b - a));
        assert!(p.config.can_push && p.warnings.is_empty());
        assert!(matches!(p.source, LiveSource::Sim { .. }));
    }

    #[test]
    fn a_network_address_needs_allow_network_and_then_warns() {
        let mut o = LiveOptions::new("udp:0.0.0.0:9000");
        let e = o.prepare().unwrap_err().to_string();
        assert!(
            e.contains("--source udp: 0.0.0.0 is not loopback") && e.contains("--allow-network"),
            "{e}"
        );
        o.allow_network = true;
        let p = o.prepare().unwrap();
        assert_eq!(p.warnings.len(), 1, "{:?}", p.warnings);
        assert_eq!(p.config.view_range_m, (-0.3, 0.3));
    }

    #[test]
    fn out_of_range_options_and_missing_files_are_refused_by_name() {
        type Change = fn(&mut LiveOptions);
        let cases: [(&str, Change); 7] = [
            ("--cutoff-hz", |o| o.cutoff_hz = f64::NAN),
            ("--display-hz", |o| o.display_hz = 0.5),
            ("--order", |o| o.order = 9),
            ("--push-every-s 0.1 is out of range", |o| {
                o.push_every_s = Some(0.1)
            }),
            ("it needs --source sim", |o| {
                o.source = "udp:9000".into();
                o.push_every_s = Some(3.0)
            }),
            ("--view-m", |o| o.view_m = Some((0.2, -0.2))),
            ("cannot read the --params file", |o| {
                o.params = Some("/nonexistent/results.json".into())
            }),
        ];
        for (what, change) in cases {
            let mut o = LiveOptions::new("sim");
            change(&mut o);
            let e = o.prepare().unwrap_err();
            assert!(
                matches!(e, LaunchError::Invalid(_)) && e.to_string().contains(what),
                "{what}: {e}"
            );
        }
    }
}
