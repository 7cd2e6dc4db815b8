//! Where live samples come from:
//!
//! - `sim`: the simulated subject of [`crate::sim`] in real time (pushes on a key).
//! - `replay:FILE`: a recording played at real speed (or `--speed` times faster). A C3D file goes
//!   through the same reading as the offline path ([`comzmp_io::process::read_raw_trial`]: the
//!   session's lab axes, COM source and foot plates; the feet's net COP as the ZMP), unfiltered, one
//!   sample per frame (the analog signals averaged over the frame); the valid start and the end
//!   come from the offline processing of the same file. A delimited text file (e.g. a processed
//!   CSV of `comzmp process`) needs a time column and `x_m`, and may have `z_m`, `zmp_m`, `fz_n`,
//!   `fx_feet_n` (or `fx_n`: the feet's lateral ground reaction) and `valid` (1 on the valid part).
//! - `udp:PORT` or `udp:HOST:PORT`: lines of [`crate::line`] (loopback unless a host is given).
//! - `qtm:HOST[:PORT]`: Qualisys Track Manager's real-time server ([`crate::qtm`]).

use crate::line::LiveSample;
use comzmp_io::process::{process_raw, read_raw_trial};
use comzmp_io::recording::Kind;
use comzmp_io::session::{Motion, Session, Trial};
use comzmp_io::table::{TextSpec, read_text};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// A source as named on the command line.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceSpec {
    /// The simulated subject.
    Sim,
    /// A recording.
    Replay(PathBuf),
    /// UDP lines on this address.
    Udp(SocketAddr),
    /// QTM's real-time server at `HOST:PORT`.
    Qtm(String),
}

/// Parse `sim`, `replay:FILE`, `udp:PORT` or `udp:HOST:PORT`.
pub fn parse_source(spec: &str) -> Result<SourceSpec, String> {
    let spec = spec.trim();
    if spec == "sim" {
        return Ok(SourceSpec::Sim);
    }
    if let Some(file) = spec.strip_prefix("replay:") {
        if file.is_empty() {
            return Err("replay: needs a file, e.g. --source replay:trial.c3d".into());
        }
        return Ok(SourceSpec::Replay(PathBuf::from(file)));
    }
    if let Some(addr) = spec.strip_prefix("udp:") {
        if let Ok(port) = addr.parse::<u16>() {
            return Ok(SourceSpec::Udp(SocketAddr::from(([127, 0, 0, 1], port))));
        }
        return addr.parse::<SocketAddr>().map(SourceSpec::Udp).map_err(|_| {
            format!("udp:{addr}: not a port or HOST:PORT (e.g. udp:9000, or udp:0.0.0.0:9000 to listen on every interface)")
        });
    }
    if let Some(addr) = spec.strip_prefix("qtm:") {
        let (host, port) = match addr.rsplit_once(':') {
            Some((h, p)) if !h.contains(':') || h.ends_with(']') => (h, Some(p)),
            _ => (addr, None),
        };
        let port = match port {
            None => crate::qtm::client::DEFAULT_PORT,
            Some(p) => p.parse::<u16>().ok().filter(|&p| p > 0).ok_or_else(|| {
                format!("qtm:{addr}: {p:?} is no port (QTM's real-time port is 22223)")
            })?,
        };
        if host.is_empty() {
            return Err(
                "qtm: needs QTM's host, e.g. --source qtm:192.168.1.10 (port 22223 by default)"
                    .into(),
            );
        }
        return Ok(SourceSpec::Qtm(format!("{host}:{port}")));
    }
    Err(format!(
        "unknown source {spec:?}: use sim, replay:FILE (C3D or CSV), udp:PORT or qtm:HOST[:PORT]"
    ))
}

/// A recording ready to play.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The file, for the page.
    pub name: String,
    /// Samples (time from the file's start).
    pub samples: Vec<LiveSample>,
    /// Valid start (s), if known.
    pub valid_start_s: Option<f64>,
    /// End of the valid part (s), if known.
    pub valid_end_s: Option<f64>,
}

