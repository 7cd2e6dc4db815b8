//! `comzmp simulate`: synthetic lab sessions with known truth, written as a lab would write them: one
//! C3D per trial (a COM point and three TYPE 2 plates as raw channels), a `session.toml` for the
//! processing and identification commands, a `truth.json` and `truth_loci.csv` (the true loci after
//! each valid start, relative to the trial's reference, with the true acceleration, for `comzmp portrait --loci`).

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use comzmp_core::model::Gains;
use comzmp_core::protocol::{
    Effects, Motion, SessionTrial, SimSettings, Subject, simulate_session,
};
use comzmp_core::sensors::{LateralAxis, PlateLayout};
use comzmp_io::atomic::write_atomic;
use comzmp_io::simulated::{LabSensors, trial_writer};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub const EXAMPLES: &str = "\
Examples:
  # The paper's second experiment: both conditions, 16 trials of each of (a) (c) (d) (e): 128 loci
  comzmp simulate --out session/
  # Push-back trials with reference spread and feedback delay, from a parameter file
  comzmp simulate --protocol push --effects p3,p4 --params subject.toml --out push/";

/// Which protocol to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProtocolArg {
    /// Motion types (a), (c), (d), (e) on both sides.
    Paper,
    /// Push-back trials while standing (unmeasured pushes).
    Push,
    /// The paper's redesigned protocol: (a), (c), (d), (e) and the push-back test of Fig. 7B. The
    /// motions fix the support limits, the pushes the feedback delay.
    Full,
    /// Quiet standing.
    Quiet,
}

/// COM-height conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ConditionArg {
    /// Subject sees the reference height (paper Table III controller).
    Controlled,
    /// Height free (paper Table II controller; P2 applies here only).
    Uncontrolled,
    /// Both.
    Both,
}

/// Effects to switch on (their sizes come from `[effects]` of --params or the defaults).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EffectArg {
    /// OU acceleration offset (torque about the COM).
    P1,
    /// COM height varying with lateral position (uncontrolled condition only).
    P2,
    /// Per-trial reference offsets.
    P3,
    /// Feedback delay and ZMP lag.
    P4,
}

/// Arguments of `comzmp simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Protocol.
    #[arg(long, value_enum, default_value_t = ProtocolArg::Paper)]
    pub protocol: ProtocolArg,
    /// Output folder (created; it must be empty, new, or an earlier simulation's, unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Random seed (the same seed gives the same files).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// TOML file with `[uncontrolled]`, `[controlled]`, `[effects]`, `[sensors]` and `[plates]` settings.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Trials per motion type and condition, sides alternating (the paper: 8 per side, 16 per type,
    /// 128 loci over both conditions).
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub trials_per_type: u32,
    /// COM-height condition(s).
    #[arg(long, value_enum, default_value_t = ConditionArg::Both)]
    pub condition: ConditionArg,
    /// Effects to switch on, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub effects: Vec<EffectArg>,
    /// Write into a folder that holds other files than an earlier simulation's (its session.toml,
    /// truth.json, truth_loci.csv and trials/ are replaced).
    #[arg(long)]
    pub force: bool,
}

/// Refuse an output folder that holds files simulate did not write, unless `force`: its
/// session.toml, truth.json and trials would replace the user's own. A folder is simulate's when
/// its truth.json names comzmp simulate as the generator.
fn check_out_folder(out: &Path, force: bool) -> Result<()> {
    let Ok(mut entries) = std::fs::read_dir(out) else {
        return Ok(());
    };
    if force || entries.next().is_none() {
        return Ok(());
    }
    let ours = std::fs::read_to_string(out.join("truth.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .and_then(|v| {
            v["generator"]
                .as_str()
                .map(|g| g.starts_with("comzmp ") && g.ends_with(" simulate"))
        })
        .unwrap_or(false);
    if !ours {
        bail!(
            "{}: the folder holds files that comzmp simulate did not write (its session.toml, truth.json and trials/ would replace any of the same names): give an empty or new folder, or add --force",
            out.display()
        );
    }
    Ok(())
}

