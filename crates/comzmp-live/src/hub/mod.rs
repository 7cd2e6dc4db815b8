//! The hub: the one place the live state lives. Sources push samples into it, the display ticker
//! turns it into frames, and WebSocket clients send it commands. Every buffer in it is bounded
//! (the phase-plane trail, the estimate history, the points since the last frame), so memory stays
//! flat however long it runs.
//!
//! Trials: a trial runs from "start" to "stop"; its samples feed the controller estimate from its
//! valid start on (the experimenter marks it, or the source does: a push's release or a reference
//! change in `sim`, the file's valid start in `replay`). With recording on ([`HubConfig::record`])
//! the hub keeps each trial's samples, from [`crate::record::PREROLL_S`] before its start, and hands
//! each ended trial to the recorder ([`Hub::take_finished_trials`]); a trial ends at its stop, at the
//! next trial's start, and when the stream restarts.

use crate::causal::{LivePipeline, LiveState};
use crate::line::{LineStats, LiveSample};
use crate::record::{MAX_TRIAL_S, PREROLL_S, TrialRecord};
use comzmp_core::geometry::PhaseBox;
use comzmp_core::identify::RecursiveEstimate;
use comzmp_core::model::{ClosedLoop, ControllerParams};
use comzmp_core::region::{StableRegion, default_box};
use comzmp_io::pipeline::{Results, ResultsError};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Samples used to measure the stream's rate before the filters are designed.
const RATE_PROBE_SAMPLES: usize = 10;
/// Trail points are kept at most this often (s).
const TRAIL_SPACING_S: f64 = 0.01;
/// Estimate history: one point per this many seconds, this many points.
const HISTORY_SPACING_S: f64 = 0.25;
const HISTORY_POINTS: usize = 480;
/// Points kept for the next frame at most.
const FRAME_POINTS_MAX: usize = 64;

mod messages;
mod params;
pub mod wire;
pub use messages::*;
pub use params::*;
use wire::{
    EstimateMessage, Filter, FrameMessage, Hello, Message, Note, RegionDrawing, StateMessage,
    ViewBox,
};

/// Counters of the server, sent in every frame and at `/api/stats`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Stats {
    /// Samples taken from the source.
    pub samples: u64,
    /// UDP line counters (udp source).
    pub udp_accepted: u64,
    /// Malformed UDP lines.
    pub udp_malformed: u64,
    /// UDP lines with a non-finite value.
    pub udp_non_finite: u64,
    /// UDP lines with an implausible value.
    pub udp_out_of_range: u64,
    /// UDP lines whose time did not advance.
    pub udp_out_of_order: u64,
    /// Times the stream started again (its time went back).
    pub restarts: u64,
    /// QTM: connections made (the first included; more are reconnections).
    pub qtm_connections: u64,
    /// QTM: frames turned into samples.
    pub qtm_frames: u64,
    /// QTM: data packets that did not parse, skipped.
    pub qtm_malformed: u64,
    /// QTM: frames without the COM's marker or body, skipped.
    pub qtm_no_com: u64,
    /// QTM: the feet's COP lies too far from the COM to be the ZMP in the lab's frame
    /// (`zmp_far_from_com`, [`crate::qtm::client::ZMP_FAR_FROM_COM_M`]).
    pub qtm_zmp_far_from_com: bool,
    /// Trials written by `--record`.
    pub recorded_trials: u64,
    /// Trials `--record` could not write (the message is on the terminal and the views' note).
    pub record_errors: u64,
    /// Commands applied.
    pub ws_commands: u64,
    /// WebSocket messages that were not commands (counted by the server, ignored).
    pub ws_malformed: u64,
    /// WebSocket requests refused because their page came from another origin.
    pub ws_refused_origin: u64,
    /// Commands that do not apply to this source (a push without `sim`).
    pub ws_ignored: u64,
    /// Clients connected now.
    pub clients: u64,
    /// Frames built.
    pub frames_built: u64,
    /// Frames sent (all clients).
    pub frames_sent: u64,
    /// Frames a client skipped because it was too slow to take them in time (all clients).
    pub frames_skipped: u64,
    /// Largest age of a frame when it was sent (µs): from its build to the socket.
    pub max_send_age_us: u64,
    /// Frames in the latency figures: per client, each first frame carrying a new newest sample.
    pub latency_frames: u64,
    /// Median time from a sample's arrival to the first frame carrying it leaving (µs, upper edge
    /// of a 50 µs bin).
    pub latency_p50_us: u64,
    /// 99th percentile of the same (µs).
    pub latency_p99_us: u64,
}

