//! Latency of the live path: UDP sample in, WebSocket frame out, at 1 kHz input.
//!
//! The server runs in-process on loopback (UDP source, 60 Hz display). A sender thread sends one
//! line per millisecond whose time stamp is the sender's clock; a WebSocket client (same process,
//! same clock) takes each frame and computes, for the newest sample the frame carries, the time
//! from that sample's sending to the frame's arrival: UDP transit, the causal filter and the
//! estimator, the wait for the display tick (at most one sample period, since a frame carries the
//! newest sample), the frame's JSON and the WebSocket transit. That bounds the time from a sample
//! arriving on UDP to its frame leaving from above. The server's own figure (newest sample's
//! arrival to the frame's build) is printed beside it.
//!
//! Distributions are not what criterion measures, so this is a plain `harness = false` bench:
//! `cargo bench -p comzmp-live --bench latency` (COMZMP_LATENCY_S sets the duration, default 20 s).

use comzmp_core::geometry::PhaseBox;
use comzmp_live::hub::HubConfig;
use comzmp_live::server::{LiveSource, ServeOptions, start};
use futures_util::StreamExt;
use serde_json::Value;
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tokio_tungstenite::connect_async;
use tokio_tungstenite::tungstenite::Message;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn main() {
    let seconds: f64 = std::env::var("COMZMP_LATENCY_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20.0);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    rt.block_on(async move {
        let cfg = HubConfig {
            source: "udp".into(),
            can_push: false,
            order: 2,
            cutoff_hz: 2.0,
            mass_kg: 70.0,
            params: None,
            reference_m: 0.0,
            height_reference_m: None,
            trail_s: 5.0,
            view_range_m: (-0.3, 0.3),
            auto_trial_s: None,
            estimate_guard_s: 0.3,
        };
        let server = start(
            ServeOptions {
                bind: "127.0.0.1:0".parse().expect("addr"),
                display_hz: 60.0,
                phase_view: PhaseBox {
                    x: (-0.3, 0.3),
                    xd: (-0.8, 0.8),
                },
            },
            cfg,
            LiveSource::Udp("127.0.0.1:0".parse().expect("addr")),
        )
        .await
        .expect("server");
        let udp_addr = server.udp_addr.expect("udp address");
        let (mut ws, _) = connect_async(format!("ws://{}/ws", server.addr))
            .await
            .expect("websocket");
        // The estimate runs too: a trial with its valid start at once.
        use futures_util::SinkExt;
        ws.send(Message::Text(r#"{"cmd":"mark_valid_start"}"#.into()))
            .await
            .expect("command");
        let clock = Instant::now();
        let stop = Arc::new(AtomicBool::new(false));
        let sender = {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let sock = UdpSocket::bind("127.0.0.1:0").expect("udp");
                let period = Duration::from_millis(1);
                let mut next = Instant::now();
                let mut sent = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    let t = clock.elapsed().as_secs_f64();
                    let x = 0.03 * (t * 1.3).sin();
                    let zmp = 1.6 * x + 0.02 * (t * 7.0).sin();
                    let line = format!("{t:.6}, {x:.6}, 0.95, {zmp:.6}, 686.7\n");
                    let _ = sock.send_to(line.as_bytes(), udp_addr);
                    sent += 1;
                    next += period;
                    let now = Instant::now();
                    if next > now {
                        std::thread::sleep(next - now);
                    } else {
                        next = now;
                    }
                }
                sent
            })
        };
        let mut e2e_ms = Vec::new();
        let mut server_ms = Vec::new();
        let warmup = 1.0;
        let end = Duration::from_secs_f64(seconds + warmup);
        while clock.elapsed() < end {
            let Ok(Some(Ok(Message::Text(t)))) =
                tokio::time::timeout(Duration::from_secs(1), ws.next()).await
            else {
                continue;
            };
            let got = clock.elapsed().as_secs_f64();
            let v: Value = serde_json::from_str(t.as_str()).unwrap_or(Value::Null);
            if v["type"] != "frame" || got < warmup {
                continue;
            }
            if let Some(ts) = v["state"]["t_s"].as_f64() {
                e2e_ms.push(1000.0 * (got - ts));
            }
            if let Some(a) = v["newest_age_us"].as_f64() {
                server_ms.push(a / 1000.0);
            }
        }
        stop.store(true, Ordering::Relaxed);
        let sent = sender.join().unwrap_or(0);
        let stats = server.stop().await;
        e2e_ms.sort_by(f64::total_cmp);
        server_ms.sort_by(f64::total_cmp);
        println!(
            "live latency at 1 kHz UDP input, 60 Hz display, {seconds} s: {} frames, {sent} samples sent",
            e2e_ms.len()
        );
        for (name, v) in [
            ("sample sent -> frame received (client)", &e2e_ms),
            ("sample arrived -> frame built (server)", &server_ms),
        ] {
            println!(
                "  {name}: median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
                percentile(v, 0.5),
                percentile(v, 0.99),
                v.last().copied().unwrap_or(f64::NAN)
            );
        }
        if let Err(e) = stats {
            println!("  server stopped with an error: {e}");
        }
    });
}
