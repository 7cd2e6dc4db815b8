//! Reading a C3D file and computing the net COP of its plates, in MB of file per second (one core).
//! Uses the real recordings in ../shared/data when present (PiG_Calibration-FlatFoot-Hole: Intel
//! float, 1.45 MB; FunctionalStatic: DEC float, 2.1 MB; and in a second group the c3d.org samples
//! with plates, 0.13 to 0.31 MB) and a synthetic 10 MB file always.
//!
//! Per file: every plate's full signals and the load-weighted net COP ([`net_cop`], what `comzmp
//! cop` computes); `wrench_net_cop`, every plate's loads and the net COP of the summed wrench
//! ([`net_cop_wrench`]); `lateral_zmp`, the pipeline's ZMP (every plate's loads along one axis and
//! that component of the same net COP, [`net_cop_along`], what `comzmp process` computes);
//! `read_only`. The `_kept` variants read and compute into buffers kept from one iteration to
//! the next ([`read_c3d_into`], [`plate_loads_into`], ...), as a pipeline that works through
//! trials one after another can.
//!
//! Each iteration frees what it made. With `COMZMP_BENCH_HOLD=1`, each keeps its result until the
//! next one is made (as a pipeline holds the trial it works on): the allocator then reuses the
//! same memory. Freeing everything lets glibc return the heap to the system, and the next read
//! writes fresh pages (a fault each, about 2 us on the 2-core host of docs/performance.md):
//! which of the two a run gets has turned on the order of a few small allocations.
#![allow(missing_docs)]

use comzmp_io::c3d::{C3d, C3dWriter, WriteAnalog, WritePlate, read_c3d, read_c3d_into};
use comzmp_io::forceplate::{
    PlateAxisLoads, PlateLoads, PlateOptions, net_cop, net_cop_along, net_cop_along_into,
    net_cop_wrench, net_cop_wrench_into, plate_count, plate_info, plate_loads, plate_loads_along,
    plate_loads_along_into, plate_loads_into, plate_signals,
};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::PathBuf;

/// `f` once an iteration, its result dropped in the iteration or (`COMZMP_BENCH_HOLD=1`) at the
/// next one.
fn run<T>(b: &mut criterion::Bencher<'_>, mut f: impl FnMut() -> T) {
    if std::env::var_os("COMZMP_BENCH_HOLD").is_some_and(|v| v == "1") {
        let mut held: Option<T> = None;
        b.iter(|| drop(held.replace(f())));
    } else {
        b.iter(f);
    }
}

fn read_and_cop(bytes: &[u8]) -> impl Sized {
    let c = read_c3d(bytes, "bench.c3d").expect("read");
    let sig: Vec<_> = (1..=plate_count(&c))
        .filter_map(|k| plate_info(&c, k, "bench.c3d").ok())
        .map(|i| plate_signals(&c, &i, &PlateOptions::default()))
        .collect();
    let refs: Vec<_> = sig.iter().collect();
    let net = net_cop(&refs);
    (c, sig, net)
}

fn read_and_wrench_cop(bytes: &[u8]) -> impl Sized {
    let c = read_c3d(bytes, "bench.c3d").expect("read");
    let opts = PlateOptions::default();
    let loads: Vec<_> = (1..=plate_count(&c))
        .filter_map(|k| plate_info(&c, k, "bench.c3d").ok())
        .map(|i| plate_loads(&c, &i, &opts))
        .collect();
    let refs: Vec<_> = loads.iter().collect();
    let net = net_cop_wrench(&refs, opts.min_fz_n);
    (c, loads, net)
}

fn read_and_lateral_zmp(bytes: &[u8]) -> impl Sized {
    let c = read_c3d(bytes, "bench.c3d").expect("read");
    let opts = PlateOptions::default();
    let loads: Vec<_> = (1..=plate_count(&c))
        .filter_map(|k| plate_info(&c, k, "bench.c3d").ok())
        .map(|i| plate_loads_along(&c, &i, &opts, 0))
        .collect();
    let refs: Vec<_> = loads.iter().collect();
    let net = net_cop_along(&refs, opts.min_fz_n);
    (c, loads, net)
}

/// The buffers a pipeline keeps from one trial to the next.
struct Kept {
    c3d: C3d,
    loads: Vec<PlateLoads>,
    along: Vec<PlateAxisLoads>,
    net: Vec<[f64; 3]>,
    net_along: Vec<f64>,
}

impl Kept {
    fn new(bytes: &[u8]) -> Self {
        Kept {
            c3d: read_c3d(bytes, "bench.c3d").expect("read"),
            loads: Vec::new(),
            along: Vec::new(),
            net: Vec::new(),
            net_along: Vec::new(),
        }
    }

    /// Read `bytes` into the kept trial; its plates.
    fn read(&mut self, bytes: &[u8]) -> Vec<comzmp_io::forceplate::PlateInfo> {
        read_c3d_into(bytes, "bench.c3d", &mut self.c3d).expect("read");
        (1..=plate_count(&self.c3d))
            .filter_map(|k| plate_info(&self.c3d, k, "bench.c3d").ok())
            .collect()
    }

    /// [`read_and_wrench_cop`] into the kept buffers; returns the net COP's length.
    fn wrench_cop(&mut self, bytes: &[u8]) -> usize {
        let infos = self.read(bytes);
        let (c, opts) = (&self.c3d, PlateOptions::default());
        self.loads.resize_with(infos.len(), PlateLoads::default);
        for (i, out) in infos.iter().zip(&mut self.loads) {
            plate_loads_into(c, i, &opts, out);
        }
        let refs: Vec<_> = self.loads.iter().collect();
        net_cop_wrench_into(&refs, opts.min_fz_n, &mut self.net);
        self.net.len()
    }