impl Stats {
    /// Take the QTM client's counters.
    pub fn set_qtm(&mut self, s: &crate::qtm::client::QtmStats) {
        self.qtm_connections = s.connections;
        self.qtm_frames = s.frames;
        self.qtm_malformed = s.malformed;
        self.qtm_no_com = s.no_com;
        self.qtm_zmp_far_from_com = s.frame_warning.is_some();
    }
    /// Take the UDP reader's counters.
    pub fn set_udp(&mut self, s: &LineStats) {
        self.udp_accepted = s.accepted;
        self.udp_malformed = s.malformed;
        self.udp_non_finite = s.non_finite;
        self.udp_out_of_range = s.out_of_range;
        self.udp_out_of_order = s.out_of_order;
    }
}

/// The trial state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct TrialState {
    /// Trial number (1-based; 0 before the first).
    pub number: u32,
    /// A trial is running.
    pub running: bool,
    /// Its start (stream time, s).
    pub start_s: Option<f64>,
    /// Its valid start (stream time, s).
    pub valid_start_s: Option<f64>,
    /// The filtered state at the valid start (x m, xd m/s).
    pub valid_state: Option<[f64; 2]>,
}

/// How the hub is set up.
#[derive(Debug, Clone)]
pub struct HubConfig {
    /// Source name, for the page.
    pub source: String,
    /// Pushes are possible (sim).
    pub can_push: bool,
    /// Filter order and design cutoff (Hz).
    pub order: usize,
    /// Design cutoff (Hz).
    pub cutoff_hz: f64,
    /// Subject mass (kg).
    pub mass_kg: f64,
    /// A given controller.
    pub params: Option<ControllerParams>,
    /// Initial reference (m).
    pub reference_m: f64,
    /// Initial height reference (m).
    pub height_reference_m: Option<f64>,
    /// Length of the phase-plane trail (s).
    pub trail_s: f64,
    /// The lateral range the subject view shows (m).
    pub view_range_m: (f64, f64),
    /// Auto-stop a trial this long after its valid start (s), sources that start trials themselves.
    pub auto_trial_s: Option<f64>,
    /// Samples this long after a valid start are shown but do not feed the estimate (s): the
    /// causal filter still carries what came before (a push, the hold).
    pub estimate_guard_s: f64,
    /// Keep every trial's samples for the recorder (`--record`).
    pub record: bool,
}

impl HubConfig {
    /// The defaults of `comzmp live` for a source that cannot push and runs no trials itself: the
    /// paper's filter (2nd order, 2 Hz), 70 kg, reference 0, a 5 s trail, a lateral view of
    /// ±0.3 m, the estimate from 0.3 s after each valid start.
    pub fn new(source: &str) -> Self {
        Self {
            source: source.to_string(),
            can_push: false,
            order: 2,
            cutoff_hz: 2.0,
            mass_kg: 70.0,
            params: None,
            reference_m: 0.0,
            height_reference_m: None,
            trail_s: 5.0,
            view_range_m: (-0.3, 0.3),
            auto_trial_s: None,
            estimate_guard_s: 0.3,
            record: false,
        }
    }
}

/// One frame as sent to every client.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The JSON text.
    pub text: String,
    /// When it was built.
    pub built: Instant,
    /// Arrival of the newest sample in it.
    pub newest_arrival: Option<Instant>,
    /// Which sample that is (the count of samples taken).
    pub newest_sample: u64,
    /// Region version it refers to.
    pub region_version: u64,
}

/// What a source or client changed that the source must act on (sim).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SourceRequest {
    /// New reference (m).
    Reference(f64),
    /// New height reference (m).
    HeightReference(f64),
    /// Push with this sign.
    Push(f64),
}

