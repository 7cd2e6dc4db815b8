//! `comzmp batch` on the real binary: simulated sessions, a session of a force-plate text export
//! and a broken manifest give one table; a rerun skips the finished sessions, --force redoes them.

mod common;
use common::*;
use std::path::Path;

/// A quiet-standing text export of an inverted pendulum (COM height 0.88 m, 60 kg): the COP leads
/// the COM by -xdd/w^2, the ground reaction is m xdd horizontally and m g vertically.
fn quiet_text(path: &Path) {
    let (m, l, g, fs) = (60.0, 0.88, 9.8, 100.0);
    let w2 = g / l;
    let mut s = String::from("time\tcopml[m]\tcopap[m]\tfml[N]\tfap[N]\tfz[N]\n");
    for i in 0..3000 {
        let t = i as f64 / fs;
        let (a1, f1, a2, f2) = (0.004, 0.35, 0.002, 0.9);
        let x = a1 * (2.0 * std::f64::consts::PI * f1 * t).sin()
            + a2 * (2.0 * std::f64::consts::PI * f2 * t).sin();
        let xdd = -a1
            * (2.0 * std::f64::consts::PI * f1).powi(2)
            * (2.0 * std::f64::consts::PI * f1 * t).sin()
            - a2 * (2.0 * std::f64::consts::PI * f2).powi(2)
                * (2.0 * std::f64::consts::PI * f2 * t).sin();
        let y = 0.006 * (2.0 * std::f64::consts::PI * 0.25 * t).cos();
        let ydd = -0.006
            * (2.0 * std::f64::consts::PI * 0.25).powi(2)
            * (2.0 * std::f64::consts::PI * 0.25 * t).cos();
        s.push_str(&format!(
            "{t}\t{}\t{}\t{}\t{}\t{}\n",
            x - xdd / w2,
            0.05 + y - ydd / w2,
            m * xdd,
            m * ydd,
            m * g
        ));
    }
    std::fs::write(path, s).expect("write");
}

#[test]
fn a_batch_of_simulated_and_text_sessions_gives_one_table() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let mut manifests = Vec::new();
    for seed in 1..=3 {
        let sim = d.join(format!("sim{seed}"));
        run(&[
            "simulate",
            "--out",
            sim.to_str().expect("path"),
            "--seed",
            &seed.to_string(),
            "--trials-per-type",
            "2",
        ]);
        manifests.push(sim.join("session.toml"));
    }
    quiet_text(&d.join("quiet.txt"));
    let text = d.join("quiet.toml");
    std::fs::write(
        &text,
        "[subject]\nid = \"Q01\"\nmass_kg = 60\nheight_m = 1.6\n\n[text]\ncop = [\"copml\", \"copap\"]\nforce = [\"fml\", \"fap\", \"fz\"]\nforce_on = \"subject\"\n\n[[trial]]\nfile = \"quiet.txt\"\nmotion = \"quiet\"\ncondition = \"eyes open\"\n",
    )
    .expect("manifest");
    let broken = d.join("broken.toml");
    std::fs::write(&broken, "[subject]\nmass_kg = \"heavy\"\n").expect("manifest");
    manifests.insert(1, broken);
    manifests.push(text);
    let out = d.join("out");
    let mut args: Vec<String> = vec!["batch".into()];
    args.extend(manifests.iter().map(|m| m.display().to_string()));
    args.extend(["--out", out.to_str().expect("path"), "--bootstrap", "20"].map(String::from));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, err) = run_status(&args);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("skipped") && err.contains("broken.toml"),
        "{err}"
    );
    assert!(err.contains("4 sessions done"), "{err}");
    let rows = csv(&out.join("batch.csv"));
    let subjects: std::collections::BTreeSet<&str> =
        rows.iter().map(|r| r["subject"].as_str()).collect();
    assert_eq!(
        subjects.into_iter().collect::<Vec<_>>(),
        ["Q01", "sim1", "sim2", "sim3"]
    );
    // Each simulated session: 7 parameters per condition, two conditions.
    for s in ["sim1", "sim2", "sim3"] {
        let n = rows.iter().filter(|r| r["subject"] == s).count();
        assert_eq!(n, 14, "{s}");
    }
    // The text session: its parameters (the limits never reached) and its sway measures, the
    // COM's included.
    let q: Vec<_> = rows.iter().filter(|r| r["subject"] == "Q01").collect();
    assert!(
        q.iter()
            .any(|r| r["quantity"] == "zmp_max_m" && r["status"] == "not_identifiable")
    );
    let rms = q
        .iter()
        .find(|r| r["quantity"] == "rms_ml_m")
        .expect("rms_ml_m");
    assert_eq!(rms["trial"], "quiet.txt");
    assert_eq!(rms["condition"], "eyes open");
    assert!(q.iter().any(|r| r["quantity"] == "com_rms_ml_m"));
    // The pendulum's COM sways less than its COP.
    let get = |k: &str| -> f64 {
        q.iter().find(|r| r["quantity"] == k).expect(k)["value"]
            .parse()
            .expect("number")
    };
    assert!(get("com_rms_ml_m") < get("rms_ml_m"));
    let failures = std::fs::read_to_string(out.join("failures.txt")).expect("failures");
    assert_eq!(failures.lines().count(), 1, "{failures}");
    // A rerun skips the four, and the table is the same.
    let before = std::fs::read_to_string(out.join("batch.csv")).expect("table");
    let (code, err) = run_status(&args);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("0 sessions done, 4 already finished, 1 failed"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("batch.csv")).expect("table"),
        before
    );
    // --force redoes them (the same numbers: the bootstrap is seeded).
    let mut forced = args.clone();
    forced.push("--force");
    let (code, err) = run_status(&forced);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("4 sessions done"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("batch.csv")).expect("table"),
        before
    );
    // A changed manifest is no longer finished.
    let m = &manifests[0];
    let t = std::fs::read_to_string(m).expect("manifest");
    let changed = t.replace("cutoff_hz = 2.0", "cutoff_hz = 2.5");
    assert_ne!(changed, t);
    std::fs::write(m, changed).expect("manifest");
    let (_, err) = run_status(&args);
    assert!(err.contains("1 sessions done, 3 already finished"), "{err}");
}
