//! Exact piecewise stepper of the closed loop, switching instants, and certified outcomes.
//!
//! Within a mode the flow is exact ([`crate::flow`]). The stepper advances in sub-steps no longer than
//! a tenth of the fastest time constant; when the partition of the end state differs from the current
//! mode it bisects the switching function $\tilde x_Z(t) - x_{Z\max}$ (or $x_{Z\min}$) to machine
//! precision, records the switch, and continues in the mode across the line. The vector field is
//! continuous, so a grazing double crossing inside one sub-step changes the orbit by less than the size
//! of the excursion. Time may run backward (negative `dt`), which stable-manifold tracing uses.
//!
//! [`certify`] decides what becomes of a state by simulation alone, with certificates: *fell* once the
//! capture point $\xi = x + \dot x/\omega$ leaves the strip $x_{Z\min} < \xi < x_{Z\max}$ (no admissible
//! ZMP brings it back, since $\dot\xi = \omega(\xi - x_Z)$); *converged* once the state enters a
//! Lyapunov ellipse of S2 that lies wholly inside S2; otherwise *undecided* at the time-out (states on a
//! saddle's stable manifold linger there forever).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section II, eqs. (5)-(7).

use crate::model::{ClosedLoop, Mode, ModeDynamics, State};

/// One mode switch found by the stepper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Switch {
    /// Time of the switch (s), on the caller's clock.
    pub time_s: f64,
    /// Mode before.
    pub from: Mode,
    /// Mode after.
    pub to: Mode,
    /// State at the switch (on the switching line).
    pub state: State,
}

/// The exact piecewise stepper of one closed loop (precomputes the three mode dynamics).
#[derive(Debug, Clone)]
pub struct Stepper {
    cl: ClosedLoop,
    dynamics: [ModeDynamics; 3],
    max_substep_s: f64,
}

fn index(mode: Mode) -> usize {
    match mode {
        Mode::S1 => 0,
        Mode::S2 => 1,
        Mode::S3 => 2,
    }
}

impl Stepper {
    /// A stepper for a closed loop.
    pub fn new(cl: &ClosedLoop) -> Self {
        let dynamics = [
            cl.mode_dynamics(Mode::S1),
            cl.mode_dynamics(Mode::S2),
            cl.mode_dynamics(Mode::S3),
        ];
        let p = cl.poles();
        let fastest = cl.omega() * 1.0f64.max(p.q1.norm()).max(p.q2.norm());
        Self {
            cl: *cl,
            dynamics,
            max_substep_s: 0.1 / fastest,
        }
    }

    /// The closed loop stepped.
    pub fn closed_loop(&self) -> &ClosedLoop {
        &self.cl
    }

    /// The dynamics of one mode.
    pub fn dynamics(&self, mode: Mode) -> &ModeDynamics {
        &self.dynamics[index(mode)]
    }

    /// Longest internal sub-step (s).
    pub fn max_substep_s(&self) -> f64 {
        self.max_substep_s
    }

