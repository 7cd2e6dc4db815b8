//! The COM-ZMP plant and the saturated piecewise-linear ZMP controller (paper, section II).
//!
//! # Equations
//! Plant, lateral plane (paper eqs. 1-3):
//! $$\ddot x = \omega^2 (x - x_Z) + \bar a, \qquad \omega^2 = \frac{\ddot z + g}{z}$$
//! Support limits (eq. 4): $x_{Z\min} \le x_Z \le x_{Z\max}$.
//! Controller (eqs. 5-6): $\tilde x_Z = {}^d x + k_1 (x - {}^d x) + k_2 \dot x$, and
//! $x_Z = \operatorname{sat}(\tilde x_Z)$ into the support, with modes
//! S1 ($\tilde x_Z \ge x_{Z\max}$, ZMP at the max edge), S2 (linear), S3 ($\tilde x_Z \le x_{Z\min}$).
//! Pole assignment (eq. 8): the S2 poles $-\omega q_1, -\omega q_2$ give
//! $k_1 = q_1 q_2 + 1$, $k_2 = (q_1 + q_2)/\omega$; conversely $q$ are the roots of
//! $q^2 - \omega k_2 q + (k_1 - 1) = 0$, complex when $(\omega k_2)^2 < 4 (k_1 - 1)$.
//!
//! # Names
//! The paper's symbols map to these names once, here, and code uses the names:
//!
//! | paper | name | unit |
//! |---|---|---|
//! | $x$, $\dot x$, $\ddot x$ | `x_m`, `xd_m_s`, `xdd_m_s2` (fields `x`, `xd` of [`State`]) | m, m/s, m/s² |
//! | $x_Z$ | `zmp` | m |
//! | $\omega$ | `omega` | rad/s (1/s) |
//! | $x_{Z\min}$, $x_{Z\max}$ | `zmp_min`, `zmp_max` | m |
//! | ${}^d x$ | `reference` | m |
//! | $k_1$, $k_2$ | `k1`, `k2` | 1, s |
//! | $q_1$, $q_2$ | `q1`, `q2` | 1 (poles are $-\omega q$) |
//! | $\bar a$ | `accel_offset` | m/s² |
//! | $\tilde x_Z$ | `command` | m |
//!
//! Every position (`x`, `zmp`, `zmp_min`, `zmp_max`, `reference`) is expressed along the same lateral
//! axis of the same frame, whatever that frame is (the lab frame in recordings).
//!
//! ## Reference
//! D. Kaneta, N. Murai, T. Sugihara, "Reassessment of COM-ZMP Model for the Identification of Lateral
//! Standing Controller of a Human", section II, eqs. (1)-(8).

use num_complex::Complex64;

mod notation;
mod params;
pub use params::ControllerParams;

/// Gravitational acceleration used throughout, as in the paper (m/s²).
pub const GRAVITY_M_S2: f64 = 9.8;

/// $\omega^2 = (\ddot z + g)/z$ (1/s²) from the COM height `z_m` (m, above the ground) and its
/// vertical acceleration `zdd_m_s2` (m/s²), paper eq. (2). For a COM height that varies in time, step
/// the loop with [`ClosedLoop::with_omega`] per interval (the flow is exact for piecewise-constant
/// $\omega$).
///
/// ```
/// use comzmp_core::model::omega2_from_height;
/// assert!((omega2_from_height(1.0, 0.0) - 9.8).abs() < 1e-12);
/// ```
pub fn omega2_from_height(z_m: f64, zdd_m_s2: f64) -> f64 {
    (zdd_m_s2 + GRAVITY_M_S2) / z_m
}

