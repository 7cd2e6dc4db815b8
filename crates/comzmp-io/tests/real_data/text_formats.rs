//! Real-data tests of the text formats (OpenSim .mot/.sto/.trc, delimited text) and of the
//! processing maths on them (filter against scipy, COM from force, segmental COM).

use super::*;

fn text(rel: &str) -> Option<String> {
    data(rel).map(|p| std::fs::read_to_string(p).expect("read"))
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b}");
}

#[test]
fn opensim_mot_cop_columns_load_with_units_and_times() {
    use comzmp_io::table::{ground_reactions, net_cop_of, read_storage};
    let Some(s) = text("opensim/Gait2354_Simbody/subject01_walk1_grf.mot") else {
        return;
    };
    let t = read_storage(&s, "grf.mot").expect("mot");
    // Values read by hand from the file.
    assert_eq!(t.time_s.len(), 1501);
    close(t.time_s[0], 0.0, 0.0, "first time");
    close(t.time_s[1], 0.0017, 1e-12, "second time");
    close(t.time_s[1500], 2.5, 1e-12, "last time");
    let c = |n: &str| t.column(n).unwrap_or_else(|| panic!("column {n}"));
    assert_eq!(c("ground_force_px").unit, "m");
    assert_eq!(c("ground_force_vy").unit, "N");
    assert_eq!(c("ground_torque_y").unit, "N m");
    close(c("ground_force_px").values[0], 0.37898285, 1e-12, "px");
    close(c("ground_force_py").values[0], -0.0075, 1e-12, "py");
    close(c("ground_force_pz").values[0], 0.12774652, 1e-12, "pz");
    close(c("1_ground_force_px").values[0], 0.81009656, 1e-12, "1 px");
    close(c("ground_force_vy").values[0], 745.4661142, 1e-9, "vy");
    close(
        c("ground_force_vx").values[1500],
        121.2435375,
        1e-9,
        "last vx",
    );
    let rate = t.rate_hz().expect("rate");
    assert!((rate - 600.0).abs() < 30.0, "{rate}");
    let grf = ground_reactions(&t);
    assert_eq!(grf.len(), 2);
    // Net COP with Y vertical: at t = 0 both feet load; the result lies between the two COPs.
    let net = net_cop_of(&t, &grf, 1, 20.0);
    let (x0, x1) = (0.37898285, 0.81009656);
    let w0 = 745.4661142;
    let w1 = c("1_ground_force_vy").values[0];
    close(
        net[0][0],
        (w0 * x0 + w1 * x1) / (w0 + w1),
        1e-12,
        "net COP x",
    );
}

#[test]
fn opensim_sto_com_columns_load_with_units_and_times() {
    use comzmp_io::table::read_storage;
    let Some(s) = text("opensim/Gait2354_Simbody/subject01_walk1_BodyKinematics_pos_global.sto")
    else {
        return;
    };
    let t = read_storage(&s, "pos.sto").expect("sto");
    assert_eq!(t.time_s.len(), 29);
    close(t.time_s[0], 0.83, 1e-12, "first time");
    close(t.time_s[28], 1.08, 1e-12, "last time");
    let x = t.column("center_of_mass_X").expect("COM X");
    assert_eq!(x.unit, "m");
    close(x.values[0], 0.5703144710094615, 1e-15, "COM X");
    close(
        t.column("center_of_mass_Y").expect("Y").values[0],
        1.0406316723456204,
        1e-15,
        "COM Y",
    );
    close(
        t.column("center_of_mass_Z").expect("Z").values[0],
        0.038939318092692354,
        1e-15,
        "COM Z",
    );
    close(x.values[28], 0.5590708063896076, 1e-15, "last COM X");
    let Some(v) = text("opensim/Gait2354_Simbody/subject01_walk1_BodyKinematics_vel_global.sto")
    else {
        return;
    };
    let tv = read_storage(&v, "vel.sto").expect("vel");
    assert_eq!(tv.column("center_of_mass_X").expect("vel X").unit, "m/s");
    // The reference run of OpenSim 4.6 on the same motion loads the same way.
    let Some(r) =
        text("reference/opensim_bodykinematics/subject01_walk1_ik_BodyKinematics_pos_global.sto")
    else {
        return;
    };
    let tr = read_storage(&r, "ref.sto").expect("reference");
    assert_eq!(tr.time_s.len(), 73);
    close(tr.time_s[0], 0.4, 1e-12, "reference first time");
    assert!(tr.column("center_of_mass_X").is_some());
}

