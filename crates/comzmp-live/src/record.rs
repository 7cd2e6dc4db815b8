//! Recording live trials (`comzmp live --record DIR`): each trial is written as it ends, every
//! file atomically ([`comzmp_io::atomic::write_atomic`]), so a killed server leaves every finished
//! trial complete and `session.toml` never names a file that is not there.
//!
//! Per trial `trial_NNN.c3d` and `trial_NNN_estimate.json`; after each trial `session.toml` again,
//! with every analysable trial so far (the others in comments, with the reason), which `comzmp
//! run` accepts.
//!
//! # The C3D file
//! - The samples from [`PREROLL_S`] before the trial's start to its stop, resampled linearly onto
//!   a uniform grid at the stream's rate (the analog rate); the COM point `CentreOfMass` at that
//!   rate divided by the smallest whole number that brings it to [`MAX_POINT_RATE_HZ`] or under (a
//!   C3D file counts its frames in 16 bits, so a trial keeps at most [`MAX_TRIAL_S`]). A gap in the
//!   stream longer than [`GAP_PERIODS`] periods is not bridged: the COM is invalid there and the
//!   plates carry nothing.
//! - The file's own frame: lateral along lab X, vertical along Z (the stream is already along the
//!   session's axes), in the units of the C3D standard (mm; N and N mm).
//! - Where the stream carries the feet's ZMP, vertical force and lateral ground reaction (`fx_n`),
//!   two TYPE 2 foot plates whose net COP is the ZMP and whose forces are the stream's
//!   ([`comzmp_core::sensors::feet_channels`], the plates centred on the trial's median ZMP). The
//!   offline pipeline takes the plant's acceleration from the lateral force: without it a trial is
//!   written (COM, and the ZMP as a point `ZMP` for inspection) but is not analysable.
//! - Events `Trial start`, `Valid start` (when one was marked) and `Trial stop`.
//!
//! # Why by hand
//! No crate writes C3D; the file goes through this workspace's one C3D writer
//! ([`comzmp_io::c3d::C3dWriter`]).

use crate::hub::wire::EstimateMessage;
use crate::line::LiveSample;
use comzmp_core::sensors::{LateralAxis, PlateLayout, feet_channels};
use comzmp_io::atomic::write_atomic;
use comzmp_io::c3d::{C3dWriter, Event};
use comzmp_io::session::{DEFAULT_VALID_START_EVENT, Motion};
use comzmp_io::simulated::type2_plates;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Samples kept from before a trial's start (s): the push or the hold that led to its valid start.
pub const PREROLL_S: f64 = 1.0;
/// Longest trial recorded (s); a longer one keeps its first part and says so.
pub const MAX_TRIAL_S: f64 = 240.0;
/// Highest point rate written (Hz): a faster stream's COM is written at its rate over a whole
/// number, the plates at the stream's rate.
pub const MAX_POINT_RATE_HZ: f64 = 250.0;
/// A step between samples longer than this many sample periods is a gap, not bridged.
pub const GAP_PERIODS: f64 = 3.5;
/// A trial is analysable when this share of its samples carry the ZMP and both feet forces.
pub const ANALYSABLE_SHARE: f64 = 0.9;
/// A trial is analysable when its valid part is at least this long (s).
pub const MIN_VALID_S: f64 = 0.5;
/// The C3D event names written.
pub const TRIAL_START_EVENT: &str = "Trial start";
/// The C3D event at the trial's stop.
pub const TRIAL_STOP_EVENT: &str = "Trial stop";

/// A trial as the hub hands it over when it ends (stream times, s).
#[derive(Debug, Clone)]
pub struct TrialRecord {
    /// Trial number (1-based).
    pub number: u32,
    /// The samples as they came, from the pre-roll on.
    pub samples: Vec<LiveSample>,
    /// The trial's start.
    pub start_s: f64,
    /// Its valid start, when one was marked.
    pub valid_start_s: Option<f64>,
    /// Its stop.
    pub stop_s: f64,
    /// The stream's measured rate (Hz).
    pub rate_hz: f64,
    /// The running estimate at the stop (it runs over all trials since its last reset).
    pub estimate: Option<EstimateMessage>,
    /// The trial ran past [`MAX_TRIAL_S`]: only its first part is here.
    pub truncated: bool,
}

/// How recorded trials are written.
#[derive(Debug, Clone)]
pub struct RecordSpec {
    /// The folder (new, or empty).
    pub dir: PathBuf,
    /// The source's name, for the files.
    pub source: String,
    /// Body mass (kg) for `[subject]`.
    pub mass_kg: f64,
    /// The filter for `[filter]`: order.
    pub order: usize,
    /// The filter's design cutoff (Hz).
    pub cutoff_hz: f64,
    /// The motion type of the trials.
    pub motion: Motion,
    /// Their condition label.
    pub condition: String,
}

