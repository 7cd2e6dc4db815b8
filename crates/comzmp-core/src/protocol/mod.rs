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

use crate::model::{ClosedLoop, ControllerParams, GRAVITY_M_S2, Gains, Mode, ModelError, Support};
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
    /// Lower support edge relative to the stance centre (m, negative; [`Subject::controller`] gives
    /// the lab limits).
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
    /// The subject's controller in the lab frame (the limits about the stance centre) with the
    /// reference at `reference_m` (lab).
    pub fn controller(&self, reference_m: f64) -> ControllerParams {
        ControllerParams {
            omega: self.omega,
            zmp_min_m: self.centre_m + self.zmp_min_m,
            zmp_max_m: self.centre_m + self.zmp_max_m,
            k1: self.gains.k1,
            k2: self.gains.k2,
            reference_m,
        }
    }
    /// The model closed loop with the reference at `reference_m` (lab).
    pub fn closed_loop(&self, reference_m: f64) -> Result<ClosedLoop, ModelError> {
        self.controller(reference_m).closed_loop()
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

mod integrate;
pub use integrate::*;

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
