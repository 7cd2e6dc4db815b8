//! Identification of the paper's 128-trial simulated session (both conditions, processed from C3D
//! files once in the setup): the structured fit of both conditions, and the fit with 1000
//! trial-level bootstrap replicates per condition (all cores), as `comzmp identify --bootstrap 1000`
//! runs it after processing.
#![allow(missing_docs)]

use comzmp_core::identify::{IdTrial, Options, bootstrap, identify};
use comzmp_core::protocol::{Effects, SimSettings, Subject, simulate_paper_session};
use comzmp_core::sensors::PlateLayout;
use comzmp_io::process::process_session;
use comzmp_io::session::Session;
use comzmp_io::simulated::{LabSensors, trial_writer};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;

fn conditions() -> Vec<Vec<IdTrial>> {
    let dir = tempfile::tempdir().expect("tempdir");
    let sensors = LabSensors::default();
    let layout = PlateLayout::default();
    let mut out = Vec::new();
    for (k, subject) in [Subject::table_ii(), Subject::table_iii()]
        .iter()
        .enumerate()
    {
        let mut manifest = String::from(
            "[subject]\nmass_kg = 70.0\n[plates]\nfeet = [1, 2]\nassist = 3\n[filter]\norder = 2\ncutoff_hz = 2.0\n",
        );
        let trials = simulate_paper_session(
            subject,
            &Effects::default(),
            16,
            &SimSettings::default(),
            k as u64,
        )
        .expect("session");
        let mut rng = ChaCha8Rng::seed_from_u64(k as u64);
        for (i, t) in trials.iter().enumerate() {
            let name = format!("c{k}_{i:03}.c3d");
            let w = trial_writer(&t.truth, subject, &sensors, &layout, &mut rng).expect("writer");
            std::fs::write(dir.path().join(&name), w.to_bytes().expect("bytes")).expect("write");
            let motion = t.truth.plan.expect("plan").motion.label();
            let _ = write!(
                manifest,
                "\n[[trial]]\nfile = \"{name}\"\nmotion = \"{motion}\"\n"
            );
        }
        let session =
            Session::parse(&manifest, &dir.path().join("session.toml")).expect("manifest");
        let processed = process_session(&session, &|| {});
        out.push(
            processed
                .into_iter()
                .zip(&session.trials)
                .map(|(p, t)| {
                    p.expect("processed")
                        .to_id_trial(&t.file_text, t.motion, 70.0, 0.5, 0.3, 0.5)
                })
                .collect(),
        );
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
