//! The sway measures of a 60 s, 100 Hz quiet-standing trial (issue figure: under 1 ms), with the
//! default 10 Hz low-pass and on the raw COP.
#![allow(missing_docs)]

use comzmp_core::sway::{SwayOptions, sway_measures};
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let n = 6000;
    let (ml, ap): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| {
            let t = i as f64 / 100.0;
            (
                0.002 * (0.9 * t).sin() + 0.0005 * (7.1 * t).cos(),
                0.004 * (0.4 * t).cos() + 0.001 * (3.3 * t).sin(),
            )
        })
        .unzip();
    let mut g = c.benchmark_group("sway");
    g.bench_function("measures_60s_100hz", |b| {
        b.iter(|| sway_measures(&ml, &ap, 100.0, &SwayOptions::default()).expect("measures"))
    });
    let raw = SwayOptions {
        cutoff_hz: 0.0,
        ..SwayOptions::default()
    };
    g.bench_function("measures_60s_100hz_raw", |b| {
        b.iter(|| sway_measures(&ml, &ap, 100.0, &raw).expect("measures"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
