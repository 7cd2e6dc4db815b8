//! `comzmp live` as a user runs it: a C3D replay through the session's settings, and the errors
//! (exit code 2, a message naming the item and the fix).

mod common;
use common::*;

#[test]
fn a_c3d_trial_replays_every_frame_through_the_session_settings() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    let out = comzmp(&[
        "simulate",
        "--out",
        &sim.display().to_string(),
        "--trials-per-type",
        "1",
        "--condition",
        "controlled",
        "--seed",
        "2",
    ]);
    assert!(out.status.success());
    let session = sim.join("session.toml").display().to_string();
    let trial = std::fs::read_dir(sim.join("trials"))
        .expect("trials")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.display().to_string().contains("_d_"))
        .expect("a (d) trial");
    let processed = dir.path().join("processed");
    assert!(
        comzmp(&[
            "process",
            &session,
            "--out",
            &processed.display().to_string()
        ])
        .status
        .success()
    );
    let stem = trial
        .file_stem()
        .expect("stem")
        .to_string_lossy()
        .to_string();
    let csv = std::fs::read_dir(&processed)
        .expect("processed")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.display().to_string().contains(&stem))
        .expect("the trial's CSV");
    let frames = std::fs::read_to_string(&csv).expect("csv").lines().count() - 1;
    let out = comzmp(&[
        "live",
        "--source",
        &format!("replay:{}", trial.display()),
        "--session",
        &session,
        "--bind",
        "127.0.0.1:0",
        "--speed",
        "50",
        "--duration-s",
        "2",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("serving http://127.0.0.1:"), "{stdout}");
    assert!(
        stderr.contains(&format!("stopped; {frames} samples")),
        "{frames} frames: {stderr}"
    );
    // The processed CSV replays too (its own columns; the valid part from `valid`).
    let out = comzmp(&[
        "live",
        "--source",
        &format!("replay:{}", csv.display()),
        "--bind",
        "127.0.0.1:0",
        "--speed",
        "50",
        "--duration-s",
        "2",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!("stopped; {frames} samples")),
        "{stderr}"
    );
}

#[test]
fn bad_sources_params_and_addresses_are_refused_with_the_fix() {
    fails_with(&["live", "--source", "camera"], "use sim, replay:FILE");
    fails_with(&["live", "--source", "udp:abc"], "not a port or HOST:PORT");
    // Off loopback only on request: the views and the UDP input have no authentication.
    fails_with(
        &["live", "--source", "sim", "--bind", "0.0.0.0:0"],
        "add --allow-network",
    );
    fails_with(
        &["live", "--source", "udp:0.0.0.0:9000"],
        "add --allow-network",
    );
    fails_with(
        &["live", "--source", "replay:nothere.c3d"],
        "needs --session SESSION.toml",
    );
    fails_with(
        &["live", "--source", "replay:nothere.csv"],
        "cannot read it",
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let two = dir.path().join("results.json");
    // A results.json of `comzmp identify --out` with two conditions.
    std::fs::write(
        &two,
        include_str!("../../comzmp-io/tests/data/results.json"),
    )
    .expect("write");
    let two = two.display().to_string();
    fails_with(
        &["live", "--source", "sim", "--params", &two],
        "choose one with --condition",
    );
    fails_with(
        &[
            "live",
            "--source",
            "sim",
            "--params",
            &two,
            "--condition",
            "x",
        ],
        "the file has controlled-height, uncontrolled-height",
    );
    // A file that only looks like one is refused, saying what it should be.
    let partial = dir.path().join("partial.json");
    let c = r#"{"omega": 2.7, "zmp_min_m": -0.2, "zmp_max_m": 0.18, "k1": 1.9, "k2": 0.45, "reference_m": 0}"#;
    std::fs::write(&partial, format!(r#"{{"conditions": {{"a": {c}}}}}"#)).expect("write");
    fails_with(
        &[
            "live",
            "--source",
            "sim",
            "--params",
            &partial.display().to_string(),
        ],
        "neither a results.json of comzmp identify",
    );
    fails_with(
        &["live", "--source", "sim", "--display-hz", "0"],
        "--display-hz 0 is out of range",
    );
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = taken.local_addr().expect("addr").to_string();
    fails_with(
        &["live", "--source", "sim", "--bind", &addr],
        "choose another with --bind",
    );
}