    /// Advance `state`, currently in `mode`, by `dt_s` (either sign). Switches are passed to
    /// `on_switch` with times relative to the start of this call. Returns the end state and mode.
    pub fn advance(
        &self,
        mut state: State,
        mut mode: Mode,
        dt_s: f64,
        on_switch: &mut dyn FnMut(Switch),
    ) -> (State, Mode) {
        let sign = if dt_s < 0.0 { -1.0 } else { 1.0 };
        let mut done = 0.0f64; // |time| advanced so far
        let total = dt_s.abs();
        let sup = self.cl.support();
        let mut guard = 0usize;
        while done < total {
            guard += 1;
            if guard > 10_000_000 {
                break; // unreachable in practice: every pass advances time or switches
            }
            let h = (total - done).min(self.max_substep_s);
            let dynamics = &self.dynamics[index(mode)];
            let end = dynamics.flow(state, sign * h);
            let end_mode = self.cl.mode(end);
            if end_mode == mode {
                state = end;
                done += h;
                continue;
            }
            // Which line is crossed first: leaving S1 or S3 crosses its own edge; leaving S2 the edge
            // on the side of the end mode.
            let (line, next) = match (mode, end_mode) {
                (Mode::S1, _) => (sup.zmp_max(), Mode::S2),
                (Mode::S3, _) => (sup.zmp_min(), Mode::S2),
                (Mode::S2, Mode::S1) => (sup.zmp_max(), Mode::S1),
                (Mode::S2, _) => (sup.zmp_min(), Mode::S3),
            };
            let f0 = self.cl.controller.command(state) - line;
            let mut lo = 0.0f64;
            let mut hi = h;
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let f = self.cl.controller.command(dynamics.flow(state, sign * mid)) - line;
                // Same side as the start (including exactly on the line when we start there).
                let same_side = if f0 == 0.0 {
                    // Started on the line: "same side" means still inside the current mode.
                    self.cl.mode(dynamics.flow(state, sign * mid)) == mode
                } else {
                    f.signum() == f0.signum() && f != 0.0
                };
                if same_side {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let at = dynamics.flow(state, sign * hi);
            done += hi;
            on_switch(Switch {
                time_s: sign * done,
                from: mode,
                to: next,
                state: at,
            });
            state = at;
            mode = next;
        }
        (state, mode)
    }
}

/// A simulated trajectory sampled at a fixed rate, with the exact switches.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Sample times (s), starting at 0.
    pub time_s: Vec<f64>,
    /// States at the sample times.
    pub states: Vec<State>,
    /// Mode at each sample time (the mode the stepper is in).
    pub modes: Vec<Mode>,
    /// Every switch with its exact time.
    pub switches: Vec<Switch>,
}

/// Simulate from `state0` for `duration_s`, sampling every `dt_s` (> 0).
/// The output has `floor(duration_s / dt_s) + 1` samples at `t = i dt_s`.
pub fn simulate(cl: &ClosedLoop, state0: State, duration_s: f64, dt_s: f64) -> Trajectory {
    let stepper = Stepper::new(cl);
    let n = if dt_s > 0.0 && duration_s >= 0.0 {
        (duration_s / dt_s + 1e-9).floor() as usize
    } else {
        0
    };
    let mut traj = Trajectory {
        time_s: Vec::with_capacity(n + 1),
        states: Vec::with_capacity(n + 1),
        modes: Vec::with_capacity(n + 1),
        switches: Vec::new(),
    };
    let mut state = state0;
    let mut mode = cl.mode(state0);
    traj.time_s.push(0.0);
    traj.states.push(state);
    traj.modes.push(mode);
    for i in 0..n {
        let t0 = i as f64 * dt_s;
        let mut sw = Vec::new();
        let (s, m) = stepper.advance(state, mode, dt_s, &mut |s| sw.push(s));
        for mut s in sw {
            s.time_s += t0;
            traj.switches.push(s);
        }
        state = s;
        mode = m;
        traj.time_s.push((i + 1) as f64 * dt_s);
        traj.states.push(state);
        traj.modes.push(mode);
    }
    traj
}

/// What becomes of a state, decided by simulation with certificates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Entered the certified Lyapunov ellipse of S2 around the reference at this time (s).
    Converged {
        /// Time of entry (s).
        time_s: f64,
    },
    /// The capture point left the strip at this time (s): a certain fall.
    Fell {
        /// Time the capture point left the strip (s).
        time_s: f64,
        /// True when it left beyond `zmp_max`, false beyond `zmp_min`.
        over_max: bool,
    },
    /// Neither within the time-out (a state on or very near a saddle's stable manifold, or a
    /// controller with no asymptotic convergence).
    Undecided,
}

