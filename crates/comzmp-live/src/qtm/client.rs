//! A client of QTM's real-time server: connect, agree on a protocol version (1.20 down to 1.12), read the
//! parameters (the markers' labels and the bodies' names), stream every frame's 3D or 6D data and
//! the force plates, and turn each frame into a [`LiveSample`]; reconnect when the connection
//! drops. Malformed frames are counted and skipped; a stream whose framing is lost is dropped and
//! opened again.

use super::packet::{Frame, Framer, PacketType, command, parse_frame};
use super::params::{ComPoint, find_com, stream_names};
use crate::line::LiveSample;
use comzmp_io::session::Axis;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio::sync::watch;

/// QTM's little-endian real-time port (the base port 22222 plus one).
pub const DEFAULT_PORT: u16 = 22223;

/// The protocol versions asked for, newest first: the first the server accepts is used (the
/// frames' 3D, 6D and force components read here have the same layout in all of them).
pub const VERSIONS: [&str; 9] = [
    "1.20", "1.19", "1.18", "1.17", "1.16", "1.15", "1.14", "1.13", "1.12",
];

/// How a QTM stream becomes live samples.
#[derive(Debug, Clone, PartialEq)]
pub struct QtmOptions {
    /// `HOST:PORT` of QTM's real-time server.
    pub addr: String,
    /// The marker label or 6D body name of the COM.
    pub com: String,
    /// The lab's lateral axis (QTM's frame, as the session's `[lab]`).
    pub lateral: Axis,
    /// The lab's vertical axis.
    pub vertical: Axis,
    /// The foot plates' QTM ids (1-based, as the session's `feet`); none: no ZMP.
    pub feet: Vec<u32>,
    /// Below this total vertical force (N) the feet's COP is undefined: no ZMP that frame.
    pub min_fz_n: f64,
}

/// Counters of a QTM stream (for `/api/stats` and the tests).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QtmStats {
    /// Connections made (the first one included).
    pub connections: u64,
    /// Frames turned into samples.
    pub frames: u64,
    /// Data packets that did not parse, skipped.
    pub malformed: u64,
    /// Frames without the COM's marker or body (not tracked that frame), skipped.
    pub no_com: u64,
    /// Frames whose time stamp did not advance, skipped.
    pub out_of_order: u64,
    /// Error packets from the server.
    pub server_errors: u64,
    /// Streams dropped for a corrupt packet size (then opened again).
    pub framing_lost: u64,
    /// The last error or event, for the experimenter.
    pub last_note: String,
    /// The protocol version agreed on.
    pub version: String,
    /// Set when the stream's ZMP cannot be the feet's COP in the lab's frame (see
    /// [`ZMP_FAR_FROM_COM_M`]).
    pub frame_warning: Option<String>,
}

/// A standing subject's COM stays over the feet: where the ZMP's mean lies farther than this from
/// the COM's over the first [`FRAME_CHECK_SAMPLES`] samples (m), the force data are likely in the
/// plates' own frames (QTM's force data coordinate system not set to the lab's), the foot plates
/// wrong, or the lateral axis not the one of the markers.
pub const ZMP_FAR_FROM_COM_M: f64 = 0.15;

/// Samples with a ZMP over which [`ZMP_FAR_FROM_COM_M`] is checked.
pub const FRAME_CHECK_SAMPLES: usize = 1000;

/// Turns frames into samples for a stream's names.
#[derive(Debug, Clone)]
pub struct FrameMap {
    com: ComPoint,
    lateral: Axis,
    vertical: Axis,
    feet: Vec<u32>,
    min_fz_n: f64,
}

impl FrameMap {
    /// The map of `opts` for the stream whose parameters are `xml`.
    pub fn new(opts: &QtmOptions, xml: &str) -> Result<Self, String> {
        let names = stream_names(xml)?;
        Ok(FrameMap {
            com: find_com(&names, &opts.com)?,
            lateral: opts.lateral,
            vertical: opts.vertical,
            feet: opts.feet.clone(),
            min_fz_n: opts.min_fz_n,
        })
    }

