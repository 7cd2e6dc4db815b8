//! `comzmp inspect` on every recording in ../shared/data (C3D, OpenSim, text); fails when the data is
//! missing under CI.

use std::path::{Path, PathBuf};
use std::process::Command;

fn data_dir() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if p.exists() {
        Some(p)
    } else if std::env::var_os("CI").is_some() {
        panic!("real data missing under CI: {}", p.display());
    } else {
        eprintln!("skipping: {} not found", p.display());
        None
    }
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("dir") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

#[test]
fn every_c3d_file_passes_inspect() {
    let Some(d) = data_dir() else { return };
    let mut all = Vec::new();
    files(&d.join("c3d"), &mut all);
    let c3d: Vec<_> = all
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d")))
        .collect();
    assert!(c3d.len() >= 14);
    for p in c3d {
        let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
            .arg("inspect")
            .arg(&p)
            .output()
            .expect("run");
        assert!(
            out.status.success(),
            "{}: {}",
            p.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("force plates"), "{}", p.display());
    }
}

#[test]
fn opensim_and_text_recordings_pass_inspect() {
    let Some(d) = data_dir() else { return };
    for rel in [
        "opensim/Gait2354_Simbody/subject01_walk1.trc",
        "opensim/Gait2354_Simbody/subject01_static.trc",
        "opensim/Gait2354_Simbody/subject01_walk1_grf.mot",
        "opensim/Gait2354_Simbody/subject01_walk1_ik.mot",
        "opensim/Gait2354_Simbody/subject01_static_output.mot",
        "opensim/Gait2354_Simbody/subject01_walk1_BodyKinematics_pos_global.sto",
        "balance/BDS/BDS00001.txt",
        "balance/PDS/PDS13OR1grf.txt",
        "balance/BMC/postureData.txt",
        "balance/BMC/kistler_fp_data.txt",
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
            .arg("inspect")
            .arg(d.join(rel))
            .output()
            .expect("run");
        assert!(
            out.status.success(),
            "{rel}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// `comzmp process` with the segmental COM on the Plug-in Gait standing trial: the processed lateral
/// COM (lab X) stays within 2 cm of the processed ZMP on average, at an adult COM height.
/// A session of the PiG static trial (3 s of standing) with the segmental COM.
fn pig_session(d: &Path, dir: &Path) -> PathBuf {
    let file = d.join("c3d/btk/PiG_Calibration-FlatFoot-Hole.c3d");
    let manifest = format!(
        "[subject]\nmass_kg = 64.0\nsex = \"male\"\n[lab]\nlateral_axis = \"x\"\n[com]\nsource = \"segments\"\n[plates]\nfeet = [1, 2]\n\n[[trial]]\nfile = {:?}\nmotion = \"quiet\"\n",
        file.display().to_string()
    );
    let session = dir.join("session.toml");
    std::fs::write(&session, manifest).expect("manifest");
    session
}

/// Identification of 3 s of quiet standing: an answer (exit 0) in which nothing is `identified`
/// (one trial gives no interval; the limits are never reached; the gains are implausible), and
/// `--strict` exits 3. (It used to print omega 5.306 [5.306, 5.306].)
#[test]
fn identify_flags_everything_on_pig_standing() {
    let Some(d) = data_dir() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let session = pig_session(&d, dir.path());
    let s = session.display().to_string();
    let run = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(["identify", &s, "--json", "--no-loto", "--bootstrap", "50"])
        .output()
        .expect("run");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&run.stdout).expect("json");
    let c = &r["conditions"]["default"];
    for key in [
        "omega",
        "zmp_min_m",
        "zmp_max_m",
        "k1",
        "k2",
        "reference_m",
        "delay_s",
    ] {
        assert_ne!(c[key]["status"], "identified", "{key}: {}", c[key]);
        assert!(c[key]["ci95"].is_null(), "{key}: {}", c[key]);
    }
    for key in ["zmp_min_m", "zmp_max_m"] {
        assert_eq!(c[key]["status"], "not_identifiable", "{key}: {}", c[key]);
    }
    let strict = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(["identify", &s, "--no-loto", "--bootstrap", "0", "--strict"])
        .output()
        .expect("run");
    assert_eq!(strict.status.code(), Some(3));
}

#[test]
fn process_with_segments_on_pig_standing() {
    let Some(d) = data_dir() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let session = pig_session(&d, dir.path());
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(["process", &session.display().to_string(), "--out"])
        .arg(&out)
        .output()
        .expect("run");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(out.join("PiG_Calibration-FlatFoot-Hole.csv")).expect("csv");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).expect("column");
    let (ix, iz, izmp) = (col("x_m"), col("z_m"), col("zmp_m"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    let mean = |k: usize| rows.iter().map(|r| r[k]).sum::<f64>() / rows.len() as f64;
    let (x, z, zmp) = (mean(ix), mean(iz), mean(izmp));
    eprintln!("PiG via process: lateral COM {x:.4} m, ZMP {zmp:.4} m, height {z:.3} m");
    assert!((x - zmp).abs() < 0.02, "COM {x} m vs ZMP {zmp} m");
    assert!((0.8..1.1).contains(&z), "height {z} m");
}

/// The upper-body markers of this static trial are stored as (0, 0, 0) with a valid residual: they
/// count as missing, so the segmental COM is refused with the cause (it read 0.42 m high, 22 cm
/// from the COP, with no warning).
#[test]
fn zero_markers_are_missing_not_a_com_at_the_floor() {
    let Some(d) = data_dir() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let manifest = format!(
        "[subject]\nmass_kg = 70.0\nheight_m = 1.75\nsex = \"male\"\n[lab]\nlateral_axis = \"x\"\n[com]\nsource = \"segments\"\n[plates]\nfeet = [1, 2]\n\n[[trial]]\nfile = {:?}\nmotion = \"quiet\"\n",
        d.join("c3d/btk/FunctionalStatic.c3d").display().to_string()
    );
    let session = dir.path().join("session.toml");
    std::fs::write(&session, manifest).expect("manifest");
    let run = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(["process", &session.display().to_string(), "--out"])
        .arg(dir.path().join("out"))
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(
        err.contains("the COM is missing") && err.contains("(0, 0, 0)"),
        "{err}"
    );
}

/// `comzmp sway --json` of the BDS and PDS trials equals the independent numpy/scipy
/// implementation (scripts/sway_reference.py, whose outputs are kept in tests/data) to 1e-9
/// relative, every measure of the COP and of the COM by force integration, the body mass and the
/// medio-lateral margin of stability; F50 and F95 are bin frequencies and must be the same bin.
/// The COM must sway less than the COP on both axes (a force sign read wrongly would not).
#[test]
fn sway_of_the_balance_data_sets_matches_the_scipy_reference() {
    let Some(d) = data_dir() else { return };
    for (rel, reference, height, support) in [
        (
            "balance/BDS/BDS00001.txt",
            "sway_BDS00001.json",
            "0.87",
            "-0.05,0.07",
        ),
        (
            "balance/PDS/PDS13OR1grf.txt",
            "sway_PDS13OR1grf.json",
            "0.935",
            "-0.12,0.1",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
            .arg("sway")
            .arg(d.join(rel))
            .args(["--json", "--com-height-m", height, "--support-ml", support])
            .output()
            .expect("run");
        assert!(
            out.status.success(),
            "{rel}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let ours: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(reference);
        let theirs: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("reference"))
                .expect("json");
        let same = |what: &str, ours: &serde_json::Value, theirs: &serde_json::Value| {
            let (ours, theirs) = (
                ours.as_object().expect("ours"),
                theirs.as_object().expect("theirs"),
            );
            for (k, v) in theirs {
                let Some(b) = v.as_f64() else { continue };
                let a = ours[k]
                    .as_f64()
                    .unwrap_or_else(|| panic!("{rel}: {what}.{k}"));
                // F50 and F95 are bin frequencies: the same bin (its frequency to rounding).
                let tol = if k.starts_with("f50") || k.starts_with("f95") {
                    1e-12
                } else {
                    1e-9
                };
                assert!(
                    (a - b).abs() <= tol * b.abs().max(1e-300),
                    "{rel}: {what}.{k} = {a}, scipy {b}"
                );
            }
            theirs.len()
        };
        assert_eq!(
            same("measures", &ours["measures"], &theirs["measures"]),
            ours["measures"].as_object().expect("measures").len(),
            "{rel}: the same COP measures"
        );
        same(
            "com.measures",
            &ours["com"]["measures"],
            &theirs["com"]["measures"],
        );
        same("com", &ours["com"], &theirs["com"]);
        same(
            "margin_of_stability.ml",
            &ours["margin_of_stability"]["ml"],
            &theirs["margin_of_stability_ml"],
        );
        for axis in ["ml", "ap"] {
            let range =
                |v: &serde_json::Value| v[format!("range_{axis}_m")].as_f64().expect("range");
            let (com, cop) = (range(&ours["com"]["measures"]), range(&ours["measures"]));
            assert!(
                com < cop,
                "{rel}: COM range {com} m not below the COP's {cop} m ({axis})"
            );
        }
    }
}

/// The BDS and PDS files as trials of sessions (`[text] layout`): `process`, `identify` and `sway`
/// of the session work; identification flags what quiet standing cannot give (the limits are
/// never reached: not identifiable), and the session's sway equals the file's.
#[test]
fn the_balance_data_sets_work_as_trials_of_a_session() {
    let Some(d) = data_dir() else { return };
    let dir = tempfile::tempdir().expect("tmp");
    for (rel, layout, mass, height) in [
        ("balance/BDS/BDS00001.txt", "bds", "54.2", "1.575"),
        ("balance/PDS/PDS13OR1grf.txt", "pds", "65.0", "1.70"),
    ] {
        let file = d.join(rel);
        let manifest = dir.path().join(format!("{layout}.toml"));
        std::fs::write(
            &manifest,
            format!(
                "[subject]\nmass_kg = {mass}\nheight_m = {height}\n\n[text]\nlayout = \"{layout}\"\n\n[[trial]]\nfile = {:?}\nmotion = \"quiet\"\n",
                file.display().to_string()
            ),
        )
        .expect("manifest");
        let m = manifest.to_str().expect("path");
        let run = |args: &[&str]| {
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
        };
        let out_dir = dir.path().join(format!("{layout}-processed"));
        run(&["process", m, "--out", out_dir.to_str().expect("path")]);
        let stem = file
            .file_stem()
            .expect("stem")
            .to_string_lossy()
            .into_owned();
        assert!(out_dir.join(format!("{stem}.csv")).exists(), "{rel}");
        let v: serde_json::Value =
            serde_json::from_str(&run(&["identify", m, "--bootstrap", "20", "--json"]))
                .expect("json");
        let c = &v["conditions"]["default"];
        for limit in ["zmp_min_m", "zmp_max_m"] {
            assert_eq!(c[limit]["status"], "not_identifiable", "{rel}: {limit}");
        }
        let session: serde_json::Value =
            serde_json::from_str(&run(&["sway", m, "--json"])).expect("json");
        let single: serde_json::Value = serde_json::from_str(&run(&[
            "sway",
            file.to_str().expect("path"),
            "--json",
            "--height-m",
            height,
        ]))
        .expect("json");
        let t = &session["trials"][0];
        assert_eq!(t["status"], "measured", "{rel}");
        assert_eq!(t["report"]["measures"], single["measures"], "{rel}");
        assert_eq!(
            t["report"]["com"]["measures"], single["com"]["measures"],
            "{rel}"
        );
    }
}

/// `comzmp batch` over three simulated sessions, a session of the BDS file and a broken manifest:
/// one table with all four sessions; the broken one reported and skipped.
#[test]
fn a_batch_with_the_bds_file_gives_one_table() {
    let Some(d) = data_dir() else { return };
    let dir = tempfile::tempdir().expect("tmp");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_comzmp"))
            .args(args)
            .output()
            .expect("run")
    };
    let mut manifests = Vec::new();
    for seed in 1..=3 {
        let sim = dir.path().join(format!("sim{seed}"));
        let s = sim.to_str().expect("path").to_string();
        assert!(
            run(&[
                "simulate",
                "--out",
                &s,
                "--seed",
                &seed.to_string(),
                "--trials-per-type",
                "1"
            ])
            .status
            .success()
        );
        manifests.push(sim.join("session.toml").display().to_string());
    }
    let bds = dir.path().join("bds.toml");
    std::fs::write(
        &bds,
        format!(
            "[subject]\nid = \"BDS subject 1\"\nmass_kg = 54.2\nheight_m = 1.575\n\n[text]\nlayout = \"bds\"\n\n[[trial]]\nfile = {:?}\nmotion = \"quiet\"\ncondition = \"open firm\"\n",
            d.join("balance/BDS/BDS00001.txt").display().to_string()
        ),
    )
    .expect("manifest");
    let broken = dir.path().join("broken.toml");
    std::fs::write(
        &broken,
        "[subject]\nmass_kg = 70\n[[trial]]\nfile = \"missing.c3d\"\nmotion = \"a\"\n",
    )
    .expect("manifest");
    manifests.push(bds.display().to_string());
    manifests.push(broken.display().to_string());
    let out = dir.path().join("out");
    let mut args: Vec<&str> = vec!["batch"];
    args.extend(manifests.iter().map(String::as_str));
    let o = out.display().to_string();
    args.extend(["--out", &o, "--bootstrap", "20"]);
    let r = run(&args);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(
        err.contains("4 sessions done") && err.contains("1 failed"),
        "{err}"
    );
    let table = std::fs::read_to_string(out.join("batch.csv")).expect("table");
    for s in ["sim1,", "sim2,", "sim3,", "BDS subject 1,"] {
        assert!(table.lines().any(|l| l.starts_with(s)), "{s}: {table}");
    }
    assert!(table.contains(",BDS00001.txt,") || table.contains("BDS00001.txt"));
    assert!(
        table
            .lines()
            .any(|l| l.starts_with("BDS subject 1,") && l.contains(",f95_ml_hz,"))
    );
}

/// `comzmp import bds` of the data set's metadata and the one trial file here: a manifest for
/// subject 1 (its mass, height and the trial's conditions), which `comzmp batch` runs.
#[test]
fn import_bds_writes_manifests_that_batch_runs() {
    let Some(d) = data_dir() else { return };
    let dir = tempfile::tempdir().expect("tmp");
    let bds = d.join("balance/BDS");
    let out = dir.path().join("sessions");
    let r = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .arg("import")
        .arg("bds")
        .arg(bds.join("BDSinfo.txt"))
        .arg(&bds)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let manifest = out.join("bds-subject-001/session.toml");
    let text = std::fs::read_to_string(&manifest).expect("manifest");
    assert!(
        text.contains("mass_kg = 54.2") && text.contains("height_m = 1.575"),
        "{text}"
    );
    assert!(text.contains("condition = \"open-firm\""), "{text}");
    let res = dir.path().join("results");
    let r = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .arg("batch")
        .arg(&manifest)
        .arg("--out")
        .arg(&res)
        .args(["--bootstrap", "10"])
        .output()
        .expect("run");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let table = std::fs::read_to_string(res.join("batch.csv")).expect("table");
    assert!(
        table
            .lines()
            .any(|l| l.starts_with("BDS subject 1,") && l.contains(",path_length_m,"))
    );
}
