//! Real-data tests: recordings and reference-tool outputs in `../shared/data` (see its MANIFEST.md).
//! They fail, not skip, when the data is missing under CI (`CI` set).

use comzmp_io::c3d::C3d;
use comzmp_io::forceplate::{
    PlateOptions, PlateSignals, ZeroPolicy, net_cop, net_cop_along, net_cop_wrench, plate_count,
    plate_info, plate_loads, plate_loads_along, plate_signals,
};
use std::path::PathBuf;

mod text_formats;

fn data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    if p.exists() {
        Some(p)
    } else if std::env::var_os("CI").is_some() {
        panic!("real data missing under CI: {}", p.display());
    } else {
        eprintln!(
            "skipping: {} not found (set CI to make this fail)",
            p.display()
        );
        None
    }
}

fn read(rel: &str) -> Option<C3d> {
    let p = data(rel)?;
    Some(C3d::from_path(&p).unwrap_or_else(|e| panic!("{e}")))
}

fn signals(c: &C3d, opts: &PlateOptions) -> Vec<PlateSignals> {
    (1..=plate_count(c))
        .map(|k| plate_signals(c, &plate_info(c, k, "test").expect("plate"), opts))
        .collect()
}

/// Net COP against the ezc3d reference CSV (mm, lab frame) on every sample the reference defines.
fn compare_net_cop(c3d_rel: &str, csv_rel: &str) {
    let (Some(c), Some(csv)) = (read(c3d_rel), data(csv_rel)) else {
        return;
    };
    let sig = signals(
        &c,
        &PlateOptions {
            min_fz_n: 20.0,
            zero: ZeroPolicy::Never,
        },
    );
    let refs: Vec<&PlateSignals> = sig.iter().collect();
    let net = net_cop(&refs);
    let text = std::fs::read_to_string(csv).expect("csv");
    let mut n = 0;
    let mut worst = 0.0f64;
    for (i, line) in text.lines().skip(1).enumerate() {
        let f: Vec<f64> = line
            .split(',')
            .map(|v| v.parse().expect("number"))
            .collect();
        let (rx, ry) = (f[2] * 1e-3, f[3] * 1e-3);
        if !(rx.is_finite() && ry.is_finite()) {
            continue;
        }
        let d = (net[i][0] - rx).abs().max((net[i][1] - ry).abs());
        worst = worst.max(d);
        n += 1;
    }
    eprintln!("{c3d_rel}: {n} loaded samples, worst net COP difference {worst:.3e} m");
    assert!(n > 1000);
    assert!(worst < 1e-6, "worst difference {worst} m");
}

#[test]
fn net_cop_matches_ezc3d_pig_calibration() {
    compare_net_cop(
        "c3d/btk/PiG_Calibration-FlatFoot-Hole.c3d",
        "reference/PiG_Calibration-FlatFoot-Hole_netcop_ezc3d.csv",
    );
}

#[test]
fn net_cop_matches_ezc3d_functional_static() {
    compare_net_cop(
        "c3d/btk/FunctionalStatic.c3d",
        "reference/FunctionalStatic_netcop_ezc3d.csv",
    );
}

#[test]
fn sample01_six_encodings_decode_equal() {
    let names = [
        "Eb015pi", "Eb015pr", "Eb015si", "Eb015sr", "Eb015vi", "Eb015vr",
    ];
    let files: Vec<C3d> = names
        .iter()
        .filter_map(|n| read(&format!("c3d/c3d.org/sample01/{n}.c3d")))
        .collect();
    if files.len() < names.len() {
        return;
    }
    let base = &files[0];
    // Integer files quantise positions to POINT:SCALE; compare within one quantum.
    let quantum = base
        .parameters
        .float("POINT", "SCALE")
        .expect("scale")
        .abs()
        * base.points.to_m;
    for (n, f) in names.iter().zip(&files) {
        assert_eq!(f.points.info.len(), 26, "{n}");
        assert_eq!(f.points.n_frames(), 450, "{n}");
        assert_eq!(f.analog.channels.len(), 16, "{n}");
        let labels: Vec<&str> = f.points.info.iter().map(|p| p.label.as_str()).collect();
        let base_labels: Vec<&str> = base.points.info.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(labels, base_labels, "{n}");
        let mut worst = 0.0f64;
        for (a, b) in f.points.positions_m.iter().zip(&base.points.positions_m) {
            assert_eq!(a[0].is_nan(), b[0].is_nan(), "{n}: validity differs");
            if a[0].is_finite() {
                for k in 0..3 {
                    worst = worst.max((a[k] - b[k]).abs());
                }
            }
        }
        assert!(
            worst <= quantum,
            "{n}: points differ by {worst} m (quantum {quantum} m)"
        );
        let mut worst_a = 0.0f64;
        for (a, b) in f.analog.values.iter().zip(&base.analog.values) {
            worst_a = worst_a.max((a - b).abs() / (1.0 + b.abs()));
        }
        assert!(
            worst_a < 1e-6,
            "{n}: analog differs by {worst_a} (relative)"
        );
        eprintln!("{n}: points within {worst:.2e} m, analog within {worst_a:.2e}");
    }
}

