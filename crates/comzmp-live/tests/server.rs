//! The server in-process on loopback: UDP lines in, WebSocket frames out; malformed UDP lines and
//! WebSocket messages are counted and ignored; the page and its assets are served from the binary.

// Test helpers outside #[test] functions unwrap as the tests do.
#![allow(clippy::unwrap_used)]

use comzmp_core::model::ControllerParams;
use comzmp_live::hub::HubConfig;
use comzmp_live::server::{LiveSource, Running, ServeOptions, start};
use futures_util::{SinkExt, StreamExt};
use serde_json::Value;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;
use tokio_tungstenite::connect_async;
use tokio_tungstenite::tungstenite::Message;

fn config(params: Option<ControllerParams>) -> HubConfig {
    HubConfig {
        params,
        estimate_guard_s: 0.0,
        ..HubConfig::new("udp")
    }
}

async fn udp_server(params: Option<ControllerParams>) -> Running {
    udp_server_with(params, comzmp_live::server::HEADER_TIMEOUT).await
}

async fn udp_server_with(params: Option<ControllerParams>, header_timeout: Duration) -> Running {
    start(
        ServeOptions {
            header_timeout,
            ..ServeOptions::loopback()
        },
        config(params),
        LiveSource::Udp("127.0.0.1:0".parse().unwrap()),
    )
    .await
    .unwrap()
}

