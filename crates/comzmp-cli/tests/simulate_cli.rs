//! `comzmp simulate`: the files a lab would write, physically consistent, reproducible.

use comzmp_io::c3d::C3d;
use comzmp_io::forceplate::{PlateOptions, ZeroPolicy, plate_info, plate_signals};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn simulate(out: &Path, extra: &[&str]) {
    let status = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .arg("simulate")
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("run");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
}

#[test]
fn noise_free_files_satisfy_newton_and_the_zmp_relation() {
    let dir = tempfile::tempdir().expect("tempdir");
    let params = dir.path().join("p.toml");
    std::fs::write(
        &params,
        "[sensors]\ncom_noise_m = 0.0\nforce_noise_n = 0.0\n",
    )
    .expect("write");
    let out = dir.path().join("s");
    simulate(
        &out,
        &[
            "--trials-per-type",
            "2",
            "--effects",
            "p2",
            "--params",
            &params.display().to_string(),
        ],
    );
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).expect("truth"))
            .expect("json");
    let trials = truth["trials"].as_array().expect("trials");
    assert_eq!(trials.len(), 16);
    let session = std::fs::read_to_string(out.join("session.toml")).expect("session");
    assert_eq!(session.matches("[[trial]]").count(), 16);
    let mut worst_ratio = 0.0f64;
    let mut worst_weight = 0.0f64;
    for t in trials {
        let file = out.join(t["file"].as_str().expect("file"));
        let cond = t["condition"].as_str().expect("condition");
        let mass = truth["conditions"][cond]["mass_kg"].as_f64().expect("mass");
        let c = C3d::from_path(&file).expect("read");
        // Noise-free: every loaded plate counts, however lightly (a threshold would drop a foot
        // that carries a few newtons and bias the net COP by its share).
        let opts = PlateOptions {
            min_fz_n: 1e-9,
            zero: ZeroPolicy::Never,
        };
        let feet: Vec<_> = (1..=2)
            .map(|k| plate_signals(&c, &plate_info(&c, k, "sim").expect("plate"), &opts))
            .collect();
        let com = c
            .points
            .trajectory(c.points.find("CentreOfMass").expect("COM"));
        let spf = c.analog.samples_per_frame;
        for (f, p) in com.iter().enumerate() {
            let i = f * spf;
            let fz: f64 = feet.iter().map(|s| s.force_n[i][2]).sum();
            let fx: f64 = feet.iter().map(|s| s.force_n[i][0]).sum();
            let cop_x: f64 = feet
                .iter()
                .filter(|s| s.cop_m[i][0].is_finite())
                .map(|s| s.force_n[i][2] * s.cop_m[i][0])
                .sum::<f64>()
                / fz;
            // The feet's reaction points from the COP to the COM (Newton with the moment balance of
            // the COM-ZMP model): Fx / Fz = (x - xZ) / z.
            let ratio = (fx * p[2] - fz * (p[0] - cop_x)).abs() / (fz * p[2]);
            if ratio > 1e-6 && std::env::var_os("SIM_DEBUG").is_some() {
                eprintln!(
                    "{} frame {f}: fx {fx} fz {fz} x {} z {} cop {cop_x}",
                    t["file"], p[0], p[2]
                );
            }
            worst_ratio = worst_ratio.max(ratio);
            if cond == "controlled-height" {
                // Constant height: the feet carry the weight exactly.
                worst_weight = worst_weight.max((fz - mass * 9.8).abs() / (mass * 9.8));
            }
        }
    }
    eprintln!("worst Fx/Fz vs (x - xZ)/z: {worst_ratio:.2e}; worst Fz vs m g: {worst_weight:.2e}");
    assert!(worst_ratio < 1e-6, "{worst_ratio}");
    assert!(worst_weight < 1e-6, "{worst_weight}");
}

#[test]
fn sessions_are_reproducible_and_outcomes_follow_the_motion_type() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    simulate(
        &a,
        &[
            "--trials-per-type",
            "2",
            "--seed",
            "5",
            "--condition",
            "controlled",
        ],
    );
    simulate(
        &b,
        &[
            "--trials-per-type",
            "2",
            "--seed",
            "5",
            "--condition",
            "controlled",
        ],
    );
    for f in [
        "truth.json",
        "session.toml",
        "truth_loci.csv",
        "trials/controlled_d_left_01.c3d",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).expect("a"),
            std::fs::read(b.join(f)).expect("b"),
            "{f}"
        );
    }
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("truth.json")).expect("truth"))
            .expect("json");
    for t in truth["trials"].as_array().expect("trials") {
        let fell = t["fell"].as_bool().expect("fell");
        let motion = t["motion"].as_str().expect("motion");
        assert_eq!(fell, motion == "c" || motion == "e", "{t}");
    }
}

