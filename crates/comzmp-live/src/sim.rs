//! A simulated subject in real time, for the `sim` source: the paper's closed loop
//! $\ddot x = \omega^2 (x - x_Z) + a$, $x_Z = \mathrm{sat}({}^d x + k_1 (x - {}^d x) + k_2 \dot x)$,
//! stepped exactly by [`comzmp_core::sim::Stepper`] one sample at a time, with
//!
//! - the reference ${}^d x$ the displayed target (the subject follows what the display shows, as in
//!   the paper's second experiment),
//! - $\omega^2 = g / z$ with the COM height $z$ following the displayed height reference by a
//!   first-order lag (1 s),
//! - $a$ a slow sway disturbance (Ornstein-Uhlenbeck, 0.02 m/s², 0.5 s) plus pushes: a lateral
//!   acceleration pulse of 0.2 s (the experimenter's key),
//! - a fall when the COM leaves the support by 10 cm: the spotter holds the subject for 1.5 s, who
//!   then stands again at the reference.
//!
//! The samples carry sensor noise (COM 1 mm, ZMP 2 mm, lateral force 2 N) like the offline
//! simulator's defaults. The feet's lateral force is $m(\omega^2 (x - x_Z) + a_{sway})$: the
//! plant's acceleration without the push, which the feet do not feel (as the offline simulator's
//! plates).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, eqs. (1)-(6) and section IV.

use crate::line::LiveSample;
use comzmp_core::model::{ClosedLoop, GRAVITY_M_S2, Mode, State};
use comzmp_core::protocol::Subject;
use comzmp_core::sim::Stepper;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// What happened at a simulated sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimEvent {
    /// A push or a reference change released the subject: a valid start (time s).
    ValidStart(f64),
    /// The COM left the support: the subject fell and is held (time s).
    Fell(f64),
    /// The subject stands again at the reference (time s).
    StandsAgain(f64),
}

/// Duration of a push pulse (s).
pub const PUSH_DURATION_S: f64 = 0.2;
/// Height-tracking time constant (s).
const HEIGHT_LAG_S: f64 = 1.0;
/// Sway disturbance: SD (m/s²) and correlation time (s).
const SWAY_SD_M_S2: f64 = 0.02;
const SWAY_TAU_S: f64 = 0.5;
/// Sensor noise SDs (m).
const COM_NOISE_M: f64 = 0.001;
const ZMP_NOISE_M: f64 = 0.002;
/// Sensor noise SD of the feet's lateral force (N), the offline simulator's force noise.
const FORCE_NOISE_N: f64 = 2.0;
/// How far beyond the support the COM goes before the subject counts as fallen (m).
const FALL_MARGIN_M: f64 = 0.10;
/// How long the spotter holds a fallen subject (s).
const HOLD_S: f64 = 1.5;

/// The simulated subject.
#[derive(Debug, Clone)]
pub struct LiveSim {
    subject: Subject,
    rng: ChaCha8Rng,
    dt_s: f64,
    t_s: f64,
    state: State,
    mode: Mode,
    reference_m: f64,
    z_m: f64,
    z_reference_m: f64,
    sway_m_s2: f64,
    push: Option<(f64, f64)>,
    held_until_s: Option<f64>,
}

