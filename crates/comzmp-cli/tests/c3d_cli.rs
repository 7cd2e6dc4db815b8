//! CLI tests of inspect, cop and convert on a C3D file written in a temporary folder.

mod common;
use common::*;
use comzmp_io::c3d::{C3dWriter, WriteAnalog, WritePlate};
use std::path::{Path, PathBuf};

/// A standing subject on one TYPE 2 plate (z down, corners in the lab): 700 N with the COP at
/// (0.30, 0.20) m in the lab, which needs Mx, My at the transducer for ORIGIN (0, 0, -0.04) m.
fn write_trial(dir: &Path) -> PathBuf {
    let frames = 10;
    let spf = 10;
    let n = frames * spf;
    // Plate frame: x along lab x, y along -lab y, z down (corners +x+y, -x+y, -x-y, +x-y of the plate).
    let corners = [
        [0.5, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.6, 0.0],
        [0.5, 0.6, 0.0],
    ];
    // Centre (0.25, 0.3). COP (0.30, 0.20) in the lab is (0.05, 0.10) in the plate frame.
    // Plate stores the reaction in the plate frame: Fz = -700 (up is -z).
    let (fz, cx, cy, oz) = (-700.0, 0.05, 0.10, -0.04);
    // COP = (-My_s/Fz, Mx_s/Fz) with M_s = M_o + F x r, r = (0, 0, oz), F = (0, 0, fz): F x r = 0.
    let (mx, my) = (cy * fz, -cx * fz);
    let ch = |label: &str, unit: &str, v: f64| WriteAnalog {
        label: label.into(),
        description: String::new(),
        unit: unit.into(),
        values: vec![v; n],
    };
    let w = C3dWriter {
        point_rate_hz: 100.0,
        points: vec![("CentreOfMass".into(), String::new())],
        positions_m: (0..frames)
            .map(|f| [0.3, 0.2 + 0.001 * f as f64, 1.0])
            .collect(),
        n_frames: frames,
        analog_per_frame: spf,
        analog: vec![
            ch("Fx", "N", 0.0),
            ch("Fy", "N", 0.0),
            ch("Fz", "N", fz),
            ch("Mx", "Nmm", mx * 1e3),
            ch("My", "Nmm", my * 1e3),
            ch("Mz", "Nmm", 0.0),
        ],
        plates: vec![WritePlate {
            kind: 2,
            corners_m: corners,
            origin_m: [0.0, 0.0, oz],
            channels: vec![1, 2, 3, 4, 5, 6],
            cal_matrix: None,
            cop_poly: None,
        }],
        events: vec![],
        software: String::new(),
        zero_frames: [0, 0],
        first_frame: 1,
    };
    let p = dir.join("trial.c3d");
    std::fs::write(&p, w.to_bytes().expect("bytes")).expect("write");
    p
}

