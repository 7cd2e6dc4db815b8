//! Identification on noise-free simulated truth (the io and CLI tests run it on processed files).

use super::*;
use crate::protocol::{Effects, SimSettings, Subject, TrialTruth, simulate_paper_session};

/// A trial's samples after its valid start (the release sample still has the old reference).
pub(crate) fn id_trial(t: &TrialTruth, name: &str) -> IdTrial {
    let r = t.release_index();
    IdTrial {
        name: name.to_string(),
        motion: t.plan.map_or(Motion::A, |p| p.motion),
        dt_s: t.dt_s,
        state_noise_var: [0.0; 2],
        samples: (r + 1..t.len())
            .map(|i| {
                let w2 = (t.zdd_m_s2[i] + GRAVITY_M_S2) / t.z_m[i];
                IdSample::new(
                    t.x_m[i],
                    t.xd_m_s[i],
                    t.xdd_m_s2[i],
                    t.zmp_m[i],
                    t.z_m[i],
                    t.zdd_m_s2[i],
                    w2,
                )
            })
            .collect(),
    }
}

fn session(subject: &Subject, effects: &Effects, seed: u64) -> Vec<IdTrial> {
    let settings = SimSettings { rate_hz: 200.0 };
    simulate_paper_session(subject, effects, 8, &settings, seed)
        .unwrap()
        .iter()
        .enumerate()
        .map(|(k, s)| id_trial(&s.truth, &format!("t{k}")))
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn structured_recovers_both_paper_controllers_on_clean_truth() {
    for (subject, seed) in [(Subject::table_ii(), 1), (Subject::table_iii(), 2)] {
        let trials = session(&subject, &Effects::default(), seed);
        let f = identify(&trials, &Options::default()).unwrap();
        eprintln!(
            "structured: omega {:.4} zmin {:.4} zmax {:.4} k1 {:.4} k2 {:.4} ref {:.5} iters {}",
            f.controller.omega,
            f.zmp_min_rel_m(),
            f.zmp_max_rel_m(),
            f.controller.k1,
            f.controller.k2,
            f.controller.reference_m,
            f.iterations
        );
        assert!(f.converged);
        assert!(
            rel(f.controller.omega, subject.omega) < 0.003,
            "omega {}",
            f.controller.omega
        );
        assert!((f.zmp_min_rel_m() - subject.zmp_min_m).abs() < 3e-4);
        assert!((f.zmp_max_rel_m() - subject.zmp_max_m).abs() < 3e-4);
        assert!(
            rel(f.controller.k1, subject.gains.k1) < 0.005,
            "k1 {}",
            f.controller.k1
        );
        assert!(
            rel(f.controller.k2, subject.gains.k2) < 0.005,
            "k2 {}",
            f.controller.k2
        );
        assert!(f.controller.reference_m.abs() < 1e-3);
    }
}

#[test]
fn every_method_runs_and_the_clustering_ones_land_near_the_truth() {
    let s = Subject::table_ii();
    let trials = session(&s, &Effects::default(), 3);
    for method in [Method::Robust, Method::KMeans, Method::Em] {
        let o = Options {
            method,
            ..Options::default()
        };
        let f = identify(&trials, &o).unwrap();
        eprintln!(
            "{}: omega {:.4} zmin {:.4} zmax {:.4} k1 {:.4} k2 {:.4} delay {}",
            method.label(),
            f.controller.omega,
            f.zmp_min_rel_m(),
            f.zmp_max_rel_m(),
            f.controller.k1,
            f.controller.k2,
            f.delay_s
        );
        assert!(
            rel(f.controller.k1, s.gains.k1) < 0.03,
            "{method:?} k1 {}",
            f.controller.k1
        );
        assert!(
            rel(f.controller.k2, s.gains.k2) < 0.03,
            "{method:?} k2 {}",
            f.controller.k2
        );
        assert!((f.zmp_max_rel_m() - s.zmp_max_m).abs() < 0.005);
    }
}

#[test]
fn the_paper_method_is_biased_where_the_structured_one_is_not() {
    let s = Subject::table_ii();
    let trials = session(&s, &Effects::default(), 4);
    let paper = identify(
        &trials,
        &Options {
            method: Method::Paper,
            ..Options::default()
        },
    )
    .unwrap();
    let st = identify(&trials, &Options::default()).unwrap();
    eprintln!(
        "paper: k1 {:.3} k2 {:.3} zmin {:.3} zmax {:.3}; structured: k1 {:.3} k2 {:.3}",
        paper.controller.k1,
        paper.controller.k2,
        paper.zmp_min_rel_m(),
        paper.zmp_max_rel_m(),
        st.controller.k1,
        st.controller.k2
    );
    let err = |f: &Fit| rel(f.controller.k1, s.gains.k1) + rel(f.controller.k2, s.gains.k2);
    assert!(err(&paper) > 5.0 * err(&st) && err(&paper) > 0.02);
}

/// Mirroring the lateral axis and shifting the lab origin change nothing but the frame.
#[test]
fn identification_is_invariant_to_mirroring_and_shifting_the_lab() {
    let s = Subject::table_iii();
    let trials = session(&s, &Effects::default(), 5);
    let base = identify(&trials, &Options::default()).unwrap();
    let map = |sign: f64, shift: f64| -> Vec<IdTrial> {
        trials
            .iter()
            .map(|t| IdTrial {
                samples: t
                    .samples
                    .iter()
                    .map(|p| IdSample {
                        x_m: sign * p.x_m + shift,
                        xd_m_s: sign * p.xd_m_s,
                        plant_accel_m_s2: sign * p.plant_accel_m_s2,
                        zmp_m: sign * p.zmp_m + shift,
                        zmp_level_m: sign * p.zmp_level_m + shift,
                        ..*p
                    })
                    .collect(),
                ..t.clone()
            })
            .collect()
    };
    for (sign, shift) in [(-1.0, 0.0), (1.0, 0.37), (-1.0, -1.2)] {
        let f = identify(&map(sign, shift), &Options::default()).unwrap();
        assert!(rel(f.controller.omega, base.controller.omega) < 1e-9);
        assert!(
            rel(f.controller.k1, base.controller.k1) < 1e-6
                && rel(f.controller.k2, base.controller.k2) < 1e-6
        );
        assert!(
            (f.controller.reference_m - (sign * base.controller.reference_m + shift)).abs() < 1e-6
        );
        let (lo, hi) = if sign > 0.0 {
            (base.zmp_min_rel_m(), base.zmp_max_rel_m())
        } else {
            (-base.zmp_max_rel_m(), -base.zmp_min_rel_m())
        };
        assert!((f.zmp_min_rel_m() - lo).abs() < 1e-6 && (f.zmp_max_rel_m() - hi).abs() < 1e-6);
    }
}

#[test]
fn robust_removes_the_reference_spread_bias() {
    let s = Subject::table_ii();
    let effects = Effects {
        reference_sd_m: 0.01,
        ..Effects::default()
    };
    let trials = session(&s, &effects, 6);
    let st = identify(&trials, &Options::default()).unwrap();
    let rb = identify(
        &trials,
        &Options {
            method: Method::Robust,
            ..Options::default()
        },
    )
    .unwrap();
    eprintln!(
        "P3 1 cm: structured k1 {:.4} k2 {:.4}; robust k1 {:.4} k2 {:.4} delay {}",
        st.controller.k1, st.controller.k2, rb.controller.k1, rb.controller.k2, rb.delay_s
    );
    assert!(rel(rb.controller.k1, s.gains.k1) < 0.02 && rel(rb.controller.k2, s.gains.k2) < 0.02);
}

#[test]
fn diagnostics_of_a_clean_fit_are_small_and_the_region_is_found() {
    let s = Subject::table_ii();
    let trials = session(&s, &Effects::default(), 7);
    let f = identify(&trials, &Options::default()).unwrap();
    let d = diagnose(&trials, &f);
    eprintln!("{d:?}");
    assert!(d.rms_zmp_m < 1e-3, "ZMP residual {}", d.rms_zmp_m);
    assert!(d.one_minus_r2 < 1e-3);
    // Exact truth: the plant residual is rounding (its correlations mean nothing here).
    assert!(d.rms_accel_m_s2 < 1e-9);
    assert_eq!(d.region_kind, Some(crate::region::RegionKind::Bounded));
    assert!(d.strip_share.is_some_and(|v| v > 0.5 && v <= 1.0));
    // Switches: (a) trials go S1/S3 -> S2 or stay in S2; falls end saturated.
    assert_eq!(d.switches.len(), trials.len());
    let loto = leave_one_trial_out(&trials, &Options::default(), &f).unwrap();
    assert!(loto < 2e-3, "leave-one-trial-out ZMP error {loto}");
}

#[test]
fn bootstrap_intervals_cover_the_truth_and_are_reproducible() {
    let s = Subject::table_iii();
    let trials = session(&s, &Effects::default(), 8);
    let (a, fa) = bootstrap(&trials, &Options::default(), 40, 9, &|| {}).unwrap();
    let (b, _) = bootstrap(&trials, &Options::default(), 40, 9, &|| {}).unwrap();
    assert_eq!(fa, 0);
    assert_eq!(a, b);
    let est = identify(&trials, &Options::default()).unwrap();
    let k1 = interval(&a, est.controller.k1, stratum_size(&trials), |f| {
        f.controller.k1
    })
    .unwrap();
    let plain = percentile_interval(&a, |f| f.controller.k1).unwrap();
    assert!(k1.lo <= plain.lo && k1.hi >= plain.hi);
    assert!(k1.lo < k1.hi && k1.hi - k1.lo < 0.05, "{k1:?}");
}

#[test]
fn the_recursive_estimator_learns_from_first_halves() {
    let s = Subject::table_ii();
    let trials = session(&s, &Effects::default(), 10);
    let mut est = RecursiveEstimator::default();
    let mut e = est.estimate();
    for t in &trials {
        for p in &t.samples[..t.samples.len() / 2] {
            e = est.update(p);
        }
    }
    eprintln!("recursive: {e:?}");
    let c = e.controller;
    assert!(rel(c.omega, s.omega) < 0.01);
    assert!(rel(c.k1, s.gains.k1) < 0.05 && rel(c.k2, s.gains.k2) < 0.05);
    assert!((c.zmp_max_m - s.zmp_max_m).abs() < 0.005 && (c.zmp_min_m - s.zmp_min_m).abs() < 0.005);
}

#[test]
fn physical_omega_removes_the_process_noise_bias_of_the_fit() {
    let s = Subject::table_ii();
    let effects = Effects {
        ou_sd_m_s2: 0.1,
        ou_tau_s: 0.5,
        ..Effects::default()
    };
    let trials = session(&s, &effects, 11);
    let fit = identify(
        &trials,
        &Options {
            omega: OmegaMode::Fit,
            ..Options::default()
        },
    )
    .unwrap();
    // The default takes the physical omega where the samples carry it.
    let auto = identify(&trials, &Options::default()).unwrap();
    assert_eq!(auto.omega_mode, OmegaMode::Physical);
    let phys = identify(
        &trials,
        &Options {
            omega: OmegaMode::Physical,
            ..Options::default()
        },
    )
    .unwrap();
    eprintln!(
        "P1 0.1 m/s^2: omega fit {:.4}, physical {:.4} (truth {})",
        fit.controller.omega, phys.controller.omega, s.omega
    );
    assert!(rel(phys.controller.omega, s.omega) < 0.002);
    assert!(rel(fit.controller.omega, s.omega) > 5.0 * rel(phys.controller.omega, s.omega));
    let d = diagnose(&trials, &phys);
    assert!(
        d.rms_accel_m_s2 > 0.03,
        "the offset shows in the residual: {}",
        d.rms_accel_m_s2
    );
}

#[test]
fn robust_finds_a_feedback_delay() {
    // Noise-free paper-protocol loci with an 80 ms delay: the lag scan has a sharp minimum there.
    let s = Subject::table_iii();
    let effects = Effects {
        delay_s: 0.08,
        ..Effects::default()
    };
    let trials = session(&s, &effects, 12);
    let rb = identify(
        &trials,
        &Options {
            method: Method::Robust,
            ..Options::default()
        },
    )
    .unwrap();
    let d = diagnose(&trials, &rb);
    let a = assess(&trials, &rb, &d, &[], 0);
    eprintln!(
        "P4 80 ms: robust delay {} k1 {:.4} k2 {:.4}; delay {:?}, k1 {:?}",
        rb.delay_s,
        rb.controller.k1,
        rb.controller.k2,
        a.verdict(Param::Delay).status,
        a.verdict(Param::K1).status
    );
    assert!((rb.delay_s - 0.08).abs() <= 0.011, "delay {}", rb.delay_s);
    assert!(rel(rb.controller.k1, s.gains.k1) < 0.02 && rel(rb.controller.k2, s.gains.k2) < 0.02);
    assert_eq!(a.verdict(Param::K1).status, Status::Identified);
    assert_eq!(a.verdict(Param::K2).status, Status::Identified);
}

#[test]
fn student_t_quantiles_match_the_tables() {
    // Tables of t(0.975): df 3 -> 3.182, 7 -> 2.365, 31 -> 2.040, large -> 1.960.
    for (df, t) in [(3, 3.182), (7, 2.365), (31, 2.040), (1_000_000, 1.960)] {
        let v = student_t_975(df);
        assert!((v - t).abs() / t < 0.01, "df {df}: {v} against {t}");
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
    /// k-means and EM on random subjects, effects, noise and trial subsets: an answer or an error
    /// with a reason, never a panic; an answer has ordered limits and finite gains.
    #[test]
    fn kmeans_and_em_never_panic(
        omega in 2.2f64..3.4,
        k1 in 1.3f64..2.6,
        k2_w in 0.8f64..2.8,
        zmin in 0.1f64..0.22,
        zmax in 0.1f64..0.22,
        delay in 0.0f64..0.2,
        ref_sd in 0.0f64..0.02,
        noise_m in 0.0f64..0.004,
        keep in 1usize..4,
        seed in 0u64..1000,
    ) {
        let subject = Subject {
            mass_kg: 70.0,
            omega,
            zmp_min_m: -zmin,
            zmp_max_m: zmax,
            gains: crate::model::Gains { k1, k2: k2_w / omega },
            centre_m: 0.0,
        };
        let effects = Effects { delay_s: delay, reference_sd_m: ref_sd, ..Effects::default() };
        let Ok(sim) = simulate_paper_session(&subject, &effects, 2, &SimSettings { rate_hz: 100.0 }, seed) else {
            return Ok(());
        };
        use rand::SeedableRng;
        use rand_distr::Distribution;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let normal = rand_distr::Normal::new(0.0, 1.0).unwrap();
        let trials: Vec<IdTrial> = sim
            .iter()
            .enumerate()
            .filter(|(k, _)| k % keep == 0)
            .map(|(k, s)| {
                let mut t = id_trial(&s.truth, &format!("t{k}"));
                for p in &mut t.samples {
                    p.x_m += noise_m * normal.sample(&mut rng);
                    p.zmp_m += noise_m * normal.sample(&mut rng);
                }
                t
            })
            .collect();
        for method in [Method::KMeans, Method::Em] {
            let o = Options { method, ..Options::default() };
            if let Ok(f) = identify(&trials, &o) {
                proptest::prop_assert!(f.controller.zmp_min_m < f.controller.zmp_max_m);
                proptest::prop_assert!(f.controller.k1.is_finite() && f.controller.k2.is_finite());
                let d = diagnose(&trials, &f);
                let _ = assess(&trials, &f, &d, &[], 0);
                let _ = leave_one_trial_out(&trials, &o, &f);
            }
        }
    }
}

/// A lag scan of `n_a` (a) trials that fit every lag alike, with noise of their own, and `n_push`
/// push-back trials whose residual grows `rise_push` (m^2) per 10 ms away from 0.1 s.
fn scan_of(n_a: usize, n_push: usize, rise_push: f64) -> Vec<LagPoint> {
    scan_with(n_a, n_push, rise_push, Motion::Push)
}

/// [`scan_of`] with the agreeing trials of motion type `agreeing`.
fn scan_with(n_a: usize, n_push: usize, rise_push: f64, agreeing: Motion) -> Vec<LagPoint> {
    (0..=30)
        .map(|k| {
            let lag_s = k as f64 * 0.01;
            let mut trial_mse = Vec::new();
            for j in 0..n_a {
                // Noise-like differences between lags, the same size as the push trials' rise.
                let wobble = 2e-8 * (((j * 7 + k * 13) % 11) as f64 / 10.0 - 0.5);
                trial_mse.push((6.0e-6 + wobble, 500, Motion::A));
            }
            for j in 0..n_push {
                let own = 1e-7 * (j % 3) as f64;
                let d = (lag_s - 0.1).abs() / 0.01;
                trial_mse.push((6.0e-6 + own + rise_push * d, 500, agreeing));
            }
            let total: f64 = trial_mse.iter().map(|t| t.0).sum::<f64>() / trial_mse.len() as f64;
            LagPoint {
                lag_s,
                rms_m: total.sqrt(),
                gains: [2.0 + lag_s, 0.5 - lag_s],
                trial_mse,
            }
        })
        .collect()
}

#[test]
fn push_back_trials_that_agree_fix_a_delay_that_noise_hides_from_the_pooled_residual() {
    let ev = delay_evidence(&scan_of(32, 8, 2e-8)).expect("evidence");
    assert!((ev.lag_s - 0.1).abs() < 0.006, "{ev:?}");
    // The pooled RMS barely rises (a few %): the relative test alone would not fix it.
    assert!(ev.sharpness < SHARP_MINIMUM, "{ev:?}");
    assert!(ev.trials_t >= EXCLUDE_T && ev.determined(), "{ev:?}");
    // The admitted lags are the close ones, and the gains' spread is theirs.
    assert!(
        ev.admissible_s[0] >= 0.05 && ev.admissible_s[1] <= 0.15,
        "{ev:?}"
    );
    let width = ev.admissible_s[1] - ev.admissible_s[0];
    assert!((ev.gain_spread[0] - 0.5 * width).abs() < 0.011, "{ev:?}");
}

#[test]
fn a_lag_scan_without_agreeing_trials_fixes_no_delay() {
    // No push-back trials: the (a) trials' differences are noise, in no direction.
    let ev = delay_evidence(&scan_of(32, 0, 0.0)).expect("evidence");
    assert!(!ev.determined(), "{ev:?}");
    // Two push-back trials are too few to agree on anything.
    let ev = delay_evidence(&scan_of(32, 2, 2e-8)).expect("evidence");
    assert!(ev.trials_t == 0.0 && !ev.determined(), "{ev:?}");
    // Smooth loci that agree are no evidence: their scan differences are the filter's, alike in
    // every trial.
    let ev = delay_evidence(&scan_with(32, 8, 2e-8, Motion::C)).expect("evidence");
    assert!(ev.trials_t == 0.0 && !ev.determined(), "{ev:?}");
}

#[test]
fn a_warning_reads_as_one_line_with_its_parameters_and_their_status() {
    let w = Warning::new(
        "delay_undetermined",
        &[Param::K1, Param::K2],
        Status::Effective,
        "the lag scan's minimum sits on its bound",
    );
    assert_eq!(
        w.to_string(),
        "delay_undetermined [k1, k2: effective]: the lag scan's minimum sits on its bound"
    );
    let note = Warning::new("few_trials", &[], Status::Identified, "only 3 trials");
    assert_eq!(note.to_string(), "few_trials: only 3 trials");
}

#[test]
fn the_residual_map_is_flat_on_a_clean_fit_and_shows_where_a_trial_is_off() {
    let s = Subject::table_ii();
    let mut trials = session(&s, &Effects::default(), 7);
    let f = identify(&trials, &Options::default()).unwrap();
    let clean = residual_map(&f, &trials, 12, 12);
    let cells: Vec<f64> = clean.rms_m.iter().flatten().flatten().copied().collect();
    assert!(cells.len() > 10, "{} cells with samples", cells.len());
    assert!(cells.iter().all(|v| *v < 1e-3), "{cells:?}");
    assert!(clean.x_range_m.0 < 0.0 && clean.x_range_m.1 > 0.0);
    // The ZMP of every trial 2 cm off: every populated cell shows about 2 cm.
    for t in &mut trials {
        for smp in &mut t.samples {
            smp.zmp_m += 0.02;
        }
    }
    let off = residual_map(&f, &trials, 12, 12);
    let cells: Vec<f64> = off.rms_m.iter().flatten().flatten().copied().collect();
    for v in cells {
        approx::assert_abs_diff_eq!(v, 0.02, epsilon = 2e-3);
    }
}

/// The selection-based weighted median against its definition (sort, then the first value whose
/// running weight reaches half the total), on random values with ties and zero weights.
#[test]
fn the_weighted_median_by_selection_is_the_sorted_definition() {
    use rand::{RngExt, SeedableRng};
    fn by_sorting(v: &[(f64, f64)]) -> Option<f64> {
        let total: f64 = v.iter().map(|p| p.1).sum();
        if total <= 1e-9 {
            return None;
        }
        let mut s = v.to_vec();
        s.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut acc = 0.0;
        for p in &s {
            acc += p.1;
            if acc >= 0.5 * total {
                return Some(p.0);
            }
        }
        s.last().map(|p| p.0)
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let (mut windowed, mut outside_window) = (0, 0);
    for case in 0..2000 {
        let n = rng.random_range(0..400usize);
        let levels = rng.random_range(1..50u32);
        let mut v: Vec<(f64, f64)> = (0..n)
            .map(|_| {
                let value = f64::from(rng.random_range(0..levels)) * 0.001;
                let weight = if rng.random_bool(0.2) {
                    0.0
                } else {
                    f64::from(rng.random_range(1..4u32))
                };
                (value, weight)
            })
            .collect();
        let want = by_sorting(&v);
        // Windowed: the values in [lo, hi] kept, the weights below and above summed; the same
        // median where it lies in the window, else asked for every value.
        let lo = f64::from(rng.random_range(0..levels)) * 0.001;
        let hi = lo + f64::from(rng.random_range(0..levels)) * 0.001;
        let mut inside: Vec<(f64, f64)> = v
            .iter()
            .copied()
            .filter(|p| p.0 >= lo && p.0 <= hi)
            .collect();
        let outside = [
            v.iter().filter(|p| p.0 < lo).map(|p| p.1).sum(),
            v.iter().filter(|p| p.0 > hi).map(|p| p.1).sum(),
        ];
        match controller::weighted_median_within(&mut inside, outside) {
            Ok(got) => {
                windowed += 1;
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "case {case}");
            }
            Err(()) => {
                outside_window += 1;
                let m = want.expect("a median outside the window is a median");
                assert!(m < lo || m > hi, "case {case}: {m} in [{lo}, {hi}]");
            }
        }
        let got = controller::weighted_median_within(&mut v, [0.0; 2]);
        assert_eq!(
            got.map(|m| m.map(f64::to_bits)),
            Ok(want.map(f64::to_bits)),
            "case {case}: n {n}"
        );
    }
    assert!(windowed > 100 && outside_window > 100);
}

#[test]
fn refits_from_statistics_equal_refits_over_samples() {
    use rand::{RngExt, SeedableRng};
    // Process noise, references that vary by trial and a feedback delay: labels that move between
    // the passes of a replicate, and trials with their own intercepts beside shared ones.
    let effects = Effects {
        ou_sd_m_s2: 0.02,
        reference_sd_m: 0.004,
        delay_s: 0.05,
        ..Effects::default()
    };
    let trials = session(&Subject::table_iii(), &effects, 3);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let methods = [
        Options::default(),
        Options {
            method: Method::KMeans,
            ..Options::default()
        },
        Options {
            method: Method::Robust,
            delays_s: vec![0.05],
            ..Options::default()
        },
        // The delay search: the lag scan on the undelayed refit's labels.
        Options {
            method: Method::Robust,
            ..Options::default()
        },
        Options {
            omega: OmegaMode::Fit,
            max_iterations: 2,
            ..Options::default()
        },
    ];
    let (mut moved, mut delays_found) = (0, 0);
    for base in methods {
        let full = identify(&trials, &base).unwrap();
        let warm = Options {
            start: Some(Start::from_fit(&full)),
            ..base.clone()
        };
        let r = refit::Refits::new(&trials, &warm).expect("a method with refits");
        for draw in 0..12 {
            let counts: Vec<usize> = if draw < 3 {
                // Leave-one-trial-out.
                (0..trials.len())
                    .map(|j| usize::from(j != draw * 7))
                    .collect()
            } else {
                let mut c = vec![0; trials.len()];
                for _ in 0..trials.len() {
                    c[rng.random_range(0..trials.len())] += 1;
                }
                c
            };
            let drawn: Vec<&IdTrial> = counts
                .iter()
                .enumerate()
                .flat_map(|(j, &c)| std::iter::repeat_n(&trials[j], c))
                .collect();
            let (a, b) = (r.fit(&counts).unwrap(), identify(&drawn, &warm).unwrap());
            let m = format!("{:?} draw {draw}", base.method);
            assert_eq!(
                (a.iterations, a.converged),
                (b.iterations, b.converged),
                "{m}"
            );
            moved += usize::from(a.iterations > 2);
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-10 * y.abs().max(1e-3);
            for p in Param::ALL {
                // The delay is the vertex of a parabola through three RMS values that differ by
                // a few 1e-4 of their size on this clean truth, where the residual sums (from
                // moments) hold 1e-14 of the ZMP's variance: within 10 ns, on a 10 ms grid.
                let (x, y) = (p.value(&a), p.value(&b));
                let tol = if p == Param::Delay {
                    1e-8
                } else {
                    1e-10 * y.abs().max(1e-3)
                };
                assert!((x - y).abs() <= tol, "{m} {p:?}: {x} vs {y}");
            }
            assert_eq!(a.omega_mode, b.omega_mode, "{m}");
            match (a.omega_by_direction, b.omega_by_direction) {
                (Some(x), Some(y)) => assert!(close(x.0, y.0) && close(x.1, y.1), "{m}"),
                (x, y) => assert_eq!(x.is_some(), y.is_some(), "{m}"),
            }
            let mut ca = a.intercepts_m.clone();
            let mut cb = b.intercepts_m.clone();
            ca.sort_by(f64::total_cmp);
            cb.sort_by(f64::total_cmp);
            assert!(ca.iter().zip(&cb).all(|(x, y)| close(*x, *y)), "{m}");
            assert!(a.labels.is_empty());
            assert_eq!(
                a.delay_evidence.is_some(),
                b.delay_evidence.is_some(),
                "{m}"
            );
            if base.method == Method::Robust && base.delays_s.len() > 1 {
                delays_found += usize::from(a.delay_s > 0.0);
            }
        }
    }
    // Some replicates relabelled beyond the first pass (the loop, not only its start, was run).
    assert!(moved > 0);
    // The delay search found the delay in the replicates (the refits with a delay were run).
    assert!(delays_found > 0);
}

/// Bootstrap-like draws of `n` trials: three leave-one-trial-out draws, then draws with
/// replacement (a count per trial).
fn draws(n: usize, seed: u64) -> Vec<Vec<usize>> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..12)
        .map(|draw| {
            if draw < 3 {
                (0..n).map(|j| usize::from(j != draw * 7)).collect()
            } else {
                let mut c = vec![0; n];
                for _ in 0..n {
                    c[rng.random_range(0..n)] += 1;
                }
                c
            }
        })
        .collect()
}

