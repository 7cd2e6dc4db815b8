//! Synthetic subjects and the paper's measurement protocol, with known truth.
//!
//! # Subject
//! The closed loop of [`crate::model`] with a mass, a support, gains and a reference, plus optional
//! effects (paper section IV):
//! - P1: an acceleration offset $\bar a$ from a torque about the COM, an Ornstein-Uhlenbeck process
//!   (stationary SD `ou_sd_m_s2`, time constant `ou_tau_s`).
//! - P2: COM height varying with lateral position, $z = z_0 - \kappa (x - c)^2$ ($c$ the stance centre),
//!   so $\omega^2 = (\ddot z + g)/z$ varies (the uncontrolled-height condition). The acceleration is
//!   then implicit; with $u = x - x_Z$ and $e$ the other accelerations,
//!   $\ddot x = \big((g - 2\kappa\dot x^2)\,u/z + e\big) / \big(1 + 2\kappa (x - c)\,u/z\big)$.
//! - P3: a per-trial offset of the reference, $N(0, s^2)$.
//! - P4: a feedback delay (the controller sees the state `delay_s` late) and a first-order lag of the
//!   ZMP behind the saturated command (`lag_s`).
//!
//! The lateral dynamics are $m\ddot x = F_{feet} + F_{assist} + F_{push}$ with
//! $F_{feet} = m(\omega^2 (x - x_Z) + \bar a)$, integrated with classical RK4 at a fixed step (the
//! effects break the closed-form flows of the model), with the mode switches located between steps.
//!
//! # Protocol (paper section III and Fig. 4; `../shared/notes/science.md` section 5)
//! - (a) rest at $x_0 = \pm(0.3..0.8)|z|$ with the reference at $x_0$; at 1 s the reference steps to the
//!   stance centre. Valid start: the step.
//! - (c) the reference moves far ($\pm 0.6..1.0$ m) so the ZMP saturates; when the capture point passes
//!   the edge by 1 to 4 cm the reference returns; the subject falls. Valid start: the return.
//! - (d) lean on the ladder 4 to 10 cm beyond the edge, held by $F = -m\omega^2 (x_0 - z)$; a push off
//!   the ladder (0.35 to 0.6 s, the hold force fading out and a half-sine added) tuned by bisection so
//!   that the capture point at release lands at 0.2 to 0.7 of the opposite limit; the subject recovers.
//!   Valid start: the release.
//! - (e) as (d) with a push too weak: the capture point ends 1 to 4 cm outside the strip on the ladder's
//!   side and the subject falls back.
//! - push: standing, three short unmeasured pushes from an experimenter (paper Fig. 7B).
//! - quiet: standing still (sway from P1 only).
//!
//! A trial ends when the COM is caught ($|x - c| \ge 0.5$ m) or a fixed time after the valid start.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, sections III-V, Figs. 4, 7 and 9.

use crate::model::{ClosedLoop, GRAVITY_M_S2, Gains, Mode, ModelError, Support};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A synthetic subject: the true controller and body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Subject {
    /// Body mass (kg).
    pub mass_kg: f64,
    /// $\omega$ (1/s) of the constant-height condition; the COM height is $z_0 = g/\omega^2$.
    pub omega: f64,
    /// Lower support edge relative to the stance centre (m, negative).
    pub zmp_min_m: f64,
    /// Upper support edge relative to the stance centre (m, positive).
    pub zmp_max_m: f64,
    /// Feedback gains.
    pub gains: Gains,
    /// Stance centre in the lab (m): the reference position without offsets.
    pub centre_m: f64,
}