    /// The components to stream.
    pub fn components(&self) -> &'static str {
        match (&self.com, self.feet.is_empty()) {
            (ComPoint::Marker(_), true) => "3D",
            (ComPoint::Marker(_), false) => "3D Force",
            (ComPoint::Body(_), true) => "6D",
            (ComPoint::Body(_), false) => "6D Force",
        }
    }

    /// The sample of a frame: the COM (mm to m) along the lateral and vertical axes; the feet's
    /// net COP over the frame's force samples (each weighted by its vertical force) as the ZMP,
    /// their mean total vertical force, and their mean total lateral ground reaction on the subject
    /// (the force's sign set by its vertical component, whichever way QTM reports it). `None` where
    /// the COM is not tracked.
    pub fn sample(&self, f: &Frame) -> Option<LiveSample> {
        let p = match self.com {
            ComPoint::Marker(i) => f.markers.as_ref()?.get(i)?,
            ComPoint::Body(i) => f.bodies.as_ref()?.get(i)?,
        };
        let along = |p: &[f32; 3], a: Axis| a.sign * f64::from(p[a.index]) * 1e-3;
        let x_m = along(p, self.lateral);
        let z_m = along(p, self.vertical);
        if !x_m.is_finite() {
            return None;
        }
        let (mut num, mut den, mut samples) = (0.0, 0.0, 0usize);
        // The lateral and vertical force components along the lab's axes, summed.
        let (mut lateral_n, mut vertical_n) = (0.0, 0.0);
        if let Some(plates) = &f.plates {
            let mut per_plate = 0usize;
            for pl in plates.iter().filter(|p| self.feet.contains(&p.id)) {
                per_plate = per_plate.max(pl.samples.len());
                for s in &pl.samples {
                    let fv = self.vertical.sign * f64::from(s.force_n[self.vertical.index]);
                    let fl = self.lateral.sign * f64::from(s.force_n[self.lateral.index]);
                    let c = along(&s.point_mm, self.lateral);
                    if fv.is_finite() && c.is_finite() {
                        num += fv.abs() * c;
                        den += fv.abs();
                    }
                    if fv.is_finite() && fl.is_finite() {
                        lateral_n += fl;
                        vertical_n += fv;
                    }
                }
            }
            samples = per_plate;
        }
        let fz_n = (samples > 0).then(|| den / samples as f64);
        let zmp_m = fz_n.filter(|&fz| fz >= self.min_fz_n).map(|_| num / den);
        // The ground reaction on the subject points up: where the plates give the force on them
        // (down), the lateral component turns round too. So either convention of the force data
        // gives the reaction.
        let fx_n = fz_n
            .filter(|&fz| fz >= self.min_fz_n)
            .map(|_| lateral_n * vertical_n.signum() / samples as f64);
        Some(LiveSample {
            t_s: f.timestamp_us as f64 * 1e-6,
            x_m,
            z_m: z_m.is_finite().then_some(z_m),
            zmp_m,
            fz_n: fz_n.filter(|_| !self.feet.is_empty()),
            fx_n: fx_n.filter(|_| !self.feet.is_empty()),
        })
    }
}

/// Why a stream ended.
#[derive(Debug)]
enum End {
    /// The connection closed or failed: open it again.
    Dropped(String),
    /// A setting is wrong (the COM's name): stop.
    Fatal(String),
    /// Shut down.
    Shutdown,
}

/// A connection's packets.
struct Conn {
    tcp: TcpStream,
    framer: Framer,
    buf: Vec<u8>,
}

impl Conn {
    async fn next(
        &mut self,
        shutdown: &mut watch::Receiver<bool>,
    ) -> Result<super::packet::Packet, End> {
        loop {
            match self.framer.next_packet() {
                Ok(Some(p)) => return Ok(p),
                Ok(None) => {}
                Err(e) => return Err(End::Dropped(e.to_string())),
            }
            let n = tokio::select! {
                r = self.tcp.read(&mut self.buf) => r.map_err(|e| End::Dropped(format!("read: {e}")))?,
                _ = shutdown.wait_for(|s| *s) => return Err(End::Shutdown),
            };
            if n == 0 {
                return Err(End::Dropped("QTM closed the connection".into()));
            }
            self.framer.feed(&self.buf[..n]);
        }
    }
    async fn send(&mut self, text: &str) -> Result<(), End> {
        self.tcp
            .write_all(&command(text))
            .await
            .map_err(|e| End::Dropped(format!("write: {e}")))
    }
    /// The reply to a command: the next command, XML or error packet (events are skipped).
    async fn reply(
        &mut self,
        shutdown: &mut watch::Receiver<bool>,
    ) -> Result<super::packet::Packet, End> {
        loop {
            let p = self.next(shutdown).await?;
            match p.kind {
                PacketType::Command | PacketType::Xml => return Ok(p),
                PacketType::Error => {
                    return Err(End::Fatal(format!("QTM refused: {}", p.text())));
                }
                _ => {}
            }
        }
    }
}

fn note(stats: &Mutex<QtmStats>, f: impl FnOnce(&mut QtmStats)) {
    let mut s = stats
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    f(&mut s);
}

