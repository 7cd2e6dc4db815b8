//! `comzmp live --record DIR` as a user runs it: 30 s of the simulated subject pushed every 3 s
//! (the default pushes, and pushes strong enough to saturate the ZMP), recorded, then `comzmp run
//! DIR/session.toml` against the simulator's controller; and a server killed mid-session leaves
//! every finished trial complete.

mod common;
use common::*;
use comzmp_io::c3d::read_c3d;
use comzmp_io::pipeline::Results;
use comzmp_io::session::Session;
use std::path::Path;
use std::time::{Duration, Instant};

/// The tolerances of the identification matrix (docs/identification.md): omega 1 %, the gains 3 %,
/// the limits and the reference 3 mm.
fn tolerance(key: &str) -> (f64, bool) {
    match key {
        "omega" => (0.01, true),
        "k1" | "k2" => (0.03, true),
        _ => (0.003, false),
    }
}

/// Every listed trial's C3D file reads, with the COM, both foot plates and its events; its
/// estimate file parses. Returns the number of trials listed.
fn check_recording(dir: &Path) -> usize {
    let session = Session::from_path(&dir.join("session.toml")).expect("session.toml parses");
    for t in &session.trials {
        let bytes = std::fs::read(&t.file).expect("the listed C3D file exists");
        let c = read_c3d(&bytes, &t.file_text).expect("the C3D file reads");
        assert!(c.points.find("CentreOfMass").is_some(), "{}", t.file_text);
        assert_eq!(comzmp_io::forceplate::plate_count(&c), 2, "{}", t.file_text);
        let labels: Vec<&str> = c.events.iter().map(|e| e.label.as_str()).collect();
        assert_eq!(
            labels,
            ["Trial start", "Valid start", "Trial stop"],
            "{}",
            t.file_text
        );
        let est = t.file.with_file_name(format!(
            "{}_estimate.json",
            t.file.file_stem().expect("a stem").to_string_lossy()
        ));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(est).expect("estimate file"))
                .expect("estimate JSON");
        assert_eq!(v["trial"]["analysable"], true);
        assert!(v["estimate"]["omega"].as_f64().is_some(), "{v}");
    }
    session.trials.len()
}

/// Record 30 s of the simulated subject pushed every 3 s with `push_m_s2` into `dir/rec`, run
/// `comzmp run` on it; each parameter's value, status and error against the simulator's controller.
fn record_and_identify(dir: &Path, push_m_s2: &str) -> Vec<(&'static str, f64, String, f64, f64)> {
    let rec = dir.join("rec");
    let rec_s = rec.display().to_string();
    run(&[
        "live",
        "--source",
        "sim",
        "--push-every-s",
        "3",
        "--push-m-s2",
        push_m_s2,
        "--record",
        &rec_s,
        "--bind",
        "127.0.0.1:0",
        "--duration-s",
        "30",
    ]);
    let listed = check_recording(&rec);
    // Pushes at 3, 6, ..., 27 s: nine trials from their releases, the last one to the stop.
    assert!(listed >= 9, "{listed} trials listed");
    let run_dir = dir.join("run");
    run(&[
        "run",
        &rec.join("session.toml").display().to_string(),
        "--out",
        &run_dir.display().to_string(),
        "--bootstrap",
        "100",
    ]);
    let truth: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(rec.join("sim_subject.json")).expect("sim_subject.json"),
    )
    .expect("truth");
    let results = Results::read(&run_dir.join("results.json")).expect("results.json");
    let c = results.conditions.get("live").expect("condition live");
    let reference = truth["controller"]["reference_m"]
        .as_f64()
        .expect("the reference");
    let mut rows = Vec::new();
    for (key, p) in [
        ("omega", &c.omega),
        ("k1", &c.k1),
        ("k2", &c.k2),
        ("reference_m", &c.reference_m),
        ("zmp_min_m", &c.zmp_min_m),
        ("zmp_max_m", &c.zmp_max_m),
    ] {
        // results.json gives the limits relative to the reference.
        let mut want = truth["controller"][key].as_f64().expect("a true value");
        if key.starts_with("zmp_") {
            want -= reference;
        }
        let (tol, relative) = tolerance(key);
        let err = if relative {
            (p.value - want).abs() / want.abs()
        } else {
            (p.value - want).abs()
        };
        // No confident wrong answer: an identified parameter's interval holds the truth.
        if p.status == "identified"
            && let Some([lo, hi]) = p.ci95
        {
            assert!(
                lo <= want && want <= hi,
                "confident-wrong {key}: {} [{lo}, {hi}] against {want}",
                p.value
            );
        }
        rows.push((key, p.value, p.status.clone(), want, err / tol));
    }
    // A recording folder is never written into twice.
    fails_with(
        &["live", "--source", "sim", "--record", &rec_s],
        "the folder is not empty",
    );
    rows
}

#[test]
fn thirty_seconds_of_recorded_pushes_are_identified_offline_as_the_simulator_has_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (default, strong) = (dir.path().join("default"), dir.path().join("strong"));
    // Both recordings at once (each runs 30 s of real time).
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(|| record_and_identify(&default, "1.5"));
        let b = s.spawn(|| record_and_identify(&strong, "2.5"));
        (
            a.join().expect("default pushes"),
            b.join().expect("strong pushes"),
        )
    });
    let show = |rows: &[(&str, f64, String, f64, f64)]| {
        rows.iter()
            .map(|r| {
                format!(
                    "{}: {} ({}) against {}, error {:.2} of the tolerance",
                    r.0, r.1, r.2, r.3, r.4
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    eprintln!(
        "pushes of 1.5 m/s^2:\n{}\npushes of 2.5 m/s^2:\n{}",
        show(&a),
        show(&b)
    );
    for (key, _, status, _, rel_err) in &a {
        if key.starts_with("zmp_") {
            // These pushes never bring the ZMP to the support's edges: the limits are flagged.
            assert!(
                status == "not_identifiable" || *rel_err <= 1.0,
                "{}",
                show(&a)
            );
        } else {
            assert!(*rel_err <= 1.0, "{key}:\n{}", show(&a));
        }
    }
    assert_eq!(a[0].2, "identified", "omega:\n{}", show(&a));
    // Pushes that saturate the ZMP: every parameter within its tolerance, the limits identified.
    for (key, _, status, _, rel_err) in &b {
        assert!(*rel_err <= 1.0, "{key}:\n{}", show(&b));
        if key.starts_with("zmp_") || *key == "omega" {
            assert_eq!(status, "identified", "{key}:\n{}", show(&b));
        }
    }
}

#[test]
fn a_killed_server_leaves_every_finished_trial_complete() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rec = dir.path().join("rec");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args([
            "live",
            "--source",
            "sim",
            "--push-every-s",
            "1",
            "--record",
            &rec.display().to_string(),
            "--bind",
            "127.0.0.1:0",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn comzmp live");
    let started = Instant::now();
    let listed = |p: &Path| {
        std::fs::read_to_string(p.join("session.toml"))
            .map(|t| t.matches("[[trial]]").count())
            .unwrap_or(0)
    };
    while listed(&rec) < 3 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no three trials recorded in 60 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    child.kill().expect("kill");
    let _ = child.wait();
    assert!(check_recording(&rec) >= 3);
    // What was recorded is analysed as it is.
    run(&[
        "process",
        &rec.join("session.toml").display().to_string(),
        "--out",
        &dir.path().join("processed").display().to_string(),
    ]);
}
