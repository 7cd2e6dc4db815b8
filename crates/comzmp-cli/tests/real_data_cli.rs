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
