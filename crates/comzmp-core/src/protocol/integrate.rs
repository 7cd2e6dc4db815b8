//! A trial's simulation: the drive of each motion type (references, the assist, pushes, the
//! catch), the plant with its effects, and the fixed-step integrator with delayed states.

use super::*;

/// What drives a trial over time: the reference and the external forces.
pub(super) struct Drive<'a> {
    plan: &'a TrialPlan,
    subject: &'a Subject,
    /// (c): time the reference returns (set while simulating).
    c_return_s: Option<f64>,
    /// (d)/(e): push start and the tuned push amplitude (N).
    push_start_s: f64,
    push_amplitude_n: f64,
    hold_n: f64,
}

pub(super) const C_REF_START_S: f64 = 0.5;
pub(super) const A_STEP_S: f64 = 1.0;
pub(super) const PUSH_START_S: f64 = 0.5;
pub(super) const AFTER_RELEASE_S: f64 = 4.0;
pub(super) const CATCH_M: f64 = 0.5;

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
pub(super) struct St {
    x: f64,
    xd: f64,
    zmp: f64,
}

pub(super) struct Physics<'a> {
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
pub(super) fn tune_push(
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
pub(super) fn run_until(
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

pub(super) struct Integrator {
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

pub(super) fn run(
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
