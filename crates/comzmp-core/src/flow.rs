//! Exact flows of the per-mode affine dynamics $\ddot x = -a_0 (x - e) - a_1 \dot x + b$.
//!
//! With $y = x - e$, $\mu = -a_1/2$ and $d = \mu^2 - a_0$, the impulse response
//! $g(t) = e^{\mu t} S(t)$ with $S(t) = \sinh(\sqrt d\, t)/\sqrt d$ ($d > 0$),
//! $\sin(\sqrt{-d}\, t)/\sqrt{-d}$ ($d < 0$) or $t$ ($d = 0$) solves $g'' + a_1 g' + a_0 g = 0$,
//! $g(0) = 0$, $g'(0) = 1$. Then
//! $$y(t) = y_0 (g' + a_1 g) + v_0 g + b\,G, \qquad v(t) = -a_0 y_0 g + v_0 g' + b\,g,$$
//! with $G(t) = \int_0^t g$. This covers every mode of the saturated controller (saddles in S1/S3,
//! nodes, repeated poles and foci in S2) with one closed form, valid for negative $t$ too (backward
//! tracing of stable manifolds). Written by hand because it is a few lines, exact, and no ODE crate
//! gives closed-form flows; a generic solver would add error and cost for nothing.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section II, eq. (7) (the closed-loop modes).

use crate::model::{ModeDynamics, State};

/// $S(t)$ and $C(t)$ ($\sinh/\cosh$-like functions of $d$) with a series near $d t^2 = 0$.
#[inline]
fn s_and_c(d: f64, t: f64) -> (f64, f64) {
    let u = d * t * t;
    if u.abs() < 1e-6 {
        // S = t (1 + u/6 + u^2/120), C = 1 + u/2 + u^2/24: error below 1e-20 relative.
        (
            t * (1.0 + u / 6.0 * (1.0 + u / 20.0)),
            1.0 + u / 2.0 * (1.0 + u / 12.0),
        )
    } else if d > 0.0 {
        let r = d.sqrt();
        ((r * t).sinh() / r, (r * t).cosh())
    } else {
        let r = (-d).sqrt();
        ((r * t).sin() / r, (r * t).cos())
    }
}

/// Impulse response $g(t)$ and its derivative $g'(t)$.
#[inline]
fn g_and_gd(a0: f64, a1: f64, t: f64) -> (f64, f64) {
    let mu = -0.5 * a1;
    let d = mu * mu - a0;
    let (s, c) = s_and_c(d, t);
    let e = (mu * t).exp();
    (e * s, e * (mu * s + c))
}

/// $G(t) = \int_0^t g$ by its Taylor series (valid for small $|a_0| t^2$ and $|a_1 t| \le 1$).
fn g_integral_series(a0: f64, a1: f64, t: f64) -> f64 {
    // Taylor coefficients c_n = g^(n)(0): c0 = 0, c1 = 1, c_{n+2} = -a1 c_{n+1} - a0 c_n.
    let (mut c_prev, mut c_cur) = (0.0f64, 1.0f64);
    let mut term_pow = t * t / 2.0; // t^(n+1)/(n+1)! for n = 1
    let mut sum = c_cur * term_pow;
    for n in 1..60 {
        let c_next = -a1 * c_cur - a0 * c_prev;
        c_prev = c_cur;
        c_cur = c_next;
        term_pow *= t / (n as f64 + 2.0);
        let add = c_cur * term_pow;
        sum += add;
        if add.abs() <= 1e-18 * sum.abs() && n > 3 {
            break;
        }
    }
    sum
}

impl ModeDynamics {
    /// The state after time `t` (s, any sign) under these dynamics, exactly.
    pub fn flow(&self, s: State, t: f64) -> State {
        let y0 = s.x - self.centre;
        let v0 = s.xd;
        if self.b != 0.0 && (self.a0 * t * t).abs() < 1e-3 && (self.a1 * t).abs() > 1.0 {
            // G by series needs |a1 t| <= 1: the flow is a semigroup, so halve the step.
            let mid = self.flow(s, 0.5 * t);
            return self.flow(mid, 0.5 * t);
        }
        let (g, gd) = g_and_gd(self.a0, self.a1, t);
        let h = gd + self.a1 * g;
        let mut y = y0 * h + v0 * g;
        let mut v = -self.a0 * y0 * g + v0 * gd;
        if self.b != 0.0 {
            let big_g = if (self.a0 * t * t).abs() >= 1e-3 {
                (1.0 - h) / self.a0
            } else {
                g_integral_series(self.a0, self.a1, t)
            };
            y += self.b * big_g;
            v += self.b * g;
        }
        State::new(y + self.centre, v)
    }

