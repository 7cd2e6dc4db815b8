//! `comzmp process` on simulated sessions, against the simulator's truth.

mod common;
use common::*;
use serde_json::Value;
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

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
    let mut per_trial: HashMap<String, Vec<(f64, f64, f64)>> = HashMap::new();
    for l in &loci {
        per_trial.entry(l["trial"].clone()).or_default().push((
            l["x"].parse().expect("x"),
            l["xd"].parse().expect("xd"),
            l["xdd"].parse().expect("xdd"),
        ));
    }
    let (mut sx, mut sxd, mut sxdd, mut n) = (0.0, 0.0, 0.0, 0usize);
    for r in &summary {
        let t = by_file[&r["file"]];
        let release = t["release_s"].as_f64().expect("release");
        let reference = t["reference_m"].as_f64().expect("reference");
        let rows = csv(&out.join(&r["output"]));
        let rate = 1.0 / rows[1]["time_s"].parse::<f64>().expect("dt");
        for (k, (x, xd, xdd)) in per_trial[&r["file"]].iter().enumerate() {
            let time = release + 0.01 * k as f64;
            // After a 0.1 s guard, and not within 0.5 s of the recording's end (the filter's edge).
            let i = (time * rate).round() as usize;
            if k < 10 || i + (0.5 * rate) as usize >= rows.len() {
                continue;
            }
            let px: f64 = rows[i]["x_m"].parse().expect("x");
            let pxd: f64 = rows[i]["xd_m_s"].parse().expect("xd");
            let pxdd: f64 = rows[i]["xdd_m_s2"].parse().expect("xdd");
            sx += (px - reference - x).powi(2);
            sxd += (pxd - xd).powi(2);
            sxdd += (pxdd - xdd).powi(2);
            n += 1;
        }
    }
    let rms = |s: f64| (s / n as f64).sqrt();
    let (rx, rxd, rxdd) = (rms(sx), rms(sxd), rms(sxdd));
    eprintln!(
        "RMS after the valid start over {n} samples: x {:.2} mm, xd {:.2} mm/s, xdd {:.4} m/s^2",
        rx * 1e3,
        rxd * 1e3,
        rxdd
    );
    // Targets of the processing issue: x < 1 mm, xd < 5 mm/s, xdd < 0.05 m/s^2.
    assert!(
        rx < 0.001 && rxd < 0.005 && rxdd < 0.05,
        "x {rx} m, xd {rxd} m/s, xdd {rxdd} m/s^2"
    );
}