/// Errors of model construction: every message says what is wrong and what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// `omega` must be finite and positive.
    #[error(
        "omega = {omega} is not a positive finite number: give omega > 0 (rad/s), e.g. sqrt(9.8/z) for COM height z"
    )]
    BadOmega {
        /// The value given.
        omega: f64,
    },
    /// The support limits must satisfy `zmp_min < zmp_max`.
    #[error(
        "support limits zmp_min = {zmp_min} m, zmp_max = {zmp_max} m: need zmp_min < zmp_max, both finite"
    )]
    BadSupport {
        /// Lower (right) edge.
        zmp_min: f64,
        /// Upper (left) edge.
        zmp_max: f64,
    },
    /// A parameter is NaN or infinite.
    #[error("{name} = {value} is not finite: give a finite number")]
    NotFinite {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// Text that does not read as what it should be.
    #[error("`{text}` is not {expected}")]
    Unparsable {
        /// The text given.
        text: String,
        /// What was expected, with an example.
        expected: &'static str,
    },
    /// Complex poles must come as a conjugate pair for real gains.
    #[error(
        "poles q1 = {q1}, q2 = {q2} are not real and not a complex-conjugate pair: give two real values or a +- bi"
    )]
    NotConjugate {
        /// First pole factor.
        q1: Complex64,
        /// Second pole factor.
        q2: Complex64,
    },
}

/// Support region along the lateral axis: `zmp_min <= zmp <= zmp_max` (m, same frame as x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    zmp_min: f64,
    zmp_max: f64,
}

impl Support {
    /// A validated support: both finite and `zmp_min < zmp_max`.
    pub fn new(zmp_min: f64, zmp_max: f64) -> Result<Self, ModelError> {
        if !(zmp_min.is_finite() && zmp_max.is_finite() && zmp_min < zmp_max) {
            return Err(ModelError::BadSupport { zmp_min, zmp_max });
        }
        Ok(Self { zmp_min, zmp_max })
    }
    /// Lower edge (the paper's right end, $x_{Z\min}$), m.
    pub fn zmp_min(&self) -> f64 {
        self.zmp_min
    }
    /// Upper edge (the paper's left end, $x_{Z\max}$), m.
    pub fn zmp_max(&self) -> f64 {
        self.zmp_max
    }
    /// Clamp a commanded ZMP into the support.
    pub fn saturate(&self, command: f64) -> f64 {
        command.clamp(self.zmp_min, self.zmp_max)
    }
    /// True when `zmp_min < p < zmp_max` (strictly inside).
    pub fn contains_strictly(&self, p: f64) -> bool {
        self.zmp_min < p && p < self.zmp_max
    }
}

/// Feedback gains of the linear part of the controller: `k1` (dimensionless) and `k2` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Position gain $k_1$.
    pub k1: f64,
    /// Velocity gain $k_2$ (s).
    pub k2: f64,
}

/// The two pole factors $q_1, q_2$: the S2 poles are $-\omega q_1$, $-\omega q_2$.
///
/// Real pairs are ordered `q1 <= q2`; a complex pair is stored with `q1.im >= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoleFactors {
    /// First factor.
    pub q1: Complex64,
    /// Second factor.
    pub q2: Complex64,
}

impl PoleFactors {
    /// Real factors.
    pub fn real(q1: f64, q2: f64) -> Self {
        let (a, b) = if q1 <= q2 { (q1, q2) } else { (q2, q1) };
        Self {
            q1: Complex64::new(a, 0.0),
            q2: Complex64::new(b, 0.0),
        }
    }
    /// A complex-conjugate pair `re +- i im`.
    pub fn complex(re: f64, im: f64) -> Self {
        Self {
            q1: Complex64::new(re, im.abs()),
            q2: Complex64::new(re, -im.abs()),
        }
    }
    /// Validated factors from two complex numbers: real, or a conjugate pair.
    pub fn new(q1: Complex64, q2: Complex64) -> Result<Self, ModelError> {
        for (name, v) in [("q1", q1), ("q2", q2)] {
            if !(v.re.is_finite() && v.im.is_finite()) {
                return Err(ModelError::NotFinite {
                    name,
                    value: if v.re.is_finite() { v.im } else { v.re },
                });
            }
        }
        let scale = 1.0 + q1.norm().max(q2.norm());
        let tol = 1e-12 * scale;
        if q1.im.abs() <= tol && q2.im.abs() <= tol {
            Ok(Self::real(q1.re, q2.re))
        } else if (q1.re - q2.re).abs() <= tol && (q1.im + q2.im).abs() <= tol {
            Ok(Self::complex(q1.re, q1.im))
        } else {
            Err(ModelError::NotConjugate { q1, q2 })
        }
    }
    /// True when the pair is complex (non-zero imaginary part).
    pub fn is_complex(&self) -> bool {
        self.q1.im != 0.0
    }
    /// Gains from poles, paper eq. (8): `k1 = q1 q2 + 1`, `k2 = (q1 + q2) / omega`.
    ///
    /// ```
    /// use comzmp_core::model::PoleFactors;
    /// let g = PoleFactors::real(0.2, 0.6).to_gains(2.0);
    /// assert!((g.k1 - 1.12).abs() < 1e-12 && (g.k2 - 0.4).abs() < 1e-12);
    /// ```
    pub fn to_gains(&self, omega: f64) -> Gains {
        let prod = self.q1 * self.q2;
        let sum = self.q1 + self.q2;
        Gains {
            k1: prod.re + 1.0,
            k2: sum.re / omega,
        }
    }
}