/// One connection: handshake, parameters, then frames until it drops.
async fn stream(
    opts: &QtmOptions,
    sink: &mut (dyn FnMut(LiveSample) + Send),
    stats: &Mutex<QtmStats>,
    shutdown: &mut watch::Receiver<bool>,
) -> End {
    let tcp = tokio::select! {
        r = TcpStream::connect(&opts.addr) => match r {
            Ok(t) => t,
            Err(e) => return End::Dropped(format!("cannot connect to QTM at {}: {e}", opts.addr)),
        },
        _ = shutdown.wait_for(|s| *s) => return End::Shutdown,
    };
    let _ = tcp.set_nodelay(true);
    note(stats, |s| s.connections += 1);
    let mut c = Conn {
        tcp,
        framer: Framer::default(),
        buf: vec![0; 1 << 16],
    };
    let run = async {
        // The server greets first.
        c.reply(shutdown).await?;
        let mut agreed = None;
        for v in VERSIONS {
            c.send(&format!("Version {v}")).await?;
            let p = loop {
                let p = c.next(shutdown).await?;
                if matches!(p.kind, PacketType::Command | PacketType::Error) {
                    break p;
                }
            };
            if p.kind == PacketType::Command && p.text().starts_with("Version set") {
                agreed = Some(v);
                break;
            }
        }
        let Some(version) = agreed else {
            return Err(End::Fatal(format!(
                "QTM accepted none of the protocol versions {} to {}: a QTM with real-time protocol 1.12 or later is needed",
                VERSIONS[VERSIONS.len() - 1],
                VERSIONS[0]
            )));
        };
        note(stats, |st| st.version = version.to_string());
        c.send("GetParameters 3D 6D").await?;
        let xml = c.reply(shutdown).await?;
        let map = FrameMap::new(opts, &xml.text()).map_err(End::Fatal)?;
        c.send(&format!("StreamFrames AllFrames {}", map.components()))
            .await?;
        let mut last_t = f64::NEG_INFINITY;
        let (mut gap_sum, mut gap_n) = (0.0, 0usize);
        loop {
            let p = c.next(shutdown).await?;
            match p.kind {
                PacketType::Data => match parse_frame(&p.body) {
                    Ok(f) => match map.sample(&f) {
                        Some(s) if s.t_s > last_t => {
                            last_t = s.t_s;
                            if let Some(z) = s.zmp_m.filter(|_| gap_n < FRAME_CHECK_SAMPLES) {
                                gap_sum += z - s.x_m;
                                gap_n += 1;
                            }
                            let gap = gap_sum / FRAME_CHECK_SAMPLES as f64;
                            note(stats, |st| {
                                st.frames += 1;
                                if gap_n == FRAME_CHECK_SAMPLES
                                    && gap.abs() > ZMP_FAR_FROM_COM_M
                                    && st.frame_warning.is_none()
                                {
                                    st.frame_warning = Some(format!(
                                        "zmp_far_from_com: over {FRAME_CHECK_SAMPLES} samples the feet's COP lies {gap:+.3} m from the COM on average (a standing subject's COM stays over the feet): set QTM's force data to the lab's (global) coordinate system, and check the session's foot plates and lateral axis; the ZMP shown is not to be trusted"
                                    ));
                                }
                            });
                            sink(s);
                        }
                        Some(_) => note(stats, |st| st.out_of_order += 1),
                        None => note(stats, |st| st.no_com += 1),
                    },
                    Err(e) => note(stats, |st| {
                        st.malformed += 1;
                        st.last_note = format!("malformed frame skipped: {e}");
                    }),
                },
                PacketType::Error => note(stats, |st| {
                    st.server_errors += 1;
                    st.last_note = format!("QTM: {}", p.text());
                }),
                PacketType::NoMoreData => note(stats, |st| {
                    st.last_note = "QTM has no data (not capturing or previewing)".into();
                }),
                _ => {}
            }
        }
    };
    let r: Result<(), End> = run.await;
    match r {
        Ok(()) => End::Dropped("stream ended".into()),
        Err(e) => e,
    }
}

/// Stream from QTM until `shutdown`: every frame's sample to `sink`, the counters in `stats`.
/// A dropped connection is opened again after `retry` (the filters and trails see the time stamps
/// restart); a wrong COM name or a refused version ends it with the error.
pub async fn run(
    opts: QtmOptions,
    mut sink: Box<dyn FnMut(LiveSample) + Send>,
    stats: Arc<Mutex<QtmStats>>,
    mut shutdown: watch::Receiver<bool>,
    retry: Duration,
) -> Result<(), String> {
    loop {
        match stream(&opts, sink.as_mut(), &stats, &mut shutdown).await {
            End::Shutdown => return Ok(()),
            End::Fatal(e) => {
                note(&stats, |s| s.last_note = e.clone());
                return Err(e);
            }
            End::Dropped(e) => {
                note(&stats, |s| {
                    if e.contains("stream is corrupt") {
                        s.framing_lost += 1;
                    }
                    s.last_note = format!("{e}; reconnecting");
                });
                tokio::select! {
                    _ = tokio::time::sleep(retry) => {},
                    _ = shutdown.wait_for(|s| *s) => return Ok(()),
                }
            }
        }
    }
}
