//! Simulating and encoding the paper's 128-trial session (both conditions, 16 trials of each of
//! (a), (c), (d), (e)): truth, sensors with noise, and C3D bytes; one core. (The `simulate` command
//! adds only the writes to disk.)
#![allow(missing_docs)]

use comzmp_core::protocol::{Effects, SimSettings, Subject, simulate_paper_session};
use comzmp_core::sensors::PlateLayout;
use comzmp_io::simulated::{LabSensors, trial_writer};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate_session");
    g.sample_size(10);
    g.bench_function("paper_128_trials_to_c3d_bytes", |b| {
        b.iter(|| {
            let sensors = LabSensors::default();
            let layout = PlateLayout::default();
            let mut bytes = 0usize;
            for (k, subject) in [Subject::table_ii(), Subject::table_iii()]
                .iter()
                .enumerate()
            {
                let trials = simulate_paper_session(
                    subject,
                    &Effects::default(),
                    16,
                    &SimSettings::default(),
                    k as u64,
                )
                .expect("session");
                let mut rng = ChaCha8Rng::seed_from_u64(k as u64);
                for t in &trials {
                    let w = trial_writer(&t.truth, subject, &sensors, &layout, &mut rng)
                        .expect("writer");
                    bytes += w.to_bytes().expect("bytes").len();
                }
            }
            bytes
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