/// Load a recording: a C3D (needs `session` for its axes, COM source and plates) or delimited text.
pub fn load_recording(path: &Path, session: Option<&Session>) -> Result<Recording, String> {
    let name = path.display().to_string();
    if Kind::of(path) == Kind::C3d {
        let session = session.ok_or_else(|| {
            format!("{name}: a C3D replay needs --session SESSION.toml for its lab axes, COM source and foot plates (docs/session.md)")
        })?;
        let trial = session
            .trials
            .iter()
            .find(|t| comzmp_io::same_file(&t.file, path))
            .cloned()
            .unwrap_or_else(|| Trial {
                file: path.to_path_buf(),
                file_text: name.clone(),
                motion: Motion::A,
                condition: String::new(),
                line: 0,
                com_file: None,
                com_file_text: None,
                output_stem: comzmp_io::session::output_stem(&name),
            });
        let raw = read_raw_trial(session, &trial).map_err(|e| e.to_string())?;
        // The offline processing of the same signals gives the valid start and the trim.
        let processed = process_raw(session, raw.clone()).map_err(|e| e.to_string())?;
        let spf = raw.samples_per_frame.max(1);
        let mean = |v: &[f64], f: usize| -> f64 {
            let s = &v[(f * spf).min(v.len())..((f + 1) * spf).min(v.len())];
            if s.is_empty() {
                f64::NAN
            } else {
                s.iter().sum::<f64>() / s.len() as f64
            }
        };
        let samples = (0..raw.x_m.len())
            .map(|f| LiveSample {
                t_s: f as f64 / raw.rate_hz,
                x_m: raw.x_m[f],
                z_m: Some(raw.z_m[f]).filter(|v| v.is_finite()),
                zmp_m: Some(mean(&raw.zmp_analog_m, f)).filter(|v| v.is_finite()),
                fz_n: Some(mean(&raw.fz_analog_n, f)).filter(|v| v.is_finite()),
                fx_n: Some(mean(&raw.fx_feet_analog_n, f)).filter(|v| v.is_finite()),
            })
            .filter(|s| s.x_m.is_finite())
            .collect();
        let dt = 1.0 / processed.rate_hz;
        return Ok(Recording {
            name,
            samples,
            valid_start_s: Some(processed.valid_start as f64 * dt),
            valid_end_s: Some(processed.valid_end as f64 * dt),
        });
    }
    let text = comzmp_io::read_input_text(path)
        .map_err(|e| format!("{name}: cannot read it ({e}); check the path after replay:"))?;
    let t = read_text(&text, &name, &TextSpec::default()).map_err(|e| e.to_string())?;
    let col = |k: &str| t.column(k).map(|c| c.values.clone());
    let x = col("x_m").ok_or_else(|| {
        format!(
            "{name}: no column x_m (the lateral COM in m); a processed CSV of comzmp process has it"
        )
    })?;
    let opt = |k: &str| col(k);
    let (z, zmp, fz, valid) = (opt("z_m"), opt("zmp_m"), opt("fz_n"), opt("valid"));
    // The feet's lateral ground reaction: `fx_feet_n` in a processed CSV, or `fx_n`.
    let fx = opt("fx_feet_n").or_else(|| opt("fx_n"));
    let at = |c: &Option<Vec<f64>>, i: usize| c.as_ref().map(|v| v[i]).filter(|v| v.is_finite());
    let mut samples = Vec::with_capacity(x.len());
    let mut last = f64::NEG_INFINITY;
    for (i, (&ti, &xi)) in t.time_s.iter().zip(&x).enumerate() {
        if ti.is_finite() && ti > last && xi.is_finite() {
            samples.push(LiveSample {
                t_s: ti,
                x_m: xi,
                z_m: at(&z, i),
                zmp_m: at(&zmp, i),
                fz_n: at(&fz, i),
                fx_n: at(&fx, i),
            });
            last = ti;
        }
    }
    if samples.len() < 10 {
        return Err(format!(
            "{name}: {} usable rows (finite, increasing time): too few to play",
            samples.len()
        ));
    }
    let (valid_start_s, valid_end_s) = match &valid {
        Some(v) => {
            let on: Vec<usize> = (0..v.len()).filter(|&i| v[i] > 0.5).collect();
            (
                on.first().map(|&i| t.time_s[i]),
                on.last().map(|&i| t.time_s[i]),
            )
        }
        None => (None, None),
    };
    let t0 = samples[0].t_s;
    for s in &mut samples {
        s.t_s -= t0;
    }
    Ok(Recording {
        name,
        samples,
        valid_start_s: valid_start_s.map(|v| v - t0),
        valid_end_s: valid_end_s.map(|v| v - t0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse() {
        assert_eq!(parse_source("sim"), Ok(SourceSpec::Sim));
        assert_eq!(
            parse_source("replay:a/b.c3d"),
            Ok(SourceSpec::Replay("a/b.c3d".into()))
        );
        assert_eq!(
            parse_source("udp:9000"),
            Ok(SourceSpec::Udp("127.0.0.1:9000".parse().unwrap()))
        );
        assert_eq!(
            parse_source("udp:0.0.0.0:9001"),
            Ok(SourceSpec::Udp("0.0.0.0:9001".parse().unwrap()))
        );
        assert_eq!(
            parse_source("qtm:localhost"),
            Ok(SourceSpec::Qtm("localhost:22223".into()))
        );
        assert_eq!(
            parse_source("qtm:10.0.0.2:22224"),
            Ok(SourceSpec::Qtm("10.0.0.2:22224".into()))
        );
        for bad in [
            "",
            "simulate",
            "replay:",
            "udp:",
            "udp:x",
            "udp:70000",
            "qtm:",
            "qtm:h:x",
            "qtm:h:0",
        ] {
            assert!(parse_source(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_processed_csv_replays_with_its_valid_part() {
        let dir = std::env::temp_dir().join(format!("comzmp-live-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.csv");
        let mut text = String::from("time_s,x_m,z_m,zmp_m,fz_n,valid\n");
        for i in 0..100 {
            let v = u8::from((20..90).contains(&i));
            text += &format!(
                "{},{},1.0,0.0,686,{v}\n",
                0.5 + i as f64 * 0.005,
                0.001 * i as f64
            );
        }
        std::fs::write(&p, text).unwrap();
        let r = load_recording(&p, None).unwrap();
        assert_eq!(r.samples.len(), 100);
        assert!((r.samples[0].t_s).abs() < 1e-12);
        assert!((r.valid_start_s.unwrap() - 0.1).abs() < 1e-9);
        assert!((r.valid_end_s.unwrap() - 0.445).abs() < 1e-9);
        assert_eq!(r.samples[5].zmp_m, Some(0.0));
        let bad = dir.join("bad.csv");
        std::fs::write(&bad, "time_s,y\n0,1\n").unwrap();
        assert!(load_recording(&bad, None).unwrap_err().contains("x_m"));
        let c3d = dir.join("t.c3d");
        assert!(
            load_recording(&c3d, None)
                .unwrap_err()
                .contains("--session")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