impl Subject {
    /// The paper's Table II controller (uncontrolled height) on a 70 kg subject.
    pub fn table_ii() -> Self {
        Self {
            mass_kg: 70.0,
            omega: 2.27,
            zmp_min_m: -0.22,
            zmp_max_m: 0.21,
            gains: Gains { k1: 2.03, k2: 0.67 },
            centre_m: 0.0,
        }
    }
    /// The paper's Table III controller (controlled height) on a 70 kg subject.
    pub fn table_iii() -> Self {
        Self {
            mass_kg: 70.0,
            omega: 2.74,
            zmp_min_m: -0.20,
            zmp_max_m: 0.18,
            gains: Gains { k1: 1.94, k2: 0.45 },
            centre_m: 0.0,
        }
    }
    /// COM height $z_0 = g/\omega^2$ (m).
    pub fn com_height_m(&self) -> f64 {
        GRAVITY_M_S2 / (self.omega * self.omega)
    }
    /// The model closed loop with the reference at `reference_m` (lab).
    pub fn closed_loop(&self, reference_m: f64) -> Result<ClosedLoop, ModelError> {
        ClosedLoop::from_parts(
            self.omega,
            self.centre_m + self.zmp_min_m,
            self.centre_m + self.zmp_max_m,
            self.gains,
            reference_m,
        )
    }
    fn support(&self) -> Result<Support, ModelError> {
        Support::new(
            self.centre_m + self.zmp_min_m,
            self.centre_m + self.zmp_max_m,
        )
    }
}

/// Optional effects P1 to P4 (all off by default).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Effects {
    /// P1: stationary SD of the OU acceleration offset (m/s²); 0 = off.
    pub ou_sd_m_s2: f64,
    /// P1: OU time constant (s).
    pub ou_tau_s: f64,
    /// P2: $\kappa$ of $z = z_0 - \kappa (x - c)^2$ (1/m); 0 = constant height.
    pub height_kappa_per_m: f64,
    /// P3: SD of the per-trial reference offset (m); 0 = off.
    pub reference_sd_m: f64,
    /// P4: feedback delay (s); 0 = off.
    pub delay_s: f64,
    /// P4: first-order ZMP lag (s); 0 = off.
    pub lag_s: f64,
}

/// The motion types of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Motion {
    /// (a) regulation from an offset rest.
    A,
    /// (c) divergence after a far reference: a fall.
    C,
    /// (d) regulation from a distance after a push off the ladder.
    D,
    /// (e) a fall after a push off the ladder too weak.
    E,
    /// Pushes while standing (unmeasured).
    Push,
    /// Quiet standing.
    Quiet,
}

impl Motion {
    /// `"a"`, `"c"`, `"d"`, `"e"`, `"push"` or `"quiet"`.
    pub fn label(self) -> &'static str {
        match self {
            Motion::A => "a",
            Motion::C => "c",
            Motion::D => "d",
            Motion::E => "e",
            Motion::Push => "push",
            Motion::Quiet => "quiet",
        }
    }
    /// True for the types whose loci converge.
    pub fn converges(self) -> bool {
        !matches!(self, Motion::C | Motion::E)
    }
}

/// The drawn parameters of one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialPlan {
    /// Motion type.
    pub motion: Motion,
    /// +1: towards the upper edge (the ladder, the offset or the far reference on that side), -1 lower.
    pub side: f64,
    /// The true reference of this trial (lab, m): centre plus the P3 offset.
    pub reference_m: f64,
    /// (a) start offset as a fraction of the edge; (c) far reference (m); (d)/(e) lean beyond the
    /// edge (m); push: push amplitude (N).
    pub magnitude: f64,
    /// (c) overshoot of the capture point past the edge (m); (d) target fraction of the opposite
    /// limit; (e) capture point outside the strip (m); push: pulse length (s).
    pub target: f64,
    /// (d)/(e) push duration (s).
    pub push_s: f64,
}

/// The simulated truth of one trial, sampled at a fixed rate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrialTruth {
    /// The plan.
    pub plan: Option<TrialPlan>,
    /// Sample period (s).
    pub dt_s: f64,
    /// Lateral COM position (m, lab), velocity, acceleration.
    pub x_m: Vec<f64>,
    /// Lateral velocity (m/s).
    pub xd_m_s: Vec<f64>,
    /// Lateral acceleration (m/s²).
    pub xdd_m_s2: Vec<f64>,
    /// COM height (m), its velocity and acceleration.
    pub z_m: Vec<f64>,
    /// Vertical velocity (m/s).
    pub zd_m_s: Vec<f64>,
    /// Vertical acceleration (m/s²).
    pub zdd_m_s2: Vec<f64>,
    /// ZMP = net COP of the feet (m, lab).
    pub zmp_m: Vec<f64>,
    /// Lateral force of the assist (ladder) plate on the subject (N).
    pub assist_n: Vec<f64>,
    /// Unmeasured push on the subject (N).
    pub push_n: Vec<f64>,
    /// Acceleration offset $\bar a$ (m/s²).
    pub accel_offset_m_s2: Vec<f64>,
    /// Mode at each sample.
    pub modes: Vec<Mode>,
    /// Mode switches after the valid start: (time s, from, to).
    pub switches: Vec<(f64, Mode, Mode)>,
    /// The valid start (release) time (s).
    pub release_s: f64,
    /// True when the COM was caught (a fall).
    pub fell: bool,
}

