//! Simulating the paper's second experiment: 128 loci (both COM-height conditions, (a) (c) (d) (e),
//! 16 per type), one core. (Writing the C3D files joins this benchmark with the simulate command.)
#![allow(missing_docs)]

use comzmp_core::protocol::{Effects, SimSettings, Subject, simulate_paper_session};
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("protocol");
    g.sample_size(10);
    g.bench_function("paper_session_128_trials", |b| {
        b.iter(|| {
            let mut n = 0;
            for (k, subject) in [Subject::table_ii(), Subject::table_iii()]
                .iter()
                .enumerate()
            {
                let s = simulate_paper_session(
                    subject,
                    &Effects::default(),
                    16,
                    &SimSettings::default(),
                    k as u64,
                )
                .expect("session");
                n += s.len();
            }
            assert_eq!(n, 128);
            n
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
