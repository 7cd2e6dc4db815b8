//! `comzmp identify` on simulated sessions written as C3D files, against the simulator's truth.

mod common;
use common::*;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn simulate(dir: &Path, seed: u64, extra: &[&str]) -> Value {
    let d = dir.display().to_string();
    let s = seed.to_string();
    let mut args = vec!["simulate", "--out", &d, "--seed", &s];
    args.extend_from_slice(extra);
    run(&args);
    serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).expect("truth"))
        .expect("json")
}

fn identify(dir: &Path, extra: &[&str]) -> Value {
    let m = dir.join("session.toml").display().to_string();
    let mut args = vec!["identify", &m, "--json"];
    args.extend_from_slice(extra);
    serde_json::from_str(&run(&args)).expect("json")
}

fn v(c: &Value, k: &str) -> f64 {
    c[k]["value"].as_f64().unwrap_or_else(|| panic!("{k}: {c}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The identification issue's accuracy on clean sessions (both truths, two seeds), and the JSON
/// schema: every parameter as {value, ci95}, poles, counts and residuals.
#[test]
fn structured_recovers_both_truths_within_the_promised_accuracy() {
    let dir = tempfile::tempdir().expect("tempdir");
    for seed in [3u64, 4] {
        let sim = dir.path().join(format!("s{seed}"));
        let truth = simulate(&sim, seed, &[]);
        let r = identify(&sim, &["--bootstrap", "50", "--seed", "2"]);
        let conds = r["conditions"].as_object().expect("conditions");
        assert_eq!(conds.len(), 2);
        for (label, c) in conds {
            let t = &truth["conditions"][label];
            let f = |k: &str| t[k].as_f64().expect("truth");
            eprintln!(
                "seed {seed} {label}: omega {:.4} ({}), zmin {:.5} ({}), zmax {:.5} ({}), k1 {:.4} ({}), k2 {:.4} ({})",
                v(c, "omega"),
                f("omega"),
                v(c, "zmp_min_m"),
                f("zmp_min_m"),
                v(c, "zmp_max_m"),
                f("zmp_max_m"),
                v(c, "k1"),
                f("k1"),
                v(c, "k2"),
                f("k2")
            );
            assert!(rel(v(c, "omega"), f("omega")) < 0.005);
            assert!((v(c, "zmp_min_m") - f("zmp_min_m")).abs() < 0.001);
            assert!((v(c, "zmp_max_m") - f("zmp_max_m")).abs() < 0.001);
            assert!(rel(v(c, "k1"), f("k1")) < 0.01);
            assert!(rel(v(c, "k2"), f("k2")) < 0.01);
            for k in ["omega", "zmp_min_m", "zmp_max_m", "k1", "k2", "reference_m"] {
                let ci = c[k]["ci95"].as_array().expect("ci95");
                let (lo, hi) = (ci[0].as_f64().expect("lo"), ci[1].as_f64().expect("hi"));
                assert!(lo <= v(c, k) && v(c, k) <= hi, "{k}: {lo} {hi}");
            }
            assert!(c["q1"]["re"].is_number() && c["q2"]["im"].is_number());
            assert_eq!(c["n_trials"], 64);
            assert!(c["n_samples"].as_u64().expect("n") > 10_000);
            let res = &c["residuals"];
            assert!(res["rms_zmp_mm"].as_f64().expect("zmp") < 5.0);
            assert!(res["loto_rms_zmp_mm"].as_f64().expect("loto") < 5.0);
            assert!(res["one_minus_r2"].as_f64().expect("r2") < 0.01);
            assert_eq!(c["region"]["kind"], "bounded");
            assert_eq!(c["bootstrap"]["replicates"], 50);
        }
    }
}

/// P3 (1 cm reference spread): robust and the default (structured, one reference per trial) keep
/// the gains within 2 %. P1: the
/// fitted omega is biased, the physical one is not.
#[test]
fn robust_handles_reference_spread_and_physical_omega_handles_process_noise() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p3 = dir.path().join("p3");
    let truth = simulate(&p3, 5, &["--effects", "p3"]);
    let st = identify(&p3, &["--bootstrap", "0", "--no-loto"]);
    let rb = identify(
        &p3,
        &["--bootstrap", "0", "--no-loto", "--method", "robust"],
    );
    for (label, c) in rb["conditions"].as_object().expect("conditions") {
        let t = &truth["conditions"][label];
        let (k1, k2) = (t["k1"].as_f64().expect("k1"), t["k2"].as_f64().expect("k2"));
        let s = &st["conditions"][label];
        eprintln!(
            "P3 {label}: robust k1 {:.4} k2 {:.4} (delay {}), structured k1 {:.4} ({:+.1} %) k2 {:.4} ({:+.1} %); truth {k1} {k2}",
            v(c, "k1"),
            v(c, "k2"),
            v(c, "delay_s"),
            v(s, "k1"),
            100.0 * (v(s, "k1") / k1 - 1.0),
            v(s, "k2"),
            100.0 * (v(s, "k2") / k2 - 1.0)
        );
        assert!(rel(v(c, "k1"), k1) < 0.02 && rel(v(c, "k2"), k2) < 0.02);
        // The default (structured) fits one reference per trial too: no bias from the spread.
        assert!(rel(v(s, "k1"), k1) < 0.02 && rel(v(s, "k2"), k2) < 0.02);
        assert!(c["trial_reference_sd_m"].as_f64().expect("sd") > 0.005);
    }
    let p1 = dir.path().join("p1");
    let truth = simulate(&p1, 6, &["--effects", "p1"]);
    let fit = identify(&p1, &["--bootstrap", "0", "--no-loto", "--omega", "fit"]);
    // The default (auto) takes the plates' omega and says the fit disagrees.
    let auto = identify(&p1, &["--bootstrap", "0", "--no-loto"]);
    for c in auto["conditions"].as_object().expect("conditions").values() {
        assert_eq!(c["omega_mode"], "physical");
        assert!(
            c["warnings"]
                .as_array()
                .expect("warnings")
                .iter()
                .any(|w| w["code"] == "omega_fit_vs_physical"),
            "{}",
            c["warnings"]
        );
    }
    let phys = identify(
        &p1,
        &["--bootstrap", "0", "--no-loto", "--omega", "physical"],
    );
    for (label, c) in phys["conditions"].as_object().expect("conditions") {
        let w = truth["conditions"][label]["omega"].as_f64().expect("omega");
        let f = v(&fit["conditions"][label], "omega");
        eprintln!(
            "P1 {label}: omega fit {f:.4} ({:+.1} %), physical {:.4} ({:+.2} %); truth {w}",
            100.0 * (f / w - 1.0),
            v(c, "omega"),
            100.0 * (v(c, "omega") / w - 1.0)
        );
        assert!(rel(v(c, "omega"), w) < 0.005);
        assert!(
            rel(f, w) > 0.02,
            "the fitted omega should show the closed-loop bias"
        );
    }
}

/// The paper's method on the same clean data: the kind of bias of the paper's labelling by motion
/// type (stable loci that start saturated count as linear), beside the structured fit.
#[test]
fn the_paper_method_shows_its_bias_beside_structured() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("s");
    let truth = simulate(&sim, 7, &[]);
    let paper = identify(
        &sim,
        &["--bootstrap", "0", "--no-loto", "--method", "paper"],
    );
    let st = identify(&sim, &["--bootstrap", "0", "--no-loto"]);
    for (label, c) in paper["conditions"].as_object().expect("conditions") {
        let t = &truth["conditions"][label];
        let s = &st["conditions"][label];
        let mut worst_paper = 0.0f64;
        let mut worst_structured = 0.0f64;
        for k in ["k1", "k2"] {
            let tv = t[k].as_f64().expect("truth");
            eprintln!(
                "{label} {k}: paper {:.4} ({:+.1} %), structured {:.4} ({:+.2} %), truth {tv}",
                v(c, k),
                100.0 * (v(c, k) / tv - 1.0),
                v(s, k),
                100.0 * (v(s, k) / tv - 1.0)
            );
            worst_paper = worst_paper.max(rel(v(c, k), tv));
            worst_structured = worst_structured.max(rel(v(s, k), tv));
        }
        assert!(worst_paper > 0.03 && worst_paper > 5.0 * worst_structured);
        assert_eq!(c["applied_motion_types"]["limits"], "(c)(e)");
    }
}

/// The table names every parameter with an interval, and --out writes results.json, table.txt and
/// switches.csv.
#[test]
fn the_table_and_the_output_folder() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("s");
    simulate(&sim, 8, &["--trials-per-type", "4"]);
    let out = dir.path().join("out");
    let text = run(&[
        "identify",
        &sim.join("session.toml").display().to_string(),
        "--bootstrap",
        "20",
        "--out",
        &out.display().to_string(),
    ]);
    for k in [
        "omega (1/s)",
        "x_Zmin (m)",
        "x_Zmax (m)",
        "k1",
        "k2 (s)",
        "stable region",
        "residuals",
    ] {
        assert!(text.contains(k), "{k} missing from\n{text}");
    }
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).expect("json"))
            .expect("json");
    assert_eq!(saved["conditions"].as_object().expect("c").len(), 2);
    assert_eq!(
        std::fs::read_to_string(out.join("table.txt")).expect("table"),
        text
    );
    let sw = std::fs::read_to_string(out.join("switches.csv")).expect("switches");
    assert!(sw.starts_with("condition,file,motion,t_s,from,to\n") && sw.lines().count() > 1);
}

