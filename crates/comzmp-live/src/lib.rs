//! # comzmp-live
//!
//! The live path of comzmp (paper Fig. 7: the subject sees the COM and the reference in real time).
//! This first part is the server-independent core:
//!
//! - [`line`](mod@line): the documented text line protocol for streamed samples (UDP), with counters of
//!   malformed input that is dropped, never fatal.
//! - [`causal`]: causal processing for the live path: a streaming Butterworth low-pass (the offline
//!   path's zero-phase filter cannot run live), backward differences, and the recursive estimator of
//!   the controller ([`comzmp_core::identify::RecursiveEstimator`]).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section IV and Fig. 7 (realtime presentation of the COM and the
//! reference).

pub mod causal;
pub mod hub;
pub mod line;
pub mod server;
pub mod sim;
pub mod source;
