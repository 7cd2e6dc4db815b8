//! The session pipeline as library calls: a session's trials processed, grouped by condition,
//! identified with diagnostics, bootstrap intervals and statuses, and written as `results.json`,
//! `table.txt` and `switches.csv`. `comzmp identify`, `report`, `run` and `demo`, the benchmarks and
//! the examples all call these functions; nothing here prints (warnings and notes are returned,
//! progress goes to a [`Progress`]).
//!
//! ```no_run
//! use comzmp_io::pipeline::{Settings, Silent, identify_session};
//! use comzmp_io::session::Session;
//! let session = Session::from_path("session.toml".as_ref())?;
//! let results = identify_session(&session, &Settings::defaults(200, 1), &Silent)?;
//! println!("{}", results.to_json_string());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod build;
pub mod results;
mod table;

pub use build::switches_csv;
pub use results::{
    BootstrapCount, ConditionResults, ParamResult, PoleJson, Results, ResultsError, WarningJson,
};

use crate::atomic::{WriteError, write_atomic};
use crate::process::{ProcessError, ProcessedTrial, process_session};
use crate::session::Session;
use comzmp_core::identify::{
    Assessment, Diagnostics, Fit, IdError, IdTrial, Method, OmegaMode, Options, Resampling,
    SummedTrial, assess_summed, diagnose_summed, identify_summed,
};
use std::path::{Path, PathBuf};

/// The most bootstrap replicates accepted (each keeps a fit in memory).
pub const MAX_BOOTSTRAP: usize = 100_000;

/// Errors of the pipeline; each names the manifest line or the condition.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A trial could not be processed.
    #[error("{} (line {line})", manifest.display())]
    Trial {
        /// The session manifest.
        manifest: PathBuf,
        /// The `[[trial]]` line.
        line: usize,
        /// What went wrong.
        #[source]
        source: ProcessError,
    },
    /// A condition could not be identified.
    #[error("{condition}: {source}")]
    Identify {
        /// The condition.
        condition: String,
        /// What went wrong.
        source: IdError,
    },
    /// A setting is out of its range.
    #[error("{0}")]
    Setting(String),
}

/// Progress of the long stages (processing, each condition's bootstrap); every method has a
/// default that does nothing.
pub trait Progress: Sync {
    /// A stage of `len` steps begins; `what` names it ("processing", "bootstrap CONDITION").
    fn begin(&self, what: &str, len: usize) {
        let _ = (what, len);
    }
    /// One step is done (called from any thread).
    fn step(&self) {}
    /// The stage has ended.
    fn end(&self) {}
}

/// No progress reports.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}

/// The guard intervals of [`ProcessedTrial::to_id_trial`] (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guards {
    /// Left out after each valid start.
    pub start_s: f64,
    /// Left out in addition after a valid start where the ZMP jumps by over 2 cm.
    pub jump_s: f64,
    /// Left out before each trial's end or trim.
    pub end_s: f64,
}

impl Guards {
    /// The defaults of a method: none for the paper's (its pipeline uses the whole locus from the
    /// valid start), else 0.5 s, 0.3 s more after a ZMP jump, and 0.5 s before the end.
    pub fn for_method(method: Method) -> Self {
        if method == Method::Paper {
            Self {
                start_s: 0.0,
                jump_s: 0.0,
                end_s: 0.0,
            }
        } else {
            Self {
                start_s: 0.5,
                jump_s: 0.3,
                end_s: 0.5,
            }
        }
    }
}

/// The identification settings of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The fit's options (method, omega, switch guard, delays).
    pub opts: Options,
    /// The guard intervals.
    pub guards: Guards,
    /// Bootstrap replicates (0: no intervals).
    pub bootstrap: usize,
    /// Seed of the bootstrap (condition k uses `seed + k`).
    pub seed: u64,
    /// Compute the leave-one-trial-out prediction error (one refit per trial).
    pub loto: bool,
}

impl Settings {
    /// The defaults (the structured method, leave-one-trial-out on) with `bootstrap` replicates and
    /// `seed`.
    pub fn defaults(bootstrap: usize, seed: u64) -> Self {
        Self {
            opts: Options::default(),
            guards: Guards::for_method(Method::Structured),
            bootstrap,
            seed,
            loto: true,
        }
    }