#[test]
fn bad_parameter_files_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let params = dir.path().join("p.toml");
    std::fs::write(&params, "[sensors]\ncom_noise = 0.0\n").expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(["simulate", "--out"])
        .arg(dir.path().join("s"))
        .arg("--params")
        .arg(&params)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("p.toml") && err.contains("com_noise"), "{err}");
    // Rates that would run away, and a negative noise, are refused before any work.
    for (text, item) in [
        ("[sensors]\nanalog_rate_hz = 1e7\n", "analog_rate_hz"),
        ("[sensors]\npoint_rate_hz = inf\n", "point_rate_hz"),
        ("[sensors]\nforce_noise_n = -1.0\n", "force_noise_n"),
    ] {
        std::fs::write(&params, text).expect("write");
        let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
            .args(["simulate", "--out"])
            .arg(dir.path().join("s"))
            .arg("--params")
            .arg(&params)
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(item), "{err}");
    }
}

#[test]
fn lateral_axis_and_plate_layout_are_configurable() {
    let dir = tempfile::tempdir().expect("tempdir");
    let params = dir.path().join("p.toml");
    std::fs::write(
        &params,
        "[sensors]\nlateral_axis = \"y\"\ncom_noise_m = 0.0\nforce_noise_n = 0.0\n\
         [plates]\nplate_centres_m = [-0.3, 0.3, 1.2]\n",
    )
    .expect("write");
    let out = dir.path().join("s");
    simulate(
        &out,
        &[
            "--trials-per-type",
            "1",
            "--condition",
            "controlled",
            "--params",
            &params.display().to_string(),
        ],
    );
    let c = C3d::from_path(&out.join("trials/controlled_a_left_01.c3d")).expect("read");
    // Lateral is lab Y: the COM starts offset along Y, not X.
    let com = c.points.trajectory(0);
    assert!(com[0][0].abs() < 1e-9 && com[0][1] > 0.01, "{:?}", com[0]);
    let p2 = plate_info(&c, 2, "sim").expect("plate 2");
    assert!(
        (p2.centre_m[1] - 0.3).abs() < 1e-6 && p2.centre_m[0].abs() < 1e-6,
        "{:?}",
        p2.centre_m
    );
    let p3 = plate_info(&c, 3, "sim").expect("plate 3");
    assert!((p3.centre_m[1] - 1.2).abs() < 1e-6, "{:?}", p3.centre_m);
    let session = std::fs::read_to_string(out.join("session.toml")).expect("session");
    assert!(session.contains("lateral_axis = \"y\""));
}

#[test]
fn the_written_manifest_reads_as_a_session() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("s");
    simulate(&out, &["--trials-per-type", "1"]);
    let s = comzmp_io::session::Session::from_path(&out.join("session.toml")).expect("manifest");
    assert_eq!(s.trials.len(), 8);
    assert_eq!(s.feet, vec![1, 2]);
    assert_eq!(s.assist, Some(3));
    assert!(
        s.trials.iter().all(|t| t.file.exists()),
        "trial files resolve against the manifest"
    );
}

#[test]
fn simulated_files_round_trip_through_our_reader_and_writer() {
    use comzmp_io::c3d::{C3dWriter, read_c3d};
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("s");
    simulate(
        &out,
        &["--trials-per-type", "1", "--condition", "uncontrolled"],
    );
    for e in std::fs::read_dir(out.join("trials")).expect("trials") {
        let p = e.expect("entry").path();
        let a = C3d::from_path(&p).expect("read");
        let bytes = C3dWriter::from_c3d(&a, "sim")
            .expect("writer")
            .to_bytes()
            .expect("bytes");
        let b = read_c3d(&bytes, "copy").expect("read back");
        assert_eq!(
            a.points.positions_m,
            b.points.positions_m,
            "{}",
            p.display()
        );
        assert_eq!(a.analog.channels, b.analog.channels);
        for (x, y) in a.analog.values.iter().zip(&b.analog.values) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "{}", p.display());
        }
    }
}
