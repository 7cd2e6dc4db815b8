//! # comzmp-core
//!
//! Pure maths of the COM-ZMP model of lateral standing balance, with no I/O:
//!
//! - [`model`]: the plant $\ddot x = \omega^2 (x - x_Z) + \bar a$, support limits, the saturated
//!   piecewise-linear ZMP controller with modes S1/S2/S3, and pole assignment both ways.
//! - [`flow`]: exact closed-form flows of each mode (forward and backward in time).
//! - [`sim`]: the exact piecewise stepper (switching instants by bisection), sampled simulation, and
//!   certified outcomes (fell / converged / undecided).
//! - [`region`]: the exact stable region (capture strip minus the saddles' stable manifolds), its
//!   membership test, boundary polylines and area share.
//! - [`geometry`]: polygons with fast membership, scan lines, clipping.
//! - [`protocol`]: synthetic subjects (effects P1 to P4) and the paper's measurement protocol, with
//!   known truth.
//! - [`sensors`]: the COM point and the foot and assist plates of a simulated lab.
//! - [`signal`]: zero-phase Butterworth filtering (scipy-compatible) and derivatives.
//! - [`com`]: COM from the horizontal ground reaction (zero-point-to-zero-point integration).
//! - [`identify`]: identification of the controller (paper, structured, robust, k-means, EM), bootstrap
//!   intervals, residual diagnostics and a recursive estimator.
//! - [`segments`]: COM from Plug-in Gait markers with de Leva's (1996) segment parameters.
//!
//! Units are SI throughout (m, s, m/s, m/s²); every position is along one lateral axis of one frame.
//!
//! ## Reference
//! D. Kaneta, N. Murai, T. Sugihara, "Reassessment of COM-ZMP Model for the Identification of Lateral
//! Standing Controller of a Human".

pub mod com;
pub mod flow;
pub mod geometry;
pub mod identify;
pub mod model;
pub mod processing;
pub mod protocol;
pub mod region;
pub mod segments;
pub mod sensors;
pub mod signal;
pub mod sim;
pub mod sway;

pub use geometry::{PhaseBox, Point};
pub use model::{
    ClosedLoop, Controller, ControllerParams, Gains, Mode, ModelError, PoleFactors, State, Support,
};
pub use region::{RegionKind, StableRegion};
