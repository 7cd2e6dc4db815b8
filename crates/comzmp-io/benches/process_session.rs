//! Processing the paper's 128-trial simulated session (both conditions, 16 trials of each of (a),
//! (c), (d), (e), 200 Hz COM and three 1 kHz plates) from C3D files on disk: read, plates, net COP,
//! filters, derivatives, valid start, trimming. `all_cores` is what `comzmp process` does (rayon over
//! trials); `one_core` runs the same trials sequentially.
#![allow(missing_docs)]

use comzmp_core::protocol::{Effects, SimSettings, Subject, simulate_paper_session};
use comzmp_core::sensors::PlateLayout;
use comzmp_io::process::{process_session, process_trial};
use comzmp_io::session::Session;
use comzmp_io::simulated::{LabSensors, trial_writer};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let sensors = LabSensors::default();
    let layout = PlateLayout::default();
    let mut manifest = String::from(
        "[subject]\nmass_kg = 70.0\n[plates]\nfeet = [1, 2]\nassist = 3\n[filter]\norder = 2\ncutoff_hz = 2.0\n",
    );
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
        for (i, t) in trials.iter().enumerate() {
            let name = format!("c{k}_{i:03}.c3d");
            let w = trial_writer(&t.truth, subject, &sensors, &layout, &mut rng).expect("writer");
            std::fs::write(dir.path().join(&name), w.to_bytes().expect("bytes")).expect("write");
            let motion = t.truth.plan.expect("plan").motion.label();
            let _ = write!(
                manifest,
                "\n[[trial]]\nfile = \"{name}\"\nmotion = \"{motion}\"\ncondition = \"c{k}\"\n"
            );
        }
    }
    let session = Session::parse(&manifest, &dir.path().join("session.toml")).expect("manifest");
    assert_eq!(session.trials.len(), 128);
    let mut g = c.benchmark_group("process_session");
    g.sample_size(10);
    g.bench_function("paper_128_trials_all_cores", |b| {
        b.iter(|| {
            let r = process_session(&session, &|| {});
            r.iter().filter(|t| t.is_ok()).count()
        })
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