impl TrialTruth {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.x_m.len()
    }
    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.x_m.is_empty()
    }
    /// Sample index of the valid start.
    pub fn release_index(&self) -> usize {
        ((self.release_s / self.dt_s).round() as usize).min(self.len().saturating_sub(1))
    }
}

/// What drives a trial over time: the reference and the external forces.
struct Drive<'a> {
    plan: &'a TrialPlan,
    subject: &'a Subject,
    /// (c): time the reference returns (set while simulating).
    c_return_s: Option<f64>,
    /// (d)/(e): push start and the tuned push amplitude (N).
    push_start_s: f64,
    push_amplitude_n: f64,
    hold_n: f64,
}

const C_REF_START_S: f64 = 0.5;
const A_STEP_S: f64 = 1.0;
const PUSH_START_S: f64 = 0.5;
const AFTER_RELEASE_S: f64 = 4.0;
const CATCH_M: f64 = 0.5;

impl Drive<'_> {
    fn reference(&self, t: f64) -> f64 {
        let p = self.plan;
        match p.motion {
            Motion::A if t < A_STEP_S => {
                p.reference_m + p.side * p.magnitude * self.edge(p.side).abs()
            }
            Motion::C if t >= C_REF_START_S && self.c_return_s.is_none_or(|r| t < r) => {
                p.reference_m + p.side * p.magnitude
            }
            _ => p.reference_m,
        }
    }
    fn edge(&self, side: f64) -> f64 {
        if side > 0.0 {
            self.subject.zmp_max_m
        } else {
            self.subject.zmp_min_m
        }
    }
    /// Lateral assist (ladder) force (N) at time t.
    fn assist(&self, t: f64) -> f64 {
        let p = self.plan;
        if !matches!(p.motion, Motion::D | Motion::E) {
            return 0.0;
        }
        let tau = (t - self.push_start_s) / p.push_s;
        if tau < 0.0 {
            self.hold_n
        } else if tau < 1.0 {
            let fade = 0.5 * (1.0 + (std::f64::consts::PI * tau).cos());
            self.hold_n * fade - p.side * self.push_amplitude_n * (std::f64::consts::PI * tau).sin()
        } else {
            0.0
        }
    }
    /// Unmeasured push (N) at time t: three half-sine pulses 2 s apart, alternating sides.
    fn push(&self, t: f64) -> f64 {
        let p = self.plan;
        if p.motion != Motion::Push {
            return 0.0;
        }
        for k in 0..3 {
            let t0 = 1.0 + 2.0 * k as f64;
            let tau = (t - t0) / p.target;
            if (0.0..1.0).contains(&tau) {
                let dir = if k % 2 == 0 { p.side } else { -p.side };
                return dir * p.magnitude * (std::f64::consts::PI * tau).sin();
            }
        }
        0.0
    }
}

/// The integrator state.
#[derive(Debug, Clone, Copy)]
struct St {
    x: f64,
    xd: f64,
    zmp: f64,
}

struct Physics<'a> {
    subject: &'a Subject,
    effects: &'a Effects,
    support: Support,
    z0: f64,
}

impl Physics<'_> {
    fn height(&self, x: f64, xd: f64, xdd: f64) -> (f64, f64, f64) {
        let k = self.effects.height_kappa_per_m;
        let u = x - self.subject.centre_m;
        (
            self.z0 - k * u * u,
            -2.0 * k * u * xd,
            -2.0 * k * (xd * xd + u * xdd),
        )
    }
    /// Lateral acceleration given the ZMP and the other accelerations `e` (m/s²).
    fn accel(&self, x: f64, xd: f64, zmp: f64, e: f64) -> f64 {
        let k = self.effects.height_kappa_per_m;
        let c = x - self.subject.centre_m;
        let z = self.z0 - k * c * c;
        let u = x - zmp;
        ((GRAVITY_M_S2 - 2.0 * k * xd * xd) * u / z + e) / (1.0 + 2.0 * k * c * u / z)
    }
    fn command(&self, reference: f64, x: f64, xd: f64) -> f64 {
        let g = self.subject.gains;
        reference + g.k1 * (x - reference) + g.k2 * xd
    }
    fn mode_of(&self, command: f64) -> Mode {
        if command >= self.support.zmp_max() {
            Mode::S1
        } else if command <= self.support.zmp_min() {
            Mode::S3
        } else {
            Mode::S2
        }
    }
}