    /// Check every setting's range; the error names the setting (as the CLI spells it) and the fix.
    pub fn validate(&self) -> Result<(), PipelineError> {
        if self.bootstrap > MAX_BOOTSTRAP {
            return Err(PipelineError::Setting(format!(
                "--bootstrap {}: give at most {MAX_BOOTSTRAP} replicates (1000 already fix a 95 % interval to a few percent of its width)",
                self.bootstrap
            )));
        }
        let max_delay = self.opts.delays_s.last().copied().unwrap_or(0.0);
        for (name, v) in [
            ("--start-guard-s", self.guards.start_s),
            ("--jump-guard-s", self.guards.jump_s),
            ("--end-guard-s", self.guards.end_s),
            ("--switch-guard-s", self.opts.guard_s),
            ("--max-delay-s", max_delay),
        ] {
            if !(v.is_finite() && (0.0..=2.0).contains(&v)) {
                return Err(PipelineError::Setting(format!(
                    "{name} {v}: give seconds between 0 and 2"
                )));
            }
        }
        Ok(())
    }
}

/// The identification choices a user makes (the options of `comzmp identify`, the arguments of
/// the Python `identify`), before the method's defaults fill the guards left unset.
#[derive(Debug, Clone, PartialEq)]
pub struct Choices {
    /// Identification method.
    pub method: Method,
    /// Where omega comes from.
    pub omega: OmegaMode,
    /// Bootstrap replicates (0: no intervals).
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// Compute the leave-one-trial-out prediction error.
    pub loto: bool,
    /// Largest feedback delay of the robust method's lag scan (s).
    pub max_delay_s: f64,
    /// Samples this close to a mode switch are not fitted (s).
    pub switch_guard_s: f64,
    /// Left out after each valid start (s); `None`: the method's default ([`Guards::for_method`]).
    pub start_guard_s: Option<f64>,
    /// Left out in addition after a ZMP jump (s); `None`: the method's default.
    pub jump_guard_s: Option<f64>,
    /// Left out before each trial's end (s); `None`: the method's default.
    pub end_guard_s: Option<f64>,
}

impl Choices {
    /// The choices of `comzmp identify` without options: the structured method, omega `auto`, 200
    /// replicates, seed 1, leave-one-trial-out on, delays to 0.3 s, a 0.1 s switch guard.
    pub fn new() -> Self {
        Self {
            method: Method::Structured,
            omega: OmegaMode::Auto,
            bootstrap: 200,
            seed: 1,
            loto: true,
            max_delay_s: 0.3,
            switch_guard_s: 0.1,
            start_guard_s: None,
            jump_guard_s: None,
            end_guard_s: None,
        }
    }

    /// The settings, every value checked ([`Settings::validate`]).
    pub fn settings(&self) -> Result<Settings, PipelineError> {
        let d = Guards::for_method(self.method);
        let st = Settings {
            opts: Options {
                method: self.method,
                omega: self.omega,
                guard_s: self.switch_guard_s,
                delays_s: delay_grid(self.max_delay_s)?,
                ..Options::default()
            },
            guards: Guards {
                start_s: self.start_guard_s.unwrap_or(d.start_s),
                jump_s: self.jump_guard_s.unwrap_or(d.jump_s),
                end_s: self.end_guard_s.unwrap_or(d.end_s),
            },
            bootstrap: self.bootstrap,
            seed: self.seed,
            loto: self.loto,
        };
        st.validate()?;
        Ok(st)
    }
}

impl Default for Choices {
    fn default() -> Self {
        Self::new()
    }
}

/// The delays `--method robust` tries: 0 to `max_delay_s` in steps of 10 ms; refused unless
/// `max_delay_s` is seconds between 0 and 2.
pub fn delay_grid(max_delay_s: f64) -> Result<Vec<f64>, PipelineError> {
    if !(max_delay_s.is_finite() && (0.0..=2.0).contains(&max_delay_s)) {
        return Err(PipelineError::Setting(format!(
            "--max-delay-s {max_delay_s}: give seconds between 0 and 2"
        )));
    }
    let steps = (max_delay_s / 0.01).round() as usize;
    Ok((0..=steps).map(|k| k as f64 * 0.01).collect())
}

/// Process every trial of a session on all cores; the first failing trial is the error, naming
/// its manifest line.
pub fn process_trials(
    session: &Session,
    progress: &dyn Progress,
) -> Result<Vec<ProcessedTrial>, PipelineError> {
    progress.begin("processing", session.trials.len());
    let results = process_session(session, &|| progress.step());
    progress.end();
    session
        .trials
        .iter()
        .zip(results)
        .map(|(trial, r)| {
            r.map_err(|source| PipelineError::Trial {
                manifest: session.path.clone(),
                line: trial.line,
                source,
            })
        })
        .collect()
}

