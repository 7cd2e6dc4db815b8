//! The benchmarks' shared session: the paper's 128 trials (both conditions, 16 of each of (a), (c),
//! (d), (e)) written as C3D files with a manifest by the library's session writer, as
//! `comzmp simulate` and `comzmp demo` write them.

use comzmp_io::session::Session;
use comzmp_io::simulated::session::{SimulationSpec, write_session};
use std::path::Path;

/// Write the session into `dir` and read its manifest back.
pub fn write_paper_session(dir: &Path) -> Session {
    write_session(dir, &SimulationSpec::paper(1), false).expect("simulated session");
    Session::from_path(&dir.join("session.toml")).expect("manifest")
}
