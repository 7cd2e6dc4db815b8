//! The wire protocol: every message the server sends a page, typed and written by serde
//! (`docs/live.md` describes them). Each is a JSON object with a `type`: `hello` (a new client's
//! configuration and the history so far), `region` (the stable region to draw, when it changes)
//! and `frame` (the newest state, at the display rate). Numbers that are not finite go as `null`
//! (serde_json's rule), so a page never sees `NaN`.

use super::{Stats, TrialState};
use comzmp_core::identify::RecursiveEstimate;
use comzmp_core::model::ControllerParams;
use serde::Serialize;
use std::collections::VecDeque;

/// A message to a page.
// A message is built and serialized at once, never stored: the frame's size does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Message<'a> {
    /// Sent once on connect.
    Hello(Hello<'a>),
    /// The region to draw, and its version (one more at each change); `null` before the first.
    Region {
        /// The version.
        version: u64,
        /// The region drawn.
        region: Option<&'a RegionDrawing>,
    },
    /// The newest state.
    Frame(FrameMessage<'a>),
}

impl Message<'_> {
    /// The JSON text sent.
    pub fn to_text(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

/// A new client's configuration.
#[derive(Debug, Clone, Serialize)]
pub struct Hello<'a> {
    /// The server's version.
    pub version: &'static str,
    /// The source's name.
    pub source: &'a str,
    /// Pushes are possible (sim).
    pub can_push: bool,
    /// Each trial is written as it ends (`--record`).
    pub recording: bool,
    /// The given controller (lab frame), if any.
    pub params: Option<ControllerParams>,
    /// The lateral range the subject view shows (m).
    pub view_range_m: [f64; 2],
    /// Length of the phase-plane trail (s).
    pub trail_s: f64,
    /// The causal filter.
    pub filter: Filter,
    /// The estimate history so far: rows of t_s, omega, k1, k2, zmp_min_m, zmp_max_m, reference_m.
    pub history: &'a VecDeque<[f64; 7]>,
    /// The phase-plane trail so far: rows of t_s, x_m, xd_m_s.
    pub trail: &'a VecDeque<[f64; 3]>,
}

/// The causal low-pass of the live path.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Filter {
    /// Order.
    pub order: usize,
    /// Design cutoff (Hz).
    pub cutoff_hz: f64,
}

/// The stable region as the page draws it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RegionDrawing {
    /// Per row of the phase-plane view, the stable x intervals.
    Drawn {
        /// Whose controller: `params` or `estimate`.
        source: String,
        /// The region's kind ([`comzmp_core::region::RegionKind::label`]).
        kind: &'static str,
        /// The controller (lab frame).
        controller: ControllerParams,
        /// The view it was computed on.
        #[serde(rename = "box")]
        view: ViewBox,
        /// Height of a row (m/s).
        row_height_m_s: f64,
        /// Rows: the row's xd (m/s) and its stable x intervals `[from, to]` (m).
        rows: Vec<(f64, Vec<[f64; 2]>)>,
    },
    /// The controller has no region to draw.
    Failed {
        /// Whose controller.
        source: String,
        /// The controller (lab frame).
        controller: ControllerParams,
        /// Why.
        error: String,
    },
}

/// A phase-plane box: x (m) and xd (m/s) ranges.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewBox {
    /// x range (m).
    pub x: [f64; 2],
    /// xd range (m/s).
    pub xd: [f64; 2],
}

/// The newest state, sent at the display rate.
#[derive(Debug, Clone, Serialize)]
pub struct FrameMessage<'a> {
    /// Frame number (1-based).
    pub seq: u64,
    /// When it was built (µs since the Unix epoch).
    pub built_unix_us: u64,
    /// Age of its newest sample at the build (µs); `null` before any.
    pub newest_age_us: Option<u64>,
    /// The stream's measured rate (Hz).
    pub rate_hz: f64,
    /// The newest filtered state.
    pub state: Option<StateMessage>,
    /// The points since the last frame: rows of t_s, x_m, xd_m_s.
    pub points: Vec<[f64; 3]>,
    /// The newest estimate-history row, once (clients keep the history).
    pub history: Option<[f64; 7]>,
    /// The reference shown (m).
    pub reference_m: f64,
    /// The COM-height reference shown (m).
    pub height_reference_m: Option<f64>,
    /// The trial.
    pub trial: TrialState,
    /// The newest sample feeds the estimate.
    pub estimating: bool,
    /// The region version the page should have.
    pub region_version: u64,
    /// The newest note.
    pub note: Option<Note<'a>>,
    /// The server's counters.
    pub stats: Stats,
}

/// The newest filtered state and the running estimate.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StateMessage {
    /// Time (s).
    pub t_s: f64,
    /// Lateral COM (m).
    pub x_m: f64,
    /// Its velocity (m/s).
    pub xd_m_s: f64,
    /// ZMP (m).
    pub zmp_m: f64,
    /// COM height (m).
    pub z_m: f64,
    /// The running estimate.
    pub estimate: EstimateMessage,
}

/// The running estimate: the controller so far and its sample counts.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EstimateMessage {
    /// The controller so far (lab frame).
    #[serde(flatten)]
    pub controller: ControllerParams,
    /// Samples seen.
    pub samples: usize,
    /// Samples used for the gains.
    pub linear_samples: usize,
    /// Samples per mode (S1, S2, S3).
    pub samples_per_mode: [usize; 3],
    /// Omega is the physical one (F_z / (m z)).
    pub omega_physical: bool,
}

impl From<&RecursiveEstimate> for EstimateMessage {
    fn from(e: &RecursiveEstimate) -> Self {
        Self {
            controller: e.controller,
            samples: e.samples,
            linear_samples: e.linear_samples,
            samples_per_mode: e.samples_per_mode,
            omega_physical: e.omega_physical,
        }
    }
}

/// A note on the stream (a source's event).
#[derive(Debug, Clone, Serialize)]
pub struct Note<'a> {
    /// Stream time (s).
    pub t_s: f64,
    /// The text.
    pub text: &'a str,
}