/// A subject caught by a spotter: from 3 s on the feet carry half the body weight. The trial is
/// trimmed there (0.1 s before), with a warning; the untouched trial is not.
#[test]
fn a_caught_subject_is_trimmed_where_the_feet_unload() {
    use comzmp_io::c3d::{C3d, C3dWriter};
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    run(&[
        "simulate",
        "--out",
        &sim.display().to_string(),
        "--trials-per-type",
        "1",
        "--condition",
        "uncontrolled",
    ]);
    let trial = sim.join("trials/uncontrolled_d_left_01.c3d");
    let c = C3d::from_path(&trial).expect("read");
    let mut w = C3dWriter::from_c3d(&c, "trial").expect("writer");
    let from = (3.0 * c.analog.rate_hz) as usize;
    // Plates 1 and 2 (the feet) are channels 1 to 12: force and moment halve together (same COP).
    for ch in &mut w.analog[..12] {
        for v in &mut ch.values[from..] {
            *v *= 0.5;
        }
    }
    let caught = sim.join("trials/caught.c3d");
    std::fs::write(&caught, w.to_bytes().expect("bytes")).expect("write");
    let manifest = std::fs::read_to_string(sim.join("session.toml")).expect("manifest");
    let extra = "\n[[trial]]\nfile = \"trials/caught.c3d\"\nmotion = \"d\"\ncondition = \"uncontrolled-height\"\n";
    std::fs::write(sim.join("session.toml"), manifest + extra).expect("manifest");
    let out = dir.path().join("out");
    run(&[
        "process",
        &sim.join("session.toml").display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    let summary = csv(&out.join("summary.csv"));
    assert_eq!(summary.len(), 5, "{summary:?}");
    let original = summary
        .iter()
        .find(|r| r["file"] == "trials/uncontrolled_d_left_01.c3d")
        .expect("original");
    let trimmed = &summary[4];
    assert!(original["warnings"].is_empty(), "{original:?}");
    assert!(trimmed["warnings"].contains("trimmed at"), "{trimmed:?}");
    let end: f64 = trimmed["valid_end_s"].parse().expect("end");
    assert!((2.85..=2.95).contains(&end), "trimmed at {end} s");
    let rows = csv(&out.join("caught.csv"));
    let last_valid = rows
        .iter()
        .rposition(|r| r["valid"] == "1")
        .expect("valid rows");
    let t: f64 = rows[last_valid]["time_s"].parse().expect("time");
    assert!(
        (t - end).abs() <= 0.006,
        "last valid row at {t} s, end {end} s"
    );
}

fn column(rows: &[HashMap<String, String>], name: &str) -> Vec<f64> {
    rows.iter()
        .map(|r| r[name].parse().expect("number"))
        .collect()
}

/// Force integration on simulated quiet standing agrees with the recorded COM point; on a fall it is
/// refused with a message naming the file and the fix. (With P1 the simulated sway is driven by a
/// torque about the COM, which shifts the COP off the COM where the force is zero: the zero-point
/// premise fails there, so this uses the plain subject.)
#[test]
fn force_integration_follows_the_com_point_on_quiet_standing_and_refuses_falls() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("quiet");
    run(&[
        "simulate",
        "--protocol",
        "quiet",
        "--out",
        &sim.display().to_string(),
        "--trials-per-type",
        "2",
        "--condition",
        "controlled",
    ]);
    let manifest = std::fs::read_to_string(sim.join("session.toml")).expect("manifest");
    let point_out = dir.path().join("point");
    run(&[
        "process",
        &sim.join("session.toml").display().to_string(),
        "--out",
        &point_out.display().to_string(),
    ]);
    let force_manifest = manifest.replace("source = \"point\"", "source = \"force-integration\"");
    assert!(
        force_manifest.contains("force-integration"),
        "{force_manifest}"
    );
    std::fs::write(sim.join("force.toml"), &force_manifest).expect("manifest");
    let force_out = dir.path().join("force");
    run(&[
        "process",
        &sim.join("force.toml").display().to_string(),
        "--out",
        &force_out.display().to_string(),
    ]);
    let summary = csv(&point_out.join("summary.csv"));
    let (mut s, mut n, mut range) = (0.0, 0usize, 0.0f64);
    for r in &summary {
        let p = csv(&point_out.join(&r["output"]));
        let f = csv(&force_out.join(&r["output"]));
        let (xp, xf) = (column(&p, "x_m"), column(&f, "x_m"));
        let lo = xp.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = xp.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        range = range.max(hi - lo);
        // Away from the ends, where the integration's boundary segments are extrapolated.
        let m = xp.len() / 10;
        for i in m..xp.len() - m {
            s += (xp[i] - xf[i]).powi(2);
            n += 1;
        }
    }
    let rms = (s / n as f64).sqrt();
    eprintln!(
        "force integration vs COM point on quiet standing: RMS {:.2} mm over {n} samples (sway range up to {:.1} mm)",
        rms * 1e3,
        range * 1e3
    );
    assert!(rms < 0.001, "RMS {rms} m");
    // A fall: the horizontal force keeps its sign, and the method is refused.
    let falls = dir.path().join("falls");
    run(&[
        "simulate",
        "--out",
        &falls.display().to_string(),
        "--trials-per-type",
        "1",
        "--condition",
        "controlled",
    ]);
    let m = std::fs::read_to_string(falls.join("session.toml"))
        .expect("manifest")
        .replace("source = \"point\"", "source = \"force-integration\"");
    std::fs::write(falls.join("force.toml"), m).expect("manifest");
    let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args([
            "process",
            &falls.join("force.toml").display().to_string(),
            "--out",
            &dir.path().join("f").display().to_string(),
        ])
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("quiet standing") && err.contains(".c3d"),
        "{err}"
    );
}

