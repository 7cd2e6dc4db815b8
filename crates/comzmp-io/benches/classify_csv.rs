//! The whole `region --classify` path on one million states: parse the CSV text, build the region for
//! the states' bounding box, classify, and write `x,xd,stable` rows (one core).
#![allow(missing_docs)]

use comzmp_core::model::{ClosedLoop, PoleFactors};
use comzmp_core::region::{StableRegion, default_box};
use comzmp_io::phase_csv::{bounding_box, parse_states, write_classified};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::fmt::Write as _;

fn states_csv(cl: &ClosedLoop, n: usize) -> String {
    let b = default_box(cl);
    let mut seed = 777u64;
    let mut u = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut s = String::from("x,xd\n");
    for _ in 0..n {
        let x = b.x.0 + u() * (b.x.1 - b.x.0);
        let xd = b.xd.0 + u() * (b.xd.1 - b.xd.0);
        writeln!(s, "{x:.6},{xd:.6}").expect("string write");
    }
    s
}

fn bench(c: &mut Criterion) {
    let w = 9.8f64.sqrt();
    let cl = ClosedLoop::from_parts(w, -0.1, 0.1, PoleFactors::real(0.2, 0.6).to_gains(w), 0.0)
        .expect("valid");
    let text = states_csv(&cl, 1_000_000);
    let mut g = c.benchmark_group("classify_csv");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1_000_000));
    g.bench_function("1e6_states/fig2a", |b| {
        b.iter(|| {
            let rows = parse_states(&text, "bench.csv").expect("parse");
            let bx = bounding_box(&rows).expect("rows");
            let region = StableRegion::new(&cl, bx).expect("region");
            let mut out = Vec::with_capacity(text.len() + 2 * rows.len() + 16);
            write_classified(&rows, &region, &mut out).expect("write");
            out.len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