/// The processed trials of a session grouped by condition (manifest order), with the guards of
/// [`ProcessedTrial::to_id_trial`].
pub fn session_trials(
    session: &Session,
    processed: &[ProcessedTrial],
    guards: &Guards,
) -> ConditionTrials {
    let id_trials = session
        .trials
        .iter()
        .zip(processed)
        .map(|(trial, p)| summed_trial(session, trial, p, guards));
    by_condition(session, id_trials)
}

/// A processed trial as the identification takes it, with the guards, and its first pass's sums
/// (taken while its samples are in the cache).
fn summed_trial(
    session: &Session,
    trial: &crate::session::Trial,
    p: &ProcessedTrial,
    guards: &Guards,
) -> SummedTrial {
    let t = p.to_id_trial(
        &trial.file_text,
        trial.motion,
        session.mass_kg,
        guards.start_s,
        guards.jump_s,
        guards.end_s,
    );
    SummedTrial::new(t)
}

/// One condition's identification trials (manifest order), each with its first pass's sums
/// ([`SummedTrial`]), which spare [`identify_summed`] a pass over samples that by then stream
/// from memory.
#[derive(Debug, Clone)]
pub struct ConditionGroup {
    /// The condition's label.
    pub label: String,
    /// Its trials.
    pub trials: Vec<SummedTrial>,
}

/// Identification trials grouped by condition, in the order the conditions first appear.
pub type ConditionTrials = Vec<ConditionGroup>;

/// The session's identification trials (manifest order) grouped by condition, in the order the
/// conditions first appear.
fn by_condition(
    session: &Session,
    id_trials: impl Iterator<Item = SummedTrial>,
) -> ConditionTrials {
    let mut groups: ConditionTrials = Vec::new();
    for (trial, t) in session.trials.iter().zip(id_trials) {
        match groups.iter_mut().find(|g| g.label == trial.condition) {
            Some(g) => g.trials.push(t),
            None => groups.push(ConditionGroup {
                label: trial.condition.clone(),
                trials: vec![t],
            }),
        }
    }
    groups
}

/// The trials of a session processed and made identification trials ([`session_trials`]) one at
/// a time on all cores, with the processing warnings of those that have any: each processed
/// trial is dropped once converted, so memory holds the identification samples (with their first
/// pass's sums, [`SummedTrial`], taken while each trial is in the cache) and a trial in flight per
/// core, not every trial's processed series (213 MB at 2,048 trials). The first failing trial in
/// manifest order is the error, as in [`process_trials`].
pub fn session_id_trials(
    session: &Session,
    guards: &Guards,
    progress: &dyn Progress,
) -> Result<(ConditionTrials, Vec<TrialWarnings>), PipelineError> {
    use rayon::prelude::*;
    progress.begin("processing", session.trials.len());
    let step = || progress.step();
    let done: Vec<Result<(SummedTrial, Vec<String>), ProcessError>> = session
        .trials
        .par_iter()
        .map(|trial| {
            let r = crate::process::process_trial(session, trial)
                .map(|p| (summed_trial(session, trial, &p, guards), p.warnings));
            step();
            r
        })
        .collect();
    progress.end();
    let mut id_trials = Vec::with_capacity(done.len());
    let mut warnings = Vec::new();
    for (trial, r) in session.trials.iter().zip(done) {
        let (t, w) = r.map_err(|source| PipelineError::Trial {
            manifest: session.path.clone(),
            line: trial.line,
            source,
        })?;
        if !w.is_empty() {
            warnings.push(TrialWarnings {
                file: trial.file_text.clone(),
                condition: trial.condition.clone(),
                warnings: w,
            });
        }
        id_trials.push(t);
    }
    Ok((by_condition(session, id_trials.into_iter()), warnings))
}

/// One condition's identification.
#[derive(Debug, Clone)]
pub struct ConditionResult {
    /// The condition's label.
    pub label: String,
    /// Its trials, as fitted.
    pub trials: Vec<IdTrial>,
    /// The fit.
    pub fit: Fit,
    /// Residuals, switches, region, lag scan.
    pub diagnostics: Diagnostics,
    /// Leave-one-trial-out RMS ZMP prediction error (m), when computed.
    pub loto_m: Option<f64>,
    /// The bootstrap replicates.
    pub replicates: Vec<Fit>,
    /// Replicates that could not be fitted.
    pub failed_replicates: usize,
    /// Statuses and warnings of every parameter.
    pub assessment: Assessment,
    /// Notes on the data that change no result by themselves (e.g. a motion type whose every
    /// trial keeps under 20 samples after the guards).
    pub notes: Vec<String>,
}

impl ConditionResult {
    /// Parameters that are not `identified`.
    pub fn not_identified(&self) -> usize {
        self.assessment.not_identified().count()
    }
}