/// The subject of one condition in the parameter file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SubjectToml {
    mass_kg: Option<f64>,
    omega: Option<f64>,
    zmp_min_m: Option<f64>,
    zmp_max_m: Option<f64>,
    k1: Option<f64>,
    k2: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct EffectsToml {
    ou_sd_m_s2: Option<f64>,
    ou_tau_s: Option<f64>,
    height_kappa_per_m: Option<f64>,
    reference_sd_m: Option<f64>,
    delay_s: Option<f64>,
    lag_s: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorsToml {
    point_rate_hz: Option<f64>,
    analog_rate_hz: Option<f64>,
    com_noise_m: Option<f64>,
    force_noise_n: Option<f64>,
    lateral_axis: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlatesToml {
    foot_centres_m: Option<[f64; 2]>,
    plate_centres_m: Option<[f64; 3]>,
    plate_half_m: Option<[f64; 2]>,
    origin_depth_m: Option<f64>,
    ladder_weight_n: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamsToml {
    uncontrolled: Option<SubjectToml>,
    controlled: Option<SubjectToml>,
    effects: Option<EffectsToml>,
    sensors: Option<SensorsToml>,
    plates: Option<PlatesToml>,
}

/// The plate layout: defaults, overridden by `[plates]`.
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

/// The effects of one condition: the sizes from the file (or defaults), switched on by --effects.
fn effects_for(on: &[EffectArg], t: Option<&EffectsToml>, uncontrolled: bool) -> Effects {
    let g = |f: fn(&EffectsToml) -> Option<f64>, d: f64| t.and_then(f).unwrap_or(d);
    let mut e = Effects::default();
    if on.contains(&EffectArg::P1) {
        e.ou_sd_m_s2 = g(|t| t.ou_sd_m_s2, 0.1);
        e.ou_tau_s = g(|t| t.ou_tau_s, 0.5);
    }
    if on.contains(&EffectArg::P2) && uncontrolled {
        e.height_kappa_per_m = g(|t| t.height_kappa_per_m, 0.5);
    }
    if on.contains(&EffectArg::P3) {
        e.reference_sd_m = g(|t| t.reference_sd_m, 0.01);
    }
    if on.contains(&EffectArg::P4) {
        e.delay_s = g(|t| t.delay_s, 0.05);
        e.lag_s = g(|t| t.lag_s, 0.03);
    }
    e
}

fn side_name(side: f64) -> &'static str {
    if side > 0.0 { "left" } else { "right" }
}

pub fn run(a: &SimulateArgs) -> Result<()> {
    check_out_folder(&a.out, a.force)?;
    let params: ParamsToml = match &a.params {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("{}: cannot read the parameter file", p.display()))?;
            toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?
        }
        None => ParamsToml::default(),
    };
    let s = params.sensors.as_ref();
    let axis = match s.and_then(|s| s.lateral_axis.as_deref()).unwrap_or("x") {
        "x" | "X" => LateralAxis::X,
        "y" | "Y" => LateralAxis::Y,
        other => bail!("[sensors] lateral_axis = {other:?}: use \"x\" or \"y\""),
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
            bail!(
                "[sensors] {name} = {v}: give a rate from 10 to {max} Hz (labs record 100-500 Hz points, 1-2 kHz plates)"
            );
        }
    }
    for (name, v) in [
        ("com_noise_m", sensors.com_noise_m),
        ("force_noise_n", sensors.force_noise_n),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("[sensors] {name} = {v}: give a noise SD of 0 or more");
        }
    }
    let layout = layout_from(params.plates.as_ref());
    let [lower, upper] = layout.foot_centres_m;
    if lower.is_nan() || upper.is_nan() || lower >= upper {
        bail!("[plates] foot_centres_m must list the lower foot first: [lower, upper]");
    }
    let mut conditions: Vec<(&str, Subject, Effects)> = Vec::new();
    if matches!(a.condition, ConditionArg::Uncontrolled | ConditionArg::Both) {
        conditions.push((
            "uncontrolled-height",
            subject_from(Subject::table_ii(), params.uncontrolled.as_ref()),
            effects_for(&a.effects, params.effects.as_ref(), true),
        ));
    }
    if matches!(a.condition, ConditionArg::Controlled | ConditionArg::Both) {
        conditions.push((
            "controlled-height",
            subject_from(Subject::table_iii(), params.controlled.as_ref()),
            effects_for(&a.effects, params.effects.as_ref(), false),
        ));
    }
    let motions: &[Motion] = match a.protocol {
        ProtocolArg::Paper => &[Motion::A, Motion::C, Motion::D, Motion::E],
        ProtocolArg::Push => &[Motion::Push],
        ProtocolArg::Full => &[Motion::A, Motion::C, Motion::D, Motion::E, Motion::Push],
        ProtocolArg::Quiet => &[Motion::Quiet],
    };
    std::fs::create_dir_all(a.out.join("trials"))
        .with_context(|| format!("{}: cannot create the output folder", a.out.display()))?;
    let settings = SimSettings {
        rate_hz: sensors.analog_rate_hz,
    };
    let mut session = String::new();
    writeln!(
        session,
        "# Written by comzmp simulate (seed {}); read it with comzmp process / identify.\n",
        a.seed
    )?;
    let mass = conditions.first().map(|c| c.1.mass_kg).unwrap_or(70.0);
    writeln!(session, "[subject]\nmass_kg = {mass}\nheight_m = 1.81\n")?;
    let lat = match axis {
        LateralAxis::X => "x",
        LateralAxis::Y => "y",
    };
    writeln!(
        session,
        "[lab]\nlateral_axis = \"{lat}\"\nvertical_axis = \"z\"\n"
    )?;
    writeln!(
        session,
        "[com]\nsource = \"point\"\npoint = \"CentreOfMass\"\n"
    )?;
    writeln!(session, "[plates]\nfeet = [1, 2]\nassist = 3\n")?;
    writeln!(session, "[filter]\norder = 2\ncutoff_hz = 2.0")?;
    let mut truth_trials = Vec::new();
    // The true loci after each valid start (100 Hz), relative to the trial's reference, for plots.
    let mut loci = String::from("x,xd,xdd,label,trial,condition\n");
    let mut truth_conditions = serde_json::Map::new();
    let mut count = 0;
    for (ci, (label, subject, effects)) in conditions.iter().enumerate() {
        let seed = a.seed.wrapping_mul(1_000_003).wrapping_add(ci as u64);
        let trials: Vec<SessionTrial> = simulate_session(
            subject,
            effects,
            motions,
            a.trials_per_type as usize,
            &settings,
            seed,
        )?;
        let mut noise_rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let g = subject.gains;
        let q = g.to_poles(subject.omega);
        truth_conditions.insert(
            label.to_string(),
            json!({
                "omega": subject.omega,
                "zmp_min_m": subject.zmp_min_m,
                "zmp_max_m": subject.zmp_max_m,
                "reference_m": subject.centre_m,
                "k1": g.k1,
                "k2": g.k2,
                "q1": {"re": q.q1.re, "im": q.q1.im},
                "q2": {"re": q.q2.re, "im": q.q2.im},
                "mass_kg": subject.mass_kg,
                "com_height_m": subject.com_height_m(),
                "effects": {
                    "ou_sd_m_s2": effects.ou_sd_m_s2,
                    "ou_tau_s": effects.ou_tau_s,
                    "height_kappa_per_m": effects.height_kappa_per_m,
                    "reference_sd_m": effects.reference_sd_m,
                    "delay_s": effects.delay_s,
                    "lag_s": effects.lag_s,
                },
            }),
        );
        for tr in &trials {
            let t = &tr.truth;
            let plan = t.plan.context("trial without a plan")?;
            let short = label.split('-').next().unwrap_or(label);
            let rel = format!(
                "trials/{short}_{}_{}_{:02}.c3d",
                plan.motion.label(),
                side_name(plan.side),
                tr.index
            );
            let bytes = trial_writer(t, subject, &sensors, &layout, &mut noise_rng)?.to_bytes()?;
            write_atomic(&a.out.join(&rel), &bytes, &[])?;
            writeln!(
                session,
                "\n[[trial]]\nfile = \"{rel}\"\nmotion = \"{}\"\ncondition = \"{label}\"",
                plan.motion.label()
            )?;
            let r = t.release_index();
            let step = ((0.01 / t.dt_s).round() as usize).max(1);
            for i in (r..t.len()).step_by(step) {
                writeln!(
                    loci,
                    "{},{},{},{},{rel},{label}",
                    t.x_m[i] - plan.reference_m,
                    t.xd_m_s[i],
                    t.xdd_m_s2[i],
                    plan.motion.label()
                )?;
            }
            truth_trials.push(json!({
                "file": rel,
                "condition": label,
                "motion": plan.motion.label(),
                "side": side_name(plan.side),
                "release_s": t.release_s,
                "reference_m": plan.reference_m,
                "fell": t.fell,
                "duration_s": (t.len() - 1) as f64 * t.dt_s,
                "state_at_release": {"x_m": t.x_m[r], "xd_m_s": t.xd_m_s[r]},
                "switches": t.switches.iter().map(|(time, from, to)| json!([time, from.label(), to.label()])).collect::<Vec<_>>(),
            }));
            count += 1;
        }
    }
    let truth = json!({
        "generator": format!("comzmp {} simulate", env!("CARGO_PKG_VERSION")),
        "seed": a.seed,
        "protocol": format!("{:?}", a.protocol).to_lowercase(),
        "frame": {"lateral_axis": lat, "vertical_axis": "z", "stance_centre_m": 0.0},
        "sensors": {
            "point_rate_hz": sensors.point_rate_hz,
            "analog_rate_hz": sensors.analog_rate_hz,
            "com_noise_m": sensors.com_noise_m,
            "force_noise_n": sensors.force_noise_n,
            "plates": {"feet": [1, 2], "assist": 3, "type": 2},
        },
        "conditions": Value::Object(truth_conditions),
        "trials": truth_trials,
    });
    write_atomic(&a.out.join("session.toml"), session.as_bytes(), &[])?;
    write_atomic(&a.out.join("truth_loci.csv"), loci.as_bytes(), &[])?;
    let tj = serde_json::to_string_pretty(&truth)?;
    write_atomic(&a.out.join("truth.json"), tj.as_bytes(), &[])?;
    eprintln!(
        "comzmp simulate: {count} trials written to {} (session.toml, truth.json, truth_loci.csv, trials/)",
        display(&a.out)
    );
    Ok(())
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
