//! A whole simulated session written as a lab would write it (what `comzmp simulate` and
//! `comzmp demo` write): one C3D per trial (a COM point and three TYPE 2 plates as raw channels), a
//! `session.toml` for the processing and identification commands, a `truth.json` ([`Truth`]) and
//! `truth_loci.csv` (the true loci after each valid start, relative to the trial's reference, with
//! the true acceleration, for `comzmp portrait --loci`).

use super::truth::{
    Truth, TruthCondition, TruthEffects, TruthFrame, TruthPlates, TruthPole, TruthSensors,
    TruthState, TruthTrial,
};
use super::{LabSensors, SimulatedError, trial_writer};
use crate::atomic::{WriteError, write_atomic};
use comzmp_core::model::Gains;
use comzmp_core::protocol::{
    Effects, Motion, ProtocolError, SessionTrial, SimSettings, Subject, simulate_session,
};
use comzmp_core::sensors::{LateralAxis, PlateLayout};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Errors writing a simulated session.
#[derive(Debug, thiserror::Error)]
pub enum SimSessionError {
    /// A parameter file or setting is wrong (the message names it and the fix).
    #[error("{0}")]
    Setting(String),
    /// The output folder holds files the simulator did not write.
    #[error(
        "{0}: the folder holds files that comzmp simulate did not write (its session.toml, truth.json and trials/ would replace any of the same names): give an empty or new folder, or add --force"
    )]
    ForeignFolder(String),
    /// The folder could not be created.
    #[error("{path}: cannot create the output folder ({source})")]
    Folder {
        /// The folder.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The simulation failed.
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    /// A trial's file could not be made.
    #[error(transparent)]
    Trial(#[from] SimulatedError),
    /// A trial's file could not be encoded.
    #[error(transparent)]
    C3d(#[from] crate::c3d::C3dError),
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Which protocol to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Protocol {
    /// Motion types (a), (c), (d), (e) on both sides.
    #[default]
    Paper,
    /// Push-back trials while standing (unmeasured pushes).
    Push,
    /// The paper's redesigned protocol: (a), (c), (d), (e) and the push-back test of Fig. 7B; the
    /// motions fix the support limits, the pushes the feedback delay.
    Full,
    /// Quiet standing.
    Quiet,
}

impl Protocol {
    /// Every protocol.
    pub const ALL: [Protocol; 4] = [
        Protocol::Paper,
        Protocol::Push,
        Protocol::Full,
        Protocol::Quiet,
    ];
    /// The protocol named `label` ([`Protocol::label`]), if there is one.
    pub fn from_label(label: &str) -> Option<Protocol> {
        Self::ALL.into_iter().find(|p| p.label() == label.trim())
    }
    /// The name in `truth.json`.
    pub fn label(self) -> &'static str {
        match self {
            Protocol::Paper => "paper",
            Protocol::Push => "push",
            Protocol::Full => "full",
            Protocol::Quiet => "quiet",
        }
    }

    /// Its motion types.
    pub fn motions(self) -> &'static [Motion] {
        match self {
            Protocol::Paper => &[Motion::A, Motion::C, Motion::D, Motion::E],
            Protocol::Push => &[Motion::Push],
            Protocol::Full => &[Motion::A, Motion::C, Motion::D, Motion::E, Motion::Push],
            Protocol::Quiet => &[Motion::Quiet],
        }
    }
}

/// The COM-height conditions to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Conditions {
    /// The subject sees the reference height (the paper's Table III controller).
    Controlled,
    /// Height free (the paper's Table II controller; P2 applies here only).
    Uncontrolled,
    /// Both.
    #[default]
    Both,
}

/// An effect to switch on (its size from `[effects]` of the parameters, or the default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Effect {
    /// OU acceleration offset (torque about the COM).
    P1,
    /// COM height varying with lateral position (uncontrolled condition only).
    P2,
    /// Per-trial reference offsets.
    P3,
    /// Feedback delay and ZMP lag.
    P4,
}