impl Gains {
    /// Pole factors from gains: roots of `q^2 - omega k2 q + (k1 - 1) = 0`, complex when
    /// `(omega k2)^2 < 4 (k1 - 1)`.
    ///
    /// ```
    /// use comzmp_core::model::Gains;
    /// // The paper's Table II controller has complex poles.
    /// let q = Gains { k1: 2.03, k2: 0.67 }.to_poles(2.27);
    /// assert!(q.is_complex() && (q.q1.re - 0.7605).abs() < 1e-3 && (q.q1.im - 0.672).abs() < 1e-3);
    /// ```
    pub fn to_poles(&self, omega: f64) -> PoleFactors {
        let sum = omega * self.k2;
        let prod = self.k1 - 1.0;
        let disc = sum * sum - 4.0 * prod;
        if disc >= 0.0 {
            let r = disc.sqrt();
            // Numerically stable quadratic roots: the larger one directly, the other from the product.
            let big = if sum >= 0.0 {
                0.5 * (sum + r)
            } else {
                0.5 * (sum - r)
            };
            let (a, b) = if big != 0.0 {
                (big, prod / big)
            } else {
                (0.5 * r, -0.5 * r)
            };
            PoleFactors::real(a, b)
        } else {
            PoleFactors::complex(0.5 * sum, 0.5 * (-disc).sqrt())
        }
    }
}

/// Mode of the saturated controller (paper eq. 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Mode {
    /// ZMP saturated at the upper edge `zmp_max` (command >= zmp_max).
    S1,
    /// Linear feedback, ZMP strictly inside the support.
    S2,
    /// ZMP saturated at the lower edge `zmp_min` (command <= zmp_min).
    S3,
}

impl Mode {
    /// Short label, "S1", "S2" or "S3".
    pub fn label(self) -> &'static str {
        match self {
            Mode::S1 => "S1",
            Mode::S2 => "S2",
            Mode::S3 => "S3",
        }
    }
}

/// The state of the lateral COM: position `x` (m) and velocity `xd` (m/s), same frame as the support.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Lateral COM position, m.
    pub x: f64,
    /// Lateral COM velocity, m/s.
    pub xd: f64,
}

impl State {
    /// A state from position (m) and velocity (m/s).
    pub const fn new(x: f64, xd: f64) -> Self {
        Self { x, xd }
    }
}

/// The saturated piecewise-linear ZMP controller (paper eqs. 5-6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    /// Support limits.
    pub support: Support,
    /// Feedback gains.
    pub gains: Gains,
    /// Reference position ${}^d x$, m.
    pub reference: f64,
}

impl Controller {
    /// A validated controller: finite gains and reference.
    pub fn new(support: Support, gains: Gains, reference: f64) -> Result<Self, ModelError> {
        for (name, value) in [("k1", gains.k1), ("k2", gains.k2), ("reference", reference)] {
            if !value.is_finite() {
                return Err(ModelError::NotFinite { name, value });
            }
        }
        Ok(Self {
            support,
            gains,
            reference,
        })
    }
    /// The unsaturated command $\tilde x_Z = {}^d x + k_1 (x - {}^d x) + k_2 \dot x$, m.
    #[inline]
    pub fn command(&self, s: State) -> f64 {
        self.reference + self.gains.k1 * (s.x - self.reference) + self.gains.k2 * s.xd
    }
    /// The mode of a state by the partition of eq. (5).
    #[inline]
    pub fn mode(&self, s: State) -> Mode {
        let c = self.command(s);
        if c >= self.support.zmp_max {
            Mode::S1
        } else if c <= self.support.zmp_min {
            Mode::S3
        } else {
            Mode::S2
        }
    }
    /// The ZMP the controller asks for: the saturated command, m.
    #[inline]
    pub fn zmp(&self, s: State) -> f64 {
        self.support.saturate(self.command(s))
    }
}

