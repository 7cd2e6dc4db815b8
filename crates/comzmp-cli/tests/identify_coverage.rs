//! Coverage of the bootstrap intervals over 50 simulated paper sessions (both truths, no effects):
//! the share of the 600 parameter intervals (omega, both limits, k1, k2, reference; two conditions)
//! that contain the truth must be at least 90 % for each parameter, with a mean width under twice
//! the parameter's accuracy target. About a minute on 2 cores: its own target, run by
//! `.ci/run` with `cargo test --release -p comzmp-cli --test identify_coverage`.

mod common;
use common::*;
use serde_json::Value;

#[test]
fn bootstrap_intervals_cover_the_truth_90_percent_per_parameter_over_50_seeds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let keys = ["omega", "zmp_min_m", "zmp_max_m", "k1", "k2", "reference_m"];
    let mut hits = [0usize; 6];
    let mut widths = [0.0f64; 6];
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
                // Width relative to the accuracy targets (omega 1 %, limits 3 mm, gains 3 %).
                let target = match *key {
                    "omega" => 0.01 * t.abs(),
                    "k1" | "k2" => 0.03 * t.abs(),
                    _ => 0.003,
                };
                widths[k] += (hi - lo) / target;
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
    // Every parameter covered at least 90 % (the intervals include a systematic allowance, so
    // they may cover more than their nominal 95 %), and no interval so wide that coverage is free:
    // the mean width stays under twice the accuracy target.
    for (k, key) in keys.iter().enumerate() {
        let w = widths[k] / total as f64;
        eprintln!("{key}: mean width {w:.2} of its accuracy target");
        assert!(hits[k] * 10 >= total * 9, "{key}: {} of {total}", hits[k]);
        assert!(w < 2.0, "{key}: mean width {w:.2} of the accuracy target");
    }
    assert!(share >= 0.90, "coverage {share}");
}