/// The COM from an OpenSim `.sto` per trial (Y-up ground frame, lateral along Z, half the C3D's
/// rate) gives the same processed state as the C3D's own COM point.
#[test]
fn opensim_com_files_give_the_same_state_as_the_com_point() {
    use comzmp_io::c3d::C3d;
    use std::fmt::Write as _;
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    run(&[
        "simulate",
        "--out",
        &sim.display().to_string(),
        "--trials-per-type",
        "1",
        "--condition",
        "controlled",
    ]);
    let manifest = std::fs::read_to_string(sim.join("session.toml")).expect("manifest");
    let mut opensim = manifest.replace(
        "source = \"point\"",
        "source = \"opensim\"\nfile_lateral_axis = \"z\"\nfile_vertical_axis = \"y\"",
    );
    opensim = opensim.replace("point = \"CentreOfMass\"", "point = \"center_of_mass\"");
    for entry in std::fs::read_dir(sim.join("trials")).expect("trials") {
        let path = entry.expect("entry").path();
        let c = C3d::from_path(&path).expect("c3d");
        let p = c.points.find("CentreOfMass").expect("com");
        let traj = c.points.trajectory(p);
        let rate = c.points.rate_hz;
        let rows: Vec<(f64, [f64; 3])> = traj
            .iter()
            .enumerate()
            .step_by(2)
            .map(|(k, q)| (k as f64 / rate, *q))
            .collect();
        let mut sto = format!(
            "Positions\nversion=1\nnRows={}\nnColumns=4\ninDegrees=no\nendheader\ntime\tcenter_of_mass_X\tcenter_of_mass_Y\tcenter_of_mass_Z\n",
            rows.len()
        );
        for (t, q) in &rows {
            // OpenSim ground: X forward (lab -y), Y up (lab z), Z lateral (lab x).
            let _ = writeln!(sto, "{t}\t{}\t{}\t{}", -q[1], q[2], q[0]);
        }
        let stem = path
            .file_stem()
            .expect("stem")
            .to_string_lossy()
            .to_string();
        std::fs::write(sim.join(format!("trials/{stem}_pos_global.sto")), sto).expect("sto");
        let rel = format!("file = \"trials/{stem}.c3d\"");
        opensim = opensim.replace(
            &rel,
            &format!("{rel}\ncom_file = \"trials/{stem}_pos_global.sto\""),
        );
    }
    std::fs::write(sim.join("opensim.toml"), &opensim).expect("manifest");
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run(&[
        "process",
        &sim.join("session.toml").display().to_string(),
        "--out",
        &a.display().to_string(),
    ]);
    run(&[
        "process",
        &sim.join("opensim.toml").display().to_string(),
        "--out",
        &b.display().to_string(),
    ]);
    let summary = csv(&a.join("summary.csv"));
    assert_eq!(summary.len(), 4);
    let (mut s, mut n) = (0.0, 0usize);
    for r in &summary {
        let (pa, pb) = (csv(&a.join(&r["output"])), csv(&b.join(&r["output"])));
        let (xa, xb) = (column(&pa, "x_m"), column(&pb, "x_m"));
        let (za, zb) = (column(&pa, "z_m"), column(&pb, "z_m"));
        assert_eq!(xa.len(), xb.len());
        for i in 0..xa.len() - 2 {
            s += (xa[i] - xb[i]).powi(2) + (za[i] - zb[i]).powi(2);
            n += 1;
        }
    }
    let rms = (s / n as f64).sqrt();
    eprintln!(
        "OpenSim COM vs C3D point: RMS {:.3} mm over {n} samples",
        rms * 1e3
    );
    assert!(rms < 5e-4, "RMS {rms} m");
}

