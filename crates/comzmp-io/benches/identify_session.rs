//! `comzmp identify` through the library ([`identify_session`]: read the C3D files, process,
//! identify both conditions) on the paper's 128-trial simulated session (37 MB of C3D, in the page
//! cache after the first run), with the choices of the command line:
//! - `point_fit`: `--bootstrap 0 --no-loto`;
//! - `defaults`: no options (200 trial-level bootstrap replicates per condition and
//!   leave-one-trial-out);
//! - `bootstrap_1000`: `--bootstrap 1000`;
//! - `robust_defaults`: `--method robust` (its delay search in every replicate);
//! - `em_point_fit`: `--method em --bootstrap 0 --no-loto`;
//! - `em_defaults`: `--method em`.
//!
//! `identified_conditions` times the identification alone on processed trials (both conditions).
//! With `COMZMP_BENCH_SESSION=path/to/session.toml` the point fit also runs on that session (e.g.
//! the 2,048 trials of `comzmp simulate --trials-per-type 256 --condition both`).
#![allow(missing_docs)]

mod common;

use comzmp_core::identify::Method;
use comzmp_io::pipeline::{
    Choices, Silent, identify_conditions, identify_session, process_trials, session_trials,
};
use comzmp_io::session::Session;
use criterion::{Criterion, criterion_group, criterion_main};

fn choices(method: Method, bootstrap: usize, loto: bool) -> Choices {
    Choices {
        method,
        bootstrap,
        loto,
        ..Choices::new()
    }
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let session = common::write_paper_session(dir.path());
    let mut g = c.benchmark_group("identify_session");
    g.sample_size(10);
    let runs = [
        ("point_fit", choices(Method::Structured, 0, false)),
        ("defaults", Choices::new()),
        ("bootstrap_1000", choices(Method::Structured, 1000, true)),
        ("robust_defaults", choices(Method::Robust, 200, true)),
        ("em_point_fit", choices(Method::Em, 0, false)),
        ("em_defaults", choices(Method::Em, 200, true)),
    ];
    for (name, ch) in runs {
        let st = ch.settings().expect("settings");
        g.bench_function(name, |b| {
            b.iter(|| {
                identify_session(&session, &st, &Silent)
                    .expect("identified")
                    .conditions
                    .len()
            })
        });
    }
    let point = choices(Method::Structured, 0, false)
        .settings()
        .expect("settings");
    let processed = process_trials(&session, &Silent).expect("processed");
    let groups = session_trials(&session, &processed, &point.guards);
    assert_eq!(groups.len(), 2);
    g.bench_function("identified_conditions", |b| {
        b.iter(|| {
            identify_conditions(groups.clone(), &point, &Silent)
                .expect("fit")
                .len()
        })
    });
    if let Some(path) = std::env::var_os("COMZMP_BENCH_SESSION") {
        let other = Session::from_path(std::path::Path::new(&path)).expect("COMZMP_BENCH_SESSION");
        let name = format!("point_fit_{}_trials", other.trials.len());
        g.bench_function(name.as_str(), |b| {
            b.iter(|| {
                identify_session(&other, &point, &Silent)
                    .expect("identified")
                    .conditions
                    .len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
