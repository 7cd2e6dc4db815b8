//! The benchmarks' shared session: the paper's 128 trials (both conditions, 16 of each of (a), (c),
//! (d), (e)) written as C3D files with a manifest, as `comzmp simulate` writes them.

use comzmp_core::protocol::{Effects, SimSettings, Subject, simulate_paper_session};
use comzmp_core::sensors::PlateLayout;
use comzmp_io::session::Session;
use comzmp_io::simulated::{LabSensors, trial_writer};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::path::Path;

/// Write the session into `dir` and read its manifest back; conditions `c0` (Table II) and `c1`
/// (Table III).
pub fn write_paper_session(dir: &Path) -> Session {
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
            std::fs::write(dir.join(&name), w.to_bytes().expect("bytes")).expect("write");
            let motion = t.truth.plan.expect("plan").motion.label();
            let _ = write!(
                manifest,
                "\n[[trial]]\nfile = \"{name}\"\nmotion = \"{motion}\"\ncondition = \"c{k}\"\n"
            );
        }
    }
    Session::parse(&manifest, &dir.join("session.toml")).expect("manifest")
}