/// The closed loop: plant with constant `omega` (and constant `accel_offset`) under the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoop {
    omega: f64,
    /// The controller.
    pub controller: Controller,
    /// Acceleration offset $\bar a$ (m/s²), zero in the paper's model (eq. 3).
    pub accel_offset: f64,
}

impl ClosedLoop {
    /// A validated closed loop with $\bar a = 0$.
    pub fn new(omega: f64, controller: Controller) -> Result<Self, ModelError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(ModelError::BadOmega { omega });
        }
        Ok(Self {
            omega,
            controller,
            accel_offset: 0.0,
        })
    }
    /// Convenience constructor from plain numbers.
    pub fn from_parts(
        omega: f64,
        zmp_min: f64,
        zmp_max: f64,
        gains: Gains,
        reference: f64,
    ) -> Result<Self, ModelError> {
        let support = Support::new(zmp_min, zmp_max)?;
        Self::new(omega, Controller::new(support, gains, reference)?)
    }
    /// The same loop with an acceleration offset $\bar a$ (m/s²).
    pub fn with_accel_offset(mut self, accel_offset_m_s2: f64) -> Result<Self, ModelError> {
        if !accel_offset_m_s2.is_finite() {
            return Err(ModelError::NotFinite {
                name: "accel_offset",
                value: accel_offset_m_s2,
            });
        }
        self.accel_offset = accel_offset_m_s2;
        Ok(self)
    }
    /// The same loop with another $\omega$ (1/s): the hook for a time-varying COM height.
    pub fn with_omega(mut self, omega: f64) -> Result<Self, ModelError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(ModelError::BadOmega { omega });
        }
        self.omega = omega;
        Ok(self)
    }
    /// $\omega$ (1/s).
    pub fn omega(&self) -> f64 {
        self.omega
    }
    /// Support limits.
    pub fn support(&self) -> Support {
        self.controller.support
    }
    /// Gains.
    pub fn gains(&self) -> Gains {
        self.controller.gains
    }
    /// Reference position, m.
    pub fn reference(&self) -> f64 {
        self.controller.reference
    }
    /// Pole factors of S2.
    pub fn poles(&self) -> PoleFactors {
        self.controller.gains.to_poles(self.omega)
    }
    /// Acceleration $\ddot x = \omega^2 (x - x_Z) + \bar a$ (m/s²) at a state under the controller.
    #[inline]
    pub fn acceleration(&self, s: State) -> f64 {
        self.omega * self.omega * (s.x - self.controller.zmp(s)) + self.accel_offset
    }
    /// The closed-loop vector field $(\dot x, \ddot x)$.
    #[inline]
    pub fn vector_field(&self, s: State) -> (f64, f64) {
        (s.xd, self.acceleration(s))
    }
    /// Mode of a state.
    #[inline]
    pub fn mode(&self, s: State) -> Mode {
        self.controller.mode(s)
    }
    /// Natural frequency (rad/s) and damping ratio of S2: $\omega_n = \omega\sqrt{k_1 - 1}$,
    /// $\zeta = \omega k_2 / (2\sqrt{k_1 - 1})$. `None` when `k1 <= 1` (no oscillatory pair).
    pub fn natural_frequency_and_damping(&self) -> Option<(f64, f64)> {
        let Gains { k1, k2 } = self.gains();
        if k1 <= 1.0 {
            return None;
        }
        let r = (k1 - 1.0).sqrt();
        Some((self.omega * r, self.omega * k2 / (2.0 * r)))
    }
    /// Affine dynamics of one mode: $\ddot x = -a_0 (x - e) - a_1 \dot x + b$.
    pub fn mode_dynamics(&self, mode: Mode) -> ModeDynamics {
        let w2 = self.omega * self.omega;
        let sup = self.support();
        match mode {
            Mode::S1 => ModeDynamics {
                a0: -w2,
                a1: 0.0,
                centre: sup.zmp_max,
                b: self.accel_offset,
            },
            Mode::S3 => ModeDynamics {
                a0: -w2,
                a1: 0.0,
                centre: sup.zmp_min,
                b: self.accel_offset,
            },
            Mode::S2 => {
                let Gains { k1, k2 } = self.gains();
                ModeDynamics {
                    a0: w2 * (k1 - 1.0),
                    a1: w2 * k2,
                    centre: self.reference(),
                    b: self.accel_offset,
                }
            }
        }
    }
}

