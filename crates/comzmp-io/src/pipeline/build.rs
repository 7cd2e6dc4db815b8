//! The results of an identified session assembled from its fits, diagnostics and assessments:
//! the [`Results`] file, its switches CSV, and the [`SessionResults`] shortcuts that write them.

use super::results::*;
use super::{ConditionResult, SessionResults, TrialWarnings};
use crate::atomic::{WriteError, write_atomic};
use comzmp_core::identify::{
    Assessment, Fit, IdTrial, Method, Param, Warning, interval, stratum_size,
};
use comzmp_core::model::Mode;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

fn param_result(a: &Assessment, p: Param) -> ParamResult {
    let v = a.verdict(p);
    ParamResult {
        ci95: v.ci95.map(|c| [c.lo, c.hi]),
        reason: v.reason.clone(),
        status: v.status.label().into(),
        value: v.value,
    }
}

fn warning_result(w: &Warning) -> WarningJson {
    WarningJson {
        code: w.code.into(),
        message: w.message.clone(),
        parameters: w.parameters.iter().map(|p| p.key().into()).collect(),
        status: w.status.label().into(),
    }
}

fn motions_used(method: Method) -> MotionTypesUsed {
    let (omega, limits, gains) = if method == Method::Paper {
        ("(a)(c)(d)(e)", "(c)(e)", "(a)(d)")
    } else {
        ("all", "all", "all")
    };
    MotionTypesUsed {
        gains: gains.into(),
        limits: limits.into(),
        omega: omega.into(),
    }
}

impl ConditionResults {
    /// The file's view of one identified condition.
    pub fn new(r: &ConditionResult) -> Self {
        let f = &r.fit;
        let d = &r.diagnostics;
        let a = &r.assessment;
        let b = &r.replicates;
        let n_strat = stratum_size(&r.trials);
        let q = f.controller.gains().to_poles(f.controller.omega);
        let damping = f
            .controller
            .closed_loop()
            .ok()
            .and_then(|cl| cl.natural_frequency_and_damping());
        let [n1, n2, n3] = f.samples_per_mode(&r.trials);
        let fitted = |t: &IdTrial| t.samples.iter().filter(|s| s.fit_weight > 0.0).count();
        // Trials with fitted samples in each mode.
        let mut tpm = [0usize; 3];
        for (t, labels) in r.trials.iter().zip(&f.labels) {
            for (k, m) in [Mode::S1, Mode::S2, Mode::S3].iter().enumerate() {
                if t.samples
                    .iter()
                    .zip(labels)
                    .any(|(s, l)| s.fit_weight > 0.0 && *l == Some(*m))
                {
                    tpm[k] += 1;
                }
            }
        }
        let mut trials_per_motion = BTreeMap::new();
        for t in &r.trials {
            *trials_per_motion
                .entry(t.motion.label().to_string())
                .or_insert(0) += 1;
        }
        let trials = r
            .trials
            .iter()
            .zip(&d.switches)
            .enumerate()
            .map(|(j, (t, sw))| TrialJson {
                file: t.name.clone(),
                motion: t.motion.label().into(),
                reference_m: f.trial_reference_m(j),
                region: d.trial_region.get(j).map_or("none", |r| r.label()).into(),
                samples: t.samples.len(),
                samples_fitted: fitted(t),
                switches: sw
                    .iter()
                    .map(|(time, a, b)| SwitchJson {
                        from: a.label().into(),
                        t_s: *time,
                        to: b.label().into(),
                    })
                    .collect(),
            })
            .collect();
        let difference = |g: &Fit| g.omega_by_direction.map_or(f64::NAN, |(a, b)| a - b);
        let omega_by_direction = f.omega_by_direction.map(|(o, i)| OmegaByDirection {
            difference_ci95: interval(b, difference(f), n_strat, difference).map(|c| [c.lo, c.hi]),
            inward: i,
            outward: o,
        });
        let refs: Vec<f64> = (0..r.trials.len())
            .map(|j| f.trial_reference_m(j))
            .collect();
        let mean_ref = refs.iter().sum::<f64>() / refs.len().max(1) as f64;
        let reference_sd = (refs.iter().map(|v| (v - mean_ref).powi(2)).sum::<f64>()
            / refs.len().max(1) as f64)
            .sqrt();
        let pole = |re: f64, im: f64| PoleJson { im, re };
        ConditionResults {
            applied_motion_types: motions_used(f.method),
            bootstrap: BootstrapCount {
                failed: r.failed_replicates,
                replicates: b.len(),
            },
            converged: f.converged,
            damping_ratio: damping.map(|d| d.1),
            delay_lag_split_gain_spread: f.lag_split_spread,
            delay_s: param_result(a, Param::Delay),
            excitation_corr_x_xd: d.excitation_corr,
            iterations: f.iterations,
            k1: param_result(a, Param::K1),
            k2: param_result(a, Param::K2),
            lag_scan_rms_zmp_mm: d.lag_scan.iter().map(|(l, e)| [*l, e * 1e3]).collect(),
            loci: LociJson {
                left_region: d.crossings.left,
                reentered_region: d.crossings.reentered,
            },
            method: f.method.label().into(),
            n_samples: r.trials.iter().map(fitted).sum(),
            n_trials: r.trials.len(),
            natural_frequency_rad_s: damping.map(|d| d.0),
            omega: param_result(a, Param::Omega),
            omega_by_direction,
            omega_mode: f.omega_mode.label().into(),
            q1: pole(q.q1.re, q.q1.im),
            q2: pole(q.q2.re, q.q2.im),
            reference_m: param_result(a, Param::Reference),
            region: RegionJson {
                kind: d.region_kind.as_ref().map(|k| k.label().to_string()),
                strip_share: d.strip_share,
            },
            residuals: ResidualsJson {
                loto_rms_zmp_mm: r.loto_m.map(|v| v * 1e3),
                one_minus_r2: d.one_minus_r2,
                physical_corr: PhysicalCorr {
                    plant: d.phys_corr.plant,
                    xd: d.phys_corr.xd,
                    xdd: d.phys_corr.xdd,
                    zmp_rate: d.phys_corr.zmp_rate,
                },
                rms_accel_m_s2: d.rms_accel_m_s2,
                rms_zmp_mm: d.rms_zmp_m * 1e3,
                table1_corr: d.table1_corr,
            },
            samples_per_mode: PerMode {
                S1: n1,
                S2: n2,
                S3: n3,
            },
            trial_reference_sd_m: reference_sd,
            trials,
            trials_per_mode: PerMode {
                S1: tpm[0],
                S2: tpm[1],
                S3: tpm[2],
            },
            trials_per_motion,
            warnings: a.warnings.iter().map(warning_result).collect(),
            zmp_limits_lab_m: [f.controller.zmp_min_m, f.controller.zmp_max_m],
            zmp_max_m: param_result(a, Param::ZmpMax),
            zmp_min_m: param_result(a, Param::ZmpMin),
        }
    }
}