/// The subject of one condition in the parameter file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SubjectToml {
    mass_kg: Option<f64>,
    omega: Option<f64>,
    zmp_min_m: Option<f64>,
    zmp_max_m: Option<f64>,
    k1: Option<f64>,
    k2: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct EffectsToml {
    ou_sd_m_s2: Option<f64>,
    ou_tau_s: Option<f64>,
    height_kappa_per_m: Option<f64>,
    reference_sd_m: Option<f64>,
    delay_s: Option<f64>,
    lag_s: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorsToml {
    point_rate_hz: Option<f64>,
    analog_rate_hz: Option<f64>,
    com_noise_m: Option<f64>,
    force_noise_n: Option<f64>,
    lateral_axis: Option<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlatesToml {
    foot_centres_m: Option<[f64; 2]>,
    plate_centres_m: Option<[f64; 3]>,
    plate_half_m: Option<[f64; 2]>,
    origin_depth_m: Option<f64>,
    ladder_weight_n: Option<f64>,
}

/// The parameter file of a simulation (`--params`): `[uncontrolled]`, `[controlled]`,
/// `[effects]`, `[sensors]` and `[plates]`, every key optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimParams {
    uncontrolled: Option<SubjectToml>,
    controlled: Option<SubjectToml>,
    effects: Option<EffectsToml>,
    sensors: Option<SensorsToml>,
    plates: Option<PlatesToml>,
}

impl SimParams {
    /// Parse a parameter file's text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SimSessionError> {
        toml::from_str(text)
            .map_err(|e| SimSessionError::Setting(format!("{}: {e}", path.display())))
    }
}

/// What to simulate.
#[derive(Debug, Clone, Default)]
pub struct SimulationSpec {
    /// The protocol.
    pub protocol: Protocol,
    /// The seed (the same seed gives the same files).
    pub seed: u64,
    /// Trials per motion type and condition, sides alternating.
    pub trials_per_type: usize,
    /// The COM-height conditions.
    pub conditions: Conditions,
    /// The effects switched on.
    pub effects: Vec<Effect>,
    /// The parameter file's settings.
    pub params: SimParams,
}

impl SimulationSpec {
    /// The paper's second experiment: both conditions, 16 trials of each of (a) (c) (d) (e).
    pub fn paper(seed: u64) -> Self {
        Self {
            seed,
            trials_per_type: 16,
            ..Self::default()
        }
    }
}

/// What [`write_session`] wrote.
#[derive(Debug, Clone)]
pub struct SimulatedSession {
    /// Trials written.
    pub trials: usize,
    /// The truth (also in `truth.json`).
    pub truth: Truth,
}

fn layout_from(t: Option<&PlatesToml>) -> PlateLayout {
    let d = PlateLayout::default();
    let Some(t) = t else { return d };
    PlateLayout {
        foot_centres_m: t.foot_centres_m.unwrap_or(d.foot_centres_m),
        plate_centres_m: t.plate_centres_m.unwrap_or(d.plate_centres_m),
        plate_half_m: t.plate_half_m.unwrap_or(d.plate_half_m),
        origin_depth_m: t.origin_depth_m.unwrap_or(d.origin_depth_m),
        ladder_weight_n: t.ladder_weight_n.unwrap_or(d.ladder_weight_n),
    }
}

fn subject_from(base: Subject, t: Option<&SubjectToml>) -> Subject {
    let Some(t) = t else { return base };
    Subject {
        mass_kg: t.mass_kg.unwrap_or(base.mass_kg),
        omega: t.omega.unwrap_or(base.omega),
        zmp_min_m: t.zmp_min_m.unwrap_or(base.zmp_min_m),
        zmp_max_m: t.zmp_max_m.unwrap_or(base.zmp_max_m),
        gains: Gains {
            k1: t.k1.unwrap_or(base.gains.k1),
            k2: t.k2.unwrap_or(base.gains.k2),
        },
        centre_m: base.centre_m,
    }
}

/// The effects of one condition: the sizes from the file (or defaults), switched on by `on`.
fn effects_for(on: &[Effect], t: Option<&EffectsToml>, uncontrolled: bool) -> Effects {
    let g = |f: fn(&EffectsToml) -> Option<f64>, d: f64| t.and_then(f).unwrap_or(d);
    let mut e = Effects::default();
    if on.contains(&Effect::P1) {
        e.ou_sd_m_s2 = g(|t| t.ou_sd_m_s2, 0.1);
        e.ou_tau_s = g(|t| t.ou_tau_s, 0.5);
    }
    if on.contains(&Effect::P2) && uncontrolled {
        e.height_kappa_per_m = g(|t| t.height_kappa_per_m, 0.5);
    }
    if on.contains(&Effect::P3) {
        e.reference_sd_m = g(|t| t.reference_sd_m, 0.01);
    }
    if on.contains(&Effect::P4) {
        e.delay_s = g(|t| t.delay_s, 0.05);
        e.lag_s = g(|t| t.lag_s, 0.03);
    }
    e
}

fn side_name(side: f64) -> &'static str {
    if side > 0.0 { "left" } else { "right" }
}

