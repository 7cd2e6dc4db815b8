//! Load test of `comzmp live` (the real binary, loopback): 20 WebSocket clients for 60 s at the
//! 60 Hz display rate, plus one client that connects and never reads. Memory (the server's
//! resident set) stays flat, no frame older than 100 ms is sent, every reading client gets nearly
//! every frame, the stalled client is dropped, and malformed messages are counted and ignored. About 65 s: run by
//! .ci/run with `cargo test --release -p comzmp-cli --test live_load`.

// Test helpers outside #[test] functions unwrap as the tests do.
#![allow(clippy::unwrap_used)]

use futures_util::{SinkExt, StreamExt};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use tokio_tungstenite::connect_async;

use tokio_tungstenite::tungstenite::Message;

const CLIENTS: usize = 20;
const SECONDS: f64 = 60.0;

fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn unix_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

#[derive(Debug, Default)]
struct ClientReport {
    frames: u64,
    max_age_us: u64,
    max_age_at_s: f64,
    malformed_sent: u64,
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn twenty_clients_for_a_minute_keep_memory_flat_and_frames_fresh() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args([
            "live",
            "--source",
            "sim",
            "--bind",
            "127.0.0.1:0",
            "--duration-s",
            "120",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let base = loop {
        let l = lines
            .next()
            .expect("the server prints its address")
            .unwrap();
        if let Some(i) = l.find("http://") {
            break l[i..].trim().trim_end_matches('/').to_string();
        }
    };
    let ws_url = format!("{}/ws", base.replace("http://", "ws://"));
    // One client that never reads, with a small receive buffer: its socket fills within seconds,
    // and the server must carry on without it (and drop it).
    let stalled = {
        let host: std::net::SocketAddr = base.trim_start_matches("http://").parse().unwrap();
        let sock = tokio::net::TcpSocket::new_v4().unwrap();
        sock.set_recv_buffer_size(4096).unwrap();
        let tcp = sock.connect(host).await.unwrap();
        tokio_tungstenite::client_async(ws_url.as_str(), tcp)
            .await
            .unwrap()
            .0
    };
    let start = Instant::now();
    let end = start + Duration::from_secs_f64(SECONDS);
    let mut tasks = Vec::new();
    for k in 0..CLIENTS {
        let url = ws_url.clone();
        tasks.push(tokio::spawn(async move {
            let (mut ws, _) = connect_async(&url).await.unwrap();
            let mut r = ClientReport::default();
            let mut next_junk = Instant::now() + Duration::from_millis(500 + 100 * k as u64);
            while Instant::now() < end {
                if Instant::now() >= next_junk {
                    ws.send(Message::Text("{\"cmd\": \"nonsense\"}".into()))
                        .await
                        .unwrap();
                    r.malformed_sent += 1;
                    next_junk += Duration::from_secs(5);
                }
                let left = end.saturating_duration_since(Instant::now());
                let Ok(m) = tokio::time::timeout(left.min(Duration::from_secs(1)), ws.next()).await
                else {
                    continue;
                };
                let Some(Ok(Message::Text(t))) = m else {
                    panic!("client {k}: the connection ended: {m:?}");
                };
                let got = unix_us();
                // Read the build time without a full parse, so the 20 clients of this process cost
                // little next to the server.
                if t.as_str().contains("\"type\":\"frame\"") {
                    r.frames += 1;
                    let built = field_u64(t.as_str(), "\"built_unix_us\":").unwrap();
                    let age = got.saturating_sub(built);
                    if age > r.max_age_us {
                        r.max_age_us = age;
                        r.max_age_at_s = start.elapsed().as_secs_f64();
                    }
                }
            }
            r
        }));
    }
    // The server's resident memory once a second.
    let mut rss = Vec::new();
    let mut during = None;
    while Instant::now() < end {
        tokio::time::sleep(Duration::from_secs(1)).await;
        let t = start.elapsed().as_secs_f64();
        rss.push((t, rss_kib(pid).unwrap()));
        if during.is_none() && t > SECONDS - 5.0 {
            during = Some(get_stats(&base).await);
        }
    }
    let during = during.unwrap();
    let mut reports = Vec::new();
    for t in tasks {
        reports.push(t.await.unwrap());
    }
    let stats = get_stats(&base).await;
    drop(stalled);
    let _ = child.kill();
    let _ = child.wait();

    let frames: Vec<u64> = reports.iter().map(|r| r.frames).collect();
    let oldest = reports.iter().max_by_key(|r| r.max_age_us).unwrap();
    let max_age_ms = oldest.max_age_us as f64 / 1000.0;
    let junk: u64 = reports.iter().map(|r| r.malformed_sent).sum();
    // Memory: after a 10 s warm-up, the resident set's growth and its least-squares slope.
    let warm: Vec<(f64, u64)> = rss.iter().copied().filter(|(t, _)| *t >= 10.0).collect();
    let (t0, r0) = warm[0];
    let (t1, r1) = *warm.last().unwrap();
    let peak = warm.iter().map(|p| p.1).max().unwrap();
    let n = warm.len() as f64;
    let mt = warm.iter().map(|p| p.0).sum::<f64>() / n;
    let mr = warm.iter().map(|p| p.1 as f64).sum::<f64>() / n;
    let slope = warm
        .iter()
        .map(|p| (p.0 - mt) * (p.1 as f64 - mr))
        .sum::<f64>()
        / warm.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    println!(
        "{CLIENTS} clients for {SECONDS} s: frames per client {}..{}; oldest frame received {max_age_ms:.1} ms (at {:.1} s); server: {} clients 5 s before the end, sent {}, skipped {}, oldest at sending {:.1} ms, sample to frame leaving median {:.2} ms p99 {:.2} ms, malformed counted {} of {junk} sent",
        frames.iter().min().unwrap(),
        frames.iter().max().unwrap(),
        oldest.max_age_at_s,
        during["clients"],
        stats["frames_sent"],
        stats["frames_skipped"],
        stats["max_send_age_us"].as_f64().unwrap() / 1000.0,
        stats["latency_p50_us"].as_f64().unwrap() / 1000.0,
        stats["latency_p99_us"].as_f64().unwrap() / 1000.0,
        stats["ws_malformed"],
    );
    println!(
        "server RSS: {} KiB at {t0:.0} s, {r1} KiB at {t1:.0} s, peak {peak} KiB; slope {slope:.2} KiB/s",
        r0
    );
    let expected = SECONDS * 60.0;
    for (k, f) in frames.iter().enumerate() {
        assert!(
            *f as f64 > 0.95 * expected,
            "client {k}: {f} frames of {expected}"
        );
    }
    assert_eq!(
        during["clients"].as_u64().unwrap(),
        CLIENTS as u64,
        "the stalled client was not dropped"
    );
    // The bound is on sending: the server measures each frame's age when it hands it to the
    // socket, and drops (counts) a frame older than 100 ms rather than send it; so also check that
    // it hardly ever had to. What a client receives adds the loopback transit and this test
    // process's own scheduling (20 clients on 2 cores beside the server): bounded more loosely.
    let sent = stats["frames_sent"].as_f64().unwrap();
    assert!(stats["max_send_age_us"].as_f64().unwrap() < 100_000.0);
    assert!(
        stats["frames_skipped"].as_f64().unwrap() < 0.01 * sent,
        "{stats}"
    );
    assert!(
        max_age_ms < 200.0,
        "a frame {max_age_ms} ms old was received"
    );
    assert_eq!(stats["ws_malformed"].as_u64().unwrap(), junk);
    assert!(
        r1 as f64 - (r0 as f64) < 2048.0,
        "RSS grew {r0} -> {r1} KiB"
    );
    assert!(
        peak as f64 - (r0 as f64) < 4096.0,
        "RSS peak {peak} vs {r0} KiB"
    );
    assert!(slope.abs() < 20.0, "RSS slope {slope} KiB/s");
}

async fn get_stats(base: &str) -> Value {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let host = base.trim_start_matches("http://").to_string();
    let mut s = tokio::net::TcpStream::connect(&host).await.unwrap();
    s.write_all(b"GET /api/stats HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).await.unwrap();
    serde_json::from_str(out.split("\r\n\r\n").nth(1).unwrap()).unwrap()
}

/// The unsigned integer after `key` in a JSON text.
fn field_u64(text: &str, key: &str) -> Option<u64> {
    let rest = &text[text.find(key)? + key.len()..];
    let end = rest
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}
