//! Fuzz the session manifest parser: any text gives a session or an error with a line, never a
//! panic. Run with `cargo fuzz run session_parse`.
#![no_main]

use comzmp_io::session::Session;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = Session::parse(text, Path::new("/nonexistent/session.toml"));
    }
});