/// Forces of the same recording described as TYPE 2 (diagonal sensitivities) and TYPE 4 (full
/// calibration matrix): equal within the cross-talk the full matrix corrects.
fn type2_vs_type4(a: &str, b: &str) {
    let (Some(c2), Some(c4)) = (read(a), read(b)) else {
        return;
    };
    let opts = PlateOptions {
        min_fz_n: 20.0,
        zero: ZeroPolicy::Never,
    };
    let (s2, s4) = (signals(&c2, &opts), signals(&c4, &opts));
    assert_eq!(s2.len(), s4.len());
    for (k, (p2, p4)) in s2.iter().zip(&s4).enumerate() {
        let peak = p2.force_n.iter().map(|f| f[2].abs()).fold(0.0, f64::max);
        let mut worst = 0.0f64;
        for (f2, f4) in p2.force_n.iter().zip(&p4.force_n) {
            for j in 0..3 {
                worst = worst.max((f2[j] - f4[j]).abs());
            }
        }
        eprintln!(
            "{a} plate {}: peak Fz {peak:.1} N, worst force difference {worst:.2} N ({:.2} %)",
            k + 1,
            100.0 * worst / peak
        );
        assert!(peak > 100.0);
        assert!(
            worst <= 0.03 * peak,
            "plate {}: {worst} N of {peak} N",
            k + 1
        );
    }
}

#[test]
fn type2_and_type4_give_the_same_forces() {
    type2_vs_type4(
        "c3d/c3d.org/sample10/TYPE-2.C3D",
        "c3d/c3d.org/sample10/TYPE-4.C3D",
    );
    type2_vs_type4(
        "c3d/c3d.org/sample10/TYPE-2a.c3d",
        "c3d/c3d.org/sample10/TYPE-4a.c3d",
    );
}

/// Convex hull of points (monotone chain), counter-clockwise.
fn hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.retain(|p| p[0].is_finite() && p[1].is_finite());
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

/// Distance (m) from a point to a convex polygon (0 inside).
fn distance_to_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    let cross =
        |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    if n >= 3 && (0..n).all(|i| cross(poly[i], poly[(i + 1) % n]) >= 0.0) {
        return 0.0;
    }
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l2 = (d[0] * d[0] + d[1] * d[1]).max(1e-18);
            let u = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0);
            (p[0] - a[0] - u * d[0]).hypot(p[1] - a[1] - u * d[1])
        })
        .fold(f64::INFINITY, f64::min)
}