/// Errors of trial simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProtocolError {
    /// The subject's parameters are invalid.
    #[error("invalid subject: {0}")]
    Model(#[from] ModelError),
    /// A rate or duration is not positive.
    #[error("{what} must be positive, got {value}")]
    NotPositive {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The push of a (d)/(e) trial could not reach its target.
    #[error(
        "trial ({motion}): no push up to {max_n:.0} N reaches the capture-point target {target_m:.3} m; reduce the lean or widen the support"
    )]
    PushUnreachable {
        /// Motion label.
        motion: &'static str,
        /// Largest push tried (N).
        max_n: f64,
        /// Target capture point (m).
        target_m: f64,
    },
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Output sample rate (Hz); the integrator takes 4 steps per sample.
    pub rate_hz: f64,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self { rate_hz: 1000.0 }
    }
}

/// Simulate one trial from its plan; `rng` drives the P1 noise.
pub fn simulate_trial(
    subject: &Subject,
    effects: &Effects,
    plan: &TrialPlan,
    settings: &SimSettings,
    rng: &mut ChaCha8Rng,
) -> Result<TrialTruth, ProtocolError> {
    if settings.rate_hz.is_nan() || settings.rate_hz <= 0.0 {
        return Err(ProtocolError::NotPositive {
            what: "the sample rate",
            value: settings.rate_hz,
        });
    }
    let support = subject.support()?;
    subject.closed_loop(plan.reference_m)?;
    let physics = Physics {
        subject,
        effects,
        support,
        z0: subject.com_height_m(),
    };
    let mut drive = Drive {
        plan,
        subject,
        c_return_s: None,
        push_start_s: PUSH_START_S,
        push_amplitude_n: 0.0,
        hold_n: 0.0,
    };
    let w2 = subject.omega * subject.omega;
    // Initial state and, for (d)/(e), the hold force and the tuned push.
    let start_x = match plan.motion {
        Motion::A => plan.reference_m + plan.side * plan.magnitude * drive.edge(plan.side).abs(),
        Motion::D | Motion::E => {
            subject.centre_m + drive.edge(plan.side) + plan.side * plan.magnitude
        }
        _ => plan.reference_m,
    };
    if matches!(plan.motion, Motion::D | Motion::E) {
        let edge = subject.centre_m + drive.edge(plan.side);
        drive.hold_n = -subject.mass_kg * w2 * (start_x - edge);
        let target = match plan.motion {
            Motion::D => {
                let opp = subject.centre_m + drive.edge(-plan.side);
                plan.reference_m + plan.target * (opp - plan.reference_m)
            }
            _ => edge + plan.side * plan.target,
        };
        drive.push_amplitude_n = tune_push(&physics, &drive, start_x, target, settings)?;
    }
    run(&physics, &mut drive, start_x, settings, rng)
}

