//! A stand-in QTM real-time server for trying `comzmp live --source qtm:` without a Qualisys
//! system (and for the browser test): the simulated subject (paper Table III) at 1 kHz, pushed
//! every 3 s to alternate sides, streamed as a `CentreOfMass` marker and one foot plate (id 1: the
//! body's weight at the ZMP), lab x lateral and z up.
//!
//! `cargo run --release -p comzmp-live --example fake_qtm -- [SECONDS]` prints
//! `fake QTM on 127.0.0.1:PORT (subject mass M kg)` and serves until SECONDS (default 120) of
//! frames are sent. A session for it: `[subject] mass_kg = M`, `[lab] lateral_axis = "x"`,
//! `[com] source = "point"`, `point = "CentreOfMass"`, `[plates] feet = [1]`, no trials needed.

use comzmp_core::protocol::Subject;
use comzmp_live::qtm::fake::FakeQtm;
use comzmp_live::qtm::packet::{ForceSample, Frame, PlateForces};
use comzmp_live::sim::LiveSim;
use std::io::Write;

fn main() -> std::io::Result<()> {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(120.0);
    let rate_hz = 1000.0;
    let subject = Subject::table_iii();
    let mut sim = LiveSim::new(subject, rate_hz, 1);
    let mut events = Vec::new();
    let n = (seconds * rate_hz) as usize;
    let mut frames = Vec::with_capacity(n);
    for k in 0..n {
        if k % 3000 == 1000 {
            sim.push(if (k / 3000) % 2 == 0 { 1.5 } else { -1.5 });
        }
        let s = sim.step(&mut events);
        events.clear();
        let mm = |v: Option<f64>| (v.unwrap_or(f64::NAN) * 1e3) as f32;
        frames.push(Frame {
            timestamp_us: (s.t_s * 1e6).round() as i64,
            frame: k as u32,
            markers: Some(vec![[mm(Some(s.x_m)), 0.0, mm(s.z_m)]]),
            bodies: None,
            plates: Some(vec![PlateForces {
                id: 1,
                samples: vec![ForceSample {
                    force_n: [
                        -(s.fx_n.unwrap_or(0.0) as f32),
                        0.0,
                        -(s.fz_n.unwrap_or(0.0) as f32),
                    ],
                    moment_n_m: [0.0; 3],
                    point_mm: [mm(s.zmp_m), 0.0, 0.0],
                }],
            }]),
            skipped: 0,
        });
    }
    let fake = FakeQtm {
        markers: vec!["CentreOfMass".into()],
        bodies: vec![],
        frames,
        rate_hz,
        drop_after: None,
        malformed_every: None,
        newest_minor: 20,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let (addr, sent) = fake.serve().await?;
        println!("fake QTM on {addr} (subject mass {} kg)", subject.mass_kg);
        std::io::stdout().flush()?;
        while sent.load(std::sync::atomic::Ordering::SeqCst) < n {
            tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        }
        Ok(())
    })
}