#[test]
fn inspect_cop_and_convert() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trial = write_trial(dir.path());
    let t = trial.display().to_string();
    let out = comzmp(&["inspect", &t]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("force plates  1") && text.contains("TYPE 2"),
        "{text}"
    );
    assert!(text.contains("max 700.0 N"), "{text}");

    let cop = dir.path().join("cop.csv");
    let out = comzmp(&["cop", &t, "--plates", "1", "-o", &cop.display().to_string()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(&cop).expect("cop");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("time_s,p1_fx_n,p1_fy_n,p1_fz_n,p1_cop_x_m,p1_cop_y_m,net_cop_x_m,net_cop_y_m")
    );
    let row: Vec<f64> = lines
        .next()
        .expect("row")
        .split(',')
        .map(|v| v.parse().expect("num"))
        .collect();
    assert!((row[3] - 700.0).abs() < 1e-3, "{row:?}");
    assert!(
        (row[4] - 0.30).abs() < 1e-6 && (row[5] - 0.20).abs() < 1e-6,
        "{row:?}"
    );
    assert!(
        (row[6] - 0.30).abs() < 1e-6 && (row[7] - 0.20).abs() < 1e-6,
        "{row:?}"
    );
    assert_eq!(csv.lines().count(), 101);

    for (to, check) in [
        ("csv", "CentreOfMass_x_m"),
        ("trc", "PathFileType"),
        ("mot", "ground_force_1_vz"),
        ("c3d", ""),
    ] {
        let o = dir.path().join(format!("out.{to}"));
        let out = comzmp(&["convert", &t, "--to", to, "-o", &o.display().to_string()]);
        assert!(
            out.status.success(),
            "{to}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let bytes = std::fs::read(&o).expect("output");
        assert!(String::from_utf8_lossy(&bytes).contains(check), "{to}");
    }
    // The converted C3D gives the same COP.
    let cop2 = dir.path().join("cop2.csv");
    let conv = dir.path().join("out.c3d").display().to_string();
    assert!(
        comzmp(&["cop", &conv, "-o", &cop2.display().to_string()])
            .status
            .success()
    );
    assert_eq!(std::fs::read_to_string(&cop2).expect("cop2"), csv);
    // Never over the input.
    let out = comzmp(&["convert", &t, "--to", "c3d", "-o", &t]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn malformed_c3d_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trial = write_trial(dir.path());
    let bytes = std::fs::read(&trial).expect("read");
    let cut = dir.path().join("cut.c3d");
    std::fs::write(&cut, &bytes[..bytes.len() - 1024]).expect("write");
    let c = cut.display().to_string();
    let out = comzmp(&["inspect", &c]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cut.c3d") && err.contains("truncated"),
        "{err}"
    );
    let out = comzmp(&[
        "cop",
        &trial.display().to_string(),
        "--plates",
        "3",
        "-o",
        "x.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no force platform 3"));
}

#[test]
fn opensim_and_text_inputs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mot = dir.path().join("grf.mot");
    std::fs::write(
        &mot,
        "grf\nversion=1\nnRows=2\nnColumns=7\ninDegrees=yes\nendheader\n\
         time\tground_force_vx\tground_force_vy\tground_force_vz\tground_force_px\tground_force_py\tground_force_pz\n\
         0\t1\t700\t2\t0.3\t0\t0.1\n0.01\t1\t5\t2\t0.4\t0\t0.2\n",
    )
    .expect("write");
    let m = mot.display().to_string();
    let out = comzmp(&["inspect", &m]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("ground force  ground_force_v*"));
    let cop = dir.path().join("cop.csv");
    let out = comzmp(&[
        "cop",
        &m,
        "--vertical",
        "y",
        "-o",
        &cop.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(&cop).expect("cop");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "time_s,g1_fx_n,g1_fy_n,g1_fz_n,g1_cop_x_m,g1_cop_z_m,net_cop_x_m,net_cop_z_m"
    );
    assert_eq!(lines[1], "0,1,700,2,0.3,0.1,0.3,0.1");
    // 5 N is below the 20 N threshold: no COP.
    assert_eq!(lines[2], "0.01,1,5,2,NaN,NaN,NaN,NaN");

    let trc = dir.path().join("m.trc");
    std::fs::write(
        &trc,
        "PathFileType\t4\t(X/Y/Z)\tm.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
         100\t100\t2\t1\tmm\t100\t1\t2\nFrame#\tTime\tCOM\t\t\n\t\tX1\tY1\tZ1\n\n1\t0\t10\t20\t1000\n2\t0.01\t11\t21\t1001\n",
    )
    .expect("write");
    let c3d = dir.path().join("m.c3d");
    let out = comzmp(&[
        "convert",
        &trc.display().to_string(),
        "--to",
        "c3d",
        "-o",
        &c3d.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c = comzmp_io::c3d::C3d::from_path(&c3d).expect("read");
    assert_eq!(c.points.info[0].label, "COM");
    assert!((c.points.positions_m[1][0] - 0.011).abs() < 1e-9);

    let txt = dir.path().join("q.txt");
    std::fs::write(&txt, "Time[s]\tCOPx[cm]\n0.01\t-7.5\n0.02\t-7.4\n").expect("write");
    let out_csv = dir.path().join("q.csv");
    let out = comzmp(&[
        "convert",
        &txt.display().to_string(),
        "--to",
        "csv",
        "-o",
        &out_csv.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = std::fs::read_to_string(&out_csv).expect("csv");
    let rows: Vec<&str> = got.lines().collect();
    assert_eq!(rows[0], "time_s,COPx_m");
    let last: Vec<f64> = rows[2]
        .split(',')
        .map(|v| v.parse().expect("num"))
        .collect();
    assert!(
        (last[0] - 0.02).abs() < 1e-15 && (last[1] + 0.074).abs() < 1e-15,
        "{got}"
    );
    // Units and the time column can be given on the command line.
    let plain = dir.path().join("plain.csv");
    std::fs::write(&plain, "t;cop\n0;12\n0.5;13\n").expect("write");
    let p = plain.display().to_string();
    let out_csv2 = dir.path().join("plain-si.csv");
    let out = comzmp(&[
        "convert",
        &p,
        "--time-column",
        "t",
        "--delimiter",
        "semicolon",
        "--unit",
        "cop=mm",
        "--to",
        "csv",
        "-o",
        &out_csv2.display().to_string(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&out_csv2).expect("csv"),
        "time_s,cop_m\n0,0.012\n0.5,0.013\n"
    );
    let bad = dir.path().join("bad.txt");
    std::fs::write(&bad, "Time,x\n0,1\n0.1,zz\n").expect("write");
    let out = comzmp(&["inspect", &bad.display().to_string()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 3"));
}