    /// Acceleration of these dynamics at a state (m/s²).
    #[inline]
    pub fn acceleration(&self, s: State) -> f64 {
        -self.a0 * (s.x - self.centre) - self.a1 * s.xd + self.b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Reference by a fine classical RK4 integration.
    fn rk4(m: &ModeDynamics, s: State, t: f64) -> State {
        let n = 20_000;
        let h = t / n as f64;
        let f = |st: State| (st.xd, m.acceleration(st));
        let mut st = s;
        for _ in 0..n {
            let k1 = f(st);
            let k2 = f(State::new(st.x + 0.5 * h * k1.0, st.xd + 0.5 * h * k1.1));
            let k3 = f(State::new(st.x + 0.5 * h * k2.0, st.xd + 0.5 * h * k2.1));
            let k4 = f(State::new(st.x + h * k3.0, st.xd + h * k3.1));
            st = State::new(
                st.x + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                st.xd + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
            );
        }
        st
    }

    #[test]
    fn saddle_matches_cosh_sinh_closed_form() {
        // x'' = w^2 (x - z): x - z = u0 cosh(wt) + v0/w sinh(wt).
        let w = 3.0f64;
        let m = ModeDynamics {
            a0: -w * w,
            a1: 0.0,
            centre: 0.1,
            b: 0.0,
        };
        let s0 = State::new(0.05, 0.2);
        for t in [-0.7, -0.01, 0.0, 0.3, 1.1] {
            let s = m.flow(s0, t);
            let u0 = s0.x - 0.1;
            let ex = 0.1 + u0 * (w * t).cosh() + s0.xd / w * (w * t).sinh();
            let exd = u0 * w * (w * t).sinh() + s0.xd * (w * t).cosh();
            assert_relative_eq!(s.x, ex, epsilon = 1e-13, max_relative = 1e-13);
            assert_relative_eq!(s.xd, exd, epsilon = 1e-13, max_relative = 1e-13);
        }
    }

    #[test]
    fn every_regime_matches_rk4() {
        let cases = [
            (9.0, 4.0, 0.0),   // focus
            (4.0, 4.0, 0.0),   // repeated
            (2.0, 6.0, 0.0),   // node
            (-9.0, 0.0, 0.3),  // saddle with offset
            (1e-12, 3.0, 0.5), // nearly zero stiffness with offset
            (0.0, 0.0, 0.5),   // free fall with offset
            (9.0, -1.0, 0.1),  // unstable focus
        ];
        for (a0, a1, b) in cases {
            let m = ModeDynamics {
                a0,
                a1,
                centre: -0.02,
                b,
            };
            let s0 = State::new(0.1, -0.3);
            for t in [0.4, -0.4, 2.0] {
                let e = m.flow(s0, t);
                let r = rk4(&m, s0, t);
                assert_relative_eq!(e.x, r.x, epsilon = 1e-9, max_relative = 1e-9);
                assert_relative_eq!(e.xd, r.xd, epsilon = 1e-9, max_relative = 1e-9);
            }
        }
    }

    #[test]
    fn flow_is_a_group() {
        let m = ModeDynamics {
            a0: 7.0,
            a1: 2.5,
            centre: 0.01,
            b: 0.2,
        };
        let s0 = State::new(0.08, 0.1);
        let a = m.flow(m.flow(s0, 0.37), 0.51);
        let b = m.flow(s0, 0.88);
        assert_relative_eq!(a.x, b.x, epsilon = 1e-14);
        let back = m.flow(b, -0.88);
        assert_relative_eq!(back.x, s0.x, epsilon = 1e-13);
        assert_relative_eq!(back.xd, s0.xd, epsilon = 1e-13);
    }
}