/// The fitted or level samples a trial must keep, after the guards, to count as more than labels.
pub const SHORT_TRIAL_SAMPLES: usize = 20;

/// Identify every condition of a session's grouped trials ([`session_trials`]).
pub fn identify_conditions(
    groups: ConditionTrials,
    st: &Settings,
    progress: &dyn Progress,
) -> Result<Vec<ConditionResult>, PipelineError> {
    st.validate()?;
    use rayon::prelude::*;
    let (opts, n_boot, seed) = (&st.opts, st.bootstrap, st.seed);
    // The conditions' fits and diagnostics side by side (each is one thread's work); then each
    // condition's intervals, which use every core themselves.
    let fitted: Vec<_> = groups
        .into_par_iter()
        .map(|g| {
            let fit = identify_summed(&g.trials, opts);
            let trials: Vec<IdTrial> = g.trials.into_iter().map(SummedTrial::into_trial).collect();
            let diagnostics = fit.as_ref().ok().map(|f| diagnose_summed(&trials, f));
            (g.label, trials, fit, diagnostics)
        })
        .collect();
    let mut out = Vec::new();
    let mut fit_sums = Vec::new();
    for (k, (label, trials, fit, diagnostics)) in fitted.into_iter().enumerate() {
        let failed = |source| PipelineError::Identify {
            condition: label.clone(),
            source,
        };
        // Short trials (falls) matter only where a whole motion type is short, for the gains and
        // for the limits' plateaus alike: then that type adds nothing but labels to the fit.
        let is_short = |t: &IdTrial| {
            t.samples
                .iter()
                .filter(|s| s.fit_weight > 0.0 || s.level_weight > 0.0)
                .count()
                < SHORT_TRIAL_SAMPLES
        };
        let mut types: Vec<&str> = trials.iter().map(|t| t.motion.label()).collect();
        types.sort_unstable();
        types.dedup();
        let mut notes = Vec::new();
        for m in types {
            let of: Vec<&IdTrial> = trials.iter().filter(|t| t.motion.label() == m).collect();
            if of.iter().all(|t| is_short(t)) {
                notes.push(format!(
                    "every ({m}) trial of {label} keeps under {SHORT_TRIAL_SAMPLES} samples after the guard intervals (e.g. {}): that type adds only labels to the fit; shorter guards (--start-guard-s, --end-guard-s) keep more",
                    of[0].name
                ));
            }
        }
        let fit = fit.map_err(failed)?;
        let (diagnostics, sums) = diagnostics.unwrap_or_else(|| diagnose_summed(&trials, &fit));
        fit_sums.push(sums);
        // One refitter for both resamplings.
        let resampling = Resampling::new(&trials, opts, &fit);
        let loto_m = if st.loto {
            resampling.leave_one_trial_out().ok()
        } else {
            None
        };
        let (replicates, failed_replicates) = if n_boot > 0 {
            progress.begin(&format!("bootstrap {label}"), n_boot);
            let r = resampling.bootstrap(n_boot, seed.wrapping_add(k as u64), &|| progress.step());
            progress.end();
            r
        } else {
            (Vec::new(), 0)
        };
        drop(resampling);
        out.push(ConditionResult {
            label,
            trials,
            fit,
            diagnostics,
            loto_m,
            replicates,
            failed_replicates,
            // Assessed below, the conditions side by side.
            assessment: Assessment {
                verdicts: Vec::new(),
                warnings: Vec::new(),
            },
            notes,
        });
    }
    out.par_iter_mut().zip(&fit_sums).for_each(|(c, sums)| {
        c.assessment = assess_summed(
            &c.trials,
            &c.fit,
            &c.diagnostics,
            sums,
            &c.replicates,
            c.failed_replicates,
        );
    });
    Ok(out)
}

/// The processing warnings of one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialWarnings {
    /// The trial's file as the manifest names it.
    pub file: String,
    /// Its condition.
    pub condition: String,
    /// The warnings.
    pub warnings: Vec<String>,
}

/// A session identified: every condition, with the settings and the processing warnings.
#[derive(Debug, Clone)]
pub struct SessionResults {
    /// The manifest's path as given.
    pub session_path: PathBuf,
    /// The settings used.
    pub settings: Settings,
    /// The conditions in manifest order.
    pub conditions: Vec<ConditionResult>,
    /// The processing warnings of the trials that have any (manifest order).
    pub processing_warnings: Vec<TrialWarnings>,
}

impl SessionResults {
    /// Parameters that are not `identified`, over every condition.
    pub fn not_identified(&self) -> usize {
        self.conditions
            .iter()
            .map(ConditionResult::not_identified)
            .sum()
    }
}

