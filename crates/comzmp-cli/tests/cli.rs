//! CLI tests on the real binary, in temporary folders.

mod common;
use common::*;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output, Stdio};

const W: &str = "3.1304951685"; // sqrt(9.8)

fn fig2(poles: &str) -> Vec<String> {
    [
        "--omega",
        W,
        "--zmp-min",
        "-0.1",
        "--zmp-max",
        "0.1",
        "--poles",
        poles,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn region_json(extra: &[&str]) -> Value {
    let mut args = vec!["region"];
    args.extend_from_slice(extra);
    args.push("--json");
    let out = comzmp(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

#[test]
fn region_json_reports_fig2_shares_in_the_science_box() {
    for (poles, share, kind) in [
        ("0.2,0.6", 0.76, "bounded"),
        ("0.5,1.0", 1.0, "full-strip"),
        ("0.2,2.0", 0.92, "bounded"),
    ] {
        let mut a: Vec<String> = fig2(poles);
        a.extend(["--x-range", "-0.3,0.3", "--xd-range", "-1.2,1.2"].map(String::from));
        let args: Vec<&str> = a.iter().map(String::as_str).collect();
        let v = region_json(&args);
        assert_eq!(v["kind"], kind);
        let s = v["strip_share"].as_f64().expect("share");
        assert!((s - share).abs() < 0.006, "{poles}: {s}");
        for key in ["k1", "k2"] {
            assert!(v[key].is_f64());
        }
        assert!(v["q1"]["re"].is_f64() && v["q1"]["im"].is_f64());
        if kind == "bounded" {
            let b = v["boundary"].as_array().expect("boundary");
            assert_eq!(b.len(), 2);
            assert!(
                !b[0]["polylines"][0]
                    .as_array()
                    .expect("polyline")
                    .is_empty()
            );
        }
    }
}

#[test]
fn region_json_complex_poles_from_table_ii_gains() {
    let v = region_json(&[
        "--omega",
        "2.27",
        "--zmp-min",
        "-0.22",
        "--zmp-max",
        "0.21",
        "--gains",
        "2.03,0.67",
    ]);
    let re = v["q1"]["re"].as_f64().expect("re");
    let im = v["q1"]["im"].as_f64().expect("im");
    assert!(
        (re - 0.760).abs() < 1e-3 && (im.abs() - 0.672).abs() < 1e-3,
        "{re} {im}"
    );
    assert!((v["damping_ratio"].as_f64().expect("zeta") - 0.749).abs() < 1e-3);
}

#[test]
fn classify_writes_rows_in_input_order() {
    let dir = tempfile::tempdir().expect("tempdir");
    let states = dir.path().join("states.csv");
    // The reference converges; a state beyond the capture strip falls; one in the strip but past the
    // manifold (Fig 2A) falls too.
    std::fs::write(&states, "x,xd\n0.0,0.0\n0.05,0.5\n-0.25,0.45\n0.02,-0.01\n").expect("write");
    let mut a = fig2("0.2,0.6");
    a.insert(0, "region".into());
    a.extend(["--classify".into(), states.display().to_string()]);
    let args: Vec<&str> = a.iter().map(String::as_str).collect();
    let out = comzmp(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf8");
    assert_eq!(
        text,
        "x,xd,stable\n0.0,0.0,1\n0.05,0.5,0\n-0.25,0.45,0\n0.02,-0.01,1\n"
    );
}

#[test]
fn classify_reads_standard_input() {
    let mut a = fig2("0.2,0.6");
    a.insert(0, "region".into());
    a.extend(["--classify".into(), "-".into()]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(&a)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn");
    use std::io::Write;
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(b"x,xd\n0.01,0\n")
        .expect("write");
    let out = child.wait_with_output().expect("wait");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "x,xd,stable\n0.01,0,1\n"
    );
}

fn assert_bad_input(args: &[&str], needle: &str) {
    let out = comzmp(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(needle), "{args:?}: {err}");
}

#[test]
fn bad_input_is_a_clear_error_with_exit_code_2() {
    assert_bad_input(
        &[
            "region",
            "--omega",
            "3",
            "--zmp-min",
            "0.1",
            "--zmp-max",
            "-0.1",
            "--poles",
            "0.2,0.6",
        ],
        "--zmp-min 0.1 must be smaller than --zmp-max -0.1",
    );
    assert_bad_input(
        &[
            "region",
            "--omega",
            "-3",
            "--zmp-min",
            "-0.1",
            "--zmp-max",
            "0.1",
            "--poles",
            "0.2,0.6",
        ],
        "--omega -3 must be a positive number",
    );
    assert_bad_input(
        &[
            "region",
            "--omega",
            "3",
            "--zmp-min",
            "-0.1",
            "--zmp-max",
            "0.1",
        ],
        "--poles",
    );
    assert_bad_input(
        &[
            "region",
            "--omega",
            "3",
            "--zmp-min",
            "-0.1",
            "--zmp-max",
            "0.1",
            "--poles",
            "0.7+0.6i,0.2",
        ],
        "conjugate",
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "x,xd\n0.1,0.2\n0.3,oops\n").expect("write");
    let b = bad.display().to_string();
    assert_bad_input(
        &[
            "region",
            "--omega",
            "3",
            "--zmp-min",
            "-0.1",
            "--zmp-max",
            "0.1",
            "--poles",
            "0.2,0.6",
            "--classify",
            &b,
        ],
        "line 3",
    );
    assert_bad_input(
        &[
            "region",
            "--omega",
            "3",
            "--zmp-min",
            "-0.1",
            "--zmp-max",
            "0.1",
            "--poles",
            "0.2,0.6",
            "--classify",
            "/nonexistent/s.csv",
        ],
        "/nonexistent/s.csv",
    );
}

fn portrait(extra: &[&str], out: &Path) -> Output {
    let mut a = fig2("0.2,0.6");
    a.insert(0, "portrait".into());
    a.extend(extra.iter().map(|s| s.to_string()));
    a.extend(["-o".into(), out.display().to_string()]);
    let args: Vec<&str> = a.iter().map(String::as_str).collect();
    comzmp(&args)
}

#[test]
fn portrait_writes_svg_and_png_with_loci() {
    let dir = tempfile::tempdir().expect("tempdir");
    let loci = dir.path().join("loci.csv");
    std::fs::write(
        &loci,
        "x,xd,label,trial\n0.05,0,a,1\n0.04,-0.05,a,1\n0.0,0.3,d,2\n0.02,0.2,d,2\n",
    )
    .expect("write");
    let l = loci.display().to_string();
    let svg = dir.path().join("p.svg");
    let o = portrait(&["--loci", &l, "--title", "Fig 2A"], &svg);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&svg).expect("svg");
    assert!(text.starts_with("<svg") && text.contains("loci: d") && text.contains("Fig 2A"));
    let png = dir.path().join("p.png");
    let o = portrait(&[], &png);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&png).expect("png");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // Never over an input; a bad extension is refused.
    let odd = dir.path().join("loci-named.png");
    std::fs::copy(&loci, &odd).expect("copy");
    let o = portrait(&["--loci", &odd.display().to_string()], &odd);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("refusing to overwrite"));
    assert!(
        std::fs::read_to_string(&odd)
            .expect("loci")
            .starts_with("x,xd")
    );
    let o = portrait(&[], &dir.path().join("p.jpg"));
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn help_has_examples() {
    for cmd in ["region", "portrait"] {
        let out = comzmp(&[cmd, "--help"]);
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("Examples:"));
    }
}

#[test]
fn devices_fifos_and_folders_are_refused_at_once_and_errors_say_their_cause_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let folder = dir.path().display().to_string();
    let mut inputs = vec![
        ("/dev/zero".to_string(), "not a regular file"),
        (folder, "it is a folder"),
    ];
    #[cfg(unix)]
    {
        let fifo = dir.path().join("trial.c3d");
        let made = Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            inputs.push((fifo.display().to_string(), "not a regular file"));
        }
    }
    for (input, why) in &inputs {
        for cmd in ["inspect", "cop"] {
            let mut args = vec![cmd, input.as_str()];
            if cmd == "cop" {
                args.extend(["-o", "/dev/null"]);
            }
            assert_bad_input(&args, why);
        }
    }
    assert_bad_input(
        &["inspect", "/nonexistent/trial.c3d"],
        "no such file; check the path",
    );
    // The OS's cause once, not twice.
    let out = comzmp(&["identify", "/nonexistent/session.toml"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
}

#[test]
fn control_characters_from_a_file_never_reach_the_terminal() {
    use comzmp_io::c3d::{C3d, C3dWriter};
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    assert!(
        comzmp(&[
            "simulate",
            "--out",
            &sim.display().to_string(),
            "--trials-per-type",
            "1",
            "--condition",
            "controlled"
        ])
        .status
        .success()
    );
    let trial = sim.join("trials/controlled_a_left_01.c3d");
    let c = C3d::from_path(&trial).expect("read");
    let mut w = C3dWriter::from_c3d(&c, "trial").expect("writer");
    // An ESC sequence that clears the screen, in a point label.
    w.points[0].0 = "\u{1b}[2J\u{1b}[HCoM".into();
    let evil = dir.path().join("evil.c3d");
    std::fs::write(&evil, w.to_bytes().expect("bytes")).expect("write");
    let out = comzmp(&["inspect", &evil.display().to_string()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(!text.contains('\u{1b}'), "{text}");
    assert!(text.contains("\\u{1b}[2J"), "{text}");
    let csv = dir.path().join("points.csv");
    let out = comzmp(&[
        "convert",
        &evil.display().to_string(),
        "--to",
        "csv",
        "-o",
        &csv.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let head = std::fs::read_to_string(&csv).expect("csv");
    assert!(!head.lines().next().unwrap_or("").contains('\u{1b}'));
}

#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    for k in 0..8u64 {
        let out = dir.path().join(format!("s{k}"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_comzmp"))
            .args([
                "simulate",
                "--out",
                &out.display().to_string(),
                "--trials-per-type",
                "100",
            ])
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        std::thread::sleep(std::time::Duration::from_millis(150 + 40 * k));
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let _ = child.wait();
        let left: Vec<String> = std::fs::read_dir(out.join("trials"))
            .into_iter()
            .flatten()
            .chain(std::fs::read_dir(&out).into_iter().flatten())
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(".comzmp-"))
            .collect();
        assert!(left.is_empty(), "run {k} left {left:?}");
    }
}

#[test]
fn numbers_in_any_float_syntax_and_either_controller_form() {
    let out = comzmp(&[
        "region",
        "--omega",
        "3",
        "--zmp-min",
        "-1e-1",
        "--zmp-max",
        "2e-1",
        "--gains",
        "2,0.5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Either controller form satisfies the requirement, and the message names both.
    assert_bad_input(
        &[
            "region",
            "--omega",
            "3",
            "--zmp-min",
            "-0.1",
            "--zmp-max",
            "0.2",
        ],
        "<--poles <Q1,Q2>|--gains <K1,K2>>",
    );
}

/// `comzmp sway` on a text export with named columns: a COP circling at 0.5 Hz with radius 5 mm
/// (mm columns), raw: the closed-form measures; --out writes the JSON and the table.
#[test]
fn sway_of_a_named_text_export_is_the_circles() {
    let dir = tempfile::tempdir().expect("tmp");
    let f = dir.path().join("circle.csv");
    let mut text = String::from("time,copx,copy\n");
    // 100 Hz, 200 samples per turn, 6 turns.
    for i in 0..1200 {
        let th = 2.0 * std::f64::consts::PI * i as f64 / 200.0;
        text.push_str(&format!(
            "{},{},{}\n",
            i as f64 / 100.0,
            5.0 * th.cos(),
            5.0 * th.sin()
        ));
    }
    std::fs::write(&f, text).expect("write");
    let file = f.to_str().expect("path");
    let out_dir = dir.path().join("out");
    let args = [
        "sway",
        file,
        "--ml",
        "copx",
        "--ap",
        "copy",
        "--unit",
        "copx=mm",
        "--unit",
        "copy=mm",
        "--cutoff-hz",
        "0",
        "--json",
        "--out",
        out_dir.to_str().expect("path"),
    ];
    let v: Value = serde_json::from_str(&run(&args)).expect("JSON");
    let m = &v["measures"];
    let get = |k: &str| m[k].as_f64().unwrap_or_else(|| panic!("{k}"));
    assert!((get("mean_distance_m") - 0.005).abs() < 1e-12);
    assert!((get("rms_ml_m") - 0.005 / 2f64.sqrt()).abs() < 1e-12);
    assert!((get("range_ap_m") - 0.01).abs() < 1e-12);
    assert!(v["source"].as_str().expect("source").contains("as given"));
    // Named columns carry no force: no COM, and no margin, each with its reason.
    assert_eq!(v["com"]["status"], "not_estimated");
    assert!(
        v["com"]["reason"]
            .as_str()
            .expect("reason")
            .contains("no ground reaction")
    );
    assert_eq!(v["margin_of_stability"]["status"], "not_estimated");
    let series = std::fs::read_to_string(out_dir.join("sway_series.csv")).expect("series");
    assert_eq!(series.lines().count(), 1201);
    assert!(series.lines().nth(1).expect("row").ends_with(",,,,,,,,"));
    assert!(out_dir.join("sway.json").exists() && out_dir.join("sway.txt").exists());
    // No unit, unknown layout, a C3D file without its axes: exit 2 naming the fix.
    fails_with(
        &["sway", file, "--ml", "copx", "--ap", "copy"],
        "--unit copx=UNIT",
    );
    fails_with(&["sway", file], "--ml COLUMN --ap COLUMN");
    fails_with(
        &[
            "sway", file, "--ml", "copx", "--ap", "nope", "--unit", "copx=mm",
        ],
        "no column \"nope\"",
    );
    fails_with(
        &[
            "sway",
            file,
            "--ml",
            "copx",
            "--ap",
            "copy",
            "--unit",
            "copx=mm",
            "--unit",
            "copy=mm",
            "--window-s",
            "5,2",
        ],
        "0 <= A < B",
    );
}

#[test]
fn sway_of_a_c3d_file_needs_its_lab_axes() {
    let dir = tempfile::tempdir().expect("tmp");
    let sim = dir.path().join("sim");
    run(&[
        "simulate",
        "--out",
        sim.to_str().expect("path"),
        "--seed",
        "2",
        "--trials-per-type",
        "1",
    ]);
    let trial = std::fs::read_dir(sim.join("trials"))
        .expect("trials")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "c3d"))
        .expect("a trial");
    let t = trial.to_str().expect("path");
    fails_with(&["sway", t], "--ml-axis and --ap-axis");
    fails_with(
        &["sway", t, "--ml-axis", "z", "--ap-axis", "x"],
        "two different lab axes",
    );
    let v: Value = serde_json::from_str(&run(&[
        "sway",
        t,
        "--ml-axis",
        "x",
        "--ap-axis",
        "y",
        "--plates",
        "1,2",
        "--json",
    ]))
    .expect("JSON");
    assert!(v["measures"]["path_length_m"].as_f64().expect("path") > 0.0);
    assert!(v["source"].as_str().expect("source").contains("plates 1,2"));
    // A simulated motion trial is no quiet standing: the COM is not estimated, and says why.
    assert!(v["com"]["status"].is_string(), "{}", v["com"]);
    // The session: every trial by the manifest's axes and foot plates; a broken trial is
    // reported and the others are measured.
    let manifest = sim.join("session.toml");
    let m = manifest.to_str().expect("path");
    let all: Value = serde_json::from_str(&run(&["sway", m, "--json"])).expect("JSON");
    let trials = all["trials"].as_array().expect("trials");
    assert!(trials.len() >= 4);
    assert!(trials.iter().all(|t| t["status"] == "measured"), "{all}");
    std::fs::write(&trial, b"not a c3d file").expect("break");
    let out = comzmp(&["sway", m, "--json"]);
    assert!(out.status.success());
    let all: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let failed: Vec<&Value> = all["trials"]
        .as_array()
        .expect("trials")
        .iter()
        .filter(|t| t["status"] == "failed")
        .collect();
    assert_eq!(failed.len(), 1, "{all}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a readable C3D file"));
    fails_with(
        &["sway", m, "--ml-axis", "x", "--ap-axis", "y"],
        "leave out --ml",
    );
}

/// An OpenSim .mot of a quiet-standing pendulum (Y up, lateral z): `sway` of the file with its
/// axes, and the file as a trial of a session (`[lab]` gives the axes): `process`, `identify`
/// and `sway` read it, the COM by force integration swaying less than the COP.
#[test]
fn a_quiet_mot_file_is_a_sway_input_and_a_trial() {
    let dir = tempfile::tempdir().expect("tmp");
    let (m, w2, fs, n) = (70.0, 9.8 / 0.95, 100.0, 3000);
    let mut text = format!(
        "quiet.mot\nversion=1\nnRows={n}\nnColumns=7\ninDegrees=yes\nendheader\ntime\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\tground_force_pz\n"
    );
    for i in 0..n {
        let t = i as f64 / fs;
        let om = 2.0 * std::f64::consts::PI * 0.3;
        let (z, zdd) = (0.005 * (om * t).sin(), -om * om * 0.005 * (om * t).sin());
        let (x, xdd) = (
            0.1 + 0.008 * (0.7 * om * t).cos(),
            -0.49 * om * om * 0.008 * (0.7 * om * t).cos(),
        );
        text.push_str(&format!(
            "{t}\t{}\t{}\t{}\t{}\t0\t{}\n",
            m * xdd,
            m * 9.8,
            m * zdd,
            x - xdd / w2,
            z - zdd / w2
        ));
    }
    let mot = dir.path().join("quiet.mot");
    std::fs::write(&mot, text).expect("mot");
    let f = mot.to_str().expect("path");
    let v: Value = serde_json::from_str(&run(&[
        "sway",
        f,
        "--ml-axis",
        "z",
        "--ap-axis",
        "x",
        "--json",
    ]))
    .expect("JSON");
    assert_eq!(v["com"]["status"], "estimated", "{}", v["com"]);
    let rms = |o: &Value, k: &str| o[k].as_f64().unwrap_or_else(|| panic!("{k}"));
    assert!(rms(&v["com"]["measures"], "rms_ml_m") < rms(&v["measures"], "rms_ml_m"));
    fails_with(&["sway", f], "--ml-axis and --ap-axis");
    let manifest = dir.path().join("s.toml");
    std::fs::write(
        &manifest,
        "[subject]\nmass_kg = 70\nheight_m = 1.73\n[lab]\nlateral_axis = \"z\"\nvertical_axis = \"y\"\n[[trial]]\nfile = \"quiet.mot\"\nmotion = \"quiet\"\n",
    )
    .expect("manifest");
    let s = manifest.to_str().expect("path");
    let out = dir.path().join("p");
    run(&["process", s, "--out", out.to_str().expect("path")]);
    assert!(out.join("quiet.csv").exists());
    let id: Value =
        serde_json::from_str(&run(&["identify", s, "--bootstrap", "10", "--json"])).expect("JSON");
    assert_eq!(
        id["conditions"]["default"]["zmp_max_m"]["status"],
        "not_identifiable"
    );
    let sw: Value = serde_json::from_str(&run(&["sway", s, "--json"])).expect("JSON");
    assert_eq!(sw["trials"][0]["report"]["measures"], v["measures"]);
    // lateral_axis = "-z" mirrors the processed ZMP, as for C3D trials.
    let flipped = dir.path().join("flipped.toml");
    let text = std::fs::read_to_string(&manifest).expect("manifest");
    std::fs::write(&flipped, text.replace("\"z\"", "\"-z\"")).expect("manifest");
    let out2 = dir.path().join("p2");
    run(&[
        "process",
        flipped.to_str().expect("path"),
        "--out",
        out2.to_str().expect("path"),
    ]);
    let zmp = |dir: &Path| -> f64 {
        csv(&dir.join("quiet.csv"))[100]["zmp_m"]
            .parse()
            .expect("zmp")
    };
    let (a, b) = (zmp(&out), zmp(&out2));
    assert!(a.abs() > 1e-4 && (a + b).abs() < 1e-12, "{a} {b}");
}
