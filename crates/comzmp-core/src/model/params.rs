//! The six numbers of a controller, as comzmp stores and exchanges them.

use super::{ClosedLoop, Gains, ModelError};

/// A controller's parameters in one frame: $\omega$ (1/s), the support limits $x_{Z\min}$,
/// $x_{Z\max}$ (m), the gains $k_1$ and $k_2$ (s) and the reference ${}^d x$ (m).
///
/// Wherever comzmp keeps one (an identified fit's lab values, the live display's controller, the
/// running estimate, the `controller` of the live wire protocol) the frame is the **lab**: the
/// limits and the reference are lab positions along the lateral axis. results.json also writes
/// limits relative to the reference (`zmp_min_m`), named as such there; this type never holds them.
///
/// ```
/// use comzmp_core::model::ControllerParams;
/// let p = ControllerParams { omega: 2.27, zmp_min_m: -0.22, zmp_max_m: 0.21, k1: 2.03, k2: 0.67, reference_m: 0.0 };
/// let cl = p.closed_loop().unwrap();
/// assert_eq!(ControllerParams::of(&cl), p);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ControllerParams {
    /// $\omega$ (1/s).
    pub omega: f64,
    /// Lower support limit (m, lab frame).
    pub zmp_min_m: f64,
    /// Upper support limit (m, lab frame).
    pub zmp_max_m: f64,
    /// Position gain $k_1$.
    pub k1: f64,
    /// Velocity gain $k_2$ (s).
    pub k2: f64,
    /// Reference position (m, lab frame).
    pub reference_m: f64,
}

impl ControllerParams {
    /// The gains.
    pub fn gains(&self) -> Gains {
        Gains {
            k1: self.k1,
            k2: self.k2,
        }
    }

    /// The validated closed loop (paper eqs. 3-8).
    pub fn closed_loop(&self) -> Result<ClosedLoop, ModelError> {
        ClosedLoop::from_parts(
            self.omega,
            self.zmp_min_m,
            self.zmp_max_m,
            self.gains(),
            self.reference_m,
        )
    }

    /// The same controller about another reference (m, lab frame).
    pub fn with_reference(&self, reference_m: f64) -> Self {
        Self {
            reference_m,
            ..*self
        }
    }

    /// The parameters of a closed loop.
    pub fn of(cl: &ClosedLoop) -> Self {
        let (s, g) = (cl.support(), cl.controller.gains);
        Self {
            omega: cl.omega(),
            zmp_min_m: s.zmp_min(),
            zmp_max_m: s.zmp_max(),
            k1: g.k1,
            k2: g.k2,
            reference_m: cl.controller.reference,
        }
    }
}