impl Results {
    /// The file's view of an identified session.
    pub fn new(s: &SessionResults) -> Self {
        let g = &s.settings.guards;
        Results {
            bootstrap: s.settings.bootstrap,
            comzmp_version: env!("CARGO_PKG_VERSION").into(),
            conditions: s
                .conditions
                .iter()
                .map(|r| (r.label.clone(), ConditionResults::new(r)))
                .collect(),
            guards_s: GuardsJson {
                end: g.end_s,
                jump: g.jump_s,
                start: g.start_s,
            },
            processing_warnings: s
                .processing_warnings
                .iter()
                .map(|t: &TrialWarnings| TrialWarningsJson {
                    condition: t.condition.clone(),
                    file: t.file.clone(),
                    warnings: t.warnings.clone(),
                })
                .collect(),
            seed: s.settings.seed,
            session: s.session_path.display().to_string(),
        }
    }
}

impl SessionResults {
    /// The `results.json` of the session.
    pub fn results(&self) -> Results {
        Results::new(self)
    }

    /// `results.json` as pretty-printed text.
    pub fn to_json_string(&self) -> String {
        self.results().to_json_string()
    }

    /// The tables like the paper's Tables II and III, one per condition (`table.txt`).
    pub fn table(&self) -> String {
        self.results().table()
    }

    /// Write `results.json`, `table.txt` and `switches.csv` into `dir` (atomically, never over
    /// `inputs`).
    pub fn write(&self, dir: &Path, inputs: &[&Path]) -> Result<(), WriteError> {
        let results = self.results();
        write_atomic(
            &dir.join("results.json"),
            results.to_json_string().as_bytes(),
            inputs,
        )?;
        write_atomic(&dir.join("table.txt"), results.table().as_bytes(), inputs)?;
        write_atomic(
            &dir.join("switches.csv"),
            switches_csv(&self.conditions).as_bytes(),
            inputs,
        )
    }
}

/// The switches of every trial as CSV (`switches.csv`:
/// `condition,file,motion,t_s,from,to`).
pub fn switches_csv(results: &[ConditionResult]) -> String {
    let mut o = String::from("condition,file,motion,t_s,from,to\n");
    for r in results {
        for (t, sw) in r.trials.iter().zip(&r.diagnostics.switches) {
            for (time, a, b) in sw {
                let _ = writeln!(
                    o,
                    "{},{},{},{},{},{}",
                    r.label,
                    t.name,
                    t.motion.label(),
                    time,
                    a.label(),
                    b.label()
                );
            }
        }
    }
    o
}
