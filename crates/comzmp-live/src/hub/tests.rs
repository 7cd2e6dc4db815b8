use super::*;

fn cfg() -> HubConfig {
    HubConfig {
        estimate_guard_s: 0.0,
        ..HubConfig::new("test")
    }
}

fn sample(t: f64) -> LiveSample {
    LiveSample {
        t_s: t,
        x_m: 0.01 * t.sin(),
        z_m: Some(1.0),
        zmp_m: Some(0.0),
        fz_n: None,
        fx_n: None,
    }
}

#[test]
fn params_come_from_a_results_file_or_a_flat_object() {
    // A results.json of `comzmp identify --out` (two conditions of a small simulated session).
    let text = include_str!("../../../comzmp-io/tests/data/results.json");
    assert!(
        params_from_json_text(text, None)
            .unwrap_err()
            .contains("--condition")
    );
    assert!(
        params_from_json_text(text, Some("c"))
            .unwrap_err()
            .contains("controlled-height, uncontrolled-height")
    );
    let mut r = Results::parse(text, "results.json").unwrap();
    let c = &r.conditions["controlled-height"];
    let p = params_from_json_text(text, Some("controlled-height")).unwrap();
    assert!((p.k1 - c.k1.value).abs() < 1e-12 && (p.omega - c.omega.value).abs() < 1e-12);
    // The support band is the lab limits, not the limits relative to the reference, also when
    // the reference is not 0.
    let c = r.conditions.get_mut("controlled-height").unwrap();
    c.reference_m.value = 0.031;
    c.zmp_limits_lab_m = [-0.169, 0.211];
    let p = params_from_results(&r, Some("controlled-height")).unwrap();
    assert!((p.zmp_min_m + 0.169).abs() < 1e-12 && (p.zmp_max_m - 0.211).abs() < 1e-12);
    assert!((p.reference_m - 0.031).abs() < 1e-12);
    // A flat object, numbers or wrapped values.
    let b = params_from_json_text(
        r#"{"omega": 2.27, "zmp_min_m": -0.22, "zmp_max_m": {"value": 0.21}, "k1": 2.03, "k2": 0.67, "reference_m": 0.01}"#,
        None,
    )
    .unwrap();
    assert!((b.reference_m - 0.01).abs() < 1e-12 && (b.zmp_max_m - 0.21).abs() < 1e-12);
    let bad = r#"{"omega": 2.0, "zmp_min_m": 0.2, "zmp_max_m": 0.1, "k1": 2.0, "k2": 0.5, "reference_m": 0.0}"#;
    assert!(params_from_json_text(bad, None).is_err());
    let neither = params_from_json_text(r#"{"omega": 2.0}"#, None).unwrap_err();
    assert!(neither.contains("neither a results.json"), "{neither}");
}

#[test]
fn frames_are_due_once_a_period_on_average() {
    let mut h = Hub::new(cfg());
    let t0 = Instant::now();
    let period = Duration::from_micros(16_667);
    // Checked every millisecond for 10 s: 600 frames, never two within 15 ms.
    let mut at = Vec::new();
    for ms in 0..10_000u64 {
        let now = t0 + Duration::from_millis(ms);
        if h.frame_due(now, period) {
            at.push(ms);
        }
    }
    assert!((599..=601).contains(&at.len()), "{}", at.len());
    assert!(
        at.windows(2)
            .all(|w| w[1] - w[0] >= 16 && w[1] - w[0] <= 17)
    );
    // After a stall the schedule restarts from now instead of a burst.
    let late = t0 + Duration::from_secs(20);
    assert!(h.frame_due(late, period));
    assert!(!h.frame_due(late + Duration::from_millis(1), period));
}

#[test]
fn commands_parse_and_junk_is_refused() {
    assert_eq!(
        parse_command(r#"{"cmd":"set_reference","x_m":0.02}"#),
        Ok(Command::SetReference { x_m: 0.02 })
    );
    assert_eq!(
        parse_command(r#"{"cmd":"trial_start"}"#),
        Ok(Command::TrialStart)
    );
    for bad in [
        "",
        "{",
        "null",
        r#"{"cmd":"launch"}"#,
        r#"{"cmd":"set_reference"}"#,
        r#"{"cmd":"set_reference","x_m":"a"}"#,
        r#"{"cmd":"set_reference","x_m":1e400}"#,
        r#"{"cmd":"set_reference","x_m":0.1,"y":1}"#,
        r#"{"cmd":"push","direction":0}"#,
    ] {
        assert!(parse_command(bad).is_err(), "{bad}");
    }
    assert!(parse_command(&"x".repeat(5000)).is_err());
}

#[test]
fn the_rate_is_measured_and_buffers_stay_bounded() {
    let mut h = Hub::new(cfg());
    let now = Instant::now();
    for i in 0..100_000 {
        h.push_sample(sample(i as f64 / 1000.0), now);
        if i % 16 == 0 {
            let _ = h.frame(now);
        }
    }
    assert!((h.rate_hz() - 1000.0).abs() < 1e-6);
    assert!(h.trail.len() <= 501, "{}", h.trail.len());
    assert!(h.history.len() <= HISTORY_POINTS);
    assert!(h.fresh.len() <= FRAME_POINTS_MAX);
    assert_eq!(h.stats.samples, 100_000);
    // No trial: nothing estimated.
    assert_eq!(h.latest().unwrap().estimate.samples, 0);
    // The sender restarts: the stream starts again, the rate is measured again.
    for i in 0..20 {
        h.push_sample(sample(i as f64 / 200.0), now);
    }
    assert_eq!(h.stats.restarts, 1);
    assert!((h.rate_hz() - 200.0).abs() < 1e-6);
    assert!(h.trail.len() <= 20);
}

#[test]
fn only_the_valid_part_of_a_trial_feeds_the_estimate() {
    let mut h = Hub::new(cfg());
    let now = Instant::now();
    for i in 0..200 {
        h.push_sample(sample(i as f64 / 100.0), now);
    }
    assert!(h.apply(Command::TrialStart));
    for i in 200..300 {
        h.push_sample(sample(i as f64 / 100.0), now);
    }
    assert_eq!(h.latest().unwrap().estimate.samples, 0);
    h.apply(Command::MarkValidStart);
    for i in 300..400 {
        h.push_sample(sample(i as f64 / 100.0), now);
    }
    assert_eq!(h.latest().unwrap().estimate.samples, 100);
    assert!(h.trial().valid_state.is_some());
    h.apply(Command::TrialStop);
    for i in 400..500 {
        h.push_sample(sample(i as f64 / 100.0), now);
    }
    assert_eq!(h.latest().unwrap().estimate.samples, 100);
    // A push without the sim source is ignored and counted.
    assert!(!h.apply(Command::Push { direction: 1.0 }));
    assert_eq!(h.stats.ws_ignored, 1);
    let f: serde_json::Value = serde_json::from_str(&h.frame(now).text).unwrap();
    assert_eq!(f["trial"]["number"], 1);
    assert_eq!(f["stats"]["ws_ignored"], 1);
}

#[test]
fn every_message_is_typed_json_without_nan_and_carries_the_keys_the_page_reads() {
    let now = Instant::now();
    let mut h = Hub::new(cfg());
    for i in 0..30 {
        h.push_sample(sample(i as f64 / 100.0), now);
    }
    // Before 20 samples of S2 the estimate's gains are NaN: on the wire they are null.
    let text = h.frame(now).text;
    assert!(!text.contains("NaN"), "{text}");
    let f: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(f["type"], "frame");
    let e = &f["state"]["estimate"];
    assert!(e["k1"].is_null() && e["samples"].is_u64(), "{e}");
    for key in [
        "omega",
        "zmp_min_m",
        "zmp_max_m",
        "k2",
        "reference_m",
        "linear_samples",
    ] {
        assert!(e.get(key).is_some(), "estimate lacks {key}: {e}");
    }
    for key in [
        "seq",
        "points",
        "reference_m",
        "trial",
        "estimating",
        "region_version",
        "stats",
    ] {
        assert!(f.get(key).is_some(), "frame lacks {key}");
    }
    let hello: serde_json::Value = serde_json::from_str(&h.hello_message()).unwrap();
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["filter"]["order"], 2);
    assert!(hello["trail"].is_array() && hello["params"].is_null());
    let r: serde_json::Value = serde_json::from_str(&h.region_message()).unwrap();
    assert_eq!(
        (r["type"].as_str(), r["version"].as_u64()),
        (Some("region"), Some(0))
    );
    assert!(r["region"].is_null());
    // A drawn region: rows of [xd, [[from, to], ...]] over the view, with its controller.
    let cl = comzmp_core::protocol::Subject::table_iii()
        .closed_loop(0.0)
        .unwrap();
    let view = PhaseBox {
        x: (-0.4, 0.4),
        xd: (-1.0, 1.0),
    };
    h.set_region(&cl, region_drawing(&cl, view, 10, "params"), now);
    let r: serde_json::Value = serde_json::from_str(&h.region_message()).unwrap();
    let d = &r["region"];
    assert_eq!(
        (d["source"].as_str(), d["kind"].as_str()),
        (Some("params"), Some("bounded"))
    );
    assert_eq!(d["box"]["xd"], serde_json::json!([-1.0, 1.0]));
    assert_eq!(d["rows"].as_array().map(Vec::len), Some(10));
    assert!(
        d["rows"][5][1][0][0].is_f64() && d["controller"]["k1"] == 1.94,
        "{d}"
    );
}

#[test]
fn the_region_is_recomputed_once_a_second_at_most_and_only_when_the_controller_moved() {
    let now = Instant::now();
    let mut h = Hub::new(cfg());
    let p = comzmp_core::protocol::Subject::table_iii().controller(0.0);
    let cl = p.closed_loop().unwrap();
    assert!(h.region_due(&cl, now), "nothing drawn yet");
    let view = PhaseBox {
        x: (-0.4, 0.4),
        xd: (-1.0, 1.0),
    };
    h.set_region(&cl, region_drawing(&cl, view, 4, "estimate"), now);
    let later = now + Duration::from_secs(2);
    let moved = |q: ControllerParams| q.closed_loop().unwrap();
    // 3 mm of a limit or the reference, or 2 % of a gain or omega: recomputed, but not within 1 s.
    let limit = moved(ControllerParams {
        zmp_max_m: p.zmp_max_m + 0.003,
        ..p
    });
    assert!(!h.region_due(&limit, now + Duration::from_millis(500)));
    assert!(h.region_due(&limit, later));
    assert!(h.region_due(&moved(p.with_reference(0.003)), later));
    assert!(h.region_due(
        &moved(ControllerParams {
            k1: p.k1 * 1.02,
            ..p
        }),
        later
    ));
    assert!(h.region_due(
        &moved(ControllerParams {
            omega: p.omega * 1.02,
            ..p
        }),
        later
    ));
    // 1 mm and 0.5 %: the drawn region still stands.
    let small = ControllerParams {
        zmp_min_m: p.zmp_min_m - 0.001,
        reference_m: 0.001,
        k2: p.k2 * 1.005,
        ..p
    };
    assert!(!h.region_due(&moved(small), later));
}
