//! Coverage of the bootstrap intervals over 50 simulated paper sessions (both truths, no effects):
//! the share of the 600 parameter intervals (omega, both limits, k1, k2, reference; two conditions)
//! that contain the truth must lie in 90 to 99 %. About a minute on 2 cores: its own target, run by
//! `.ci/run` with `cargo test --release -p comzmp-cli --test identify_coverage`.

use serde_json::Value;
use std::process::Command;

fn run(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(args)
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn bootstrap_intervals_cover_the_truth_90_to_99_percent_over_50_seeds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let keys = ["omega", "zmp_min_m", "zmp_max_m", "k1", "k2", "reference_m"];
    let mut hits = [0usize; 6];
    let mut total = 0usize;
    for seed in 1..=50u64 {
        let sim = dir.path().join(format!("s{seed}"));
        let d = sim.display().to_string();
        let s = seed.to_string();
        run(&["simulate", "--out", &d, "--seed", &s]);
        let r: Value = serde_json::from_str(&run(&[
            "identify",
            &sim.join("session.toml").display().to_string(),
            "--bootstrap",
            "200",
            "--seed",
            &s,
            "--json",
            "--no-loto",
        ]))
        .expect("json");
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(sim.join("truth.json")).expect("truth"))
                .expect("json");
        for (label, c) in r["conditions"].as_object().expect("conditions") {
            for (k, key) in keys.iter().enumerate() {
                let t = truth["conditions"][label][*key].as_f64().expect("truth");
                let ci = c[*key]["ci95"].as_array().expect("ci95");
                let (lo, hi) = (ci[0].as_f64().expect("lo"), ci[1].as_f64().expect("hi"));
                if lo <= t && t <= hi {
                    hits[k] += 1;
                }
            }
            total += 1;
        }
        std::fs::remove_dir_all(&sim).expect("clean");
    }
    let all: usize = hits.iter().sum();
    let share = all as f64 / (total * keys.len()) as f64;
    for (k, key) in keys.iter().enumerate() {
        eprintln!("{key}: {} of {total}", hits[k]);
    }
    eprintln!(
        "coverage {all} of {} = {:.1} %",
        total * keys.len(),
        100.0 * share
    );
    assert!((0.90..=0.99).contains(&share), "coverage {share}");
}
