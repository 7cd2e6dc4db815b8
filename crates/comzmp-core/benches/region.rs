//! Benchmarks of the stable region: construction and classification of one million states.
#![allow(missing_docs)]

use comzmp_core::model::{ClosedLoop, Gains, PoleFactors};
use comzmp_core::region::{StableRegion, default_box};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn loops() -> Vec<(&'static str, ClosedLoop)> {
    let w = 9.8f64.sqrt();
    vec![
        (
            "fig2a",
            ClosedLoop::from_parts(w, -0.1, 0.1, PoleFactors::real(0.2, 0.6).to_gains(w), 0.0)
                .expect("valid"),
        ),
        (
            "table2",
            ClosedLoop::from_parts(2.27, -0.22, 0.21, Gains { k1: 2.03, k2: 0.67 }, 0.0)
                .expect("valid"),
        ),
    ]
}

fn states(cl: &ClosedLoop, n: usize) -> Vec<[f64; 2]> {
    let b = default_box(cl);
    let mut seed = 12345u64;
    let mut u = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            [
                b.x.0 + u() * (b.x.1 - b.x.0),
                b.xd.0 + u() * (b.xd.1 - b.xd.0),
            ]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    for (name, cl) in loops() {
        c.bench_function(&format!("region_build/{name}"), |b| {
            b.iter(|| StableRegion::with_default_box(black_box(&cl)).expect("region"))
        });
    }
    let mut g = c.benchmark_group("region_classify");
    g.sample_size(10);
    for (name, cl) in loops() {
        let region = StableRegion::with_default_box(&cl).expect("region");
        let pts = states(&cl, 1_000_000);
        g.throughput(Throughput::Elements(pts.len() as u64));
        g.bench_function(format!("1e6_states/{name}"), |b| {
            b.iter(|| pts.iter().filter(|p| region.contains(**p)).count())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
