//! The CLI tests' shared harness: run the real binary, check its exit and read its CSV outputs.
// Each test target uses a part of it.
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};

/// Run `comzmp` with `args`.
pub fn comzmp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args(args)
        .output()
        .expect("run comzmp")
}

/// Run `comzmp` with `args`, which must succeed; its standard output.
pub fn run(args: &[&str]) -> String {
    let out = comzmp(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Run `comzmp` with `args`: its exit code and standard error.
pub fn run_status(args: &[&str]) -> (Option<i32>, String) {
    let out = comzmp(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `comzmp args` must fail with exit code 2 and an error containing `needle`.
pub fn fails_with(args: &[&str], needle: &str) {
    let (code, err) = run_status(args);
    assert_eq!(code, Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
}

/// The rows of a CSV file with a header, each a map from column name to text.
pub fn csv(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}
