//! The client against the fake server: frames at 1 kHz, malformed packets, a dropped connection.

use super::client::{QtmOptions, QtmStats, run};
use super::fake::FakeQtm;
use super::packet::{ForceSample, Frame, PlateForces};
use crate::line::LiveSample;
use comzmp_io::session::Axis;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Frame `k` at 1 kHz: the COM marker swaying along lab y (mm), feet plates 1 and 2 with their
/// COPs 0.1 m either side and loads that shift with the sway; plate 3 (the assist) loaded far
/// away, which the ZMP must ignore.
fn frame(k: usize) -> Frame {
    let t = k as f64 * 1e-3;
    let y = 20.0 * (2.0 * t).sin();
    let left = 350.0 + 3.0 * y;
    let right = 350.0 - 3.0 * y;
    let plate = |id, fz: f64, cop_y: f64| PlateForces {
        id,
        samples: vec![
            ForceSample {
                force_n: [0.0, 1.0, -fz as f32],
                moment_n_m: [0.0; 3],
                point_mm: [300.0, cop_y as f32, 0.0],
            };
            2
        ],
    };
    Frame {
        timestamp_us: (k as i64) * 1000,
        frame: k as u32,
        markers: Some(vec![[0.0, 0.0, 0.0], [5.0, y as f32, 1000.0]]),
        bodies: None,
        plates: Some(vec![
            plate(1, left, 100.0),
            plate(2, right, -100.0),
            plate(3, 500.0, 900.0),
        ]),
        skipped: 0,
    }
}

/// The stand-in server for frames of [`frame`]'s markers ("LASI", "CentreOfMass").
fn fake_of(frames: Vec<Frame>, rate_hz: f64) -> FakeQtm {
    FakeQtm {
        markers: vec!["LASI".into(), "CentreOfMass".into()],
        bodies: vec![],
        frames,
        rate_hz,
        drop_after: None,
        malformed_every: None,
        newest_minor: 20,
    }
}

/// The client's options for [`frame`]'s stream at `addr`: the COM marker along lab -y, z up, the
/// feet on plates 1 and 2.
fn com_options(addr: std::net::SocketAddr) -> QtmOptions {
    QtmOptions {
        addr: addr.to_string(),
        com: "CentreOfMass".into(),
        lateral: Axis {
            index: 1,
            sign: -1.0,
        },
        vertical: Axis {
            index: 2,
            sign: 1.0,
        },
        feet: vec![1, 2],
        min_fz_n: 20.0,
    }
}

