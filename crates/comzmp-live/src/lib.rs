//! # comzmp-live
//!
//! The live display of comzmp (paper Fig. 7: the subject sees the COM and the reference in real
//! time), served by `comzmp live` to a browser: a subject view (the lateral COM, the support, the
//! reference position, the COM height against its reference) and an experimenter view (the live
//! phase plane over the stable region, trial controls, the valid start, the controller estimate as it
//! converges). `docs/live.md` is the user's guide.
//!
//! - [`line`](mod@line): the documented text line protocol for streamed samples (UDP), with counters of
//!   malformed input that is dropped, never fatal.
//! - [`causal`]: causal processing for the live path: a streaming Butterworth low-pass (the offline
//!   path's zero-phase filter cannot run live), differences, and the recursive estimator of the
//!   controller ([`comzmp_core::identify::RecursiveEstimator`]).
//! - [`sim`]: the paper's closed loop in real time, following the displayed reference, with pushes.
//! - [`source`]: the sources (`sim`, `replay:FILE` through the offline reader, `udp:PORT`).
//! - [`qtm`]: Qualisys Track Manager's real-time protocol: its packets, a client that turns frames
//!   into live samples, and a stand-in server for the tests.
//! - [`hub`]: the live state, bounded buffers, trials, commands and frames.
//! - [`record`]: `--record DIR`: each trial as it ends, as C3D, its estimate as JSON, and a
//!   `session.toml` that `comzmp run` accepts.
//! - [`server`]: the axum/WebSocket server and the embedded page.
//! - [`launch`]: `comzmp live` as library calls: the options checked, the server set up and run.
//!
//! The server is written on axum and tokio (the well-kept web stack of Rust); the page is plain
//! HTML, CSS and JavaScript compiled into the binary (no framework, nothing fetched from elsewhere).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section IV and Fig. 7 (realtime presentation of the COM and the
//! reference).

pub mod causal;
pub mod hub;
pub mod launch;
pub mod line;
pub mod qtm;
pub mod record;
pub mod server;
pub mod sim;
pub mod source;
