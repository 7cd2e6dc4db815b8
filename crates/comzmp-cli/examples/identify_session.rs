//! `comzmp identify SESSION.toml --json` as library calls: the session pipeline with the default
//! settings (structured method, omega auto, 200 bootstrap replicates, seed 1).
//!
//! ```sh
//! cargo run --release --example identify_session -- comzmp-demo/session/session.toml
//! ```

use comzmp_io::pipeline::{Settings, Silent, identify_session};
use comzmp_io::session::Session;
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: identify_session SESSION.toml");
        return ExitCode::from(2);
    };
    let run = || -> Result<String, Box<dyn std::error::Error>> {
        let session = Session::from_path(path.as_ref())?;
        let results = identify_session(&session, &Settings::defaults(200, 1), &Silent)?;
        for w in results
            .conditions
            .iter()
            .flat_map(|c| &c.assessment.warnings)
        {
            eprintln!("warning: {}: {}", w.code, w.message);
        }
        Ok(results.to_json_string())
    };
    match run() {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
