use super::*;
use crate::hub::{Hub, HubConfig};
use comzmp_io::c3d::read_c3d;
use comzmp_io::session::Session;
use std::time::Instant;

fn spec(dir: &Path) -> RecordSpec {
    RecordSpec {
        dir: dir.to_path_buf(),
        source: "test \"source\"\nnext".into(),
        mass_kg: 70.0,
        order: 2,
        cutoff_hz: 2.0,
        motion: Motion::Push,
        condition: "live".into(),
    }
}

/// A standing subject at 1 kHz: the COM on a slow sine, the ZMP ahead of it, the feet's forces.
fn sample(t: f64) -> LiveSample {
    let x = 0.01 * (2.0 * t).sin();
    LiveSample {
        t_s: t,
        x_m: x,
        z_m: Some(1.0),
        zmp_m: Some(2.0 * x),
        fz_n: Some(686.0),
        fx_n: Some(686.0 * (x - 2.0 * x)),
    }
}

fn trial(samples: Vec<LiveSample>, valid_start_s: Option<f64>) -> TrialRecord {
    TrialRecord {
        number: 1,
        start_s: samples[0].t_s + 0.5,
        valid_start_s,
        stop_s: samples.last().unwrap().t_s,
        samples,
        rate_hz: 1000.0,
        estimate: None,
        truncated: false,
    }
}

#[test]
fn resampling_interpolates_and_leaves_gaps_open() {
    let s = [0.0, 0.001, 0.002, 0.010, 0.011].map(|t| LiveSample {
        x_m: t,
        fx_n: None,
        ..sample(t)
    });
    let (rows, gaps) = resample(&s, 2000.0, 100);
    assert_eq!(gaps, 1);
    assert_eq!(rows.len(), 23);
    assert!((rows[1][X] - 0.0005).abs() < 1e-12);
    assert!(rows[1][FX].is_nan());
    // 0.002 to 0.010 s is 16 periods: not bridged.
    assert!(rows[5][X].is_nan() && rows[5][ZMP].is_nan());
    assert!((rows[21][X] - 0.0105).abs() < 1e-12);
    assert!(resample(&[], 1000.0, 10).0.is_empty());
}

