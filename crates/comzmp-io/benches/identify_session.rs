//! Identification of the paper's 128-trial simulated session (both conditions, processed from C3D
//! files once in the setup): the structured fit of both conditions, and the fit with 1000
//! trial-level bootstrap replicates per condition (all cores), as `comzmp identify --bootstrap 1000`
//! runs it after processing.
#![allow(missing_docs)]

mod common;

use comzmp_core::identify::{IdTrial, Options, bootstrap, identify};
use comzmp_io::process::process_session;
use criterion::{Criterion, criterion_group, criterion_main};

fn conditions() -> Vec<Vec<IdTrial>> {
    let dir = tempfile::tempdir().expect("tempdir");
    let session = common::write_paper_session(dir.path());
    let processed = process_session(&session, &|| {});
    let mut out: Vec<Vec<IdTrial>> = vec![Vec::new(), Vec::new()];
    for (p, t) in processed.into_iter().zip(&session.trials) {
        let k = usize::from(t.condition == "c1");
        out[k].push(p.expect("processed").to_id_trial(
            &t.file_text,
            t.motion,
            session.mass_kg,
            0.5,
            0.3,
            0.5,
        ));
    }
    out
}

fn bench(c: &mut Criterion) {
    let conds = conditions();
    let opts = Options::default();
    let mut g = c.benchmark_group("identify_session");
    g.sample_size(10);
    g.bench_function("structured_both_conditions", |b| {
        b.iter(|| {
            conds
                .iter()
                .map(|t| identify(t, &opts).expect("fit").k1)
                .sum::<f64>()
        })
    });
    g.bench_function("bootstrap_1000_both_conditions", |b| {
        b.iter(|| {
            conds
                .iter()
                .map(|t| bootstrap(t, &opts, 1000, 1, &|| {}).expect("boot").0.len())
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