/// Each loaded plate's mean COP against the footprint of the foot standing on it: the convex hull of
/// the heel, toe and ankle markers over the plate's loaded samples, for the closer foot. Markers sit on
/// the skin above the sole and behind the toes, so the COP may lie up to 3 cm outside that hull.
fn cop_under_feet(rel: &str, feet: &[(&str, &str, &str)]) {
    let Some(c) = read(rel) else { return };
    let sig = signals(&c, &PlateOptions::default());
    let spf = c.analog.samples_per_frame.max(1);
    let mut checked = 0;
    for (k, s) in sig.iter().enumerate() {
        let loaded: Vec<usize> = (0..s.cop_m.len())
            .filter(|&i| s.cop_m[i][0].is_finite())
            .collect();
        if loaded.len() < 10 {
            continue;
        }
        let n = loaded.len() as f64;
        let cop = [
            loaded.iter().map(|&i| s.cop_m[i][0]).sum::<f64>() / n,
            loaded.iter().map(|&i| s.cop_m[i][1]).sum::<f64>() / n,
        ];
        let mut best: Option<(f64, &str)> = None;
        for (heel, toe, ankle) in feet {
            let mut pts = Vec::new();
            for name in [heel, toe, ankle] {
                let p = c
                    .points
                    .find(name)
                    .unwrap_or_else(|| panic!("{rel}: no marker {name}"));
                let t = c.points.trajectory(p);
                pts.extend(loaded.iter().map(|&i| {
                    let q = t[(i / spf).min(t.len() - 1)];
                    [q[0], q[1]]
                }));
            }
            let d = distance_to_polygon(cop, &hull(pts));
            eprintln!(
                "{rel} plate {}: mean COP ({:.3}, {:.3}) m over {} samples; {heel}/{toe}/{ankle} footprint: {d:.3} m away",
                k + 1,
                cop[0],
                cop[1],
                loaded.len()
            );
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, heel));
            }
        }
        let (dist, heel) = best.expect("a foot");
        assert!(
            dist <= 0.03,
            "{rel} plate {}: mean COP {dist:.3} m outside the {heel} footprint",
            k + 1
        );
        checked += 1;
    }
    assert!(checked >= 2, "{rel}: only {checked} loaded plates");
}

#[test]
fn cop_lies_under_the_feet_type3_and_pig() {
    cop_under_feet(
        "c3d/c3d.org/sample10/TYPE-3.c3d",
        &[("RHEE", "RTOE", "RANK"), ("LHEE", "LTOE", "LANK")],
    );
    cop_under_feet(
        "c3d/btk/PiG_Calibration-FlatFoot-Hole.c3d",
        &[("RHEE", "RTOE", "RANK"), ("LHEE", "LTOE", "LANK")],
    );
}

#[test]
fn every_sample_file_reads() {
    for rel in [
        "c3d/btk/FunctionalStatic.c3d",
        "c3d/btk/PiG_Calibration-FlatFoot-Hole.c3d",
        "c3d/c3d.org/sample10/TYPE-2.C3D",
        "c3d/c3d.org/sample10/TYPE-2a.c3d",
        "c3d/c3d.org/sample10/TYPE-3.c3d",
        "c3d/c3d.org/sample10/TYPE-4.C3D",
        "c3d/c3d.org/sample10/TYPE-4a.c3d",
        "c3d/ezc3d_testsuite/FP_Type3.c3d",
    ] {
        let Some(c) = read(rel) else { return };
        assert!(c.points.n_frames() > 0 || c.analog.n_samples() > 0, "{rel}");
        for k in 1..=plate_count(&c) {
            let info = plate_info(&c, k, rel).unwrap_or_else(|e| panic!("{e}"));
            // The loads alone equal the full signals' to the bit, whatever the plate type.
            for zero in ZeroPolicy::ALL {
                let opts = PlateOptions {
                    zero,
                    ..PlateOptions::default()
                };
                let (full, loads) = (
                    plate_signals(&c, &info, &opts),
                    plate_loads(&c, &info, &opts),
                );
                let bits = |v: &[[f64; 3]]| -> Vec<[u64; 3]> {
                    v.iter().map(|q| q.map(f64::to_bits)).collect()
                };
                assert_eq!(bits(&full.force_n), bits(&loads.force_n), "{rel} plate {k}");
                assert_eq!(
                    bits(&full.load_moment_n_m),
                    bits(&loads.load_moment_n_m),
                    "{rel}"
                );
                assert_eq!(
                    (full.sign, full.baseline),
                    (loads.sign, loads.baseline),
                    "{rel}"
                );
                assert_eq!(full.force_n.len(), c.analog.n_samples(), "{rel}");
                // And the loads along each lab axis equal their components to the bit.
                for axis in 0..3 {
                    let along = plate_loads_along(&c, &info, &opts, axis);
                    let kept: Vec<[u64; 3]> = along
                        .samples
                        .iter()
                        .map(|q| {
                            [q.vertical_n, q.force_along_n, q.load_moment_along_n_m]
                                .map(f64::to_bits)
                        })
                        .collect();
                    let wanted: Vec<[u64; 3]> = loads
                        .force_n
                        .iter()
                        .zip(&loads.load_moment_n_m)
                        .map(|(f, m)| [f[info.vertical_axis], f[axis], m[axis]].map(f64::to_bits))
                        .collect();
                    assert_eq!(kept, wanted, "{rel} plate {k} axis {axis}");
                    assert_eq!((along.sign, along.baseline), (loads.sign, loads.baseline));
                }
            }
        }
        // The net COP along an axis is that component of the summed wrench's, to the bit.
        let opts = PlateOptions::default();
        let infos: Vec<_> = (1..=plate_count(&c))
            .filter_map(|k| plate_info(&c, k, rel).ok())
            .collect();
        let loads: Vec<_> = infos.iter().map(|i| plate_loads(&c, i, &opts)).collect();
        let net = net_cop_wrench(&loads.iter().collect::<Vec<_>>(), opts.min_fz_n);
        for axis in 0..3 {
            let along: Vec<_> = infos
                .iter()
                .map(|i| plate_loads_along(&c, i, &opts, axis))
                .collect();
            let got = net_cop_along(&along.iter().collect::<Vec<_>>(), opts.min_fz_n);
            let want: Vec<u64> = net.iter().map(|q| q[axis].to_bits()).collect();
            assert_eq!(
                got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                want,
                "{rel} axis {axis}"
            );
        }
    }
}