/// Bisect the push amplitude so that the capture point at release equals `target` (deterministic:
/// the tuning runs without P1 noise).
fn tune_push(
    physics: &Physics<'_>,
    drive: &Drive<'_>,
    start_x: f64,
    target: f64,
    settings: &SimSettings,
) -> Result<f64, ProtocolError> {
    let w = physics.subject.omega;
    let side = drive.plan.side;
    let xi_at_release = |amp: f64| -> f64 {
        let mut d = Drive {
            plan: drive.plan,
            subject: drive.subject,
            c_return_s: None,
            push_start_s: drive.push_start_s,
            push_amplitude_n: amp,
            hold_n: drive.hold_n,
        };
        let quiet = Effects {
            ou_sd_m_s2: 0.0,
            ..*physics.effects
        };
        let p = Physics {
            subject: physics.subject,
            effects: &quiet,
            support: physics.support,
            z0: physics.z0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let s = (drive.push_start_s + drive.plan.push_s) * settings.rate_hz;
        let tr = run_until(&p, &mut d, start_x, settings, &mut rng, s.round() as usize);
        let (x, xd) = tr;
        x + xd / w
    };
    // Pushing harder moves the capture point away from the ladder (towards -side).
    let f = |amp: f64| side * (xi_at_release(amp) - target);
    let (mut lo, mut hi) = (0.0f64, physics.subject.mass_kg * 2.0);
    let mut tries = 0;
    while f(hi) > 0.0 {
        lo = hi;
        hi *= 2.0;
        tries += 1;
        if tries > 12 {
            return Err(ProtocolError::PushUnreachable {
                motion: drive.plan.motion.label(),
                max_n: hi,
                target_m: target,
            });
        }
    }
    let (mut flo, mut fhi) = (f(lo), f(hi));
    if flo <= 0.0 {
        return Ok(lo);
    }
    // Illinois regula falsi: the capture point at release is piecewise linear in the amplitude, so
    // this converges in a few steps where bisection needs fifty.
    let mut side_kept = 0i8;
    for _ in 0..60 {
        let mid = (lo * fhi - hi * flo) / (fhi - flo);
        let fm = f(mid);
        if fm.abs() < 1e-7 || (hi - lo) < 1e-9 * hi {
            return Ok(mid);
        }
        if fm > 0.0 {
            lo = mid;
            flo = fm;
            if side_kept == 1 {
                fhi *= 0.5;
            }
            side_kept = 1;
        } else {
            hi = mid;
            fhi = fm;
            if side_kept == -1 {
                flo *= 0.5;
            }
            side_kept = -1;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Integrate without recording, for `n` samples: the state at the end.
fn run_until(
    physics: &Physics<'_>,
    drive: &mut Drive<'_>,
    start_x: f64,
    settings: &SimSettings,
    rng: &mut ChaCha8Rng,
    n: usize,
) -> (f64, f64) {
    let mut core = Integrator::new(physics, start_x, settings);
    for _ in 0..n {
        core.sample_step(physics, drive, rng);
    }
    (core.st.x, core.st.xd)
}

struct Integrator {
    st: St,
    t: f64,
    h: f64,
    sub: usize,
    abar: f64,
    history: std::collections::VecDeque<(f64, f64, f64)>,
}

impl Integrator {
    fn new(physics: &Physics<'_>, start_x: f64, settings: &SimSettings) -> Self {
        let sub = 4;
        let h = 1.0 / (settings.rate_hz * sub as f64);
        let zmp0 = physics
            .support
            .saturate(physics.command(start_x, start_x, 0.0));
        Self {
            st: St {
                x: start_x,
                xd: 0.0,
                zmp: zmp0,
            },
            t: 0.0,
            h,
            sub,
            abar: 0.0,
            history: std::collections::VecDeque::new(),
        }
    }

    /// The state the controller sees at time t (delayed by P4).
    fn seen(&self, physics: &Physics<'_>, t: f64, x: f64, xd: f64) -> (f64, f64) {
        let d = physics.effects.delay_s;
        if d <= 0.0 {
            return (x, xd);
        }
        let target = t - d;
        match self.history.iter().position(|&(ht, _, _)| ht >= target) {
            Some(0) | None => self
                .history
                .front()
                .map(|&(_, hx, hv)| (hx, hv))
                .unwrap_or((x, xd)),
            Some(i) => {
                let (t0, x0, v0) = self.history[i - 1];
                let (t1, x1, v1) = self.history[i];
                let a = if t1 > t0 {
                    (target - t0) / (t1 - t0)
                } else {
                    0.0
                };
                (x0 + a * (x1 - x0), v0 + a * (v1 - v0))
            }
        }
    }

    /// Derivatives of (x, xd, zmp) at time t.
    fn deriv(&self, physics: &Physics<'_>, drive: &Drive<'_>, t: f64, s: St) -> (f64, f64, f64) {
        let (sx, sv) = self.seen(physics, t, s.x, s.xd);
        let cmd = physics
            .support
            .saturate(physics.command(drive.reference(t), sx, sv));
        let (zmp, dzmp) = if physics.effects.lag_s > 0.0 {
            (s.zmp, (cmd - s.zmp) / physics.effects.lag_s)
        } else {
            (cmd, 0.0)
        };
        let m = physics.subject.mass_kg;
        let e = (drive.assist(t) + drive.push(t)) / m + self.abar;
        (s.xd, physics.accel(s.x, s.xd, zmp, e), dzmp)
    }

    fn zmp_now(&self, physics: &Physics<'_>, drive: &Drive<'_>) -> f64 {
        if physics.effects.lag_s > 0.0 {
            self.st.zmp
        } else {
            let (sx, sv) = self.seen(physics, self.t, self.st.x, self.st.xd);
            physics
                .support
                .saturate(physics.command(drive.reference(self.t), sx, sv))
        }
    }

    /// Advance by one output sample (several RK4 steps), updating P1 once per step.
    fn sample_step(&mut self, physics: &Physics<'_>, drive: &Drive<'_>, rng: &mut ChaCha8Rng) {
        for _ in 0..self.sub {
            if physics.effects.delay_s > 0.0 {
                self.history.push_back((self.t, self.st.x, self.st.xd));
                while self
                    .history
                    .front()
                    .is_some_and(|h| h.0 < self.t - physics.effects.delay_s - 2.0 * self.h)
                {
                    self.history.pop_front();
                }
            }
            let (h, t, s) = (self.h, self.t, self.st);
            let add = |s: St, k: (f64, f64, f64), f: f64| St {
                x: s.x + f * k.0,
                xd: s.xd + f * k.1,
                zmp: s.zmp + f * k.2,
            };
            let k1 = self.deriv(physics, drive, t, s);
            let k2 = self.deriv(physics, drive, t + 0.5 * h, add(s, k1, 0.5 * h));
            let k3 = self.deriv(physics, drive, t + 0.5 * h, add(s, k2, 0.5 * h));
            let k4 = self.deriv(physics, drive, t + h, add(s, k3, h));
            self.st = St {
                x: s.x + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                xd: s.xd + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
                zmp: s.zmp + h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2),
            };
            self.t += h;
            let sd = physics.effects.ou_sd_m_s2;
            if sd > 0.0 {
                let tau = physics.effects.ou_tau_s.max(1e-3);
                let a = (-h / tau).exp();
                let n: f64 = Normal::new(0.0, 1.0).map(|d| d.sample(rng)).unwrap_or(0.0);
                self.abar = self.abar * a + sd * (1.0 - a * a).sqrt() * n;
            }
        }
    }
}

fn run(
    physics: &Physics<'_>,
    drive: &mut Drive<'_>,
    start_x: f64,
    settings: &SimSettings,
    rng: &mut ChaCha8Rng,
) -> Result<TrialTruth, ProtocolError> {
    let plan = *drive.plan;
    let dt = 1.0 / settings.rate_hz;
    let mut core = Integrator::new(physics, start_x, settings);
    let w = physics.subject.omega;
    let centre = physics.subject.centre_m;
    let edge_side = centre + drive.edge(plan.side);
    let mut out = TrialTruth {
        plan: Some(plan),
        dt_s: dt,
        ..TrialTruth::default()
    };
    let mut release = match plan.motion {
        Motion::A => Some(A_STEP_S),
        Motion::D | Motion::E => Some(drive.push_start_s + plan.push_s),
        Motion::Push | Motion::Quiet => Some(0.0),
        Motion::C => None,
    };
    let fixed_len = match plan.motion {
        Motion::Push => Some(8.0),
        Motion::Quiet => Some(30.0),
        _ => None,
    };
    let max_s = 60.0;
    let mut prev_mode: Option<Mode> = None;
    let mut k = 0usize;
    loop {
        let t = k as f64 * dt;
        let (x, xd) = (core.st.x, core.st.xd);
        let zmp = core.zmp_now(physics, drive);
        let m = physics.subject.mass_kg;
        let assist = drive.assist(t);
        let push = drive.push(t);
        let e = (assist + push) / m + core.abar;
        let xdd = physics.accel(x, xd, zmp, e);
        let (z, zd, zdd) = physics.height(x, xd, xdd);
        let (sx, sv) = core.seen(physics, t, x, xd);
        let mode = physics.mode_of(physics.command(drive.reference(t), sx, sv));
        out.x_m.push(x);
        out.xd_m_s.push(xd);
        out.xdd_m_s2.push(xdd);
        out.z_m.push(z);
        out.zd_m_s.push(zd);
        out.zdd_m_s2.push(zdd);
        out.zmp_m.push(zmp);
        out.assist_n.push(assist);
        out.push_n.push(push);
        out.accel_offset_m_s2.push(core.abar);
        out.modes.push(mode);
        if let (Some(p), Some(r)) = (prev_mode, release) {
            if p != mode && t > r {
                out.switches.push((t, p, mode));
            }
        }
        prev_mode = Some(mode);
        // (c): return the reference once the capture point is past the edge by the overshoot.
        if plan.motion == Motion::C && drive.c_return_s.is_none() && t >= C_REF_START_S {
            let xi = x + xd / w;
            if plan.side * (xi - edge_side) >= plan.target {
                drive.c_return_s = Some(t + dt);
                release = Some(t + dt);
            }
        }
        let caught = (x - centre).abs() >= CATCH_M && release.is_some_and(|r| t > r);
        let done = match (fixed_len, release) {
            (Some(len), _) => t >= len,
            (None, Some(r)) => t >= r + AFTER_RELEASE_S,
            (None, None) => false,
        };
        if caught {
            out.fell = true;
        }
        if caught || done || t >= max_s {
            break;
        }
        core.sample_step(physics, drive, rng);
        k += 1;
    }
    out.release_s = release.unwrap_or(0.0);
    Ok(out)
}

/// Draw the plan of one trial.
pub fn draw_plan(
    subject: &Subject,
    effects: &Effects,
    motion: Motion,
    side: f64,
    rng: &mut ChaCha8Rng,
) -> TrialPlan {
    let offset = if effects.reference_sd_m > 0.0 {
        Normal::new(0.0, effects.reference_sd_m)
            .map(|d| d.sample(rng))
            .unwrap_or(0.0)
    } else {
        0.0
    };
    let reference_m = subject.centre_m + offset;
    let (magnitude, target, push_s) = match motion {
        Motion::A => (rng.random_range(0.3..0.8), 0.0, 0.0),
        Motion::C => (
            rng.random_range(0.6..1.0),
            rng.random_range(0.01..0.04),
            0.0,
        ),
        Motion::D => (
            rng.random_range(0.04..0.10),
            rng.random_range(0.2..0.7),
            rng.random_range(0.35..0.6),
        ),
        Motion::E => (
            rng.random_range(0.04..0.10),
            rng.random_range(0.01..0.04),
            rng.random_range(0.35..0.6),
        ),
        Motion::Push => (
            rng.random_range(0.3..0.6) * subject.mass_kg,
            rng.random_range(0.1..0.2),
            0.0,
        ),
        Motion::Quiet => (0.0, 0.0, 0.0),
    };
    TrialPlan {
        motion,
        side,
        reference_m,
        magnitude,
        target,
        push_s,
    }
}

/// One simulated trial of a session.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionTrial {
    /// 1-based number within its motion type and side.
    pub index: usize,
    /// The truth.
    pub truth: TrialTruth,
}

/// Simulate `per_type` trials of each of (a), (c), (d), (e) on both sides (`per_type / 2` per side,
/// rounded up), in a fixed order, reproducible from `seed`.
pub fn simulate_paper_session(
    subject: &Subject,
    effects: &Effects,
    per_type: usize,
    settings: &SimSettings,
    seed: u64,
) -> Result<Vec<SessionTrial>, ProtocolError> {
    simulate_session(
        subject,
        effects,
        &[Motion::A, Motion::C, Motion::D, Motion::E],
        per_type,
        settings,
        seed,
    )
}

/// Simulate `per_type` trials of each motion, alternating sides, reproducible from `seed`.
pub fn simulate_session(
    subject: &Subject,
    effects: &Effects,
    motions: &[Motion],
    per_type: usize,
    settings: &SimSettings,
    seed: u64,
) -> Result<Vec<SessionTrial>, ProtocolError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for &motion in motions {
        for i in 0..per_type {
            let side = if i % 2 == 0 { 1.0 } else { -1.0 };
            let plan = draw_plan(subject, effects, motion, side, &mut rng);
            let truth = simulate_trial(subject, effects, &plan, settings, &mut rng)?;
            out.push(SessionTrial {
                index: i + 1,
                truth,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::region::StableRegion;

    #[test]
    fn paper_session_types_converge_or_fall_as_the_region_predicts() {
        for subject in [Subject::table_ii(), Subject::table_iii()] {
            let trials = simulate_paper_session(
                &subject,
                &Effects::default(),
                8,
                &SimSettings::default(),
                7,
            )
            .unwrap();
            assert_eq!(trials.len(), 32);
            for tr in &trials {
                let t = &tr.truth;
                let plan = t.plan.unwrap();
                let r = t.release_index();
                let cl = subject.closed_loop(plan.reference_m).unwrap();
                let region = StableRegion::with_default_box(&cl).unwrap();
                let at_release = region.contains([t.x_m[r], t.xd_m_s[r]]);
                assert_eq!(t.fell, !plan.motion.converges(), "{plan:?}");
                assert_eq!(at_release, plan.motion.converges(), "{plan:?} at release");
                let last = t.len() - 1;
                if !t.fell {
                    assert!(
                        (t.x_m[last] - plan.reference_m).abs() < 0.01,
                        "{plan:?} ends at {}",
                        t.x_m[last]
                    );
                }
            }
        }
    }

    #[test]
    fn pushes_hit_their_capture_point_targets() {
        let subject = Subject::table_ii();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for motion in [Motion::D, Motion::E] {
            for side in [1.0, -1.0] {
                let plan = draw_plan(&subject, &Effects::default(), motion, side, &mut rng);
                let t = simulate_trial(
                    &subject,
                    &Effects::default(),
                    &plan,
                    &SimSettings::default(),
                    &mut rng,
                )
                .unwrap();
                let r = t.release_index();
                let xi = t.x_m[r] + t.xd_m_s[r] / subject.omega;
                let target = match motion {
                    Motion::D => {
                        let opp = if side > 0.0 {
                            subject.zmp_min_m
                        } else {
                            subject.zmp_max_m
                        };
                        plan.target * opp
                    }
                    _ => {
                        (if side > 0.0 {
                            subject.zmp_max_m
                        } else {
                            subject.zmp_min_m
                        }) + side * plan.target
                    }
                };
                assert!(
                    (xi - target).abs() < 2e-3,
                    "{motion:?} side {side}: xi {xi} target {target}"
                );
                // The assist force is zero after the release and holds the lean before the push.
                assert!(t.assist_n[r + 1..].iter().all(|f| f.abs() < 1e-9));
                assert!(t.assist_n[0].abs() > 10.0);
            }
        }
    }

    #[test]
    fn height_effect_and_newton() {
        // With P2 the height follows z0 - kappa x^2 and the implicit acceleration satisfies the plant.
        let subject = Subject::table_ii();
        let eff = Effects {
            height_kappa_per_m: 0.5,
            ..Effects::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let plan = draw_plan(&subject, &eff, Motion::D, 1.0, &mut rng);
        let t = simulate_trial(&subject, &eff, &plan, &SimSettings::default(), &mut rng).unwrap();
        let z0 = subject.com_height_m();
        for i in (0..t.len()).step_by(97) {
            let x = t.x_m[i];
            assert!((t.z_m[i] - (z0 - 0.5 * x * x)).abs() < 1e-12);
            let w2 = (t.zdd_m_s2[i] + GRAVITY_M_S2) / t.z_m[i];
            let rhs = w2 * (x - t.zmp_m[i]) + (t.assist_n[i] + t.push_n[i]) / subject.mass_kg;
            assert!((t.xdd_m_s2[i] - rhs).abs() < 1e-9, "sample {i}");
        }
    }

    #[test]
    fn sessions_are_deterministic() {
        let s = Subject::table_iii();
        let e = Effects {
            ou_sd_m_s2: 0.05,
            ou_tau_s: 0.5,
            reference_sd_m: 0.01,
            ..Effects::default()
        };
        let a = simulate_paper_session(&s, &e, 2, &SimSettings::default(), 42).unwrap();
        let b = simulate_paper_session(&s, &e, 2, &SimSettings::default(), 42).unwrap();
        assert_eq!(a, b);
        let c = simulate_paper_session(&s, &e, 2, &SimSettings::default(), 43).unwrap();
        assert_ne!(a, c);
    }
}