#[test]
fn a_trial_with_the_feet_forces_becomes_plates_whose_net_cop_is_the_zmp() {
    let dir = tempfile_dir("plates");
    let mut rec = Recorder::create(spec(&dir)).unwrap();
    let samples: Vec<LiveSample> = (0..3000).map(|i| sample(10.0 + i as f64 * 1e-3)).collect();
    let t = trial(samples.clone(), Some(11.0));
    let w = rec.write(&t).unwrap().clone();
    assert!(w.analysable, "{w:?}");
    // 1 kHz: the COM at 250 Hz, 4 analog samples a frame.
    assert_eq!(
        (w.point_rate_hz, w.analog_per_frame, w.frames),
        (250.0, 4, 750)
    );
    let bytes = std::fs::read(dir.join(&w.file)).unwrap();
    let c = read_c3d(&bytes, "t").unwrap();
    let com = c.points.find("CentreOfMass").unwrap();
    let np = c.points.info.len();
    for f in [0, 100, 749] {
        let p = c.points.positions_m[f * np + com];
        let s = samples[4 * f];
        assert!((p[0] - s.x_m).abs() < 1e-6 && (p[2] - 1.0).abs() < 1e-6);
    }
    let ev: Vec<(&str, f64)> = c
        .events
        .iter()
        .map(|e| (e.label.as_str(), e.time_s))
        .collect();
    assert_eq!(ev.len(), 3);
    assert!(
        (ev[0].1 - 0.5).abs() < 1e-6 && (ev[1].1 - 1.0).abs() < 1e-6,
        "{ev:?}"
    );
    // The plates through the offline reader: the feet's net COP is the ZMP, the forces the stream's.
    use comzmp_io::forceplate::{PlateOptions, plate_count, plate_info, plate_signals};
    assert_eq!(plate_count(&c), 2);
    let signals: Vec<_> = (1..=2)
        .map(|k| {
            plate_signals(
                &c,
                &plate_info(&c, k, "t").unwrap(),
                &PlateOptions::default(),
            )
        })
        .collect();
    for k in [0, 1111, 2999] {
        let s = samples[k];
        let fz: f64 = signals.iter().map(|p| p.force_n[k][2]).sum();
        let cop: f64 = signals
            .iter()
            .filter(|p| p.force_n[k][2] > 20.0)
            .map(|p| p.force_n[k][2] * p.cop_m[k][0])
            .sum::<f64>()
            / fz;
        let fx: f64 = signals.iter().map(|p| p.force_n[k][0]).sum();
        assert!((fz - 686.0).abs() < 1e-3, "{k}: {fz}");
        assert!((cop - s.zmp_m.unwrap()).abs() < 1e-6, "{k}: {cop}");
        assert!((fx - s.fx_n.unwrap()).abs() < 1e-3, "{k}: {fx}");
    }
    // The manifest lists it; strings are quoted; the set-up reads.
    let text = std::fs::read_to_string(dir.join("session.toml")).unwrap();
    assert!(text.contains("file = \"trial_001.c3d\"") && text.contains("motion = \"push\""));
    let s = Session::from_path(&dir.join("session.toml")).unwrap();
    assert_eq!(s.trials.len(), 1);
    assert_eq!(s.feet, vec![1, 2]);
    // A folder in use is refused.
    assert!(
        Recorder::create(spec(&dir))
            .unwrap_err()
            .contains("not empty")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn trials_the_pipeline_cannot_analyse_are_written_but_not_listed_and_say_why() {
    let dir = tempfile_dir("unlisted");
    let mut rec = Recorder::create(spec(&dir)).unwrap();
    let without_fx: Vec<LiveSample> = (0..2000)
        .map(|i| LiveSample {
            fx_n: None,
            ..sample(i as f64 * 1e-3)
        })
        .collect();
    let w = rec.write(&trial(without_fx, Some(0.6))).unwrap().clone();
    let why = w.not_analysable_because.clone().unwrap();
    assert!(!w.analysable && why.contains("fx_n"), "{why}");
    let c = read_c3d(&std::fs::read(dir.join(&w.file)).unwrap(), "t").unwrap();
    // The ZMP is kept as a point for inspection; no plates without the lateral force.
    assert!(c.points.find("ZMP").is_some());
    assert_eq!(comzmp_io::forceplate::plate_count(&c), 0);
    let mut unmarked = trial((0..2000).map(|i| sample(i as f64 * 1e-3)).collect(), None);
    unmarked.number = 2;
    let w = rec.write(&unmarked).unwrap().clone();
    assert!(
        w.not_analysable_because
            .as_deref()
            .unwrap()
            .contains("no valid start")
    );
    let text = std::fs::read_to_string(dir.join("session.toml")).unwrap();
    assert!(!text.contains("[[trial]]"), "{text}");
    assert!(text.contains("# trial_001.c3d is not listed") && text.contains("# trial_002.c3d"));
    // The source's name cannot break the manifest.
    assert!(text.lines().all(|l| !l.starts_with("next")), "{text}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_hub_hands_over_each_trial_with_its_preroll_when_it_ends() {
    let mut hub = Hub::new(HubConfig {
        record: true,
        ..HubConfig::new("test")
    });
    let now = Instant::now();
    let mut t = 0.0;
    let mut feed = |hub: &mut Hub, until: f64| {
        while t < until {
            hub.push_sample(sample(t), now);
            t += 0.005;
        }
    };
    feed(&mut hub, 3.0);
    hub.mark_valid_start(3.0);
    feed(&mut hub, 5.0);
    // A new trial ends the running one; it gets a pre-roll too.
    hub.start_trial();
    feed(&mut hub, 6.0);
    hub.stop_trial();
    feed(&mut hub, 7.0);
    let done = hub.take_finished_trials();
    assert_eq!(done.len(), 2);
    let (a, b) = (&done[0], &done[1]);
    assert_eq!((a.number, b.number), (1, 2));
    assert!(
        (a.samples[0].t_s - 2.0).abs() < 0.006,
        "{}",
        a.samples[0].t_s
    );
    assert!((a.stop_s - 5.0).abs() < 0.006 && a.valid_start_s == Some(3.0));
    assert!((b.samples[0].t_s - 4.0).abs() < 0.006 && b.valid_start_s.is_none());
    assert!((a.rate_hz - 200.0).abs() < 1e-6);
    assert!(hub.take_finished_trials().is_empty());
    // Without recording nothing is kept.
    let mut off = Hub::new(HubConfig::new("test"));
    off.start_trial();
    off.push_sample(sample(0.0), now);
    off.stop_trial();
    assert!(off.take_finished_trials().is_empty());
}

fn tempfile_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("comzmp-record-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_live_filter_order_beyond_the_offline_one_is_written_as_4_and_said() {
    let dir = tempfile_dir("order");
    let rec = Recorder::create(RecordSpec {
        order: 6,
        ..spec(&dir)
    })
    .unwrap();
    let text = rec.session_toml();
    assert!(text.contains("order = 4\n"), "{text}");
    assert!(
        text.contains("order 6 is beyond the offline filter's 1 to 4"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