/// The processing warnings of a session's processed trials, for the trials that have any.
pub fn processing_warnings(session: &Session, trials: &[ProcessedTrial]) -> Vec<TrialWarnings> {
    session
        .trials
        .iter()
        .zip(trials)
        .filter(|(_, t)| !t.warnings.is_empty())
        .map(|(trial, t)| TrialWarnings {
            file: trial.file_text.clone(),
            condition: trial.condition.clone(),
            warnings: t.warnings.clone(),
        })
        .collect()
}

/// Identify a session's processed trials ([`process_trials`]): group them by condition and
/// identify each ([`identify_conditions`]).
pub fn identify_processed(
    session: &Session,
    processed: &[ProcessedTrial],
    st: &Settings,
    progress: &dyn Progress,
) -> Result<SessionResults, PipelineError> {
    let groups = session_trials(session, processed, &st.guards);
    Ok(SessionResults {
        session_path: session.path.clone(),
        settings: st.clone(),
        conditions: identify_conditions(groups, st, progress)?,
        processing_warnings: processing_warnings(session, processed),
    })
}

/// The whole pipeline of `comzmp identify`: process a session's trials and identify every
/// condition.
pub fn identify_session(
    session: &Session,
    st: &Settings,
    progress: &dyn Progress,
) -> Result<SessionResults, PipelineError> {
    st.validate()?;
    let (groups, processing_warnings) = session_id_trials(session, &st.guards, progress)?;
    Ok(SessionResults {
        session_path: session.path.clone(),
        settings: st.clone(),
        conditions: identify_conditions(groups, st, progress)?,
        processing_warnings,
    })
}

/// The trial files and the manifest of a session: the inputs an output must never replace.
pub fn session_inputs(session: &Session) -> Vec<&Path> {
    let mut v: Vec<&Path> = session.trials.iter().map(|t| t.file.as_path()).collect();
    v.push(session.path.as_path());
    v
}

/// `summary.csv` of processed trials: one line per trial with its file, motion, condition, valid
/// part (s), samples, output CSV and warnings.
pub fn summary_csv(session: &Session, trials: &[ProcessedTrial]) -> String {
    use std::fmt::Write as _;
    let mut summary = String::from(
        "file,motion,condition,valid_start_s,valid_end_s,duration_s,samples,output,warnings\n",
    );
    for (trial, t) in session.trials.iter().zip(trials) {
        let samples = t.valid_end.saturating_sub(t.valid_start);
        let _ = writeln!(
            summary,
            "{},{},{},{},{},{},{},{}.csv,{}",
            trial.file_text,
            trial.motion.label(),
            trial.condition,
            t.valid_start_s(),
            t.valid_end as f64 / t.rate_hz,
            samples.saturating_sub(1) as f64 / t.rate_hz,
            samples,
            trial.output_stem,
            t.warnings.join("; ").replace(',', ";")
        );
    }
    summary
}

/// Write one CSV per processed trial ([`crate::process::trial_csv`], named by the trial's output
/// stem) and `summary.csv` into `out` (created; atomically, never over an input).
pub fn write_processed(
    session: &Session,
    trials: &[ProcessedTrial],
    out: &Path,
) -> Result<(), WriteError> {
    use rayon::prelude::*;
    std::fs::create_dir_all(out).map_err(|source| WriteError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let inputs = session_inputs(session);
    // Formatting the CSVs is most of the work: on all cores.
    let texts: Vec<String> = trials.par_iter().map(crate::process::trial_csv).collect();
    for (trial, text) in session.trials.iter().zip(texts) {
        let name = format!("{}.csv", trial.output_stem);
        write_atomic(&out.join(name), text.as_bytes(), &inputs)?;
    }
    write_atomic(
        &out.join("summary.csv"),
        summary_csv(session, trials).as_bytes(),
        &inputs,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_choices_are_the_default_settings_and_unset_guards_follow_the_method() {
        assert_eq!(
            Choices::new().settings().unwrap(),
            Settings::defaults(200, 1)
        );
        let paper = Choices {
            method: Method::Paper,
            end_guard_s: Some(0.2),
            ..Choices::new()
        }
        .settings()
        .unwrap();
        assert_eq!(
            paper.guards,
            Guards {
                start_s: 0.0,
                jump_s: 0.0,
                end_s: 0.2
            }
        );
        let e = Choices {
            max_delay_s: 3.0,
            ..Choices::new()
        }
        .settings()
        .unwrap_err();
        assert!(e.to_string().contains("--max-delay-s 3"), "{e}");
    }
}