impl LiveSim {
    /// A subject with the given controller at `rate_hz`, standing still at its stance centre.
    pub fn new(subject: Subject, rate_hz: f64, seed: u64) -> Self {
        let z = subject.com_height_m();
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            dt_s: 1.0 / rate_hz.max(1.0),
            t_s: 0.0,
            state: State::new(subject.centre_m, 0.0),
            mode: Mode::S2,
            reference_m: subject.centre_m,
            z_m: z,
            z_reference_m: z,
            sway_m_s2: 0.0,
            push: None,
            held_until_s: None,
            subject,
        }
    }

    /// The subject simulated.
    pub fn subject(&self) -> &Subject {
        &self.subject
    }

    /// Sample period (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Time of the next sample (s).
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// The COM height the subject stands at when the height reference is not set (m).
    pub fn natural_height_m(&self) -> f64 {
        self.subject.com_height_m()
    }

    /// Set the displayed reference (m, lab lateral); the subject moves to it.
    pub fn set_reference(&mut self, x_m: f64) {
        if x_m.is_finite() {
            self.reference_m = x_m;
        }
    }

    /// Set the displayed COM-height reference (m); the subject's height follows it.
    pub fn set_height_reference(&mut self, z_m: f64) {
        if z_m.is_finite() && z_m > 0.3 {
            self.z_reference_m = z_m;
        }
    }

    /// Push the subject: a lateral acceleration pulse of `accel_m_s2` (sign = direction) for
    /// [`PUSH_DURATION_S`]. Ignored while held after a fall.
    pub fn push(&mut self, accel_m_s2: f64) {
        if self.held_until_s.is_none() && accel_m_s2.is_finite() {
            self.push = Some((self.t_s + PUSH_DURATION_S, accel_m_s2));
        }
    }

    fn closed_loop(&self, omega: f64, accel: f64) -> Option<ClosedLoop> {
        let s = Subject {
            omega,
            ..self.subject
        };
        s.closed_loop(self.reference_m)
            .ok()?
            .with_accel_offset(accel)
            .ok()
    }

    /// One sample: advance by the sample period and return what the sensors see.
    pub fn step(&mut self, events: &mut Vec<SimEvent>) -> LiveSample {
        let dt = self.dt_s;
        let t = self.t_s;
        let noise: [f64; 5] = std::array::from_fn(|_| StandardNormal.sample(&mut self.rng));
        // What the sensors see is the state at t, before the step.
        let x_t = self.state.x;
        // Height: first-order lag to its reference.
        let alpha = 1.0 - (-dt / HEIGHT_LAG_S).exp();
        self.z_m += alpha * (self.z_reference_m - self.z_m);
        let omega = (GRAVITY_M_S2 / self.z_m).sqrt();
        // Sway: exact OU step.
        let phi = (-dt / SWAY_TAU_S).exp();
        self.sway_m_s2 = phi * self.sway_m_s2 + SWAY_SD_M_S2 * (1.0 - phi * phi).sqrt() * noise[0];
        let push = match self.push {
            Some((end, a)) if t < end => a,
            Some(_) => {
                self.push = None;
                events.push(SimEvent::ValidStart(t));
                0.0
            }
            None => 0.0,
        };
        let sup_lo = self.subject.centre_m + self.subject.zmp_min_m;
        let sup_hi = self.subject.centre_m + self.subject.zmp_max_m;
        let zmp;
        // The feet's lateral ground reaction over the mass: the plant's acceleration without the
        // push (the feet do not feel the experimenter's hand); held, the spotter's hand balances it.
        let mut feet_accel = 0.0;
        if let Some(until) = self.held_until_s {
            // Held by the spotter: the COM stays where it fell; the ZMP under it.
            zmp = self.state.x.clamp(sup_lo, sup_hi);
            feet_accel = omega * omega * (x_t - zmp);
            self.state.xd = 0.0;
            if t >= until {
                self.held_until_s = None;
                self.state = State::new(self.reference_m, 0.0);
                self.mode = Mode::S2;
                events.push(SimEvent::StandsAgain(t));
            }
        } else if let Some(cl) = self.closed_loop(omega, self.sway_m_s2 + push) {
            zmp = cl.controller.zmp(self.state);
            feet_accel = omega * omega * (x_t - zmp) + self.sway_m_s2;
            let stepper = Stepper::new(&cl);
            let (s, m) = stepper.advance(self.state, cl.mode(self.state), dt, &mut |_| {});
            self.state = s;
            self.mode = m;
            if s.x < sup_lo - FALL_MARGIN_M || s.x > sup_hi + FALL_MARGIN_M {
                self.held_until_s = Some(t + HOLD_S);
                self.push = None;
                events.push(SimEvent::Fell(t));
            }
        } else {
            zmp = self.state.x;
        }
        self.t_s += dt;
        let m = self.subject.mass_kg;
        LiveSample {
            t_s: t,
            x_m: x_t + COM_NOISE_M * noise[1],
            z_m: Some(self.z_m + COM_NOISE_M * noise[2]),
            zmp_m: Some(zmp + ZMP_NOISE_M * noise[3]),
            fz_n: Some(m * GRAVITY_M_S2),
            fx_n: Some(m * feet_accel + FORCE_NOISE_N * noise[4]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(sim: &mut LiveSim, seconds: f64, events: &mut Vec<SimEvent>) -> Vec<LiveSample> {
        let n = (seconds / sim.dt_s).round() as usize;
        (0..n).map(|_| sim.step(events)).collect()
    }

    #[test]
    fn the_subject_moves_to_a_new_reference_and_holds_it() {
        let mut sim = LiveSim::new(Subject::table_iii(), 200.0, 1);
        let mut ev = Vec::new();
        run(&mut sim, 2.0, &mut ev);
        sim.set_reference(0.05);
        let s = run(&mut sim, 6.0, &mut ev);
        let tail: Vec<f64> = s[s.len() - 200..].iter().map(|s| s.x_m).collect();
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!((mean - 0.05).abs() < 0.01, "mean {mean}");
        assert!(ev.is_empty(), "{ev:?}");
    }

    #[test]
    fn a_small_push_is_recovered_and_a_large_one_falls_then_stands_again() {
        let mut sim = LiveSim::new(Subject::table_iii(), 200.0, 2);
        let mut ev = Vec::new();
        sim.push(1.0);
        let s = run(&mut sim, 5.0, &mut ev);
        assert!(
            matches!(ev.as_slice(), [SimEvent::ValidStart(t)] if (t - PUSH_DURATION_S).abs() < 0.01),
            "{ev:?}"
        );
        let peak = s.iter().map(|s| s.x_m).fold(0.0f64, f64::max);
        assert!(peak > 0.01, "peak {peak}");
        assert!(s.last().unwrap().x_m.abs() < 0.01);
        ev.clear();
        sim.push(8.0);
        run(&mut sim, 5.0, &mut ev);
        assert!(ev.iter().any(|e| matches!(e, SimEvent::Fell(_))), "{ev:?}");
        assert!(
            ev.iter().any(|e| matches!(e, SimEvent::StandsAgain(_))),
            "{ev:?}"
        );
    }

    #[test]
    fn the_height_follows_its_reference_and_changes_omega_squared() {
        let mut sim = LiveSim::new(Subject::table_iii(), 200.0, 3);
        let mut ev = Vec::new();
        sim.set_height_reference(0.9);
        let s = run(&mut sim, 6.0, &mut ev);
        let z = s.last().unwrap().z_m.unwrap();
        assert!((z - 0.9).abs() < 0.01, "z {z}");
    }
}

#[cfg(test)]
mod estimate_tests {
    use super::*;
    use crate::hub::{Hub, HubConfig};
    use std::time::Instant;

    /// The live path end to end without the server: the simulated subject pushed to both sides,
    /// each push a trial from its release (as the `sim` source runs them), through the causal
    /// filter into the recursive estimate.
    /// The subject (seed `seed`) pushed `pushes` times to alternate sides, 4 s apart, through a
    /// hub as the `sim` source runs it: each push a trial from its release.
    fn pushed(subj: Subject, seed: u64, pushes: usize) -> Hub {
        let mut hub = Hub::new(HubConfig {
            can_push: true,
            mass_kg: subj.mass_kg,
            auto_trial_s: Some(3.5),
            ..HubConfig::new("sim")
        });
        let mut sim = LiveSim::new(subj, 200.0, seed);
        let mut ev = Vec::new();
        let now = Instant::now();
        for k in 0..pushes {
            sim.push(if k % 2 == 0 { 1.5 } else { -1.5 });
            for _ in 0..800 {
                let s = sim.step(&mut ev);
                hub.push_sample(s, now);
                for e in ev.drain(..) {
                    if let SimEvent::ValidStart(t) = e {
                        hub.stop_trial();
                        hub.mark_valid_start(t);
                    }
                }
            }
        }
        hub
    }

    #[test]
    fn pushes_through_the_hub_make_the_estimate_converge_to_the_subject() {
        let subj = Subject::table_iii();
        let hub = pushed(subj, 5, 40);
        let e = hub.latest().unwrap().estimate;
        eprintln!("{e:?}");
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        let c = e.controller;
        assert!(rel(c.omega, subj.omega) < 0.05, "{e:?}");
        assert!(rel(c.k1, subj.gains.k1) < 0.05, "{e:?}");
        assert!(rel(c.k2, subj.gains.k2) < 0.10, "{e:?}");
        assert!(c.reference_m.abs() < 0.005, "{e:?}");
        assert_eq!(hub.trial().number, 40);
        assert!(e.omega_physical);
        // These pushes never saturate the ZMP: the counts say so (the limits are not seen).
        assert_eq!(e.samples_per_mode, [0, e.linear_samples, 0], "{e:?}");
    }

    #[test]
    fn five_pushes_give_omega_within_3_percent_from_the_feet_force() {
        let subj = Subject::table_iii();
        let e = pushed(subj, 9, 5).latest().unwrap().estimate;
        let rel = (e.controller.omega - subj.omega).abs() / subj.omega;
        eprintln!(
            "omega {} against {} ({:.2} %)",
            e.controller.omega,
            subj.omega,
            100.0 * rel
        );
        assert!(
            e.omega_physical && rel < 0.03,
            "{e:?} against {}",
            subj.omega
        );
    }
}