/// Settings that would run away (a cutoff far below a trial's time scale, a hundred million
/// bootstrap replicates) are refused with the item and the fix, exit 2.
#[test]
fn runaway_settings_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("s");
    simulate(
        &sim,
        3,
        &["--trials-per-type", "2", "--condition", "controlled"],
    );
    let manifest = sim.join("session.toml");
    let text = std::fs::read_to_string(&manifest).expect("manifest");
    let low = sim.join("low.toml");
    std::fs::write(&low, text.replace("cutoff_hz = 2.0", "cutoff_hz = 1e-4")).expect("write");
    for (session, extra, needle) in [
        (&low, "0", "cutoff_hz"),
        (&manifest, "100000000", "--bootstrap 100000000"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
            .args([
                "identify",
                &session.display().to_string(),
                "--bootstrap",
                extra,
            ])
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(needle) && (err.contains("at least") || err.contains("at most")),
            "{err}"
        );
    }
}

/// The example `identify_session` (the pipeline as library calls), built beside the binary.
fn example_binary() -> std::path::PathBuf {
    let bin = Path::new(env!("CARGO_BIN_EXE_comzmp"));
    let exe = bin
        .parent()
        .expect("target folder")
        .join("examples")
        .join(format!("identify_session{}", std::env::consts::EXE_SUFFIX));
    if !exe.exists() {
        // `cargo test` builds the examples; a run of this test target alone may not have.
        let mut args = vec!["build", "-p", "comzmp-cli", "--example", "identify_session"];
        if bin.components().any(|c| c.as_os_str() == "release") {
            args.push("--release");
        }
        let st = Command::new(env!("CARGO"))
            .args(&args)
            .status()
            .expect("cargo");
        assert!(st.success(), "cargo {args:?}");
    }
    exe
}

#[test]
fn the_library_example_prints_what_identify_prints_on_the_demo_session() {
    let dir = tempfile::tempdir().expect("tempdir");
    let demo = dir.path().join("demo");
    run(&[
        "demo",
        "--out",
        &demo.display().to_string(),
        "--bootstrap",
        "10",
    ]);
    let manifest = demo.join("session").join("session.toml");
    let m = manifest.display().to_string();
    let cli: Value = serde_json::from_str(&run(&["identify", &m, "--json"])).expect("json");
    let out = Command::new(example_binary())
        .arg(&manifest)
        .output()
        .expect("example");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lib: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(lib, cli);
    // Not vacuous: two conditions with their bootstrap intervals.
    let conditions = cli["conditions"].as_object().expect("conditions");
    assert_eq!(conditions.len(), 2);
    for c in conditions.values() {
        assert_eq!(c["bootstrap"]["replicates"], 200);
        assert!(c["k1"]["ci95"].is_array(), "{}", c["k1"]);
    }
}