/// A COM point missing in most frames is an error naming the file, not a silently filled curve.
#[test]
fn a_mostly_missing_com_is_refused() {
    use comzmp_io::c3d::{C3d, C3dWriter};
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    run(&[
        "simulate",
        "--out",
        &sim.display().to_string(),
        "--trials-per-type",
        "1",
        "--condition",
        "controlled",
    ]);
    let trial = sim.join("trials/controlled_a_left_01.c3d");
    let c = C3d::from_path(&trial).expect("read");
    let mut w = C3dWriter::from_c3d(&c, "trial").expect("writer");
    let n = w.positions_m.len();
    for p in &mut w.positions_m[..n * 3 / 5] {
        *p = [f64::NAN; 3];
    }
    std::fs::write(&trial, w.to_bytes().expect("bytes")).expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args([
            "process",
            &sim.join("session.toml").display().to_string(),
            "--out",
            &dir.path().join("out").display().to_string(),
        ])
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("controlled_a_left_01.c3d") && err.contains("COM is missing"),
        "{err}"
    );
}

#[test]
fn outputs_are_named_from_the_path_and_never_overwrite_each_other() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    run(&[
        "simulate",
        "--out",
        &sim.display().to_string(),
        "--trials-per-type",
        "2",
        "--condition",
        "controlled",
        "--protocol",
        "push",
    ]);
    // Two trials called trial.c3d in two folders, and one called summary.c3d.
    for (from, to) in [
        ("controlled_push_left_01.c3d", "s1/trial.c3d"),
        ("controlled_push_right_02.c3d", "s2/trial.c3d"),
    ] {
        std::fs::create_dir_all(sim.join(to).parent().unwrap()).unwrap();
        std::fs::copy(sim.join("trials").join(from), sim.join(to)).unwrap();
    }
    std::fs::copy(
        sim.join("trials/controlled_push_left_01.c3d"),
        sim.join("summary.c3d"),
    )
    .unwrap();
    let text = std::fs::read_to_string(sim.join("session.toml")).unwrap();
    let head = &text[..text.find("[[trial]]").unwrap()];
    let mut manifest = head.to_string();
    for f in ["s1/trial.c3d", "s2/trial.c3d", "summary.c3d"] {
        manifest += &format!("[[trial]]\nfile = \"{f}\"\nmotion = \"push\"\n\n");
    }
    let m = sim.join("renamed.toml");
    std::fs::write(&m, &manifest).unwrap();
    let out = dir.path().join("out");
    run(&[
        "process",
        &m.display().to_string(),
        "--out",
        &out.display().to_string(),
    ]);
    for f in [
        "s1_trial.csv",
        "s2_trial.csv",
        "summary_2.csv",
        "summary.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let summary = csv(&out.join("summary.csv"));
    let outputs: Vec<&str> = summary.iter().map(|r| r["output"].as_str()).collect();
    assert_eq!(outputs, ["s1_trial.csv", "s2_trial.csv", "summary_2.csv"]);
    // A trial listed twice, and two conditions that map to one file name: exit 2, line and fix.
    let refused = |text: &str, needles: &[&str]| {
        std::fs::write(&m, text).unwrap();
        let (code, err) = run_status(&[
            "process",
            &m.display().to_string(),
            "--out",
            &out.display().to_string(),
        ]);
        assert_eq!(code, Some(2), "{err}");
        assert!(needles.iter().all(|n| err.contains(n)), "{err}");
    };
    refused(
        &(manifest.clone() + "[[trial]]\nfile = \"./s1/trial.c3d\"\nmotion = \"push\"\n"),
        &["listed already", "line"],
    );
    refused(
        &(head.to_string()
            + "[[trial]]\nfile = \"s1/trial.c3d\"\nmotion = \"push\"\ncondition = \"height ctl\"\n\n[[trial]]\nfile = \"s2/trial.c3d\"\nmotion = \"push\"\ncondition = \"height-ctl\"\n"),
        &["would share their output files", "rename one"],
    );
}

