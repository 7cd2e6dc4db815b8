//! The identification matrix (issue 13): randomised subjects (real, complex and nearly repeated
//! poles; asymmetric limits; omega 2.2 to 3.4, so falls of different lengths; mass 45 to 110 kg),
//! effects at realistic strengths (OU disturbance, reference spread, feedback delay with a ZMP lag,
//! varying height), sensor noise 0.5x to 4x, three protocols (paper: (a), (c), (d), (e); push: the
//! push-back test alone; full: both, as in the paper's redesigned protocol), each written as C3D
//! files by `comzmp simulate` and fitted by `comzmp identify` (100 bootstrap replicates).
//!
//! Per method, effect and protocol it prints the accuracy share (omega 1 %, limits and reference
//! 3 mm, gains 3 %, delay 20 ms), the interval coverage and the confident-wrong share: the truth
//! outside the interval (or no interval) while the parameter is `identified`; and per method and
//! parameter the coverage on the clean sessions. The assertions: no confident-wrong parameter, and
//! for the default method on the clean sessions of the full protocol (the one whose data determine
//! every parameter) at least 90 % of the parameters accurate and `identified`.
//!
//! `COMZMP_MATRIX_SESSIONS` sets the number of sessions (default 15, the CI size: every effect
//! with every protocol once); `COMZMP_MATRIX_METHODS` a comma-separated list of methods (default
//! the default method); `COMZMP_MATRIX_EFFECTS` a comma-separated list of effects to cycle through
//! (default `clean,p1,p3,p4,p2`; `clean` alone measures the clean sessions' coverage on many
//! sessions); `COMZMP_MATRIX_VERBOSE` lists every parameter that is inaccurate, flagged
//! or outside its interval, with its status and reason; `COMZMP_MATRIX_KEEP` keeps each session in the temporary folder as
//! `comzmp-matrix-K`.

mod common;
use common::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::process::Command;

/// A small deterministic generator (splitmix64), so the matrix is the same on every machine.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / u64::MAX as f64
    }
    fn in_range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// One randomised subject as the `[controlled]` table of a parameter file.
fn subject(r: &mut Rng, condition: &str) -> String {
    let omega = r.in_range(2.2, 3.4);
    // Poles -omega q1, -omega q2: k1 = q1 q2 + 1, k2 = (q1 + q2) / omega (for a complex pair
    // re +- i im: k1 = re^2 + im^2 + 1, k2 = 2 re / omega).
    let (k1, k2) = match (r.next() * 3.0) as u32 {
        0 => {
            let (q1, q2) = (r.in_range(0.5, 0.8), r.in_range(1.2, 1.8));
            (q1 * q2 + 1.0, (q1 + q2) / omega)
        }
        1 => {
            let (re, im) = (r.in_range(0.5, 0.8), r.in_range(0.3, 0.8));
            (re * re + im * im + 1.0, 2.0 * re / omega)
        }
        _ => {
            let q = r.in_range(0.9, 1.1);
            ((q - 0.02) * (q + 0.02) + 1.0, 2.0 * q / omega)
        }
    };
    format!(
        "[{condition}]\nmass_kg = {}\nomega = {omega}\nzmp_min_m = {}\nzmp_max_m = {}\nk1 = {k1}\nk2 = {k2}\n",
        r.in_range(45.0, 110.0),
        -r.in_range(0.12, 0.22),
        r.in_range(0.12, 0.22),
    )
}

/// Remove a session's folder, or keep it as `comzmp-matrix-K` with `COMZMP_MATRIX_KEEP`.
fn finish(sim: &std::path::Path, k: u64) {
    if std::env::var_os("COMZMP_MATRIX_KEEP").is_some() {
        let keep = std::env::temp_dir().join(format!("comzmp-matrix-{k}"));
        let _ = std::fs::remove_dir_all(&keep);
        std::fs::rename(sim, &keep).expect("keep");
    } else {
        std::fs::remove_dir_all(sim).expect("clean");
    }
}

const KEYS: [&str; 7] = [
    "omega",
    "zmp_min_m",
    "zmp_max_m",
    "k1",
    "k2",
    "reference_m",
    "delay_s",
];

fn accurate(key: &str, v: f64, t: f64) -> bool {
    match key {
        "omega" => ((v - t) / t).abs() <= 0.01,
        "k1" | "k2" => ((v - t) / t).abs() <= 0.03,
        "delay_s" => (v - t).abs() <= 0.02,
        _ => (v - t).abs() <= 0.003,
    }
}

