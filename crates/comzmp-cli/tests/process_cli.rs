//! `comzmp process` on simulated sessions, against the simulator's truth.

use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

fn run(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(args)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn valid_starts_and_states_match_the_truth() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    let out = dir.path().join("out");
    let s = sim.display().to_string();
    run(&[
        "simulate",
        "--out",
        &s,
        "--trials-per-type",
        "8",
        "--seed",
        "3",
    ]);
    run(&[
        "process",
        &sim.join("session.toml").display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("truth.json")).expect("truth"))
            .expect("json");
    let by_file: HashMap<String, &Value> = truth["trials"]
        .as_array()
        .expect("trials")
        .iter()
        .map(|t| (t["file"].as_str().expect("file").to_string(), t))
        .collect();
    let summary = csv(&out.join("summary.csv"));
    assert_eq!(summary.len(), 64);
    // Valid start within 50 ms of the release on (d)/(e) trials.
    let mut errs = Vec::new();
    for r in &summary {
        if r["motion"] == "d" || r["motion"] == "e" {
            let t = by_file[&r["file"]];
            let got: f64 = r["valid_start_s"].parse().expect("number");
            errs.push(got - t["release_s"].as_f64().expect("release"));
        }
    }
    let within = errs.iter().filter(|e| e.abs() <= 0.05).count();
    eprintln!(
        "valid start: {within} of {} within 50 ms; errors (s): {errs:?}",
        errs.len()
    );
    assert!(within as f64 >= 0.95 * errs.len() as f64);
    // States after the valid start against the true loci (relative to the trial's reference).
    let loci = csv(&sim.join("truth_loci.csv"));
    let mut per_trial: HashMap<String, Vec<(f64, f64)>> = HashMap::new();
    for l in &loci {
        per_trial
            .entry(l["trial"].clone())
            .or_default()
            .push((l["x"].parse().expect("x"), l["xd"].parse().expect("xd")));
    }
    let (mut sx, mut sxd, mut n) = (0.0, 0.0, 0usize);
    for r in &summary {
        let t = by_file[&r["file"]];
        let release = t["release_s"].as_f64().expect("release");
        let reference = t["reference_m"].as_f64().expect("reference");
        let rows = csv(&out.join(&r["output"]));
        let rate = 1.0 / rows[1]["time_s"].parse::<f64>().expect("dt");
        for (k, (x, xd)) in per_trial[&r["file"]].iter().enumerate() {
            let time = release + 0.01 * k as f64;
            // After a 0.1 s guard, and not within 0.5 s of the recording's end (the filter's edge).
            let i = (time * rate).round() as usize;
            if k < 10 || i + (0.5 * rate) as usize >= rows.len() {
                continue;
            }
            let px: f64 = rows[i]["x_m"].parse().expect("x");
            let pxd: f64 = rows[i]["xd_m_s"].parse().expect("xd");
            sx += (px - reference - x).powi(2);
            sxd += (pxd - xd).powi(2);
            n += 1;
        }
    }
    let (rx, rxd) = ((sx / n as f64).sqrt(), (sxd / n as f64).sqrt());
    eprintln!(
        "RMS after the valid start over {n} samples: x {:.2} mm, xd {:.2} mm/s",
        rx * 1e3,
        rxd * 1e3
    );
    // Targets of the processing issue: x < 1 mm, xd < 5 mm/s.
    assert!(rx < 0.001 && rxd < 0.005, "x {rx} m, xd {rxd} m/s");
}