#[test]
fn simulate_refuses_a_folder_it_did_not_write() {
    let dir = tempfile::tempdir().expect("tempdir");
    let own = dir.path().join("own");
    std::fs::create_dir_all(&own).unwrap();
    std::fs::write(own.join("session.toml"), "my own manifest").unwrap();
    let o = own.display().to_string();
    let (code, err) = run_status(&["simulate", "--out", &o, "--trials-per-type", "1"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(own.join("session.toml")).unwrap(),
        "my own manifest"
    );
    // An earlier simulation's folder is simulate's own: rewritten; --force writes anywhere.
    let sim = dir.path().join("sim").display().to_string();
    for _ in 0..2 {
        run(&["simulate", "--out", &sim, "--trials-per-type", "1"]);
    }
    run(&["simulate", "--out", &o, "--trials-per-type", "1", "--force"]);
    assert!(
        std::fs::read_to_string(own.join("session.toml"))
            .unwrap()
            .contains("[[trial]]")
    );
}

/// The lab turned so that y is up and the old lateral x is z: (x, y, z) -> (y, z, x), a rotation.
fn to_y_up(p: [f64; 3]) -> [f64; 3] {
    [p[1], p[2], p[0]]
}

/// Every trial of the simulated session in `sim` rewritten by `change` into `to/trials/` (same file
/// names); the first (original, rewritten) pair of paths.
fn rewrite_trials(
    sim: &std::path::Path,
    to: &std::path::Path,
    change: impl Fn(&mut comzmp_io::c3d::C3dWriter),
) -> (std::path::PathBuf, std::path::PathBuf) {
    use comzmp_io::c3d::{C3d, C3dWriter};
    std::fs::create_dir_all(to.join("trials")).expect("mkdir");
    let mut one = None;
    for e in std::fs::read_dir(sim.join("trials")).expect("trials") {
        let path = e.expect("entry").path();
        let c = C3d::from_path(&path).expect("read");
        let mut w = C3dWriter::from_c3d(&c, "sim").expect("writer");
        change(&mut w);
        let out = to.join("trials").join(path.file_name().expect("name"));
        std::fs::write(&out, w.to_bytes().expect("bytes")).expect("write");
        one.get_or_insert((path, out));
    }
    one.expect("a trial")
}

#[test]
fn a_y_up_lab_gives_the_same_trials_as_the_z_up_lab_it_turns() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim");
    let yup = dir.path().join("yup");
    run(&[
        "simulate",
        "--out",
        &sim.display().to_string(),
        "--trials-per-type",
        "2",
        "--seed",
        "5",
    ]);
    let one = rewrite_trials(&sim, &yup, |w| {
        for p in &mut w.positions_m {
            *p = to_y_up(*p);
        }
        for plate in &mut w.plates {
            for corner in &mut plate.corners_m {
                *corner = to_y_up(*corner);
            }
        }
    });
    let manifest = std::fs::read_to_string(sim.join("session.toml")).expect("manifest");
    assert!(manifest.contains("lateral_axis = \"x\"\nvertical_axis = \"z\""));
    let turned = manifest.replace(
        "lateral_axis = \"x\"\nvertical_axis = \"z\"",
        "lateral_axis = \"z\"\nvertical_axis = \"y\"",
    );
    std::fs::write(yup.join("session.toml"), &turned).expect("manifest");
    let process = |folder: &Path| {
        run(&[
            "process",
            &folder.join("session.toml").display().to_string(),
            "--out",
            &folder.join("out").display().to_string(),
        ]);
    };
    process(&sim);
    process(&yup);
    let mut compared = 0;
    for e in std::fs::read_dir(sim.join("out")).expect("out") {
        let name = e.expect("entry").file_name();
        let (a, b) = (
            csv(&sim.join("out").join(&name)),
            csv(&yup.join("out").join(&name)),
        );
        assert_eq!(a.len(), b.len(), "{name:?}");
        for (ra, rb) in a.iter().zip(&b) {
            for (key, va) in ra {
                let vb = &rb[key];
                match (va.parse::<f64>(), vb.parse::<f64>()) {
                    (Ok(x), Ok(y)) => assert!(
                        (x - y).abs() <= 1e-9 * (1.0 + x.abs()) || (x.is_nan() && y.is_nan()),
                        "{name:?} {key}: {x} against {y}"
                    ),
                    _ => assert_eq!(va, vb, "{name:?} {key}"),
                }
            }
        }
        compared += 1;
    }
    assert!(compared >= 17, "{compared} files compared");
    // `cop` on a turned file names its COP columns by the lab axes across y, and they are the
    // z-up lab's (y, x) COP.
    let (z_file, y_file) = one;
    let cop = |file: &Path, out: &str| {
        let o = dir.path().join(out);
        run(&[
            "cop",
            &file.display().to_string(),
            "--plates",
            "1,2",
            "-o",
            &o.display().to_string(),
        ]);
        csv(&o)
    };
    let (za, ya) = (cop(&z_file, "z.csv"), cop(&y_file, "y.csv"));
    assert!(ya[0].contains_key("net_cop_x_m") && ya[0].contains_key("net_cop_z_m"));
    assert!(ya[0].contains_key("p1_cop_z_m") && !ya[0].contains_key("p1_cop_y_m"));
    let mut loaded = 0;
    for (rz, ry) in za.iter().zip(&ya) {
        for (zk, yk) in [
            ("net_cop_x_m", "net_cop_z_m"),
            ("net_cop_y_m", "net_cop_x_m"),
            ("p1_fz_n", "p1_fy_n"),
        ] {
            let (x, y): (f64, f64) = (rz[zk].parse().expect("num"), ry[yk].parse().expect("num"));
            assert!(
                (x - y).abs() <= 1e-9 * (1.0 + x.abs()) || (x.is_nan() && y.is_nan()),
                "{zk} {x} against {yk} {y}"
            );
        }
        loaded += usize::from(rz["p1_fz_n"].parse::<f64>().expect("num") > 100.0);
    }
    assert!(loaded > 100, "{loaded} loaded samples");
    // The manifest's vertical must agree with the plates': a Z-up manifest on the turned files is
    // refused with the fix.
    std::fs::write(
        yup.join("session.toml"),
        turned.replace(
            "lateral_axis = \"z\"\nvertical_axis = \"y\"",
            "lateral_axis = \"x\"\nvertical_axis = \"z\"",
        ),
    )
    .expect("manifest");
    let (code, err) = run_status(&[
        "process",
        &yup.join("session.toml").display().to_string(),
        "--out",
        &yup.join("out2").display().to_string(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("vertical_axis = \"y\""), "{err}");
    // The assist plate gives only its lateral force: mounted upright (its normal along lab y) it
    // does not make the foot plates' floor ambiguous.
    let wall = dir.path().join("wall");
    rewrite_trials(&sim, &wall, |w| {
        for corner in &mut w.plates[2].corners_m {
            *corner = [corner[0], corner[2], corner[1]];
        }
    });
    std::fs::write(wall.join("session.toml"), &manifest).expect("manifest");
    run(&[
        "process",
        &wall.join("session.toml").display().to_string(),
        "--out",
        &wall.join("out").display().to_string(),
    ]);
}