/// The parts of a trial, the large buffers as bits (NaN equal to NaN), the rest as printed.
fn trial_bits(c: &C3d) -> (Vec<[u64; 3]>, Vec<u64>, Vec<u64>, String) {
    let rest = format!(
        "{:?} {} {} {:?} {:?} {} {} {:?} {} {} {:?} {:?}",
        c.processor,
        c.float_storage,
        c.first_frame,
        c.parameters,
        c.points.info,
        c.points.rate_hz,
        c.points.to_m,
        c.points.source_unit,
        c.analog.rate_hz,
        c.analog.samples_per_frame,
        c.analog.channels,
        (&c.events, &c.warnings),
    );
    (
        c.points
            .positions_m
            .iter()
            .map(|p| p.map(f64::to_bits))
            .collect(),
        c.points.residuals_m.iter().map(|v| v.to_bits()).collect(),
        c.analog.values.iter().map(|v| v.to_bits()).collect(),
        rest,
    )
}

#[test]
fn reading_into_kept_buffers_equals_reading_anew() {
    use comzmp_io::c3d::{read_c3d, read_c3d_into};
    use comzmp_io::forceplate::{
        PlateAxisLoads, PlateLoads, net_cop_along_into, net_cop_wrench_into,
        plate_loads_along_into, plate_loads_into,
    };
    // Large and small files, every processor and plate type, in an order that grows and shrinks
    // the kept buffers, twice round.
    let files = [
        "c3d/btk/PiG_Calibration-FlatFoot-Hole.c3d",
        "c3d/c3d.org/sample01/Eb015pi.c3d",
        "c3d/c3d.org/sample10/TYPE-4a.c3d",
        "c3d/c3d.org/sample01/Eb015vr.c3d",
        "c3d/btk/FunctionalStatic.c3d",
        "c3d/c3d.org/sample10/TYPE-3.c3d",
        "c3d/c3d.org/sample01/Eb015si.c3d",
        "c3d/c3d.org/sample10/TYPE-2a.c3d",
    ];
    let opts = PlateOptions::default();
    let Some(mut kept) = read(files[0]) else {
        return;
    };
    let (mut loads, mut along) = (Vec::<PlateLoads>::new(), Vec::<PlateAxisLoads>::new());
    let (mut net, mut net_along) = (Vec::new(), Vec::new());
    for rel in files.iter().chain(&files) {
        let Some(path) = data(rel) else { return };
        let bytes = std::fs::read(&path).expect("read");
        let fresh = read_c3d(&bytes, rel).unwrap_or_else(|e| panic!("{e}"));
        read_c3d_into(&bytes, rel, &mut kept).unwrap_or_else(|e| panic!("{e}"));
        assert!(trial_bits(&kept) == trial_bits(&fresh), "{rel}");
        let infos: Vec<_> = (1..=plate_count(&fresh))
            .filter_map(|k| plate_info(&fresh, k, rel).ok())
            .collect();
        loads.resize_with(loads.len().max(infos.len()), PlateLoads::default);
        along.resize_with(along.len().max(infos.len()), PlateAxisLoads::default);
        for (k, info) in infos.iter().enumerate() {
            // As printed: every value to the bit (NaN and the sign of zero included).
            plate_loads_into(&kept, info, &opts, &mut loads[k]);
            let want = plate_loads(&fresh, info, &opts);
            assert_eq!(
                format!("{:?}", loads[k]),
                format!("{want:?}"),
                "{rel} plate {k}"
            );
            plate_loads_along_into(&kept, info, &opts, 1, &mut along[k]);
            let want = plate_loads_along(&fresh, info, &opts, 1);
            assert_eq!(format!("{:?}", along[k]), format!("{want:?}"), "{rel}");
        }
        let fresh_loads: Vec<_> = infos
            .iter()
            .map(|i| plate_loads(&fresh, i, &opts))
            .collect();
        net_cop_wrench_into(
            &loads[..infos.len()].iter().collect::<Vec<_>>(),
            opts.min_fz_n,
            &mut net,
        );
        let want = net_cop_wrench(&fresh_loads.iter().collect::<Vec<_>>(), opts.min_fz_n);
        let bits =
            |v: &[[f64; 3]]| -> Vec<[u64; 3]> { v.iter().map(|q| q.map(f64::to_bits)).collect() };
        assert_eq!(bits(&net), bits(&want), "{rel}");
        net_cop_along_into(
            &along[..infos.len()].iter().collect::<Vec<_>>(),
            opts.min_fz_n,
            &mut net_along,
        );
        let want: Vec<u64> = want.iter().map(|q| q[1].to_bits()).collect();
        let got: Vec<u64> = net_along.iter().map(|v| v.to_bits()).collect();
        assert_eq!(got, want, "{rel}");
    }
}