#[test]
fn opensim_trc_markers_load_in_metres() {
    use comzmp_io::table::read_trc;
    let Some(s) = text("opensim/Gait2354_Simbody/subject01_walk1.trc") else {
        return;
    };
    let t = read_trc(&s, "walk.trc").expect("trc");
    assert_eq!(t.time_s.len(), 151);
    close(t.time_s[1], 0.017, 1e-12, "second time");
    close(
        t.column("R.ASIS_x").expect("x").values[0],
        0.61724762,
        1e-12,
        "R.ASIS x",
    );
    close(
        t.column("R.ASIS_y").expect("y").values[0],
        1.05527502,
        1e-12,
        "R.ASIS y",
    );
    close(
        t.column("L.ASIS_z").expect("z").values[0],
        -0.08890979,
        1e-12,
        "L.ASIS z",
    );
    assert_eq!(t.columns.len(), 41 * 3);
}

#[test]
fn quiet_standing_text_files_load_in_si() {
    use comzmp_io::table::{TextSpec, read_text};
    if let Some(s) = text("balance/BDS/BDS00001.txt") {
        let t = read_text(&s, "BDS00001.txt", &TextSpec::default()).expect("BDS");
        assert_eq!(t.time_s.len(), 6000);
        close(t.time_s[0], 0.01, 1e-12, "BDS time");
        close(t.time_s[5999], 60.0, 1e-12, "BDS last time");
        let c = t.column("COPx").expect("COPx");
        assert_eq!((c.source_unit.as_str(), c.unit.as_str()), ("cm", "m"));
        close(c.values[0], -0.07988789, 1e-12, "BDS COPx");
        close(
            t.column("Fz").expect("Fz").values[0],
            539.066061,
            1e-9,
            "BDS Fz",
        );
        close(
            t.column("Mx").expect("Mx").values[0],
            5.383505,
            1e-12,
            "BDS Mx (N m)",
        );
        close(t.rate_hz().expect("rate"), 100.0, 1e-6, "BDS rate");
    }
    if let Some(s) = text("balance/PDS/PDS13OR1grf.txt") {
        // No units in the header: the README states m and N.
        let spec = TextSpec::default();
        let t = read_text(&s, "PDS13OR1grf.txt", &spec).expect("PDS");
        assert_eq!(t.time_s.len(), 6000);
        close(
            t.column("COPNET_Z").expect("COPNET_Z").values[0],
            -0.012640,
            1e-12,
            "PDS COPNET_Z",
        );
        close(
            t.column("GRFNET_Y").expect("GRFNET_Y").values[0],
            637.104569,
            1e-9,
            "PDS GRFNET_Y",
        );
    }
    if let Some(s) = text("balance/BMC/postureData.txt") {
        let t = read_text(&s, "postureData.txt", &TextSpec::default()).expect("BMC");
        assert_eq!(t.time_s.len(), 6000);
        close(
            t.column("COG_X").expect("COG_X").values[0],
            0.2238,
            1e-12,
            "BMC COG_X",
        );
    }
    if let Some(s) = text("balance/BMC/kistler_fp_data.txt") {
        let t = read_text(&s, "kistler_fp_data.txt", &TextSpec::default()).expect("Kistler");
        assert_eq!(t.columns.len(), 8);
        close(
            t.column("Channel 0").expect("ch0").values[0],
            -0.045707,
            1e-12,
            "Kistler ch 0",
        );
    }
}