/// One trial on disk.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordedTrial {
    /// Trial number.
    pub number: u32,
    /// The C3D file, relative to the folder.
    pub file: String,
    /// The estimate's JSON file, relative to the folder.
    pub estimate_file: String,
    /// Listed in `session.toml` for `comzmp run`.
    pub analysable: bool,
    /// Why not, when not.
    pub not_analysable_because: Option<String>,
    /// Point frames written.
    pub frames: usize,
    /// Point rate (Hz).
    pub point_rate_hz: f64,
    /// Analog samples per frame.
    pub analog_per_frame: usize,
    /// Gaps in the stream not bridged.
    pub gaps: usize,
}

/// The estimate file of one trial.
#[derive(Debug, Serialize)]
struct EstimateFile<'a> {
    generator: String,
    source: &'a str,
    trial: &'a RecordedTrial,
    /// Stream time of the file's first frame (s): the file's times are from it.
    file_start_s: f64,
    start_s: f64,
    valid_start_s: Option<f64>,
    stop_s: f64,
    rate_hz: f64,
    samples: usize,
    truncated: bool,
    /// The running estimate at the stop (over every trial since its last reset).
    estimate: Option<EstimateMessage>,
}

/// Writes trials into one folder.
#[derive(Debug, Clone)]
pub struct Recorder {
    spec: RecordSpec,
    trials: Vec<RecordedTrial>,
}

/// The columns of a resampled trial.
const X: usize = 0;
const Z: usize = 1;
const ZMP: usize = 2;
const FZ: usize = 3;
const FX: usize = 4;