/// The simulated sensors of the parameters, every range checked.
fn sensors_from(s: Option<&SensorsToml>) -> Result<LabSensors, SimSessionError> {
    let bad = SimSessionError::Setting;
    let axis = match s.and_then(|s| s.lateral_axis.as_deref()).unwrap_or("x") {
        "x" | "X" => LateralAxis::X,
        "y" | "Y" => LateralAxis::Y,
        other => {
            return Err(bad(format!(
                "[sensors] lateral_axis = {other:?}: use \"x\" or \"y\""
            )));
        }
    };
    let sensors = LabSensors {
        point_rate_hz: s.and_then(|s| s.point_rate_hz).unwrap_or(200.0),
        analog_rate_hz: s.and_then(|s| s.analog_rate_hz).unwrap_or(1000.0),
        com_noise_m: s.and_then(|s| s.com_noise_m).unwrap_or(0.001),
        force_noise_n: s.and_then(|s| s.force_noise_n).unwrap_or(2.0),
        axis,
    };
    for (name, v, max) in [
        ("point_rate_hz", sensors.point_rate_hz, 2000.0),
        ("analog_rate_hz", sensors.analog_rate_hz, 20000.0),
    ] {
        if !(10.0..=max).contains(&v) {
            return Err(bad(format!(
                "[sensors] {name} = {v}: give a rate from 10 to {max} Hz (labs record 100-500 Hz points, 1-2 kHz plates)"
            )));
        }
    }
    for (name, v) in [
        ("com_noise_m", sensors.com_noise_m),
        ("force_noise_n", sensors.force_noise_n),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(format!(
                "[sensors] {name} = {v}: give a noise SD of 0 or more"
            )));
        }
    }
    Ok(sensors)
}

/// Refuse an output folder that holds files the simulator did not write, unless `force`: its
/// session.toml, truth.json and trials would replace the user's own. A folder is the simulator's
/// when its truth.json names comzmp simulate as the generator.
fn check_out_folder(out: &Path, force: bool) -> Result<(), SimSessionError> {
    let Ok(mut entries) = std::fs::read_dir(out) else {
        return Ok(());
    };
    if force || entries.next().is_none() {
        return Ok(());
    }
    let ours = Truth::read(&out.join("truth.json")).is_ok_and(|t| t.is_ours());
    if ours {
        Ok(())
    } else {
        Err(SimSessionError::ForeignFolder(out.display().to_string()))
    }
}

