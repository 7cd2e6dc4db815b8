//! Fuzz the processing path: C3D bytes to a processed trial (the plates' COP, the COM point, the
//! zero-phase filter, the valid start and the trim) under a fixed manifest. No input may panic,
//! hang or allocate more than the file's size warrants. Run with `cargo fuzz run process_trial`.
#![no_main]

use comzmp_io::c3d::read_c3d;
use comzmp_io::process::{process_raw, raw_trial_from_c3d};
use comzmp_io::session::Session;
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::OnceLock;

const MANIFEST: &str = r#"
[subject]
mass_kg = 70.0
height_m = 1.81
[lab]
lateral_axis = "x"
[com]
source = "point"
point = "CentreOfMass"
[plates]
feet = [1, 2]
assist = 3
[[trial]]
file = "trial.c3d"
motion = "d"
"#;

fn session() -> &'static Session {
    static S: OnceLock<Session> = OnceLock::new();
    S.get_or_init(|| Session::parse(MANIFEST, Path::new("/nonexistent/session.toml")).expect("manifest"))
}

fuzz_target!(|data: &[u8]| {
    let s = session();
    if let Ok(c) = read_c3d(data, "trial.c3d") {
        if let Ok(raw) = raw_trial_from_c3d(s, &s.trials[0], &c) {
            let _ = process_raw(s, raw);
        }
    }
});