#[test]
fn every_sample_file_round_trips_through_the_writer() {
    use comzmp_io::c3d::{C3dWriter, read_c3d};
    let mut files = Vec::new();
    for dir in [
        "c3d/btk",
        "c3d/c3d.org/sample01",
        "c3d/c3d.org/sample10",
        "c3d/ezc3d_testsuite",
    ] {
        let Some(d) = data(dir) else { return };
        for e in std::fs::read_dir(d).expect("dir") {
            let p = e.expect("entry").path();
            if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("c3d")) {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 14, "{files:?}");
    for p in files {
        let name = p.display().to_string();
        let a = C3d::from_path(&p).expect("read");
        let bytes = C3dWriter::from_c3d(&a, &name)
            .expect("writer")
            .to_bytes()
            .expect("bytes");
        let b = read_c3d(&bytes, "converted.c3d").expect("read back");
        assert_eq!(a.points.info, b.points.info, "{name}");
        assert_eq!(a.points.n_frames(), b.points.n_frames(), "{name}");
        let mut worst = 0.0f64;
        for (x, y) in a.points.positions_m.iter().zip(&b.points.positions_m) {
            for k in 0..3 {
                assert_eq!(x[k].is_nan(), y[k].is_nan(), "{name}");
                if x[k].is_finite() {
                    // f32 storage in mm.
                    worst = worst.max((x[k] - y[k]).abs() / (1e-3 + x[k].abs()));
                }
            }
        }
        assert!(worst < 1e-6, "{name}: points differ by {worst} (relative)");
        assert_eq!(a.analog.values.len(), b.analog.values.len(), "{name}");
        let mut worst_a = 0.0f64;
        for (x, y) in a.analog.values.iter().zip(&b.analog.values) {
            worst_a = worst_a.max((x - y).abs() / (1.0 + x.abs()));
        }
        assert!(worst_a < 1e-6, "{name}: analog differs by {worst_a}");
        let (sa, sb) = (
            signals(&a, &PlateOptions::default()),
            signals(&b, &PlateOptions::default()),
        );
        let mut worst_c = 0.0f64;
        for (pa, pb) in sa.iter().zip(&sb) {
            for (ca, cb) in pa.cop_m.iter().zip(&pb.cop_m) {
                if ca[0].is_finite() && cb[0].is_finite() {
                    worst_c = worst_c.max((ca[0] - cb[0]).abs().max((ca[1] - cb[1]).abs()));
                }
            }
        }
        assert!(worst_c < 1e-5, "{name}: COP differs by {worst_c} m");
        eprintln!(
            "{name}: round trip within {worst:.1e} (points), {worst_a:.1e} (analog), {worst_c:.1e} m (COP)"
        );
    }
}
