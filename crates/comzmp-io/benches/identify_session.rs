//! Identification of the paper's 128-trial simulated session (both conditions, processed from C3D
//! files once in the setup) through the library pipeline that `comzmp identify` runs: the point fit
//! of both conditions (`--bootstrap 0 --no-loto`), and the fit with 1000 trial-level bootstrap
//! replicates per condition (all cores, `--bootstrap 1000 --no-loto`).
#![allow(missing_docs)]

mod common;

use comzmp_io::pipeline::{Settings, Silent, identify_conditions, process_trials, session_trials};
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let session = common::write_paper_session(dir.path());
    let processed = process_trials(&session, &Silent).expect("processed");
    let settings = |bootstrap| Settings {
        loto: false,
        ..Settings::defaults(bootstrap, 1)
    };
    let (point, boot) = (settings(0), settings(1000));
    let groups = session_trials(&session, &processed, &point.guards);
    assert_eq!(groups.len(), 2);
    let mut g = c.benchmark_group("identify_session");
    g.sample_size(10);
    g.bench_function("structured_both_conditions", |b| {
        b.iter(|| {
            identify_conditions(groups.clone(), &point, &Silent)
                .expect("fit")
                .len()
        })
    });
    g.bench_function("bootstrap_1000_both_conditions", |b| {
        b.iter(|| {
            identify_conditions(groups.clone(), &boot, &Silent)
                .expect("boot")
                .iter()
                .map(|r| r.replicates.len())
                .sum::<usize>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
