//! Processing the paper's 128-trial simulated session (both conditions, 16 trials of each of (a),
//! (c), (d), (e), 200 Hz COM and three 1 kHz plates) from C3D files on disk: read, plates, net COP,
//! filters, derivatives, valid start, trimming. `all_cores` is the library call `comzmp process`
//! makes (`pipeline::process_trials`, rayon over trials); `one_core` runs the same trials
//! sequentially.
#![allow(missing_docs)]

mod common;

use comzmp_io::pipeline::{Silent, process_trials};
use comzmp_io::process::process_trial;
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let session = common::write_paper_session(dir.path());
    assert_eq!(session.trials.len(), 128);
    let mut g = c.benchmark_group("process_session");
    g.sample_size(10);
    g.bench_function("paper_128_trials_all_cores", |b| {
        b.iter(|| process_trials(&session, &Silent).map(|t| t.len()))
    });
    g.bench_function("paper_128_trials_one_core", |b| {
        b.iter(|| {
            session
                .trials
                .iter()
                .filter(|t| process_trial(&session, t).is_ok())
                .count()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