/// The live state.
#[derive(Debug)]
pub struct Hub {
    cfg: HubConfig,
    probe: Vec<(LiveSample, Instant)>,
    pipeline: Option<LivePipeline>,
    rate_hz: f64,
    latest: Option<LiveState>,
    newest_arrival: Option<Instant>,
    trail: VecDeque<[f64; 3]>,
    fresh: VecDeque<[f64; 3]>,
    history: VecDeque<[f64; 7]>,
    reference_m: f64,
    height_reference_m: Option<f64>,
    trial: TrialState,
    /// Counters.
    pub stats: Stats,
    requests: VecDeque<SourceRequest>,
    region_version: u64,
    region: Option<RegionDrawing>,
    region_text: String,
    /// The controller the region was computed for.
    region_key: Option<ControllerParams>,
    region_at: Option<Instant>,
    seq: u64,
    note: Option<(f64, String)>,
    history_sent_s: f64,
    next_frame: Option<Instant>,
    /// Recording: the last [`PREROLL_S`] of samples.
    preroll: VecDeque<LiveSample>,
    /// Recording: the running trial's samples, and whether it ran past [`MAX_TRIAL_S`].
    recording: Option<(Vec<LiveSample>, bool)>,
    /// Recording: ended trials the recorder has not taken yet.
    finished: Vec<TrialRecord>,
}

/// Ended trials held for the recorder at most; beyond, the oldest is dropped and counted.
const FINISHED_MAX: usize = 16;