/// Linear affine second-order dynamics of one mode: $\ddot x = -a_0 (x - e) - a_1 \dot x + b$,
/// with `e` = `centre` (m), `a0` (1/s²), `a1` (1/s), `b` (m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeDynamics {
    /// Stiffness coefficient $a_0$ (1/s²); negative in the saturated modes (a saddle).
    pub a0: f64,
    /// Damping coefficient $a_1$ (1/s).
    pub a1: f64,
    /// Centre $e$ (m): the equilibrium when $b = 0$.
    pub centre: f64,
    /// Constant forcing $b$ (m/s²).
    pub b: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn table_ii_poles_damping_and_frequency() {
        // science.md: Table II gives q = 0.760 +- 0.672i (damping 0.749, natural 2.30 rad/s).
        let g = Gains { k1: 2.03, k2: 0.67 };
        let q = g.to_poles(2.27);
        assert!(q.is_complex());
        assert_relative_eq!(q.q1.re, 0.760_45, epsilon = 1e-4);
        assert_relative_eq!(q.q1.im, 0.672_1, epsilon = 2e-4);
        let cl = ClosedLoop::from_parts(2.27, -0.22, 0.21, g, 0.0).unwrap();
        let (wn, zeta) = cl.natural_frequency_and_damping().unwrap();
        assert_relative_eq!(wn, 2.304, epsilon = 1e-3);
        assert_relative_eq!(zeta, 0.749, epsilon = 1e-3);
    }

    #[test]
    fn poles_gains_round_trip_real_repeated_complex() {
        let w = 9.8f64.sqrt();
        for q in [
            PoleFactors::real(0.2, 0.6),
            PoleFactors::real(0.5, 1.0),
            PoleFactors::real(0.2, 2.0),
            PoleFactors::real(0.7, 0.7),
            PoleFactors::real(-0.3, 1.5),
            PoleFactors::complex(0.76, 0.67),
        ] {
            let g = q.to_gains(w);
            let back = g.to_poles(w);
            assert_relative_eq!(back.q1.re, q.q1.re, epsilon = 1e-6);
            assert_relative_eq!(back.q2.re, q.q2.re, epsilon = 1e-6);
            assert_relative_eq!(back.q1.im.abs(), q.q1.im.abs(), epsilon = 1e-6);
        }
        let g = PoleFactors::real(0.2, 0.6).to_gains(w);
        assert_relative_eq!(g.k1, 1.12, epsilon = 1e-12);
        assert_relative_eq!(g.k2, 0.8 / w, epsilon = 1e-12);
    }

    #[test]
    fn modes_follow_the_partition() {
        let cl = ClosedLoop::from_parts(3.0, -0.1, 0.1, Gains { k1: 2.0, k2: 0.5 }, 0.0).unwrap();
        assert_eq!(cl.mode(State::new(0.0, 0.0)), Mode::S2);
        assert_eq!(cl.mode(State::new(0.05, 0.0)), Mode::S1); // command = 0.1 exactly
        assert_eq!(cl.mode(State::new(-0.2, 0.0)), Mode::S3);
        assert_relative_eq!(cl.acceleration(State::new(0.3, 0.0)), 9.0 * 0.2);
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(Support::new(0.1, -0.1).is_err());
        assert!(Support::new(0.1, 0.1).is_err());
        let sup = Support::new(-0.1, 0.1).unwrap();
        let c = Controller::new(sup, Gains { k1: 2.0, k2: 0.5 }, 0.0).unwrap();
        assert!(ClosedLoop::new(0.0, c).is_err());
        assert!(ClosedLoop::new(f64::NAN, c).is_err());
        assert!(PoleFactors::new(Complex64::new(0.5, 0.2), Complex64::new(0.4, -0.2)).is_err());
    }
}
