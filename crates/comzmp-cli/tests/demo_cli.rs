//! `comzmp demo` and `comzmp report` end to end.

use std::process::Command;

#[test]
fn demo_prints_truth_beside_identified_and_writes_a_self_contained_report() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("demo");
    let run = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args([
            "demo",
            "--out",
            &out.display().to_string(),
            "--bootstrap",
            "50",
        ])
        .output()
        .expect("run");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = String::from_utf8_lossy(&run.stdout);
    // Each parameter row: condition, parameter, truth, identified, interval.
    let mut rows = 0;
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() >= 4 && f[0].ends_with("-height") {
            let (truth, got): (f64, f64) =
                (f[2].parse().expect("truth"), f[3].parse().expect("got"));
            let ok = match f[1] {
                "omega" => (got / truth - 1.0).abs() < 0.005,
                "zmp_min_m" | "zmp_max_m" => (got - truth).abs() < 0.001,
                _ => (got / truth - 1.0).abs() < 0.01,
            };
            assert!(ok, "{line}");
            rows += 1;
        }
    }
    assert_eq!(rows, 10, "{text}");
    assert!(text.contains("report.html"));
    let html = std::fs::read_to_string(out.join("report.html")).expect("report");
    // Per condition: the portrait, one time series per motion type, the residual map and the
    // bootstrap distributions; then the loci of both conditions overlaid.
    assert_eq!(html.matches("<svg").count(), 2 * (1 + 4 + 2) + 1);
    assert!(!html.contains("<script") && !html.contains("src=") && !html.contains("<link"));
    assert!(html.contains("Provenance") && html.contains("comzmp demo"));
    for f in [
        "results.json",
        "table.txt",
        "figures/portrait_controlled_height.svg",
        "figures/portrait_uncontrolled_height.png",
        "figures/series_controlled_height_d.svg",
        "figures/bootstrap_uncontrolled_height.svg",
        "figures/residual_map_controlled_height.svg",
        "figures/loci_overlay.svg",
        "results.csv",
        "figures/trials/controlled_height_controlled_e_right_16.png",
        "switches.csv",
        "session/session.toml",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The report of the same session by `comzmp report`.
    let rep = dir.path().join("r/report.html");
    let run = Command::new(env!("CARGO_BIN_EXE_comzmp"))
        .args([
            "report",
            &out.join("session/session.toml").display().to_string(),
            "-o",
            &rep.display().to_string(),
            "--bootstrap",
            "0",
        ])
        .output()
        .expect("run");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        std::fs::read_to_string(&rep)
            .expect("report")
            .contains("Condition controlled-height")
    );
}