/// The zero-phase Butterworth filter in scipy mode against scipy's `butter(2, 2 Hz)` + `filtfilt`
/// (default odd padding of 9 samples) on the reference CSVs' raw net COP.
#[test]
fn filter_matches_scipy_on_the_reference_csvs() {
    use comzmp_core::signal::{Padding, butter_filtfilt};
    for (rel, rate) in [
        (
            "reference/PiG_Calibration-FlatFoot-Hole_netcop_ezc3d.csv",
            1000.0,
        ),
        ("reference/FunctionalStatic_netcop_ezc3d.csv", 1080.0),
    ] {
        let Some(s) = text(rel) else { return };
        let rows: Vec<Vec<f64>> = s
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
            .collect();
        for (raw_col, ref_col) in [(2, 4), (3, 5)] {
            let raw: Vec<f64> = rows.iter().map(|r| r[raw_col]).collect();
            let want: Vec<f64> = rows.iter().map(|r| r[ref_col]).collect();
            let got = butter_filtfilt(&raw, 2, 2.0, rate, Padding::Scipy).expect("filter");
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = got
                .iter()
                .zip(&want)
                .map(|(a, b)| (a - b).abs() / scale)
                .fold(0.0f64, f64::max);
            eprintln!("{rel} column {raw_col}: worst relative difference from scipy {worst:.2e}");
            assert!(worst < 1e-12, "{rel}: {worst}");
        }
    }
}