/// A sublevel set $y^\top P y \le c$ of a Lyapunov function of S2 ($y = (x - {}^d x, \dot x)$) that lies
/// wholly inside S2, so that every state in it converges to the reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergenceCertificate {
    p11: f64,
    p12: f64,
    p22: f64,
    level: f64,
    reference: f64,
}

impl ConvergenceCertificate {
    /// The certificate of a closed loop, or `None` when the reference is not an asymptotically stable
    /// equilibrium of S2 (`k1 <= 1`, `k2 <= 0`, or the reference not strictly inside the support).
    pub fn new(cl: &ClosedLoop) -> Option<Self> {
        let d = cl.mode_dynamics(Mode::S2);
        let (a0, a1) = (d.a0, d.a1);
        if !(a0 > 0.0 && a1 > 0.0) || cl.accel_offset != 0.0 {
            return None;
        }
        let sup = cl.support();
        let r = cl.reference();
        if !sup.contains_strictly(r) {
            return None;
        }
        // Solve A^T P + P A = -I for A = [[0, 1], [-a0, -a1]].
        let p12 = 1.0 / (2.0 * a0);
        let p22 = (1.0 + a0) / (2.0 * a0 * a1);
        let p11 = a1 / (2.0 * a0) + (1.0 + a0) / (2.0 * a1);
        let det = p11 * p22 - p12 * p12;
        // max of k . y over y^T P y <= c is sqrt(c k^T P^-1 k).
        let g = cl.gains();
        let (k1, k2) = (g.k1, g.k2);
        let kpk = (p22 * k1 * k1 - 2.0 * p12 * k1 * k2 + p11 * k2 * k2) / det;
        let margin = (sup.zmp_max() - r).min(r - sup.zmp_min());
        let level = 0.81 * margin * margin / kpk;
        Some(Self {
            p11,
            p12,
            p22,
            level,
            reference: r,
        })
    }
    /// True when the state lies inside the certified ellipse.
    #[inline]
    pub fn contains(&self, s: State) -> bool {
        let y = s.x - self.reference;
        let v = s.xd;
        self.p11 * y * y + 2.0 * self.p12 * y * v + self.p22 * v * v <= self.level
    }
}

/// Decide by simulation what becomes of `state0`, with a time-out of `timeout_s`.
/// Requires `accel_offset == 0` for the fall certificate as stated (the strip shifts by
/// $\bar a/\omega^2$ otherwise, which is taken into account).
pub fn certify(cl: &ClosedLoop, state0: State, timeout_s: f64) -> Outcome {
    let stepper = Stepper::new(cl);
    let cert = ConvergenceCertificate::new(cl);
    certify_with(&stepper, cert.as_ref(), state0, timeout_s)
}

/// [`certify`] with a prepared stepper and certificate (for many states of one closed loop).
pub fn certify_with(
    stepper: &Stepper,
    cert: Option<&ConvergenceCertificate>,
    state0: State,
    timeout_s: f64,
) -> Outcome {
    let cl = stepper.closed_loop();
    let w = cl.omega();
    let shift = cl.accel_offset / (w * w);
    let (lo, hi) = (
        cl.support().zmp_min() + shift,
        cl.support().zmp_max() + shift,
    );
    let dt = 0.5 * stepper.max_substep_s();
    let mut state = state0;
    let mut mode = cl.mode(state);
    let mut t = 0.0;
    loop {
        let xi = state.x + state.xd / w;
        if xi > hi {
            return Outcome::Fell {
                time_s: t,
                over_max: true,
            };
        }
        if xi < lo {
            return Outcome::Fell {
                time_s: t,
                over_max: false,
            };
        }
        if let Some(c) = cert {
            if c.contains(state) {
                return Outcome::Converged { time_s: t };
            }
        }
        if t >= timeout_s {
            return Outcome::Undecided;
        }
        let (s, m) = stepper.advance(state, mode, dt, &mut |_| {});
        state = s;
        mode = m;
        t += dt;
    }
}