/// Run the client on `opts` until it has `n` samples (at most 5 s) and stop it: the samples and
/// the counters.
async fn stream_until(opts: QtmOptions, n: usize) -> (Vec<LiveSample>, QtmStats) {
    let got: Arc<Mutex<Vec<LiveSample>>> = Arc::default();
    let stats: Arc<Mutex<QtmStats>> = Arc::default();
    let (stop, shutdown) = tokio::sync::watch::channel(false);
    let sink = {
        let got = got.clone();
        Box::new(move |s: LiveSample| got.lock().unwrap().push(s))
    };
    let client = tokio::spawn(run(
        opts,
        sink,
        stats.clone(),
        shutdown,
        Duration::from_millis(50),
    ));
    for _ in 0..100 {
        tokio::time::sleep(Duration::from_millis(50)).await;
        if got.lock().unwrap().len() >= n {
            break;
        }
    }
    stop.send(true).unwrap();
    assert_eq!(client.await.unwrap(), Ok(()));
    let got = got.lock().unwrap().clone();
    let st = stats.lock().unwrap().clone();
    (got, st)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_at_1_khz_arrive_once_through_malformed_packets_and_a_dropped_connection() {
    let n = 1500;
    let fake = FakeQtm {
        drop_after: Some(500),
        malformed_every: Some(100),
        ..fake_of((0..n).map(frame).collect(), 1000.0)
    };
    let (addr, _) = fake.serve().await.unwrap();
    let opts = com_options(addr);
    let (got, st) = stream_until(opts, n).await;
    assert_eq!(got.len(), n, "{st:?}");
    assert_eq!(st.connections, 2, "{st:?}");
    assert_eq!(st.malformed, 15, "{st:?}");
    for (k, s) in got.iter().enumerate() {
        let f = frame(k);
        let y = f64::from(f.markers.as_ref().unwrap()[1][1]);
        assert!((s.t_s - k as f64 * 1e-3).abs() < 1e-12);
        assert!((s.x_m + y * 1e-3).abs() < 1e-12, "{k}: {s:?}");
        assert!((s.z_m.unwrap() - 1.0).abs() < 1e-9);
        // Net COP of the feet along -y: (Fl * 0.1 - Fr * 0.1) / (Fl + Fr), negated.
        let y_exact = 20.0 * (2.0 * k as f64 * 1e-3).sin();
        let (l, r) = (350.0 + 3.0 * y_exact, 350.0 - 3.0 * y_exact);
        let (l, r) = (f64::from(l as f32), f64::from(r as f32));
        let want = -(l * 0.1 - r * 0.1) / (l + r);
        assert!(
            (s.zmp_m.unwrap() - want).abs() < 1e-9,
            "{k}: {s:?} against {want}"
        );
        assert!((s.fz_n.unwrap() - (l + r)).abs() < 1e-6);
        // The plates give the force on them (Fz down) of 1 N along +y per sample: the reaction
        // on the subject is -1 N along y per sample, +1 N along the lateral -y, 2 N from both feet.
        assert!((s.fx_n.unwrap() - 2.0).abs() < 1e-9, "{k}: {s:?}");
    }
}

#[tokio::test]
async fn a_com_name_qtm_does_not_stream_ends_the_client_with_the_names_it_has() {
    let fake = FakeQtm {
        markers: vec!["LASI".into()],
        bodies: vec!["Pelvis".into()],
        frames: vec![frame(0)],
        rate_hz: 100.0,
        drop_after: None,
        malformed_every: None,
        newest_minor: 20,
    };
    let (addr, _) = fake.serve().await.unwrap();
    let opts = QtmOptions {
        addr: addr.to_string(),
        com: "COM".into(),
        lateral: Axis {
            index: 0,
            sign: 1.0,
        },
        vertical: Axis {
            index: 2,
            sign: 1.0,
        },
        feet: vec![],
        min_fz_n: 20.0,
    };
    let (_stop, shutdown) = tokio::sync::watch::channel(false);
    let e = run(
        opts,
        Box::new(|_| {}),
        Arc::default(),
        shutdown,
        Duration::from_millis(10),
    )
    .await
    .unwrap_err();
    assert!(e.contains("LASI") && e.contains("Pelvis"), "{e}");
}

#[tokio::test]
async fn the_client_agrees_on_the_newest_version_the_server_accepts_and_stops_below_1_12() {
    let fake = |newest_minor| FakeQtm {
        newest_minor,
        ..fake_of((0..50).map(frame).collect(), 1000.0)
    };
    let (addr, _) = fake(17).serve().await.unwrap();
    let (got, st) = stream_until(com_options(addr), 50).await;
    assert_eq!(got.len(), 50);
    assert_eq!(st.version, "1.17");
    let (addr, _) = fake(5).serve().await.unwrap();
    let (_stop, shutdown) = tokio::sync::watch::channel(false);
    let e = run(
        com_options(addr),
        Box::new(|_| {}),
        Arc::default(),
        shutdown,
        Duration::from_millis(10),
    )
    .await
    .unwrap_err();
    assert!(e.contains("1.12"), "{e}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cop_far_from_the_com_is_flagged_not_shown_as_the_zmp_silently() {
    // The plates' COP in their own frames (about 0) while the COM stands 0.4 m away in the lab.
    let far = |k| {
        let mut f = frame(k);
        if let Some(m) = f.markers.as_mut() {
            m[1][1] += 400.0;
        }
        f
    };
    for (frames, flagged) in [
        ((0..1200).map(far).collect::<Vec<_>>(), true),
        ((0..1200).map(frame).collect(), false),
    ] {
        let n = frames.len();
        let fake = fake_of(frames, 2000.0);
        let (addr, _) = fake.serve().await.unwrap();
        let opts = com_options(addr);
        let (got, st) = stream_until(opts, n).await;
        assert_eq!(got.len(), n);
        assert_eq!(st.frame_warning.is_some(), flagged, "{st:?}");
        if flagged {
            assert!(st.frame_warning.unwrap().starts_with("zmp_far_from_com"));
        }
    }
}