/// Force integration on a quiet-standing trial (BDS00001): the COM sways less than the COP along both
/// horizontal axes, as it must (the COP oscillates about the COM to control it).
#[test]
fn force_integration_com_sways_less_than_the_cop_on_bds00001() {
    use comzmp_core::com::com_from_force;
    use comzmp_core::signal::{Padding, butter_filtfilt};
    use comzmp_io::table::{TextSpec, read_text};
    let Some(s) = text("balance/BDS/BDS00001.txt") else {
        return;
    };
    let t = read_text(&s, "BDS00001.txt", &TextSpec::default()).expect("BDS");
    let rate = t.rate_hz().expect("rate");
    // Body mass from the vertical force (the BDS plate carries the whole subject).
    let fz = &t.column("Fz").expect("Fz").values;
    let mass = fz.iter().sum::<f64>() / fz.len() as f64 / 9.8;
    let range = |v: &[f64]| {
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    for (force, cop) in [("Fx", "COPx"), ("Fy", "COPy")] {
        let f = &t.column(force).expect("force").values;
        // The plate reports the force on it; the subject receives the opposite. Low-pass at 10 Hz so
        // that the zeros are the force's, not the noise's.
        let on_subject: Vec<f64> = f.iter().map(|v| -v).collect();
        let f_lp =
            butter_filtfilt(&on_subject, 2, 10.0, rate, Padding::Seconds(1.0)).expect("filter");
        let mean = f_lp.iter().sum::<f64>() / f_lp.len() as f64;
        // A constant offset of the horizontal channel is not a force on the COM.
        let f_lp: Vec<f64> = f_lp.iter().map(|v| v - mean).collect();
        let c = &t.column(cop).expect("cop").values;
        let com = com_from_force(&f_lp, c, mass, 1.0 / rate, 3.0).expect("quiet standing");
        let (rc, rp) = (range(&com), range(c));
        // Inverted pendulum: COP - COM = -xdd/w^2, opposite to the force on the subject.
        let d: Vec<f64> = c.iter().zip(&com).map(|(p, x)| p - x).collect();
        let corr = {
            let (md, mf) = (d.iter().sum::<f64>() / d.len() as f64, 0.0);
            let num: f64 = d.iter().zip(&f_lp).map(|(a, b)| (a - md) * (b - mf)).sum();
            let den = (d.iter().map(|a| (a - md).powi(2)).sum::<f64>()
                * f_lp.iter().map(|b| b * b).sum::<f64>())
            .sqrt();
            num / den
        };
        eprintln!(
            "BDS00001 {cop}: COM range {:.1} mm, COP range {:.1} mm, corr(COP - COM, F) {corr:.2} (mass {mass:.1} kg)",
            rc * 1e3,
            rp * 1e3
        );
        assert!(
            rc < rp,
            "{cop}: COM range {rc} m is not below the COP range {rp} m"
        );
        assert!(
            corr < -0.5,
            "{cop}: COP - COM should oppose the force on the subject, corr {corr}"
        );
    }
}

/// Segmental COM (de Leva, Plug-in Gait markers) of the standing subject of
/// PiG_Calibration-FlatFoot-Hole: horizontally within 2 cm of the mean net COP (a standing subject's
/// COM projects near it), at an adult's COM height.
#[test]
fn segmental_com_of_pig_standing_sits_over_the_cop() {
    use comzmp_io::process::segmental_com;
    use comzmp_io::session::Sex;
    let Some(c) = read("c3d/btk/PiG_Calibration-FlatFoot-Hole.c3d") else {
        return;
    };
    let s = signals(&c, &PlateOptions::default());
    let refs: Vec<_> = s.iter().collect();
    let cop = net_cop(&refs);
    let loaded: Vec<&[f64; 3]> = cop.iter().filter(|p| p[0].is_finite()).collect();
    let mean_cop = [0, 1].map(|k| loaded.iter().map(|p| p[k]).sum::<f64>() / loaded.len() as f64);
    for sex in [Sex::Male, Sex::Female] {
        let com = segmental_com(&c, sex).expect("markers");
        let valid: Vec<&[f64; 3]> = com.iter().filter(|p| p[0].is_finite()).collect();
        assert!(
            valid.len() > com.len() * 9 / 10,
            "{} of {} frames",
            valid.len(),
            com.len()
        );
        let mean = [0, 1, 2].map(|k| valid.iter().map(|p| p[k]).sum::<f64>() / valid.len() as f64);
        let (dx, dy) = (mean[0] - mean_cop[0], mean[1] - mean_cop[1]);
        eprintln!(
            "PiG {sex:?}: COM ({:.4}, {:.4}, {:.4}) m, mean net COP ({:.4}, {:.4}) m: off by {:.1} mm lateral (x), {:.1} mm antero-posterior (y)",
            mean[0],
            mean[1],
            mean[2],
            mean_cop[0],
            mean_cop[1],
            dx * 1e3,
            dy * 1e3
        );
        assert!(
            dx.hypot(dy) < 0.02,
            "{sex:?}: {dx} m, {dy} m from the mean COP"
        );
        assert!(
            (0.8..1.1).contains(&mean[2]),
            "{sex:?}: COM height {} m",
            mean[2]
        );
    }
}

/// The summed-wrench net COP equals the Fz-weighted mean of the plate COPs wherever every plate is
/// loaded (AMTI plates of PiG and FunctionalStatic; each Kistler and AMTI plate of TYPE-3 alone).
#[test]
fn wrench_net_cop_equals_the_weighted_cop_where_all_plates_are_loaded() {
    use comzmp_io::forceplate::net_cop_wrench;
    for (rel, plates) in [
        ("c3d/btk/PiG_Calibration-FlatFoot-Hole.c3d", vec![0usize, 1]),
        ("c3d/btk/FunctionalStatic.c3d", vec![0, 1]),
        ("c3d/c3d.org/sample10/TYPE-3.c3d", vec![0]),
        ("c3d/c3d.org/sample10/TYPE-3.c3d", vec![1]),
        ("c3d/c3d.org/sample10/TYPE-3.c3d", vec![2]),
        ("c3d/c3d.org/sample10/TYPE-3.c3d", vec![3]),
        ("c3d/c3d.org/sample10/TYPE-2a.c3d", vec![0, 1]),
    ] {
        let Some(c) = read(rel) else { return };
        let s = signals(&c, &PlateOptions::default());
        let refs: Vec<&PlateSignals> = plates.iter().map(|&k| &s[k]).collect();
        let a = net_cop(&refs);
        let b = net_cop_wrench(&refs, 20.0);
        let mut worst = 0.0f64;
        let mut n = 0;
        for i in 0..a.len() {
            let all = refs.iter().all(|p| p.cop_m[i][0].is_finite());
            if all {
                n += 1;
                worst = worst
                    .max((a[i][0] - b[i][0]).abs())
                    .max((a[i][1] - b[i][1]).abs());
            }
        }
        eprintln!(
            "{rel} {plates:?}: {n} samples with every plate loaded, worst difference {worst:.2e} m"
        );
        assert!(n > 10, "{rel} {plates:?}: only {n} loaded samples");
        assert!(worst < 1e-9, "{rel}: {worst}");
    }
}