impl Hub {
    /// A hub with nothing yet.
    pub fn new(cfg: HubConfig) -> Self {
        Self {
            reference_m: cfg.reference_m,
            height_reference_m: cfg.height_reference_m,
            probe: Vec::new(),
            pipeline: None,
            rate_hz: f64::NAN,
            latest: None,
            newest_arrival: None,
            trail: VecDeque::new(),
            fresh: VecDeque::new(),
            history: VecDeque::new(),
            trial: TrialState::default(),
            stats: Stats::default(),
            requests: VecDeque::new(),
            region_version: 0,
            region: None,
            region_text: Message::Region {
                version: 0,
                region: None,
            }
            .to_text(),
            region_key: None,
            region_at: None,
            seq: 0,
            note: None,
            history_sent_s: f64::NEG_INFINITY,
            next_frame: None,
            preroll: VecDeque::new(),
            recording: None,
            finished: Vec::new(),
            cfg,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &HubConfig {
        &self.cfg
    }

    /// The measured sample rate (Hz), NaN before it is known.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The newest state.
    pub fn latest(&self) -> Option<&LiveState> {
        self.latest.as_ref()
    }

    /// The trial state.
    pub fn trial(&self) -> &TrialState {
        &self.trial
    }

    /// The displayed reference (m).
    pub fn reference_m(&self) -> f64 {
        self.reference_m
    }

    /// Requests for the source (sim), oldest first.
    pub fn take_requests(&mut self) -> Vec<SourceRequest> {
        self.requests.drain(..).collect()
    }

    fn request(&mut self, r: SourceRequest) {
        if self.requests.len() >= 64 {
            self.requests.pop_front();
        }
        self.requests.push_back(r);
    }

    /// Take one sample that arrived at `arrival`. A sample whose time does not advance starts the
    /// stream afresh (the sender restarted): the filters, the trail and the estimate start again.
    pub fn push_sample(&mut self, s: LiveSample, arrival: Instant) {
        self.stats.samples += 1;
        let last = self
            .probe
            .last()
            .map(|p| p.0.t_s)
            .or(self.latest.map(|l| l.t_s));
        if last.is_some_and(|l| s.t_s <= l) {
            self.restart(s.t_s);
        }
        if self.cfg.record {
            self.keep(s);
        }
        if self.pipeline.is_none() {
            self.probe.push((s, arrival));
            if self.probe.len() < RATE_PROBE_SAMPLES {
                return;
            }
            let mut dts: Vec<f64> = self
                .probe
                .windows(2)
                .map(|w| w[1].0.t_s - w[0].0.t_s)
                .collect();
            dts.sort_by(f64::total_cmp);
            let rate = 1.0 / dts[dts.len() / 2];
            // The design needs the cutoff under Nyquist: a stream slower than 2.5 times the
            // cutoff gets a cutoff of 0.4 times its rate.
            let cutoff = self.cfg.cutoff_hz.min(0.4 * rate);
            match LivePipeline::new(rate, self.cfg.order, cutoff, self.cfg.mass_kg) {
                Ok(p) => {
                    self.pipeline = Some(p);
                    self.rate_hz = rate;
                }
                Err(_) => {
                    // Not a usable rate yet (e.g. a burst of identical stamps): probe again.
                    self.probe.clear();
                    return;
                }
            }
            for (s, a) in std::mem::take(&mut self.probe) {
                self.take(s, a);
            }
            return;
        }
        self.take(s, arrival);
    }

    /// Recording: keep a sample in the running trial, and in the pre-roll (which runs on
    /// through a trial: a trial started at another's stop gets its pre-roll too).
    fn keep(&mut self, s: LiveSample) {
        if let Some((samples, truncated)) = &mut self.recording {
            if samples
                .first()
                .is_none_or(|f| s.t_s - f.t_s <= MAX_TRIAL_S + PREROLL_S)
            {
                samples.push(s);
            } else {
                *truncated = true;
            }
        }
        while self
            .preroll
            .front()
            .is_some_and(|f| f.t_s < s.t_s - PREROLL_S)
        {
            self.preroll.pop_front();
        }
        self.preroll.push_back(s);
    }

    /// End the running trial (and hand its samples to the recorder).
    fn end_trial(&mut self) {
        if !self.trial.running {
            return;
        }
        self.trial.running = false;
        if let Some((samples, truncated)) = self.recording.take() {
            if self.finished.len() >= FINISHED_MAX {
                let lost = self.finished.remove(0);
                self.stats.record_errors += 1;
                let t = self.now_s();
                let text = format!(
                    "trial {} not recorded: {FINISHED_MAX} ended trials waited for the disk",
                    lost.number
                );
                eprintln!("comzmp live: {text}");
                self.note(t, &text);
            }
            self.finished.push(TrialRecord {
                number: self.trial.number,
                start_s: self.trial.start_s.unwrap_or(f64::NAN),
                valid_start_s: self.trial.valid_start_s,
                stop_s: samples.last().map_or(f64::NAN, |s| s.t_s),
                samples,
                rate_hz: self.rate_hz,
                estimate: self.latest.map(|l| EstimateMessage::from(&l.estimate)),
                truncated,
            });
        }
    }

    /// The trials ended since the last call, oldest first (recording on).
    pub fn take_finished_trials(&mut self) -> Vec<TrialRecord> {
        std::mem::take(&mut self.finished)
    }

    fn restart(&mut self, t_s: f64) {
        self.end_trial();
        self.preroll.clear();
        self.probe.clear();
        self.pipeline = None;
        self.rate_hz = f64::NAN;
        self.latest = None;
        self.trail.clear();
        self.fresh.clear();
        self.history.clear();
        self.history_sent_s = f64::NEG_INFINITY;
        self.stats.restarts += 1;
        self.note(
            t_s,
            "the stream restarted (its time went back): filters and estimate start again",
        );
    }

    fn estimating(&self, t_s: f64) -> bool {
        self.trial.running
            && self
                .trial
                .valid_start_s
                .is_some_and(|v| t_s >= v + self.cfg.estimate_guard_s)
    }

    fn take(&mut self, s: LiveSample, arrival: Instant) {
        let estimate = self.estimating(s.t_s);
        let Some(p) = self.pipeline.as_mut() else {
            return;
        };
        let st = p.push(&s, estimate);
        self.newest_arrival = Some(arrival);
        let point = [st.t_s, st.x_m, st.xd_m_s];
        if self
            .trail
            .back()
            .is_none_or(|b| st.t_s - b[0] >= TRAIL_SPACING_S - 1e-9)
        {
            let cap = (self.cfg.trail_s / TRAIL_SPACING_S).ceil() as usize + 1;
            while self.trail.len() >= cap {
                self.trail.pop_front();
            }
            self.trail.push_back(point);
            while self.fresh.len() >= FRAME_POINTS_MAX {
                self.fresh.pop_front();
            }
            self.fresh.push_back(point);
        }
        if self
            .history
            .back()
            .is_none_or(|b| st.t_s - b[0] >= HISTORY_SPACING_S)
        {
            let e = &st.estimate.controller;
            while self.history.len() >= HISTORY_POINTS {
                self.history.pop_front();
            }
            self.history.push_back([
                st.t_s,
                e.omega,
                e.k1,
                e.k2,
                e.zmp_min_m,
                e.zmp_max_m,
                e.reference_m,
            ]);
        }
        if self.trial.running
            && let (Some(v), Some(limit)) = (self.trial.valid_start_s, self.cfg.auto_trial_s)
            && st.t_s - v > limit
        {
            self.end_trial();
        }
        if self.trial.valid_start_s.is_some_and(|v| v <= st.t_s) && self.trial.valid_state.is_none()
        {
            self.trial.valid_state = Some([st.x_m, st.xd_m_s]);
        }
        self.latest = Some(st);
    }

    /// Apply a client's command; false when it does not apply to this source.
    pub fn apply(&mut self, c: Command) -> bool {
        match c {
            Command::SetReference { x_m } => {
                self.reference_m = x_m;
                self.request(SourceRequest::Reference(x_m));
            }
            Command::SetHeightReference { z_m } => {
                self.height_reference_m = z_m;
                if let Some(z) = z_m {
                    self.request(SourceRequest::HeightReference(z));
                }
            }
            Command::Push { direction } => {
                if !self.cfg.can_push {
                    self.stats.ws_ignored += 1;
                    return false;
                }
                self.request(SourceRequest::Push(direction.signum()));
            }
            Command::TrialStart => self.start_trial(),
            Command::MarkValidStart => {
                let t = self.now_s();
                self.mark_valid_start(t);
            }
            Command::TrialStop => self.end_trial(),
            Command::ResetEstimate => {
                if let Some(p) = self.pipeline.as_mut() {
                    p.reset_estimate();
                }
                self.history.clear();
                self.history_sent_s = f64::NEG_INFINITY;
                // A region drawn from the old estimate no longer applies.
                if self.cfg.params.is_none() && self.region.is_some() {
                    self.region = None;
                    self.region_key = None;
                    self.region_changed();
                }
            }
        }
        self.stats.ws_commands += 1;
        true
    }

    fn now_s(&self) -> f64 {
        self.latest.map_or(0.0, |s| s.t_s)
    }

    /// Start a trial now (ending the running one).
    pub fn start_trial(&mut self) {
        self.end_trial();
        if self.cfg.record {
            self.recording = Some((self.preroll.iter().copied().collect(), false));
        }
        self.trial = TrialState {
            number: self.trial.number + 1,
            running: true,
            start_s: Some(self.now_s()),
            valid_start_s: None,
            valid_state: None,
        };
    }

    /// Mark the valid start at stream time `t_s` (starting a trial when none runs).
    pub fn mark_valid_start(&mut self, t_s: f64) {
        if !self.trial.running {
            self.start_trial();
        }
        self.trial.valid_start_s = Some(t_s);
        self.trial.valid_state = None;
    }

    /// Show a note (what the source did) at stream time `t_s`.
    pub fn note(&mut self, t_s: f64, text: &str) {
        self.note = Some((t_s, text.to_string()));
    }

    /// Stop the running trial.
    pub fn stop_trial(&mut self) {
        self.end_trial();
    }

    /// The controller whose stable region to show, and where it comes from: the given parameters
    /// about the displayed reference, else the running estimate once usable.
    pub fn region_controller(&self) -> Option<(ClosedLoop, &'static str)> {
        if let Some(p) = &self.cfg.params {
            let cl = p.with_reference(self.reference_m).closed_loop().ok();
            return cl.map(|c| (c, "params"));
        }
        let e = self.latest.as_ref()?.estimate;
        estimate_closed_loop(&e).map(|c| (c, "estimate"))
    }

    /// Whether the region should be recomputed for `cl` (changed by more than 1 %, or 2 mm, and
    /// not recomputed in the last second).
    pub fn region_due(&self, cl: &ClosedLoop, now: Instant) -> bool {
        let new = ControllerParams::of(cl);
        let Some(old) = self.region_key else {
            return true;
        };
        if self
            .region_at
            .is_some_and(|t| now.duration_since(t).as_secs_f64() < 1.0)
        {
            return false;
        }
        let moved_m = |a: f64, b: f64| (a - b).abs() > 0.002;
        let moved_rel = |a: f64, b: f64| (a - b).abs() > 0.01 * b.abs().max(1e-3);
        moved_m(new.zmp_min_m, old.zmp_min_m)
            || moved_m(new.zmp_max_m, old.zmp_max_m)
            || moved_m(new.reference_m, old.reference_m)
            || moved_rel(new.omega, old.omega)
            || moved_rel(new.k1, old.k1)
            || moved_rel(new.k2, old.k2)
    }

    /// Store a computed region for `cl`.
    pub fn set_region(&mut self, cl: &ClosedLoop, region: RegionDrawing, now: Instant) {
        self.region_key = Some(ControllerParams::of(cl));
        self.region_at = Some(now);
        self.region = Some(region);
        self.region_changed();
    }

    /// The version of the region (one more at each change).
    pub fn region_version(&self) -> u64 {
        self.region_version
    }

    /// The region message (sent on connect and when it changes), serialized once per change.
    pub fn region_message(&self) -> String {
        self.region_text.clone()
    }

    fn region_changed(&mut self) {
        self.region_version += 1;
        self.region_text = Message::Region {
            version: self.region_version,
            region: self.region.as_ref(),
        }
        .to_text();
    }

    /// The hello message: configuration for a new client.
    pub fn hello_message(&self) -> String {
        Message::Hello(Hello {
            version: env!("CARGO_PKG_VERSION"),
            source: &self.cfg.source,
            can_push: self.cfg.can_push,
            recording: self.cfg.record,
            params: self.cfg.params,
            view_range_m: [self.cfg.view_range_m.0, self.cfg.view_range_m.1],
            trail_s: self.cfg.trail_s,
            filter: Filter {
                order: self.cfg.order,
                cutoff_hz: self.cfg.cutoff_hz,
            },
            history: &self.history,
            trail: &self.trail,
        })
        .to_text()
    }

    /// Whether a frame is due at `now` for frames every `period`; when it is, the next one is
    /// scheduled a period after this one's slot (so the rate holds on average), or a period after
    /// `now` when the schedule fell behind.
    pub fn frame_due(&mut self, now: Instant, period: Duration) -> bool {
        match self.next_frame {
            Some(due) if now < due => false,
            Some(due) => {
                let next = due + period;
                self.next_frame = Some(if next <= now { now + period } else { next });
                true
            }
            None => {
                self.next_frame = Some(now + period);
                true
            }
        }
    }

    /// Time since the newest sample arrived (all of `now` - start when none has).
    pub fn idle_for(&self, now: Instant) -> Duration {
        self.newest_arrival
            .map_or(Duration::MAX, |a| now.saturating_duration_since(a))
    }

    /// Build the next frame from the newest state.
    pub fn frame(&mut self, now: Instant) -> Frame {
        self.seq += 1;
        self.stats.frames_built += 1;
        let points: Vec<[f64; 3]> = self.fresh.drain(..).collect();
        let unix_us = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_micros() as u64);
        let state = self.latest.map(|s| StateMessage {
            t_s: s.t_s,
            x_m: s.x_m,
            xd_m_s: s.xd_m_s,
            zmp_m: s.zmp_m,
            z_m: s.z_m,
            estimate: EstimateMessage::from(&s.estimate),
        });
        // The newest estimate-history point, once (clients keep the history).
        let history = self
            .history
            .back()
            .filter(|h| h[0] > self.history_sent_s)
            .copied();
        if let Some(h) = history {
            self.history_sent_s = h[0];
        }
        let text = Message::Frame(FrameMessage {
            seq: self.seq,
            built_unix_us: unix_us,
            newest_age_us: self
                .newest_arrival
                .map(|a| now.duration_since(a).as_micros() as u64),
            rate_hz: self.rate_hz,
            state,
            points,
            history,
            reference_m: self.reference_m,
            height_reference_m: self.height_reference_m,
            trial: self.trial,
            estimating: self.latest.is_some_and(|s| self.estimating(s.t_s)),
            region_version: self.region_version,
            note: self.note.as_ref().map(|(t, n)| Note { t_s: *t, text: n }),
            stats: self.stats,
        })
        .to_text();
        Frame {
            text,
            built: now,
            newest_arrival: self.newest_arrival,
            newest_sample: self.stats.samples,
            region_version: self.region_version,
        }
    }
}

#[cfg(test)]
mod tests;
