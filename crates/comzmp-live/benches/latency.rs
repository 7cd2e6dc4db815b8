//! Latency of the live path: UDP sample (then a QTM frame) in, WebSocket frame out, at 1 kHz
//! input.
//!
//! The server runs in-process on loopback (UDP source, 60 Hz display). A sender thread sends one
//! line per millisecond whose time stamp is the sender's clock; a WebSocket client (same process,
//! same clock) takes each frame.
//!
//! Printed: the server's own figure, the issue's: from a sample's arrival on UDP to the first frame
//! carrying it (as its newest sample) leaving for the socket, as the server's client task records
//! it; and the client's: from the sending of a frame's newest sample to the frame's arrival
//! (adds the UDP and WebSocket transit and the client's scheduling). A frame is built by the
//! source as soon as a sample makes it due, so its newest sample has just arrived; when the sender
//! stalls (this machine has 2 cores for the sender, the server and the client), the frame waits
//! for the next sample or the 1 ms ticker, and the client's figure shows the stall, so the
//! sender's own gaps are printed too.
//!
//! Distributions are not what criterion measures, so this is a plain `harness = false` bench:
//! `cargo bench -p comzmp-live --bench latency` (COMZMP_LATENCY_S sets the duration, default 20 s).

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
        let cfg = HubConfig::new("udp");
        let server = start(
            ServeOptions::loopback(),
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
                let mut last = Instant::now();
                let mut gaps = (0u64, Duration::ZERO);
                while !stop.load(Ordering::Relaxed) {
                    let gap = last.elapsed();
                    last = Instant::now();
                    if gap > Duration::from_millis(5) {
                        gaps.0 += 1;
                    }
                    gaps.1 = gaps.1.max(gap);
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
                (sent, gaps)
            })
        };
        let mut e2e_ms = Vec::new();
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
        }
        stop.store(true, Ordering::Relaxed);
        let (sent, gaps) = sender.join().unwrap_or((0, (0, Duration::ZERO)));
        let server_stats = server.stats();
        let stopped = server.stop().await;
        e2e_ms.sort_by(f64::total_cmp);
        println!(
            "live latency at 1 kHz UDP input, 60 Hz display, {seconds} s: {} frames, {sent} samples sent",
            e2e_ms.len()
        );
        println!(
            "  sample arrived on UDP -> its first frame left (server, {} frames): median {:.2} ms, p99 {:.2} ms (50 us bins)",
            server_stats.latency_frames,
            server_stats.latency_p50_us as f64 / 1000.0,
            server_stats.latency_p99_us as f64 / 1000.0
        );
        println!(
            "  frame's newest sample sent -> frame received (client): median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            percentile(&e2e_ms, 0.5),
            percentile(&e2e_ms, 0.99),
            e2e_ms.last().copied().unwrap_or(f64::NAN)
        );
        println!(
            "  the sender's own stalls: {} gaps over 5 ms between sends, longest {:.1} ms (a stall ages the newest sample)",
            gaps.0,
            gaps.1.as_secs_f64() * 1000.0
        );
        if let Err(e) = stopped {
            println!("  server stopped with an error: {e}");
        }
        qtm(seconds).await;
    });
}

/// The same through the QTM client: the stand-in QTM server streams 1 kHz frames (a COM marker
/// and a foot plate) over TCP; the server's figure, from a frame's arrival to the first WebSocket
/// frame carrying it leaving.
async fn qtm(seconds: f64) {
    use comzmp_io::session::Axis;
    use comzmp_live::qtm::client::QtmOptions;
    use comzmp_live::qtm::fake::FakeQtm;
    use comzmp_live::qtm::packet::{ForceSample, Frame, PlateForces};
    use futures_util::SinkExt;
    let n = ((seconds + 1.0) * 1000.0) as usize;
    let frames = (0..n)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let x = 30.0 * (t * 1.3).sin();
            Frame {
                timestamp_us: k as i64 * 1000,
                frame: k as u32,
                markers: Some(vec![[x as f32, 0.0, 950.0]]),
                bodies: None,
                plates: Some(vec![PlateForces {
                    id: 1,
                    samples: vec![ForceSample {
                        force_n: [0.0, 0.0, -686.7],
                        moment_n_m: [0.0; 3],
                        point_mm: [(1.6 * x) as f32, 0.0, 0.0],
                    }],
                }]),
                skipped: 0,
            }
        })
        .collect();
    let fake = FakeQtm {
        markers: vec!["COM".into()],
        bodies: vec![],
        frames,
        rate_hz: 1000.0,
        drop_after: None,
        malformed_every: None,
        newest_minor: 20,
    };
    let (qtm_addr, _) = fake.serve().await.expect("fake QTM");
    let server = start(
        ServeOptions::loopback(),
        HubConfig::new("qtm"),
        LiveSource::Qtm(QtmOptions {
            addr: qtm_addr.to_string(),
            com: "COM".into(),
            lateral: Axis {
                index: 0,
                sign: 1.0,
            },
            vertical: Axis {
                index: 2,
                sign: 1.0,
            },
            feet: vec![1],
            min_fz_n: 20.0,
        }),
    )
    .await
    .expect("server");
    let (mut ws, _) = connect_async(format!("ws://{}/ws", server.addr))
        .await
        .expect("websocket");
    ws.send(Message::Text(r#"{"cmd":"mark_valid_start"}"#.into()))
        .await
        .expect("command");
    let end = Instant::now() + Duration::from_secs_f64(seconds + 1.0);
    let mut frames = 0u64;
    while Instant::now() < end {
        if let Ok(Some(Ok(Message::Text(_)))) =
            tokio::time::timeout(Duration::from_secs(1), ws.next()).await
        {
            frames += 1;
        }
    }
    let st = server.stats();
    let _ = server.stop().await;
    println!(
        "live latency at 1 kHz QTM input (the stand-in server over TCP), 60 Hz display, {seconds} s: {frames} messages, {} frames streamed",
        st.qtm_frames
    );
    println!(
        "  frame arrived from QTM -> its first WebSocket frame left (server, {} frames): median {:.2} ms, p99 {:.2} ms (50 us bins); {} malformed, {} connections",
        st.latency_frames,
        st.latency_p50_us as f64 / 1000.0,
        st.latency_p99_us as f64 / 1000.0,
        st.qtm_malformed,
        st.qtm_connections
    );
}
