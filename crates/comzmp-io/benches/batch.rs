//! `comzmp batch` through the library ([`run_session`] per manifest, as the command runs them):
//! sessions of 32 simulated trials (both conditions, 4 of each of (a), (c), (d), (e)) with the
//! default identification (200 bootstrap replicates and leave-one-trial-out), every session redone
//! (`force`). The manifests share one set of trial files (the batch's work is per session, not per
//! file); 10 and 40 sessions: the time per session must not grow with their number (linear).
//! `COMZMP_BENCH_BATCH=N` adds a run of N sessions (e.g. 100).
#![allow(missing_docs)]

use comzmp_io::batch::{BatchSettings, Outcome, run_session};
use comzmp_io::pipeline::Choices;
use comzmp_io::simulated::session::{SimulationSpec, write_session};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SimulationSpec {
        trials_per_type: 4,
        ..SimulationSpec::paper(1)
    };
    write_session(dir.path(), &spec, false).expect("simulated session");
    let text = std::fs::read_to_string(dir.path().join("session.toml")).expect("manifest");
    let mut counts = vec![10usize, 40];
    if let Some(n) = std::env::var("COMZMP_BENCH_BATCH")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        counts.push(n);
    }
    let most = counts.iter().copied().max().unwrap_or(0);
    let manifests: Vec<PathBuf> = (0..most)
        .map(|k| {
            let p = dir.path().join(format!("session-{k:03}.toml"));
            std::fs::write(&p, &text).expect("manifest");
            p
        })
        .collect();
    let st = BatchSettings {
        identify: Choices::new().settings().expect("settings"),
        sway: Default::default(),
        force: true,
    };
    let out = dir.path().join("out");
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    for n in counts {
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(format!("sessions_{n}_of_32_trials"), |b| {
            b.iter(|| {
                manifests[..n]
                    .iter()
                    .filter(|m| matches!(run_session(m, &out, &st), Outcome::Done(_)))
                    .count()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