/// Simulate `spec` and write the session into `out` (created; it must be empty, new, or an earlier
/// simulation's, unless `force`).
pub fn write_session(
    out: &Path,
    spec: &SimulationSpec,
    force: bool,
) -> Result<SimulatedSession, SimSessionError> {
    check_out_folder(out, force)?;
    let params = &spec.params;
    let sensors = sensors_from(params.sensors.as_ref())?;
    let layout = layout_from(params.plates.as_ref());
    let [lower, upper] = layout.foot_centres_m;
    if lower.is_nan() || upper.is_nan() || lower >= upper {
        return Err(SimSessionError::Setting(
            "[plates] foot_centres_m must list the lower foot first: [lower, upper]".into(),
        ));
    }
    let mut conditions: Vec<(&str, Subject, Effects)> = Vec::new();
    if matches!(spec.conditions, Conditions::Uncontrolled | Conditions::Both) {
        conditions.push((
            "uncontrolled-height",
            subject_from(Subject::table_ii(), params.uncontrolled.as_ref()),
            effects_for(&spec.effects, params.effects.as_ref(), true),
        ));
    }
    if matches!(spec.conditions, Conditions::Controlled | Conditions::Both) {
        conditions.push((
            "controlled-height",
            subject_from(Subject::table_iii(), params.controlled.as_ref()),
            effects_for(&spec.effects, params.effects.as_ref(), false),
        ));
    }
    let trials_dir = out.join("trials");
    std::fs::create_dir_all(&trials_dir).map_err(|source| SimSessionError::Folder {
        path: out.display().to_string(),
        source,
    })?;
    let settings = SimSettings {
        rate_hz: sensors.analog_rate_hz,
    };
    let lat = match sensors.axis {
        LateralAxis::X => "x",
        LateralAxis::Y => "y",
    };
    let mass = conditions.first().map(|c| c.1.mass_kg).unwrap_or(70.0);
    let mut session = format!(
        "# Written by comzmp simulate (seed {}); read it with comzmp process / identify.\n\n[subject]\nmass_kg = {mass}\nheight_m = 1.81\n\n[lab]\nlateral_axis = \"{lat}\"\nvertical_axis = \"z\"\n\n[com]\nsource = \"point\"\npoint = \"CentreOfMass\"\n\n[plates]\nfeet = [1, 2]\nassist = 3\n\n[filter]\norder = 2\ncutoff_hz = 2.0\n",
        spec.seed
    );
    let mut truth_trials = Vec::new();
    // The true loci after each valid start (100 Hz), relative to the trial's reference, for plots.
    let mut loci = String::from("x,xd,xdd,label,trial,condition\n");
    let mut truth_conditions = BTreeMap::new();
    for (ci, (label, subject, effects)) in conditions.iter().enumerate() {
        let seed = spec.seed.wrapping_mul(1_000_003).wrapping_add(ci as u64);
        let trials: Vec<SessionTrial> = simulate_session(
            subject,
            effects,
            spec.protocol.motions(),
            spec.trials_per_type,
            &settings,
            seed,
        )?;
        let mut noise_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let g = subject.gains;
        let q = g.to_poles(subject.omega);
        truth_conditions.insert(
            label.to_string(),
            TruthCondition {
                com_height_m: subject.com_height_m(),
                effects: TruthEffects {
                    delay_s: effects.delay_s,
                    height_kappa_per_m: effects.height_kappa_per_m,
                    lag_s: effects.lag_s,
                    ou_sd_m_s2: effects.ou_sd_m_s2,
                    ou_tau_s: effects.ou_tau_s,
                    reference_sd_m: effects.reference_sd_m,
                },
                k1: g.k1,
                k2: g.k2,
                mass_kg: subject.mass_kg,
                omega: subject.omega,
                q1: TruthPole {
                    im: q.q1.im,
                    re: q.q1.re,
                },
                q2: TruthPole {
                    im: q.q2.im,
                    re: q.q2.re,
                },
                reference_m: subject.centre_m,
                zmp_max_m: subject.zmp_max_m,
                zmp_min_m: subject.zmp_min_m,
            },
        );
        for tr in &trials {
            let t = &tr.truth;
            let plan = t.plan.ok_or(SimulatedError::NoPlan)?;
            let short = label.split('-').next().unwrap_or(label);
            let rel = format!(
                "trials/{short}_{}_{}_{:02}.c3d",
                plan.motion.label(),
                side_name(plan.side),
                tr.index
            );
            let bytes = trial_writer(t, subject, &sensors, &layout, &mut noise_rng)?.to_bytes()?;
            write_atomic(&out.join(&rel), &bytes, &[])?;
            let _ = write!(
                session,
                "\n[[trial]]\nfile = \"{rel}\"\nmotion = \"{}\"\ncondition = \"{label}\"\n",
                plan.motion.label()
            );
            let r = t.release_index();
            let step = ((0.01 / t.dt_s).round() as usize).max(1);
            for i in (r..t.len()).step_by(step) {
                let _ = writeln!(
                    loci,
                    "{},{},{},{},{rel},{label}",
                    t.x_m[i] - plan.reference_m,
                    t.xd_m_s[i],
                    t.xdd_m_s2[i],
                    plan.motion.label()
                );
            }
            truth_trials.push(TruthTrial {
                condition: label.to_string(),
                duration_s: (t.len() - 1) as f64 * t.dt_s,
                fell: t.fell,
                file: rel,
                motion: plan.motion.label().into(),
                reference_m: plan.reference_m,
                release_s: t.release_s,
                side: side_name(plan.side).into(),
                state_at_release: TruthState {
                    x_m: t.x_m[r],
                    xd_m_s: t.xd_m_s[r],
                },
                switches: t
                    .switches
                    .iter()
                    .map(|(time, from, to)| (*time, from.label().into(), to.label().into()))
                    .collect(),
            });
        }
    }
    let truth = Truth {
        conditions: truth_conditions,
        frame: TruthFrame {
            lateral_axis: lat.into(),
            stance_centre_m: 0.0,
            vertical_axis: "z".into(),
        },
        generator: format!("comzmp {} simulate", env!("CARGO_PKG_VERSION")),
        protocol: spec.protocol.label().into(),
        seed: spec.seed,
        sensors: TruthSensors {
            analog_rate_hz: sensors.analog_rate_hz,
            com_noise_m: sensors.com_noise_m,
            force_noise_n: sensors.force_noise_n,
            plates: TruthPlates {
                assist: 3,
                feet: vec![1, 2],
                kind: 2,
            },
            point_rate_hz: sensors.point_rate_hz,
        },
        trials: truth_trials,
    };
    write_atomic(&out.join("session.toml"), session.as_bytes(), &[])?;
    write_atomic(&out.join("truth_loci.csv"), loci.as_bytes(), &[])?;
    write_atomic(
        &out.join("truth.json"),
        truth.to_json_string().as_bytes(),
        &[],
    )?;
    Ok(SimulatedSession {
        trials: truth.trials.len(),
        truth,
    })
}