    /// [`read_and_lateral_zmp`] into the kept buffers; returns the ZMP's length.
    fn lateral_zmp(&mut self, bytes: &[u8]) -> usize {
        let infos = self.read(bytes);
        let (c, opts) = (&self.c3d, PlateOptions::default());
        self.along.resize_with(infos.len(), PlateAxisLoads::default);
        for (i, out) in infos.iter().zip(&mut self.along) {
            plate_loads_along_into(c, i, &opts, 0, out);
        }
        let refs: Vec<_> = self.along.iter().collect();
        net_cop_along_into(&refs, opts.min_fz_n, &mut self.net_along);
        self.net_along.len()
    }
}

fn synthetic() -> Vec<u8> {
    // 60 s of standing: 40 markers at 100 Hz, 2 plates + 6 spare channels at 1000 Hz.
    let frames = 6000;
    let spf = 10;
    let n = frames * spf;
    let ch = |i: usize| WriteAnalog {
        label: format!("A{i}"),
        description: String::new(),
        unit: if i % 6 >= 3 { "Nmm".into() } else { "N".into() },
        values: (0..n)
            .map(|s| {
                if i % 6 == 2 {
                    -350.0 + (s % 7) as f64
                } else {
                    (s % 13) as f64
                }
            })
            .collect(),
    };
    C3dWriter {
        point_rate_hz: 100.0,
        points: (0..40).map(|k| (format!("M{k}"), String::new())).collect(),
        positions_m: (0..40 * frames)
            .map(|k| [0.001 * (k % 97) as f64, 0.2, 0.9])
            .collect(),
        n_frames: frames,
        analog_per_frame: spf,
        analog: (0..18).map(ch).collect(),
        plates: (0..2)
            .map(|p| WritePlate {
                kind: 2,
                corners_m: [
                    [0.5 + 0.5 * p as f64, 0.6, 0.0],
                    [0.5 * p as f64, 0.6, 0.0],
                    [0.5 * p as f64, 0.0, 0.0],
                    [0.5 + 0.5 * p as f64, 0.0, 0.0],
                ],
                origin_m: [0.0, 0.0, -0.04],
                channels: (1 + 6 * p..=6 + 6 * p).collect(),
                cal_matrix: None,
                cop_poly: None,
            })
            .collect(),
        events: vec![],
        software: String::new(),
        zero_frames: [0, 0],
        first_frame: 1,
    }
    .to_bytes()
    .expect("bytes")
}

fn bench(c: &mut Criterion) {
    let mut files: Vec<(String, Vec<u8>)> = vec![("synthetic_60s_10MB".into(), synthetic())];
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/c3d/btk");
    for name in ["PiG_Calibration-FlatFoot-Hole.c3d", "FunctionalStatic.c3d"] {
        if let Ok(b) = std::fs::read(data.join(name)) {
            files.push((name.into(), b));
        }
    }
    let mut g = c.benchmark_group("c3d_read_net_cop");
    for (name, bytes) in &files {
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(name.as_str(), |b| run(b, || read_and_cop(bytes)));
        g.bench_function(format!("{name}/wrench_net_cop"), |b| {
            run(b, || read_and_wrench_cop(bytes))
        });
        g.bench_function(format!("{name}/lateral_zmp"), |b| {
            run(b, || read_and_lateral_zmp(bytes))
        });
        g.bench_function(format!("{name}/read_only"), |b| {
            run(b, || read_c3d(bytes, "bench.c3d").expect("read"))
        });
        let mut kept = Kept::new(bytes);
        g.bench_function(format!("{name}/wrench_net_cop_kept"), |b| {
            b.iter(|| kept.wrench_cop(bytes))
        });
        g.bench_function(format!("{name}/lateral_zmp_kept"), |b| {
            b.iter(|| kept.lateral_zmp(bytes))
        });
    }
    g.finish();
    // The smaller sample files with plates (every processor, plate types 2, 3 and 4): the net COP
    // and the pipeline's ZMP, shorter runs.
    let samples =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/c3d/c3d.org");
    let mut g = c.benchmark_group("c3d_read_net_cop_samples");
    g.warm_up_time(std::time::Duration::from_millis(500));
    g.measurement_time(std::time::Duration::from_secs(1));
    for name in [
        "sample01/Eb015pi.c3d",
        "sample01/Eb015pr.c3d",
        "sample01/Eb015si.c3d",
        "sample01/Eb015sr.c3d",
        "sample01/Eb015vi.c3d",
        "sample01/Eb015vr.c3d",
        "sample10/TYPE-2a.c3d",
        "sample10/TYPE-3.c3d",
        "sample10/TYPE-4a.c3d",
    ] {
        let Ok(bytes) = std::fs::read(samples.join(name)) else {
            continue;
        };
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_function(format!("{name}/wrench_net_cop"), |b| {
            run(b, || read_and_wrench_cop(&bytes))
        });
        g.bench_function(format!("{name}/lateral_zmp"), |b| {
            run(b, || read_and_lateral_zmp(&bytes))
        });
        g.bench_function(format!("{name}/read_only"), |b| {
            run(b, || read_c3d(&bytes, "bench.c3d").expect("read"))
        });
        let mut kept = Kept::new(&bytes);
        g.bench_function(format!("{name}/wrench_net_cop_kept"), |b| {
            b.iter(|| kept.wrench_cop(&bytes))
        });
        g.bench_function(format!("{name}/lateral_zmp_kept"), |b| {
            b.iter(|| kept.lateral_zmp(&bytes))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