/// The trials drawn `counts[j]` times each, in order.
fn drawn_by<'a>(trials: &'a [IdTrial], counts: &[usize]) -> Vec<&'a IdTrial> {
    counts
        .iter()
        .enumerate()
        .flat_map(|(j, &c)| std::iter::repeat_n(&trials[j], c))
        .collect()
}

/// [`session`] of Table III with process noise, references that vary by trial and measured ZMP
/// noise of 1 mm (which keeps EM's variances off their floor: on noise-free plateaus a saturated
/// mode's variance collapses, and EM's fixed points then differ with the path).
fn noisy_em_session() -> Vec<IdTrial> {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let effects = Effects {
        ou_sd_m_s2: 0.02,
        reference_sd_m: 0.004,
        ..Effects::default()
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let normal = rand_distr::Normal::new(0.0, 1.0).unwrap();
    let mut trials = session(&Subject::table_iii(), &effects, 3);
    for t in &mut trials {
        for s in &mut t.samples {
            let e = 0.001 * normal.sample(&mut rng);
            s.zmp_m += e;
            s.zmp_level_m += e;
        }
    }
    trials
}

/// The EM options of the refits of `trials`: started at the EM fit of them all.
fn em_warm_start(trials: &[IdTrial]) -> Options {
    let base = Options {
        method: Method::Em,
        ..Options::default()
    };
    let full = identify(trials, &base).unwrap();
    Options {
        start: Some(Start::from_fit(&full)),
        ..base
    }
}

#[test]
fn em_refits_from_statistics_equal_the_loop_over_samples() {
    // EM's refits count each drawn trial's E-step: the loop over the drawn trials' samples (a
    // trial drawn twice visited twice) from the same state runs the same passes to the same
    // parameters, to rounding.
    let trials = noisy_em_session();
    let warm = em_warm_start(&trials);
    let Some(refit::Refits::Em(r)) = refit::Refits::new(&trials, &warm) else {
        panic!("EM has refits");
    };
    let mut moved = 0;
    for (draw, counts) in draws(trials.len(), 5).iter().enumerate() {
        let a = r.fit(counts).unwrap();
        let drawn = drawn_by(&trials, counts);
        let start = r.warm_state_of(counts);
        let b = em::fit_em(
            &drawn,
            &vec![0; drawn.len()],
            true,
            &warm,
            start,
            em::EmStop::Parameters,
        )
        .unwrap();
        let m = format!("draw {draw}");
        assert_eq!(
            (a.iterations, a.converged),
            (b.iterations, b.converged),
            "{m}"
        );
        moved += usize::from(a.iterations > 3);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-10 * y.abs().max(1e-3);
        let c = &a.controller;
        for (x, y) in [
            (c.zmp_min_m, b.zmin),
            (c.zmp_max_m, b.zmax),
            (c.k1, b.k1),
            (c.k2, b.k2),
        ] {
            assert!(close(x, y), "{m}: {x} vs {y}");
        }
        // An intercept is a difference of terms of the ZMP's size (0.1 m): rounding relative
        // to that.
        assert!(
            a.intercepts_m
                .iter()
                .zip(&b.intercepts)
                .all(|(x, y)| (x - y).abs() <= 1e-11),
            "{m}"
        );
        assert!(a.labels.is_empty());
    }
    // Some refits jumped (four passes: the start, a plain pass, the jump, the pass from it).
    assert!(moved > 0);
    // Without windows about the limits (every M-step asks for every level and the E-step is
    // rerun): the same refits.
    let narrow = r.with_window(0.0);
    let Some(refit::Refits::Em(wide)) = refit::Refits::new(&trials, &warm) else {
        panic!("EM has refits");
    };
    for counts in &draws(trials.len(), 7) {
        let (a, b) = (narrow.fit(counts).unwrap(), wide.fit(counts).unwrap());
        assert_eq!(a.iterations, b.iterations);
        for p in Param::ALL {
            let (x, y) = (p.value(&a), p.value(&b));
            assert!(
                (x - y).abs() <= 1e-12 * y.abs().max(1e-3),
                "{p:?}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn em_refits_reach_the_fixed_point_of_identify_on_the_drawn_trials() {
    // The refit from the fit's end and identify from the fit's start meet, to the loop's
    // tolerance.
    let trials = noisy_em_session();
    let warm = em_warm_start(&trials);
    let r = refit::Refits::new(&trials, &warm).unwrap();
    // Not vacuous: the refits take part of each trial's samples as hard.
    let refit::Refits::Em(em_refits) = &r else {
        panic!("EM has EM refits");
    };
    let (soft, all) = em_refits
        .split_counts()
        .iter()
        .fold((0, 0), |(s, a), &(ts, ta)| (s + ts, a + ta));
    assert!(soft < all && all > 0, "{soft} soft of {all}");
    for (draw, counts) in draws(trials.len(), 6).iter().enumerate() {
        let (a, b) = (
            r.fit(counts).unwrap(),
            identify(&drawn_by(&trials, counts), &warm).unwrap(),
        );
        assert!(a.converged && b.converged);
        for p in Param::ALL {
            // Within 4e-8 relative where measured.
            let (x, y) = (p.value(&a), p.value(&b));
            assert!(
                (x - y).abs() <= 1e-6 * y.abs().max(1e-3),
                "draw {draw} {p:?}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn hard_samples_add_the_terms_of_their_visits() {
    // A refit's E-step over the samples it visits plus the other hard ones' moments equals the
    // E-step over every sample, at states in the anchor's box and (visiting every sample) outside
    // it, with the mixture's variances moved by factors up to 64; no sample added from moments
    // has a second mode of weight at the state.
    use em_hard::{SplitTrial, box_about};
    use rand::{RngExt, SeedableRng};
    let trials = noisy_em_session();
    let warm = em_warm_start(&trials);
    let Some(refit::Refits::Em(r)) = refit::Refits::new(&trials, &warm) else {
        panic!("EM has refits");
    };
    let anchor = r.warm_state_of(&vec![1; trials.len()]);
    let (p0, terms0) = (anchor.p, anchor.mixture.terms());
    let bx = box_about(p0.zmax - p0.zmin);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut hard, mut all, mut inside, mut partial, mut states) = (0, 0, 0, 0, 0);
    let close = |x: f64, y: f64, scale: f64| (x - y).abs() <= 1e-9 * scale.max(1e-300);
    for (j, t) in trials.iter().enumerate() {
        let samples = em::em_samples(t, 0);
        let c0 = anchor.intercepts[j];
        let split = SplitTrial::whole(samples.clone()).anchored(&p0, c0, &terms0, bx);
        let (soft, n) = split.counts();
        assert_eq!(n, samples.len());
        hard += n - soft;
        all += n;
        for draw in 0..24 {
            // Half the states within the box's reach, half up to three times as far.
            let reach = if draw % 2 == 0 { 0.95 } else { 3.0 };
            let mut u = || reach * (2.0 * rng.random::<f64>() - 1.0);
            let p = em::Params {
                zmin: p0.zmin + u() * bx.limit_m,
                zmax: p0.zmax + u() * bx.limit_m,
                k1: p0.k1 * (1.0 + 0.01 * u()),
                k2: p0.k2 * (1.0 + 0.01 * u()),
            };
            let c = c0 + 0.3 * u() * bx.command_m;
            let (pi, var) = anchor.mixture.parts();
            let pi = pi.map(|w| w * (1.0 + 0.1 * u()));
            let total: f64 = pi.iter().sum();
            let mix = em::Mixture::of(pi.map(|w| w / total), var.map(|v| v * 4f64.powf(u())));
            let terms = mix.terms();
            let window = (draw % 3 != 0).then_some(0.01 * (p0.zmax - p0.zmin));
            let (mut a, mut b) = (TrialStats::default(), TrialStats::default());
            let ea = split.e_step(c, &p, &terms, window, &mut a);
            let eb = em::em_e_step(&samples, c, &p, &terms, window, None, &mut b);
            let m = format!("trial {j} draw {draw}");
            assert!(
                close(ea.ll, eb.ll, eb.ll.abs()),
                "{m}: {} vs {}",
                ea.ll,
                eb.ll
            );
            for k in 0..3 {
                assert!(close(ea.sw[k], eb.sw[k], eb.sw[k]), "{m} sw {k}");
                assert!(close(ea.sr[k], eb.sr[k], eb.sr[k]), "{m} sr {k}");
            }
            for k in 0..4 {
                assert!(close(a.sums[k], b.sums[k], b.sums[k].abs()), "{m} sums {k}");
            }
            let scale = b.normal.xtx[0][0].abs() + b.normal.xtx[1][1].abs();
            for i in 0..2 {
                for k in 0..2 {
                    assert!(close(a.normal.xtx[i][k], b.normal.xtx[i][k], scale), "{m}");
                }
                assert!(close(a.normal.xty[i], b.normal.xty[i], scale), "{m}");
                assert!(
                    close(a.up_outside[i], b.up_outside[i], b.up_outside[i]),
                    "{m}"
                );
                assert!(
                    close(a.down_outside[i], b.down_outside[i], b.down_outside[i]),
                    "{m}"
                );
            }
            assert!(
                close(a.normal.weight, b.normal.weight, b.normal.weight),
                "{m}"
            );
            let sorted = |v: &[(f64, f64)]| {
                let mut v = v.to_vec();
                v.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
                v
            };
            assert_eq!(sorted(&a.up), sorted(&b.up), "{m}");
            assert_eq!(sorted(&a.down), sorted(&b.down), "{m}");
            assert_eq!((a.zlo, a.zhi), (b.zlo, b.zhi), "{m}");
            states += 1;
            let (visited, added) = split.parts(c, &p, &terms);
            if added.is_empty() {
                continue;
            }
            inside += 1;
            partial += usize::from(visited.len() > soft);
            for s in added {
                let cmd = c + p.k1 * s.x_m + p.k2 * s.xd_m_s;
                let res = [s.zmp_m - p.zmax, s.zmp_m - cmd, s.zmp_m - p.zmin];
                let lg: [f64; 3] = std::array::from_fn(|k| {
                    terms.log_scale[k] - res[k] * res[k] * terms.half_inv_var[k]
                });
                let top = (0..3).max_by(|&a, &b| lg[a].total_cmp(&lg[b])).unwrap_or(0);
                let other = (0..3).filter(|&k| k != top);
                let single = other
                    .map(|k| lg[k] - lg[top])
                    .all(|d| d < em::NEGLIGIBLE_LOG_RATIO);
                assert!(single, "{m}: {lg:?}");
            }
        }
    }
    // Not vacuous: most samples hard at the anchor, states on both sides of the bounds, and
    // states that add some tiers and visit others.
    let share = hard as f64 / all as f64;
    assert!(share > 0.3, "hard share {share}");
    assert!(
        inside > states / 8 && inside < states * 7 / 8,
        "{inside} of {states}"
    );
    assert!(
        partial > 0 && partial < inside,
        "{partial} partial of {inside}"
    );
}

#[test]
fn one_resampling_gives_the_separate_calls_results() {
    // leave_one_trial_out and bootstrap_from each build their refitter; a Resampling shares one,
    // built on first use, whichever comes first.
    let trials = noisy_em_session();
    for method in [Method::Structured, Method::Em, Method::Paper] {
        let opts = Options {
            method,
            ..Options::default()
        };
        let fit = identify(&trials, &opts).unwrap();
        let loto = leave_one_trial_out(&trials, &opts, &fit).unwrap();
        let (boot, failed) = bootstrap_from(&trials, &opts, &fit, 6, 3, &|| {});
        let shared = Resampling::new(&trials, &opts, &fit);
        let (b2, f2) = shared.bootstrap(6, 3, &|| {});
        let l2 = shared.leave_one_trial_out().unwrap();
        assert_eq!(loto.to_bits(), l2.to_bits(), "{method:?}");
        assert_eq!((boot.len(), failed), (b2.len(), f2), "{method:?}");
        assert!(boot.len() == 6, "{method:?}: {} replicates", boot.len());
        for (x, y) in boot.iter().zip(&b2) {
            for p in Param::ALL {
                assert_eq!(
                    p.value(x).to_bits(),
                    p.value(y).to_bits(),
                    "{method:?} {p:?}"
                );
            }
        }
    }
}

/// Pearson's r of stored vectors (the two-pass formula).
fn stored_corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}

#[test]
fn diagnostics_equal_their_definitions_over_stored_residuals_and_their_checks_fire() {
    let s = Subject::table_ii();
    let mut trials = session(&s, &Effects::default(), 7);
    // Noise on the state, so that the residuals' correlations are defined.
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for t in &mut trials {
        for x in &mut t.samples {
            x.plant_accel_m_s2 += 0.01 * (rng.random::<f64>() - 0.5);
            x.omega2_phys *= 1.0 + 0.01 * (rng.random::<f64>() - 0.5);
        }
    }
    let f = identify(&trials, &Options::default()).unwrap();
    let d = diagnose(&trials, &f);
    // The residuals over the fitted samples, stored.
    let (mut eps, mut plant, mut e_phys, mut xd, mut lin_x, mut lin_xd) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for (j, t) in trials.iter().enumerate() {
        for (i, x) in t.samples.iter().enumerate() {
            if x.fit_weight <= 0.0 {
                continue;
            }
            let p = f.controller.omega.powi(2) * (x.x_m - x.zmp_m);
            let p = if f.omega_mode == OmegaMode::Fit {
                p
            } else {
                x.omega2_phys * (x.x_m - x.zmp_m)
            };
            eps.push(x.plant_accel_m_s2 - p);
            plant.push(p);
            e_phys.push(x.plant_accel_m_s2 - x.omega2_phys * (x.x_m - x.zmp_m));
            xd.push(x.xd_m_s);
            if f.labels[j][i] == Some(Mode::S2) {
                lin_x.push(x.x_m);
                lin_xd.push(x.xd_m_s);
            }
        }
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    assert!(close(d.table1_corr, stored_corr(&eps, &plant)), "{d:?}");
    assert!(close(d.phys_corr.xd, stored_corr(&e_phys, &xd)));
    assert!(close(d.excitation_corr, stored_corr(&lin_x, &lin_xd)));
    let rms = (eps.iter().map(|e| e * e).sum::<f64>() / eps.len() as f64).sqrt();
    assert!(close(d.rms_accel_m_s2, rms));
    // The loci's warning counts what the trials' statuses say.
    let crossed = d
        .trial_region
        .iter()
        .filter(|r| matches!(r, TrialRegion::Left | TrialRegion::Reentered))
        .count();
    assert_eq!(crossed, d.crossings.left + d.crossings.reentered);
    assert_eq!(
        d.warnings.iter().any(|w| w.code == "loci_cross_region"),
        crossed > 0
    );
    // Position and velocity made to move together in the linear mode: weakly excited gains.
    let mut tied = trials.clone();
    for (j, t) in tied.iter_mut().enumerate() {
        for (i, x) in t.samples.iter_mut().enumerate() {
            if f.labels[j][i] == Some(Mode::S2) {
                x.xd_m_s = 2.0 * x.x_m + 0.06 * (rng.random::<f64>() - 0.5);
            }
        }
    }
    let dt = diagnose(&tied, &f);
    assert!(
        dt.excitation_corr > 0.95 && dt.excitation_corr <= 0.98,
        "{}",
        dt.excitation_corr
    );
    assert!(dt.warnings.iter().any(|w| w.code == "gains_weakly_excited"));
    assert!(!d.warnings.iter().any(|w| w.code == "gains_weakly_excited"));
    // An upper limit moved into the linear mode's range has linear-mode samples beyond it; where
    // the ZMP follows the linear command past the limit, the limit has no plateau; the lower limit
    // keeps its checks clean.
    let codes = |trials: &[IdTrial], f: &Fit| -> Vec<(&'static str, Vec<Param>)> {
        assess(trials, f, &d, &[], 0)
            .warnings
            .into_iter()
            .map(|w| (w.code, w.parameters))
            .collect()
    };
    let clean = codes(&trials, &f);
    assert!(
        !clean
            .iter()
            .any(|c| c.0 == "no_plateau" || c.0 == "limit_inside_linear_mode"),
        "{clean:?}"
    );
    let mut moved = f.clone();
    let c = &mut moved.controller;
    c.zmp_max_m = c.zmp_min_m + 0.5 * (c.zmp_max_m - c.zmp_min_m);
    let w = codes(&trials, &moved);
    assert!(
        w.contains(&("limit_inside_linear_mode", vec![Param::ZmpMax])),
        "{w:?}"
    );
    let mut unsaturated = trials.clone();
    for (j, t) in unsaturated.iter_mut().enumerate() {
        for i in 0..t.samples.len() {
            if f.labels[j][i] == Some(Mode::S1) {
                let c = f.command(&trials, j, i).unwrap();
                (t.samples[i].zmp_m, t.samples[i].zmp_level_m) = (c, c);
            }
        }
    }
    let w2 = codes(&unsaturated, &f);
    assert!(w2.contains(&("no_plateau", vec![Param::ZmpMax])), "{w2:?}");
    for w in [&w, &w2] {
        assert!(!w.iter().any(|c| c.1 == vec![Param::ZmpMin]), "{w:?}");
    }
}

#[test]
fn identify_summed_equals_identify_with_every_method_and_start() {
    let effects = Effects {
        ou_sd_m_s2: 0.05,
        ou_tau_s: 0.5,
        reference_sd_m: 0.005,
        ..Effects::default()
    };
    let trials = session(&Subject::table_iii(), &effects, 3);
    let summed: Vec<SummedTrial> = trials.iter().cloned().map(SummedTrial::new).collect();
    assert!(summed.iter().zip(&trials).all(|(s, t)| s.trial() == t));
    for method in Method::ALL {
        let o = Options {
            method,
            ..Options::default()
        };
        assert_eq!(
            identify_summed(&summed, &o).unwrap(),
            identify(&trials, &o).unwrap(),
            "{method:?}"
        );
    }
    // A warm start reads no ZMPs: the same fit from sums that hold them.
    let full = identify(&trials, &Options::default()).unwrap();
    let warm = Options {
        start: Some(Start::from_fit(&full)),
        ..Options::default()
    };
    assert_eq!(
        identify_summed(&summed, &warm).unwrap(),
        identify(&trials, &warm).unwrap()
    );
    // No trials: the same error as identify's.
    assert!(matches!(
        identify_summed(&[], &Options::default()),
        Err(IdError::TooLittle(_))
    ));
    let back: Vec<IdTrial> = summed.into_iter().map(SummedTrial::into_trial).collect();
    assert_eq!(back, trials);
}

#[test]
fn assess_summed_equals_assess_and_retakes_sums_of_another_fit() {
    let trials = session(&Subject::table_ii(), &Effects::default(), 4);
    let fit = identify(&trials, &Options::default()).unwrap();
    let (d, sums) = diagnose_summed(&trials, &fit);
    assert_eq!(d, diagnose(&trials, &fit));
    assert_eq!(sums, FitSums::of(&trials, &fit));
    let want = assess(&trials, &fit, &d, &[], 0);
    assert_eq!(assess_summed(&trials, &fit, &d, &sums, &[], 0), want);
    // The sums of another fit (other limits) and of fewer trials are taken again.
    let mut other = fit.clone();
    other.controller.zmp_max_m -= 0.02;
    let other_sums = FitSums::of(&trials, &other);
    assert_ne!(other_sums, sums);
    assert_eq!(assess_summed(&trials, &fit, &d, &other_sums, &[], 0), want);
    let fewer = &trials[1..];
    let mut cut = fit.clone();
    cut.labels.remove(0);
    cut.intercepts_m.remove(0);
    assert_eq!(
        assess_summed(&trials, &fit, &d, &FitSums::of(fewer, &cut), &[], 0),
        want
    );
}