#[derive(Default)]
struct Tally {
    params: usize,
    accurate: usize,
    covered: usize,
    with_ci: usize,
    identified: usize,
    accurate_and_identified: usize,
    confident_wrong: usize,
    refused: usize,
}

#[test]
fn default_method_is_never_confidently_wrong_over_the_matrix() {
    let n: u64 = std::env::var("COMZMP_MATRIX_SESSIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(15);
    let methods: Vec<String> = std::env::var("COMZMP_MATRIX_METHODS")
        .map(|v| v.split(',').map(|m| m.trim().to_string()).collect())
        .unwrap_or_else(|_| vec![String::new()]);
    let dir = tempfile::tempdir().expect("tempdir");
    let mut tallies: BTreeMap<String, Tally> = BTreeMap::new();
    // Coverage per method and parameter on the clean sessions: (covered, with an interval).
    let mut clean_coverage: BTreeMap<(String, &str), (usize, usize)> = BTreeMap::new();
    let mut wrong = Vec::new();
    let mut refusals = Vec::new();
    let effects: Vec<String> = std::env::var("COMZMP_MATRIX_EFFECTS")
        .map(|v| v.split(',').map(|m| m.trim().to_string()).collect())
        .unwrap_or_else(|_| ["clean", "p1", "p3", "p4", "p2"].map(String::from).to_vec());
    let mut r = Rng(2026);
    for k in 0..n {
        let effect = effects[(k as usize) % effects.len()].as_str();
        assert!(
            ["clean", "p1", "p2", "p3", "p4"].contains(&effect),
            "COMZMP_MATRIX_EFFECTS: {effect:?} is not one of clean, p1, p2, p3, p4"
        );
        let protocol = ["paper", "full", "push"][(k % 3) as usize];
        // P2 (height varying with the lateral position) acts in the uncontrolled condition only.
        let condition = if effect == "p2" {
            "uncontrolled"
        } else {
            "controlled"
        };
        let mut params = subject(&mut r, condition);
        let noise = r.in_range(0.5, 4.0);
        params += &format!(
            "[sensors]\ncom_noise_m = {}\nforce_noise_n = {}\n",
            0.001 * noise,
            2.0 * noise
        );
        let mut effects = String::from("[effects]\n");
        match effect {
            "p1" => effects += &format!("ou_sd_m_s2 = {}\n", r.in_range(0.02, 0.1)),
            "p3" => effects += &format!("reference_sd_m = {}\n", r.in_range(0.005, 0.02)),
            "p4" => {
                effects += &format!("delay_s = {}\nlag_s = 0.03\n", r.in_range(0.05, 0.2));
            }
            // z = z0 - kappa x^2: a height drop of 1 to 4 cm at 0.2 m from the centre.
            "p2" => {
                effects += &format!("height_kappa_per_m = {}\n", r.in_range(0.25, 1.0));
            }
            _ => {}
        }
        params += &effects;
        let sim = dir.path().join(format!("m{k}"));
        std::fs::create_dir_all(&sim).expect("dir");
        let p = sim.join("params.toml");
        std::fs::write(&p, &params).expect("params");
        let out = sim.join("session");
        let (o, ps, seed) = (
            out.display().to_string(),
            p.display().to_string(),
            (100 + k).to_string(),
        );
        let mut args = vec![
            "simulate",
            "--out",
            &o,
            "--params",
            &ps,
            "--seed",
            &seed,
            "--condition",
            condition,
            "--trials-per-type",
            "8",
        ];
        if effect != "clean" {
            args.extend(["--effects", effect]);
        }
        args.extend(["--protocol", protocol]);
        run(&args);
        let truth: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).expect("truth"))
                .expect("json");
        for method in &methods {
            let label = if method.is_empty() {
                format!("{effect}/{protocol}")
            } else {
                format!("{method}/{effect}/{protocol}")
            };
            let tally = tallies.entry(label.clone()).or_default();
            let session = out.join("session.toml").display().to_string();
            let mut id_args = vec![
                "identify",
                &session,
                "--json",
                "--no-loto",
                "--bootstrap",
                "100",
                "--seed",
                &seed,
            ];
            if !method.is_empty() {
                id_args.extend(["--method", method]);
            }
            // A refusal (exit 2 with a reason) is an answer too: counted, never a wrong number.
            let id = Command::new(env!("CARGO_BIN_EXE_comzmp"))
                .args(&id_args)
                .output()
                .expect("run");
            let stderr = String::from_utf8_lossy(&id.stderr);
            if !id.status.success() {
                assert_eq!(id.status.code(), Some(2), "session {k}: {stderr}");
                assert!(stderr.contains("comzmp: error:"), "session {k}: {stderr}");
                tally.refused += 1;
                refusals.push(format!(
                    "session {k} ({label}): {}",
                    stderr.lines().last().unwrap_or("")
                ));
                continue;
            }
            let res: Value = serde_json::from_slice(&id.stdout).expect("json");
            for (cond, c) in res["conditions"].as_object().expect("conditions") {
                let t = &truth["conditions"][cond];
                for key in KEYS {
                    let status = c[key]["status"].as_str().expect("status");
                    let v = c[key]["value"].as_f64().expect("value");
                    let tv = if key == "delay_s" {
                        t["effects"]["delay_s"].as_f64().expect("delay")
                            + t["effects"]["lag_s"].as_f64().expect("lag")
                    } else {
                        t[key].as_f64().expect("truth")
                    };
                    if key == "delay_s" && c["method"] != "robust" {
                        continue;
                    }
                    let ci = c[key]["ci95"].as_array().map(|a| {
                        (
                            a[0].as_f64().unwrap_or(f64::NAN),
                            a[1].as_f64().unwrap_or(f64::NAN),
                        )
                    });
                    let acc = accurate(key, v, tv);
                    let cov = ci.is_some_and(|(lo, hi)| lo <= tv && tv <= hi);
                    tally.params += 1;
                    tally.accurate += usize::from(acc);
                    tally.with_ci += usize::from(ci.is_some());
                    tally.covered += usize::from(cov);
                    tally.identified += usize::from(status == "identified");
                    tally.accurate_and_identified += usize::from(acc && status == "identified");
                    if effect == "clean" {
                        let e = clean_coverage.entry((method.clone(), key)).or_default();
                        e.0 += usize::from(cov);
                        e.1 += usize::from(ci.is_some());
                    }
                    let flagged = status != "identified";
                    if (!acc || flagged || (ci.is_some() && !cov))
                        && std::env::var_os("COMZMP_MATRIX_VERBOSE").is_some()
                    {
                        eprintln!(
                            "session {k} ({label}): {key} = {v:.4}, truth {tv:.4}, ci {ci:?}, {status}{}: {}",
                            if acc { "" } else { ", inaccurate" },
                            c[key]["reason"].as_str().unwrap_or("")
                        );
                    }
                    if status == "identified" && !cov {
                        tally.confident_wrong += 1;
                        wrong.push(format!(
                            "session {k} ({label}): {key} = {v:.4}, truth {tv:.4}, ci {ci:?}"
                        ));
                    }
                }
            }
        }
        finish(&sim, k);
    }
    eprintln!(
        "{:<14} {:>6} {:>9} {:>9} {:>11} {:>12} {:>15} {:>8}",
        "effect",
        "params",
        "accurate",
        "coverage",
        "identified",
        "acc.+ident.",
        "confident-wrong",
        "refused"
    );
    for (label, t) in &tallies {
        let pc = |a: usize, b: usize| 100.0 * a as f64 / b.max(1) as f64;
        eprintln!(
            "{label:<14} {:>6} {:>8.0}% {:>8.0}% {:>10.0}% {:>11.0}% {:>14.1}% {:>8}",
            t.params,
            pc(t.accurate, t.params),
            pc(t.covered, t.with_ci),
            pc(t.identified, t.params),
            pc(t.accurate_and_identified, t.params),
            pc(t.confident_wrong, t.params),
            t.refused
        );
    }
    for ((method, key), (covered, with_ci)) in &clean_coverage {
        let m = if method.is_empty() { "default" } else { method };
        eprintln!(
            "clean-coverage {m}/{key}: {covered}/{with_ci} intervals hold the truth ({:.0} %)",
            100.0 * *covered as f64 / (*with_ci).max(1) as f64
        );
    }
    for w in &wrong {
        eprintln!("confident-wrong: {w}");
    }
    for r in &refusals {
        eprintln!("refused: {r}");
    }
    assert!(
        wrong.is_empty(),
        "{} confident-wrong parameters",
        wrong.len()
    );
    // The full protocol's data determine every parameter: flagging them does not pass (for the
    // default method; the others' shares are printed).
    for (label, t) in &tallies {
        let default = label.starts_with("clean/") || label.starts_with("structured/");
        if default && label.ends_with("clean/full") && t.params > 0 {
            let share = t.accurate_and_identified as f64 / t.params as f64;
            assert!(
                share >= 0.9,
                "{label}: only {:.0} % of the parameters accurate and identified",
                100.0 * share
            );
        }
    }
}