impl Recorder {
    /// A recorder into `spec.dir`, which must be new or empty (nothing there is overwritten).
    pub fn create(spec: RecordSpec) -> Result<Self, String> {
        let dir = &spec.dir;
        match std::fs::read_dir(dir) {
            Ok(mut entries) => {
                if entries.next().is_some() {
                    return Err(format!(
                        "--record {}: the folder is not empty (a recording there is never overwritten); choose a new folder",
                        dir.display()
                    ));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                std::fs::create_dir_all(dir).map_err(|e| {
                    format!("--record {}: cannot create the folder: {e}", dir.display())
                })?;
            }
            Err(e) => {
                return Err(format!(
                    "--record {}: cannot read the folder: {e}",
                    dir.display()
                ));
            }
        }
        Ok(Self {
            spec,
            trials: Vec::new(),
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.spec.dir
    }

    /// The trials written so far.
    pub fn trials(&self) -> &[RecordedTrial] {
        &self.trials
    }

    /// Write a file of the folder atomically (e.g. the simulator's truth).
    pub fn write_file(&self, name: &str, bytes: &[u8]) -> Result<(), String> {
        write_atomic(&self.spec.dir.join(name), bytes, &[]).map_err(|e| e.to_string())
    }

    /// Write one trial: its C3D file, its estimate, then the session again.
    pub fn write(&mut self, t: &TrialRecord) -> Result<&RecordedTrial, String> {
        let stem = format!("trial_{:03}", t.number);
        let (writer, mut rec) = trial_c3d(t, &stem)?;
        let bytes = writer.to_bytes().map_err(|e| format!("{stem}.c3d: {e}"))?;
        self.write_file(&rec.file, &bytes)?;
        rec.estimate_file = format!("{stem}_estimate.json");
        let est = EstimateFile {
            generator: format!("comzmp {} live", env!("CARGO_PKG_VERSION")),
            source: &self.spec.source,
            trial: &rec,
            file_start_s: t.samples.first().map_or(t.start_s, |s| s.t_s),
            start_s: t.start_s,
            valid_start_s: t.valid_start_s,
            stop_s: t.stop_s,
            rate_hz: t.rate_hz,
            samples: t.samples.len(),
            truncated: t.truncated,
            estimate: t.estimate,
        };
        let json = serde_json::to_string_pretty(&est).map_err(|e| e.to_string())?;
        self.write_file(&rec.estimate_file, json.as_bytes())?;
        self.trials.retain(|r| r.number != rec.number);
        self.trials.push(rec);
        self.write_file("session.toml", self.session_toml().as_bytes())?;
        Ok(self.trials.last().expect("just pushed"))
    }

    /// The manifest of the trials so far.
    pub fn session_toml(&self) -> String {
        let s = &self.spec;
        let mut out = String::new();
        let source = s.source.replace(['\n', '\r'], " ");
        let _ = writeln!(
            out,
            "# Recorded by comzmp {} live --record from {source}: `comzmp run session.toml` identifies",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(
            out,
            "# the trials below. The C3D files are in their own frame: lateral along X, vertical along Z."
        );
        let _ = writeln!(out, "\n[subject]\nmass_kg = {}", s.mass_kg);
        let _ = writeln!(out, "\n[lab]\nlateral_axis = \"x\"\nvertical_axis = \"z\"");
        let _ = writeln!(out, "\n[com]\nsource = \"point\"\npoint = \"CentreOfMass\"");
        let _ = writeln!(out, "\n[plates]\nfeet = [1, 2]\nzero = \"never\"");
        let order = s.order.clamp(1, 4);
        if order != s.order {
            let _ = writeln!(
                out,
                "\n# The live filter's order {} is beyond the offline filter's 1 to 4: order {order} here.",
                s.order
            );
        }
        let _ = writeln!(
            out,
            "\n[filter]\norder = {order}\ncutoff_hz = {}",
            s.cutoff_hz
        );
        let _ = writeln!(
            out,
            "\n[events]\nvalid_start = \"{DEFAULT_VALID_START_EVENT}\""
        );
        let condition = toml_string(&s.condition);
        for t in &self.trials {
            if t.analysable {
                let _ = writeln!(
                    out,
                    "\n[[trial]]\nfile = {}\nmotion = \"{}\"\ncondition = {condition}",
                    toml_string(&t.file),
                    s.motion.label()
                );
            } else {
                let _ = writeln!(
                    out,
                    "\n# {} is not listed: {}",
                    t.file,
                    t.not_analysable_because
                        .as_deref()
                        .unwrap_or("not analysable")
                        .replace(['\n', '\r'], " ")
                );
            }
        }
        out
    }
}

/// A TOML basic string.
fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The trial's samples on a uniform grid at `rate_hz` from its first sample: columns x, z, zmp,
/// fz, fx (NaN where the stream had none or in a gap), at most `max_n` rows; and the gaps.
fn resample(samples: &[LiveSample], rate_hz: f64, max_n: usize) -> (Vec<[f64; 5]>, usize) {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return (Vec::new(), 0);
    };
    let dt = 1.0 / rate_hz;
    let n = (((last.t_s - first.t_s) / dt).floor() as usize + 1).min(max_n);
    let cols = |s: &LiveSample| {
        let o = |v: Option<f64>| v.unwrap_or(f64::NAN);
        [s.x_m, o(s.z_m), o(s.zmp_m), o(s.fz_n), o(s.fx_n)]
    };
    let gaps = samples
        .windows(2)
        .filter(|w| w[1].t_s - w[0].t_s > GAP_PERIODS * dt)
        .count();
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    for k in 0..n {
        let t = first.t_s + k as f64 * dt;
        while i + 1 < samples.len() && samples[i + 1].t_s <= t {
            i += 1;
        }
        let a = &samples[i];
        let row = match samples.get(i + 1) {
            Some(b) if b.t_s - a.t_s > GAP_PERIODS * dt => [f64::NAN; 5],
            Some(b) => {
                let f = (t - a.t_s) / (b.t_s - a.t_s);
                let (ca, cb) = (cols(a), cols(b));
                std::array::from_fn(|c| ca[c] + f * (cb[c] - ca[c]))
            }
            None => cols(a),
        };
        out.push(row);
    }
    (out, gaps)
}

/// The median of the finite values.
fn median(v: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    comzmp_core::processing::upper_median(&mut v)
}

/// The C3D file of a trial and what it holds.
fn trial_c3d(t: &TrialRecord, stem: &str) -> Result<(C3dWriter, RecordedTrial), String> {
    if !(t.rate_hz.is_finite() && t.rate_hz > 0.0) {
        return Err(format!("{stem}: the stream's rate is not known yet"));
    }
    let spf = (t.rate_hz / MAX_POINT_RATE_HZ).ceil().max(1.0) as usize;
    let max_frames = ((MAX_TRIAL_S + PREROLL_S) * t.rate_hz / spf as f64) as usize;
    let (rows, gaps) = resample(&t.samples, t.rate_hz, max_frames * spf);
    let frames = rows.len() / spf;
    if frames < 2 {
        return Err(format!(
            "{stem}: {} samples, too few to write",
            t.samples.len()
        ));
    }
    let rows = &rows[..frames * spf];
    let t0 = t.samples[0].t_s;
    let point_rate_hz = t.rate_hz / spf as f64;
    let complete = rows
        .iter()
        .filter(|r| r[ZMP].is_finite() && r[FZ].is_finite() && r[FX].is_finite())
        .count();
    let has_zmp = rows.iter().any(|r| r[ZMP].is_finite());
    let with_plates = complete as f64 >= ANALYSABLE_SHARE * rows.len() as f64;
    let heights = rows.iter().filter(|r| r[Z].is_finite()).count();
    let valid_s = t
        .valid_start_s
        .map(|v| t.stop_s.min(t0 + rows.len() as f64 / t.rate_hz) - v);
    let not_analysable = if !with_plates {
        Some(if !has_zmp {
            "the stream carries no ZMP (no foot plates)".to_string()
        } else {
            format!(
                "{:.0} % of its samples carry the ZMP, the vertical force and the feet's lateral ground reaction (fx_n), under {:.0} %: the offline pipeline takes the plant's acceleration from that force",
                100.0 * complete as f64 / rows.len() as f64,
                100.0 * ANALYSABLE_SHARE
            )
        })
    } else if (heights as f64) < ANALYSABLE_SHARE * rows.len() as f64 {
        Some("the stream carries no COM height (z_m) for most samples".into())
    } else if valid_s.is_none() {
        Some(
            "no valid start was marked (the file starts before it: a push, a hold or a lean)"
                .into(),
        )
    } else if valid_s.is_some_and(|v| v < MIN_VALID_S) {
        Some(format!(
            "its valid part is {:.2} s, under {MIN_VALID_S} s",
            valid_s.unwrap_or(0.0)
        ))
    } else {
        None
    };
    let positions_m: Vec<[f64; 3]> = (0..frames)
        .flat_map(|f| {
            let r = &rows[f * spf];
            let com = [r[X], 0.0, r[Z]];
            let com = if com.iter().all(|v| v.is_finite()) {
                com
            } else {
                [f64::NAN; 3]
            };
            let zmp = [r[ZMP], 0.0, 0.0];
            let zmp = if r[ZMP].is_finite() {
                zmp
            } else {
                [f64::NAN; 3]
            };
            std::iter::once(com).chain((!with_plates && has_zmp).then_some(zmp))
        })
        .collect();
    let mut points = vec![(
        "CentreOfMass".to_string(),
        "whole-body centre of mass (live stream)".to_string(),
    )];
    if !with_plates && has_zmp {
        points.push((
            "ZMP".into(),
            "the stream's ZMP (lateral along X), for inspection".into(),
        ));
    }
    let (analog, plates) = if with_plates {
        let centre = median(rows.iter().map(|r| r[ZMP])).unwrap_or(0.0);
        let layout = PlateLayout::default().shifted((centre * 100.0).round() / 100.0);
        let mut channels: Vec<Vec<f64>> = (0..12).map(|_| Vec::with_capacity(rows.len())).collect();
        for r in rows {
            let ch = if r[ZMP].is_finite() && r[FZ].is_finite() && r[FX].is_finite() {
                feet_channels(&layout, r[FX], r[FZ], r[ZMP])
            } else {
                [[0.0; 6]; 2]
            };
            for (p, c) in ch.iter().enumerate() {
                for j in 0..6 {
                    // Moments in N mm, as lab systems write them.
                    channels[6 * p + j].push(if j < 3 { c[j] } else { c[j] * 1e3 });
                }
            }
        }
        type2_plates(
            &layout,
            LateralAxis::X,
            &["lower foot plate", "upper foot plate"],
            channels,
        )
    } else {
        (Vec::new(), Vec::new())
    };
    let end_s = (frames * spf) as f64 / t.rate_hz;
    let event = |label: &str, at: f64| Event {
        label: label.into(),
        context: "General".into(),
        time_s: (at - t0).clamp(0.0, end_s),
    };
    let mut events = vec![event(TRIAL_START_EVENT, t.start_s)];
    if let Some(v) = t.valid_start_s {
        events.push(event(DEFAULT_VALID_START_EVENT, v));
    }
    events.push(event(TRIAL_STOP_EVENT, t.stop_s));
    let writer = C3dWriter {
        point_rate_hz,
        points,
        positions_m,
        n_frames: frames,
        analog_per_frame: if with_plates { spf } else { 0 },
        analog,
        plates,
        events,
        software: format!("comzmp {} live --record", env!("CARGO_PKG_VERSION")),
        zero_frames: [0, 0],
        first_frame: 1,
    };
    let rec = RecordedTrial {
        number: t.number,
        file: format!("{stem}.c3d"),
        estimate_file: String::new(),
        analysable: not_analysable.is_none(),
        not_analysable_because: not_analysable,
        frames,
        point_rate_hz,
        analog_per_frame: spf,
        gaps,
    };
    Ok((writer, rec))
}

#[cfg(test)]
mod tests;
