//! The git commit the binary is built from, for the report's provenance (`COMZMP_GIT_COMMIT`,
//! empty when the source is not a git checkout or git is missing).

use std::process::Command;

fn main() {
    let run = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = run(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_default();
    let dirty =
        run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let text = if commit.is_empty() {
        String::new()
    } else if dirty {
        format!("{commit} (with local changes)")
    } else {
        commit
    };
    println!("cargo:rustc-env=COMZMP_GIT_COMMIT={text}");
    println!("cargo:rerun-if-changed=../../.git/HEAD");
    println!("cargo:rerun-if-changed=../../.git/index");
}