async fn next_json<S>(ws: &mut S, kind: &str) -> Value
where
    S: StreamExt<Item = Result<Message, tokio_tungstenite::tungstenite::Error>> + Unpin,
{
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let m = tokio::time::timeout(left, ws.next())
            .await
            .expect("a message within 5 s")
            .unwrap()
            .unwrap();
        if let Message::Text(t) = m {
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            if v["type"] == kind {
                return v;
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn udp_samples_become_frames_and_junk_is_counted_not_fatal() {
    let server = udp_server(None).await;
    let udp_addr = server.udp_addr.unwrap();
    let (mut ws, _) = connect_async(format!("ws://{}/ws", server.addr))
        .await
        .unwrap();
    let hello = next_json(&mut ws, "hello").await;
    assert_eq!(hello["source"], "udp");
    let tx = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    // 200 good samples (two per datagram), then junk of every kind, then 100 more good ones.
    for i in (0..200).step_by(2) {
        let t = i as f64 * 0.005;
        let text = format!(
            "{t}, 0.01, 1.0, 0.0, 686\n{}, 0.01, 1.0, 0.0, 686\n",
            t + 0.005
        );
        tx.send_to(text.as_bytes(), udp_addr).await.unwrap();
    }
    let junk: [&[u8]; 7] = [
        b"hello world\n",
        b"1.5, nan, 1.0\n",
        b"2.0, 5000.0\n",
        b"0.1, 0.01\n",
        b"# a comment\n\n",
        b"\xff\xfe\x00garbage",
        b"3.0, 0.01, 1.0, 0.0, 686, 7, 8\n",
    ];
    for j in junk {
        tx.send_to(j, udp_addr).await.unwrap();
    }
    for i in 200..300 {
        let t = 1.0 + i as f64 * 0.005;
        tx.send_to(format!("{t} 0.02 1.0 0.0 686").as_bytes(), udp_addr)
            .await
            .unwrap();
    }
    // Junk on the WebSocket too.
    for m in [
        Message::Text("not json".into()),
        Message::Text(r#"{"cmd":"launch"}"#.into()),
        Message::Text(r#"{"cmd":"set_reference","x_m":"left"}"#.into()),
        Message::Binary(vec![0u8, 1, 2].into()),
        Message::Text(r#"{"cmd":"push","direction":1}"#.into()),
        Message::Text(r#"{"cmd":"set_reference","x_m":0.04}"#.into()),
    ] {
        ws.send(m).await.unwrap();
    }
    let deadline = Instant::now() + Duration::from_secs(5);
    let frame = loop {
        let f = next_json(&mut ws, "frame").await;
        if f["stats"]["samples"] == 300 && f["reference_m"] == 0.04 {
            break f;
        }
        assert!(Instant::now() < deadline, "last frame {f}");
    };
    let s = &frame["stats"];
    assert_eq!(s["udp_accepted"], 300);
    assert_eq!(s["udp_malformed"], 3, "{s}"); // words, the invalid UTF-8 line, 7 fields
    assert_eq!(s["udp_non_finite"], 1);
    assert_eq!(s["udp_out_of_range"], 1);
    assert_eq!(s["udp_out_of_order"], 1);
    assert_eq!(s["ws_malformed"], 4);
    assert_eq!(s["ws_ignored"], 1); // a push without the simulator
    assert_eq!(s["ws_commands"], 1);
    assert!((frame["rate_hz"].as_f64().unwrap() - 200.0).abs() < 1e-6);
    let x = frame["state"]["x_m"].as_f64().unwrap();
    // The step from 0.01 to 0.02 m, through the 2nd-order Butterworth (4 % overshoot).
    assert!(x > 0.01 && x < 0.021, "{x}");
    // A message over the size limit is counted and ends only that client's connection.
    let (mut big, _) = connect_async(format!("ws://{}/ws", server.addr))
        .await
        .unwrap();
    let _ = big.send(Message::Text("x".repeat(20_000).into())).await;
    let deadline = Instant::now() + Duration::from_secs(5);
    while server.stats().ws_malformed < 5 || server.stats().clients > 1 {
        assert!(Instant::now() < deadline, "{:?}", server.stats());
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // A client that goes away without a closing handshake is not counted.
    let (gone, _) = connect_async(format!("ws://{}/ws", server.addr))
        .await
        .unwrap();
    while server.stats().clients < 2 {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    drop(gone);
    while server.stats().clients > 1 {
        assert!(Instant::now() < deadline, "{:?}", server.stats());
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(server.stats().ws_malformed, 5);
    let f = next_json(&mut ws, "frame").await;
    assert_eq!(f["stats"]["clients"], 1);
    drop(ws);
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_region_of_given_parameters_is_sent_and_follows_the_reference() {
    let p = ControllerParams {
        omega: 2.74,
        zmp_min_m: -0.20,
        zmp_max_m: 0.18,
        k1: 1.94,
        k2: 0.45,
        reference_m: 0.0,
    };
    let server = udp_server(Some(p)).await;
    let (mut ws, _) = connect_async(format!("ws://{}/ws", server.addr))
        .await
        .unwrap();
    // The first region message may come before the first computation (null).
    let mut r = next_json(&mut ws, "region").await;
    if r["region"].is_null() {
        r = next_json(&mut ws, "region").await;
    }
    assert_eq!(r["region"]["source"], "params");
    assert_eq!(r["region"]["kind"], "bounded");
    let rows = r["region"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 120);
    // The reference (0, 0) is inside: the middle row holds an interval around x = 0.
    let mid = &rows[60];
    assert!(mid[0].as_f64().unwrap().abs() < 0.01);
    assert!(
        mid[1]
            .as_array()
            .unwrap()
            .iter()
            .any(|iv| iv[0].as_f64().unwrap() < 0.0 && iv[1].as_f64().unwrap() > 0.0)
    );
    ws.send(Message::Text(
        r#"{"cmd":"set_reference","x_m":0.05}"#.into(),
    ))
    .await
    .unwrap();
    let r2 = next_json(&mut ws, "region").await;
    assert!((r2["region"]["controller"]["reference_m"].as_f64().unwrap() - 0.05).abs() < 1e-12);
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_views_and_assets_are_embedded() {
    let server = udp_server(None).await;
    for (path, needle) in [
        ("/", "Subject view"),
        ("/subject", "id=\"com\""),
        ("/experimenter", "id=\"phase\""),
        ("/live.js", "WebSocket"),
        ("/live.css", "#com"),
        ("/api/stats", "frames_built"),
    ] {
        let body = http_get(server.addr, path).await;
        assert!(body.starts_with("HTTP/1.1 200"), "{path}: {body}");
        assert!(body.contains(needle), "{path}");
    }
    server.stop().await.unwrap();
}

async fn http_get(addr: std::net::SocketAddr, path: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    s.write_all(format!("GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n").as_bytes())
        .await
        .unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).await.unwrap();
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replay_runs_one_trial_from_its_valid_start_to_its_end() {
    use comzmp_live::line::LiveSample;
    use comzmp_live::source::Recording;
    // 4 s at 200 Hz; valid from 1 s to 3 s.
    let samples: Vec<LiveSample> = (0..800)
        .map(|i| {
            let t = i as f64 / 200.0;
            let x = 0.02 * (2.0 * t).sin();
            LiveSample {
                t_s: t,
                x_m: x,
                z_m: Some(0.95),
                zmp_m: Some(1.9 * x),
                fz_n: Some(686.7),
                fx_n: None,
            }
        })
        .collect();
    let server = start(
        ServeOptions::loopback(),
        config(None),
        LiveSource::Replay {
            recording: Recording {
                name: "synthetic".into(),
                samples,
                valid_start_s: Some(1.0),
                valid_end_s: Some(3.0),
            },
            speed: 20.0,
            looped: false,
        },
    )
    .await
    .unwrap();
    let (mut ws, _) = connect_async(format!("ws://{}/ws", server.addr))
        .await
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    let f = loop {
        let f = next_json(&mut ws, "frame").await;
        if f["stats"]["samples"] == 800 {
            break f;
        }
        assert!(Instant::now() < deadline, "{f}");
    };
    assert_eq!(f["trial"]["number"], 1);
    assert_eq!(f["trial"]["running"], false);
    assert!((f["trial"]["valid_start_s"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    // The estimate took the valid part only: 1 s to 3 s at 200 Hz (one sample either side for the
    // central differences).
    let n = f["state"]["estimate"]["samples"].as_u64().unwrap();
    assert!((399..=402).contains(&n), "{n}");
    assert!(f["trial"]["valid_state"].is_array());
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_websocket_from_another_origin_is_refused_and_the_same_origin_opens() {
    use tokio_tungstenite::tungstenite::client::IntoClientRequest;
    let server = udp_server(None).await;
    let url = format!("ws://{}/ws", server.addr);
    let with_origin = |origin: &str| {
        let mut req = url.as_str().into_client_request().unwrap();
        req.headers_mut().insert("Origin", origin.parse().unwrap());
        req
    };
    // A page from another port of this machine, and one from another site.
    for other in [
        format!("http://127.0.0.1:{}", server.addr.port() + 1),
        "http://evil.example".to_string(),
        "null".to_string(),
    ] {
        let e = connect_async(with_origin(&other)).await.unwrap_err();
        assert!(e.to_string().contains("403"), "{other}: {e}");
    }
    // The live page's own origin opens.
    let (mut ws, _) = connect_async(with_origin(&format!("http://{}", server.addr)))
        .await
        .unwrap();
    next_json(&mut ws, "hello").await;
    let stats: Value = reqwest_like_get(server.addr, "/api/stats").await;
    assert_eq!(stats["ws_refused_origin"], 3, "{stats}");
}

/// GET `path` over a plain TCP connection; the JSON body.
async fn reqwest_like_get(addr: std::net::SocketAddr, path: &str) -> Value {
    let body = try_http_get(addr, path).await.expect("response");
    let at = body.find("\r\n\r\n").expect("header end");
    serde_json::from_str(&body[at + 4..]).unwrap()
}

/// GET `path`: the whole response, or None when the server closes without one within 3 s.
async fn try_http_get(addr: std::net::SocketAddr, path: &str) -> Option<String> {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut s = tokio::net::TcpStream::connect(addr).await.ok()?;
    s.write_all(
        format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .await
    .ok()?;
    let mut out = Vec::new();
    tokio::time::timeout(Duration::from_secs(3), s.read_to_end(&mut out))
        .await
        .ok()?
        .ok()?;
    let text = String::from_utf8_lossy(&out).into_owned();
    text.starts_with("HTTP/1.1 200").then_some(text)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connections_that_trickle_their_header_are_closed_and_new_clients_get_in() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let server = udp_server_with(None, Duration::from_millis(800)).await;
    // More trickling connections than the server holds at once (slowloris): each sends one
    // header byte at a time and never finishes.
    let n = comzmp_live::server::MAX_CONNECTIONS + 64;
    let mut slow = Vec::with_capacity(n);
    for _ in 0..n {
        let mut s = tokio::net::TcpStream::connect(server.addr).await.unwrap();
        s.write_all(b"G").await.unwrap();
        slow.push(s);
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    for s in &mut slow {
        let _ = s.write_all(b"E").await;
    }
    // After the header timeout every trickling connection is closed by the server ...
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let mut closed = 0;
    for s in &mut slow {
        let mut buf = [0u8; 256];
        match tokio::time::timeout(Duration::from_millis(200), s.read(&mut buf)).await {
            Ok(Ok(_)) | Ok(Err(_)) => closed += 1,
            Err(_) => {}
        }
    }
    assert!(
        closed >= comzmp_live::server::MAX_CONNECTIONS,
        "{closed} of {n} closed"
    );
    // ... and a new client gets the page, while the trickling sockets are still open on our side.
    let page = try_http_get(server.addr, "/").await;
    assert!(
        page.is_some_and(|p| p.contains("<html")),
        "no page for a new client"
    );
    drop(slow);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_qtm_stream_at_1_khz_reaches_the_views_through_a_dropped_connection() {
    use comzmp_live::qtm::fake::FakeQtm;
    use comzmp_live::qtm::packet::{ForceSample, Frame, PlateForces};
    let n = 2000;
    let frames = (0..n)
        .map(|k| Frame {
            timestamp_us: k as i64 * 1000,
            frame: k as u32,
            markers: Some(vec![[15.0, 0.0, 1000.0]]),
            bodies: None,
            plates: Some(vec![PlateForces {
                id: 1,
                samples: vec![ForceSample {
                    force_n: [0.0, 0.0, -686.0],
                    moment_n_m: [0.0; 3],
                    point_mm: [5.0, 0.0, 0.0],
                }],
            }]),
            skipped: 0,
        })
        .collect();
    let fake = FakeQtm {
        markers: vec!["COM".into()],
        bodies: vec![],
        frames,
        rate_hz: 1000.0,
        drop_after: Some(800),
        malformed_every: Some(250),
        newest_minor: 20,
    };
    let (server, mut ws) = qtm_server(fake, 1, HubConfig::new("qtm")).await;
    assert_eq!(next_json(&mut ws, "hello").await["source"], "qtm");
    let frame = frame_after_qtm_frames(&mut ws, n, 10).await;
    let s = &frame["stats"];
    assert_eq!(s["samples"], n, "{s}");
    assert_eq!(s["qtm_connections"], 2, "{s}");
    assert_eq!(s["qtm_malformed"], 8, "{s}");
    assert!(
        (frame["rate_hz"].as_f64().unwrap() - 1000.0).abs() < 1e-6,
        "{frame}"
    );
    let x = frame["state"]["x_m"].as_f64().unwrap();
    assert!((x - 0.015).abs() < 1e-4, "{x}");
    drop(ws);
    server.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn five_pushes_streamed_by_qtm_with_the_feet_force_give_omega_within_3_percent() {
    use comzmp_core::protocol::Subject;
    use comzmp_live::qtm::fake::FakeQtm;
    use comzmp_live::qtm::packet::{ForceSample, Frame, PlateForces};
    use comzmp_live::sim::LiveSim;
    // The simulated subject pushed five times, as QTM would stream it: the COM as a marker (mm),
    // the feet on one plate whose COP is the ZMP and whose vertical force is the body's weight.
    let subj = Subject::table_iii();
    let mut sim = LiveSim::new(subj, 200.0, 3);
    let mut events = Vec::new();
    let mut frames = Vec::new();
    for k in 0..5 {
        sim.push(if k % 2 == 0 { 1.5 } else { -1.5 });
        for _ in 0..800 {
            let s = sim.step(&mut events);
            let n = frames.len();
            frames.push(Frame {
                timestamp_us: (s.t_s * 1e6).round() as i64,
                frame: n as u32,
                markers: Some(vec![[
                    (s.x_m * 1e3) as f32,
                    0.0,
                    (s.z_m.unwrap() * 1e3) as f32,
                ]]),
                bodies: None,
                plates: Some(vec![PlateForces {
                    id: 2,
                    samples: vec![ForceSample {
                        force_n: [-s.fx_n.unwrap() as f32, 0.0, -s.fz_n.unwrap() as f32],
                        moment_n_m: [0.0; 3],
                        point_mm: [(s.zmp_m.unwrap() * 1e3) as f32, 0.0, 0.0],
                    }],
                }]),
                skipped: 0,
            });
        }
    }
    let n = frames.len();
    let fake = FakeQtm {
        markers: vec!["COM".into()],
        bodies: vec![],
        frames,
        // Ten times real time.
        rate_hz: 2000.0,
        drop_after: None,
        malformed_every: None,
        newest_minor: 20,
    };
    let (server, mut ws) = qtm_server(
        fake,
        2,
        HubConfig {
            mass_kg: subj.mass_kg,
            ..HubConfig::new("qtm")
        },
    )
    .await;
    next_json(&mut ws, "hello").await;
    ws.send(Message::Text(r#"{"cmd":"mark_valid_start"}"#.into()))
        .await
        .unwrap();
    let frame = frame_after_qtm_frames(&mut ws, n, 20).await;
    let e = &frame["state"]["estimate"];
    let omega = e["omega"].as_f64().unwrap();
    let rel = (omega - subj.omega).abs() / subj.omega;
    assert!(
        e["omega_physical"] == true && rel < 0.03,
        "omega {omega} against {}: {e}",
        subj.omega
    );
    assert!(e["samples_per_mode"][1].as_u64().unwrap() > 100, "{e}");
    drop(ws);
    server.stop().await.unwrap();
}

/// A server fed by `fake` (the COM as marker "COM" along lab x, z up, the feet on plate `foot`)
/// with `cfg`, and a WebSocket client on it.
async fn qtm_server(
    fake: comzmp_live::qtm::fake::FakeQtm,
    foot: u32,
    cfg: HubConfig,
) -> (
    Running,
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>,
) {
    use comzmp_io::session::Axis;
    let (qtm_addr, _) = fake.serve().await.unwrap();
    let server = start(
        ServeOptions::loopback(),
        cfg,
        LiveSource::Qtm(comzmp_live::qtm::client::QtmOptions {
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
            feet: vec![foot],
            min_fz_n: 20.0,
        }),
    )
    .await
    .unwrap();
    let (ws, _) = connect_async(format!("ws://{}/ws", server.addr))
        .await
        .unwrap();
    (server, ws)
}

/// The first frame whose stats count `n` QTM frames, within `seconds`.
async fn frame_after_qtm_frames<S>(ws: &mut S, n: usize, seconds: u64) -> Value
where
    S: StreamExt<Item = Result<Message, tokio_tungstenite::tungstenite::Error>> + Unpin,
{
    let deadline = Instant::now() + Duration::from_secs(seconds);
    loop {
        let f = next_json(ws, "frame").await;
        if f["stats"]["qtm_frames"] == n {
            return f;
        }
        assert!(Instant::now() < deadline, "last frame {f}");
    }
}