/// A time-out long enough for [`certify`] to decide every state not within about `1e-12` of a stable
/// manifold: 30 e-folds of the slowest S2 eigenvalue (decaying or growing) plus 30 of the saddles,
/// at most `2000 / omega`.
pub fn default_timeout_s(cl: &ClosedLoop) -> f64 {
    let w = cl.omega();
    let p = cl.poles();
    // The S2 eigenvalues are -omega q: their rates are omega |Re q|.
    let slowest = w * p.q1.re.abs().min(p.q2.re.abs());
    let s2 = if slowest > 0.0 {
        30.0 / slowest
    } else {
        f64::INFINITY
    };
    (s2 + 30.0 / w).min(2000.0 / w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Gains, PoleFactors};
    use approx::assert_relative_eq;

    fn fig2(q1: f64, q2: f64) -> ClosedLoop {
        let w = 9.8f64.sqrt();
        let g = PoleFactors::real(q1, q2).to_gains(w);
        ClosedLoop::from_parts(w, -0.1, 0.1, g, 0.0).unwrap()
    }

    #[test]
    fn switching_instant_matches_the_saddle_closed_form() {
        // Start in S1 at rest beyond the edge... with k1 = 2 the command at x = 0.07 is 0.14 > 0.1:
        // S1, x'' = w^2 (x - 0.1) < 0 pulls x down: cosh solution until command = 0.1, i.e. x = 0.05 +
        // ... compute the switch time from the closed form and compare.
        let w = 3.0;
        let cl = ClosedLoop::from_parts(w, -0.1, 0.1, Gains { k1: 2.0, k2: 0.0 }, 0.0).unwrap();
        let traj = simulate(&cl, State::new(0.07, 0.0), 1.0, 0.01);
        let sw = traj.switches.first().copied().unwrap();
        assert_eq!((sw.from, sw.to), (Mode::S1, Mode::S2));
        // x(t) = 0.1 - 0.03 cosh(w t); command = 2 x = 0.1 at x = 0.05: cosh(w t) = 5/3.
        let t_exact = (5.0f64 / 3.0).acosh() / w;
        assert_relative_eq!(sw.time_s, t_exact, epsilon = 1e-12);
        assert_relative_eq!(sw.state.x, 0.05, epsilon = 1e-12);
    }

    #[test]
    fn linear_mode_converges_and_saturation_falls() {
        let cl = fig2(0.5, 1.0);
        assert!(matches!(
            certify(&cl, State::new(0.03, 0.0), 60.0),
            Outcome::Converged { .. }
        ));
        // Capture point outside the strip: falls at once.
        assert!(matches!(
            certify(&cl, State::new(0.05, 0.3), 60.0),
            Outcome::Fell { over_max: true, .. }
        ));
    }

    #[test]
    fn backward_then_forward_returns() {
        let cl = fig2(0.2, 2.0);
        let st = Stepper::new(&cl);
        let s0 = State::new(0.08, -0.1);
        let m0 = cl.mode(s0);
        let (s1, m1) = st.advance(s0, m0, -0.8, &mut |_| {});
        let (s2, _) = st.advance(s1, m1, 0.8, &mut |_| {});
        assert_relative_eq!(s2.x, s0.x, epsilon = 1e-9);
        assert_relative_eq!(s2.xd, s0.xd, epsilon = 1e-9);
    }

    #[test]
    fn certificate_ellipse_is_inside_s2() {
        let cl = fig2(0.2, 0.6);
        let c = ConvergenceCertificate::new(&cl).unwrap();
        for i in 0..3600 {
            let a = i as f64 * std::f64::consts::TAU / 3600.0;
            for r in [0.01, 0.05, 0.1, 0.2, 0.5] {
                let s = State::new(r * a.cos(), r * a.sin());
                if c.contains(s) {
                    assert_eq!(cl.mode(s), Mode::S2);
                }
            }
        }
    }
}
