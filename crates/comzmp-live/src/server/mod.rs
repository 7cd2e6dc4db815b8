//! The server: an axum app on one tokio runtime.
//!
//! - The source task pushes samples into the [`Hub`] as they arrive (UDP datagrams, the simulator's
//!   real-time clock, or a recording's time stamps).
//! - A frame is built from the newest state once per display period, by the source right after it
//!   took the samples that made the frame due (so the newest sample in a frame has just arrived),
//!   or by a ticker when samples stop. It is published on a `watch` channel, which holds only the
//!   newest frame: a slow client skips frames instead of queueing them, and nothing a client does
//!   can hold up the source.
//! - Each WebSocket client has its own task: it sends the newest frame when there is one, drops a
//!   frame that has waited longer than [`MAX_FRAME_AGE`], gives up on a client whose socket takes
//!   longer than [`SEND_TIMEOUT`] to take a frame, and reads the client's commands (counted and
//!   ignored when they are not commands).
//! - The page (HTML, JavaScript, CSS) is compiled into the binary; nothing is fetched from
//!   elsewhere.
//! - Connections are accepted by a loop of its own on hyper (axum::serve sets no header
//!   timeout): each must send its request header within `ServeOptions::header_timeout`, at most
//!   [`MAX_CONNECTIONS`] are open at once, and a WebSocket opens only for a page of the same
//!   origin ([`same_origin`]): no page from another site can move the reference or read the COM.
//!
//! Latency: each client task records, for the first frame it sends that carries a new newest
//! sample, the time from that sample's arrival to the frame's leaving for the socket
//! (`latency_p50_us`, `latency_p99_us` in the counters; the `latency` benchmark reports them).

use crate::hub::{Frame, Hub, HubConfig, SourceRequest, parse_command, region_drawing};
use crate::line::LineReader;
use crate::sim::{LiveSim, SimEvent};
use crate::source::Recording;
use axum::Router;
use axum::extract::State;
use axum::extract::ws::{Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::http::header;
use axum::response::{Html, IntoResponse, Json, Response};
use axum::routing::get;
use comzmp_core::geometry::PhaseBox;
use futures_util::{SinkExt, StreamExt};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tokio::net::{TcpListener, UdpSocket};
use tokio::sync::watch;

use tokio::time::{MissedTickBehavior, interval, timeout};

mod sources;
use sources::*;

/// A frame older than this when its client is ready is dropped, not sent.
pub const MAX_FRAME_AGE: Duration = Duration::from_millis(100);
/// A client whose socket does not take a frame within this time is disconnected.
pub const SEND_TIMEOUT: Duration = Duration::from_secs(2);
/// Largest WebSocket message accepted from a client (bytes).
const MAX_CLIENT_MESSAGE: usize = 16 * 1024;

const INDEX_HTML: &str = include_str!("../../assets/index.html");
const SUBJECT_HTML: &str = include_str!("../../assets/subject.html");
const EXPERIMENTER_HTML: &str = include_str!("../../assets/experimenter.html");
const LIVE_JS: &str = include_str!("../../assets/live.js");
const LIVE_CSS: &str = include_str!("../../assets/live.css");

/// Errors of the server.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The web address cannot be bound.
    #[error(
        "cannot listen on {addr} ({source}); is another program using it? choose another with --bind"
    )]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The UDP address cannot be bound.
    #[error("cannot receive UDP on {addr} ({source}); choose another port with --source udp:PORT")]
    Udp {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The server stopped with an error.
    #[error("the web server failed: {0}")]
    Serve(std::io::Error),
}

/// A source ready to run.
#[derive(Debug)]
pub enum LiveSource {
    /// The simulated subject, with the push strength (m/s²).
    Sim {
        /// The simulator.
        sim: Box<LiveSim>,
        /// Acceleration of a push (m/s²).
        push_m_s2: f64,
        /// Push every this many seconds, right and left in turn.
        push_every_s: Option<f64>,
    },
    /// A recording at `speed` times real time, repeated when `looped`.
    Replay {
        /// The recording.
        recording: Recording,
        /// Playback speed.
        speed: f64,
        /// Play again from the start at the end.
        looped: bool,
    },
    /// UDP lines on this address.
    Udp(SocketAddr),
    /// QTM's real-time server.
    Qtm(crate::qtm::client::QtmOptions),
}

/// Server settings.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Web address.
    pub bind: SocketAddr,
    /// Frames per second.
    pub display_hz: f64,
    /// The phase-plane view (x m, xd m/s).
    pub phase_view: PhaseBox,
    /// Time a connection has to send its request header ([`HEADER_TIMEOUT`] by default).
    pub header_timeout: Duration,
    /// Write each trial as it ends (`--record DIR`).
    pub record: Option<crate::record::Recorder>,
}

impl ServeOptions {
    /// A free loopback port, 60 frames per second, the phase plane over +-0.3 m by +-0.8 m/s,
    /// [`HEADER_TIMEOUT`]: for an embedded server (the tests and the benchmarks); `comzmp live`
    /// sets its own from its options.
    pub fn loopback() -> Self {
        ServeOptions {
            bind: SocketAddr::from(([127, 0, 0, 1], 0)),
            display_hz: 60.0,
            phase_view: PhaseBox {
                x: (-0.3, 0.3),
                xd: (-0.8, 0.8),
            },
            header_timeout: HEADER_TIMEOUT,
            record: None,
        }
    }
}

/// Default time a connection has to send a request header.
pub const HEADER_TIMEOUT: Duration = Duration::from_secs(10);

#[derive(Debug, Default)]
struct SendStats {
    sent: AtomicU64,
    skipped: AtomicU64,
    max_age_us: AtomicU64,
    malformed: AtomicU64,
    refused_origin: AtomicU64,
    latency: LatencyHistogram,
}

/// Width of a latency bin (µs) and the bins (0 to 100 ms; the last one holds everything beyond).
const LATENCY_BIN_US: u64 = 50;
const LATENCY_BINS: usize = 2001;

/// Latencies from a sample's arrival to the first frame carrying it leaving for a socket, in bins
/// of [`LATENCY_BIN_US`].
#[derive(Debug)]
struct LatencyHistogram(Vec<AtomicU64>);

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self((0..LATENCY_BINS).map(|_| AtomicU64::new(0)).collect())
    }
}

impl LatencyHistogram {
    fn record(&self, d: Duration) {
        let bin = (d.as_micros() as u64 / LATENCY_BIN_US).min(LATENCY_BINS as u64 - 1);
        self.0[bin as usize].fetch_add(1, Ordering::Relaxed);
    }

    /// Count, and the upper edges (µs) of the bins holding the 50th and 99th percentiles.
    fn percentiles(&self) -> (u64, u64, u64) {
        let counts: Vec<u64> = self.0.iter().map(|c| c.load(Ordering::Relaxed)).collect();
        let n: u64 = counts.iter().sum();
        let at = |q: f64| {
            let rank = ((n as f64) * q).ceil().max(1.0) as u64;
            let mut acc = 0;
            for (i, c) in counts.iter().enumerate() {
                acc += c;
                if acc >= rank {
                    return (i as u64 + 1) * LATENCY_BIN_US;
                }
            }
            0
        };
        if n == 0 {
            (0, 0, 0)
        } else {
            (n, at(0.5), at(0.99))
        }
    }
}

struct App {
    hub: Mutex<Hub>,
    frames: watch::Receiver<Arc<WireFrame>>,
    publish: watch::Sender<Arc<WireFrame>>,
    period: Duration,
    view: PhaseBox,
    region_busy: AtomicBool,
    send: SendStats,
    shutdown: watch::Receiver<bool>,
}

/// A frame on the wire: its text shared by every client.
#[derive(Debug)]
struct WireFrame {
    text: Utf8Bytes,
    built: Instant,
    region_version: u64,
    newest_arrival: Option<Instant>,
    newest_sample: u64,
}

impl From<Frame> for WireFrame {
    fn from(f: Frame) -> Self {
        Self {
            text: f.text.into(),
            built: f.built,
            region_version: f.region_version,
            newest_arrival: f.newest_arrival,
            newest_sample: f.newest_sample,
        }
    }
}

fn lock(m: &Mutex<Hub>) -> MutexGuard<'_, Hub> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A running server.
pub struct Running {
    /// The web address bound (the port when `--bind` asked for 0).
    pub addr: SocketAddr,
    /// The UDP address bound (udp source).
    pub udp_addr: Option<SocketAddr>,
    app: Arc<App>,
    stop: watch::Sender<bool>,
    task: tokio::task::JoinHandle<Result<(), LiveError>>,
    recorder: Option<tokio::task::JoinHandle<()>>,
}

impl Running {
    /// A copy of the counters now.
    pub fn stats(&self) -> crate::hub::Stats {
        let mut s = lock(&self.app.hub).stats;
        merge_send_stats(&mut s, &self.app.send);
        s
    }

    /// Stop, and wait for the server to finish (and the recorder to write the last trial).
    pub async fn stop(self) -> Result<(), LiveError> {
        let _ = self.stop.send(true);
        if let Some(r) = self.recorder {
            let _ = r.await;
        }
        match self.task.await {
            Ok(r) => r,
            Err(e) => Err(LiveError::Serve(std::io::Error::other(e.to_string()))),
        }
    }

    /// Wait until the server ends (on a stop through [`Running::stopper`], or an error); returns
    /// the final counters.
    pub async fn wait(self) -> Result<crate::hub::Stats, LiveError> {
        let Running {
            app,
            task,
            recorder,
            ..
        } = self;
        if let Some(r) = recorder {
            let _ = r.await;
        }
        match task.await {
            Ok(r) => r?,
            Err(e) => return Err(LiveError::Serve(std::io::Error::other(e.to_string()))),
        }
        let mut s = lock(&app.hub).stats;
        merge_send_stats(&mut s, &app.send);
        Ok(s)
    }

    /// A handle that stops the server from elsewhere (e.g. on Ctrl-C).
    pub fn stopper(&self) -> watch::Sender<bool> {
        self.stop.clone()
    }
}

fn merge_send_stats(s: &mut crate::hub::Stats, send: &SendStats) {
    s.frames_sent = send.sent.load(Ordering::Relaxed);
    s.frames_skipped = send.skipped.load(Ordering::Relaxed);
    s.max_send_age_us = send.max_age_us.load(Ordering::Relaxed);
    s.ws_malformed = send.malformed.load(Ordering::Relaxed);
    s.ws_refused_origin = send.refused_origin.load(Ordering::Relaxed);
    let (n, p50, p99) = send.latency.percentiles();
    s.latency_frames = n;
    s.latency_p50_us = p50;
    s.latency_p99_us = p99;
}

/// Bind, start the source, the ticker and the web server; returns at once.
pub async fn start(
    opts: ServeOptions,
    mut cfg: HubConfig,
    source: LiveSource,
) -> Result<Running, LiveError> {
    cfg.record = opts.record.is_some();
    let listener = TcpListener::bind(opts.bind)
        .await
        .map_err(|source| LiveError::Bind {
            addr: opts.bind,
            source,
        })?;
    let addr = listener.local_addr().map_err(LiveError::Serve)?;
    let udp = match &source {
        LiveSource::Udp(a) => Some(
            UdpSocket::bind(a)
                .await
                .map_err(|source| LiveError::Udp { addr: *a, source })?,
        ),
        _ => None,
    };
    let udp_addr = udp.as_ref().and_then(|u| u.local_addr().ok());
    let mut hub = Hub::new(cfg);
    let first: WireFrame = hub.frame(Instant::now()).into();
    let (frame_tx, frame_rx) = watch::channel(Arc::new(first));
    let (stop_tx, stop_rx) = watch::channel(false);
    let app = Arc::new(App {
        hub: Mutex::new(hub),
        frames: frame_rx,
        publish: frame_tx,
        period: Duration::from_secs_f64(1.0 / opts.display_hz.clamp(1.0, 1000.0)),
        view: opts.phase_view,
        region_busy: AtomicBool::new(false),
        send: SendStats::default(),
        shutdown: stop_rx.clone(),
    });
    match source {
        LiveSource::Sim {
            sim,
            push_m_s2,
            push_every_s,
        } => {
            tokio::spawn(run_sim(*sim, push_m_s2, push_every_s, app.clone()));
        }
        LiveSource::Replay {
            recording,
            speed,
            looped,
        } => {
            tokio::spawn(run_replay(recording, speed, looped, app.clone()));
        }
        LiveSource::Udp(_) => {
            if let Some(sock) = udp {
                tokio::spawn(run_udp(sock, app.clone()));
            }
        }
        LiveSource::Qtm(opts) => {
            tokio::spawn(run_qtm(opts, app.clone()));
        }
    }
    tokio::spawn(run_ticker(app.clone()));
    let recorder = opts
        .record
        .map(|r| tokio::spawn(run_recorder(r, app.clone())));
    let router = Router::new()
        .route("/", get(|| async { Html(INDEX_HTML) }))
        .route("/subject", get(|| async { Html(SUBJECT_HTML) }))
        .route("/experimenter", get(|| async { Html(EXPERIMENTER_HTML) }))
        .route(
            "/live.js",
            get(|| async { asset("text/javascript", LIVE_JS) }),
        )
        .route("/live.css", get(|| async { asset("text/css", LIVE_CSS) }))
        .route("/ws", get(ws_handler))
        .route("/api/stats", get(stats_handler))
        .with_state(app.clone());
    let task = tokio::spawn(serve_connections(
        listener,
        router,
        stop_rx,
        opts.header_timeout,
    ));
    Ok(Running {
        addr,
        udp_addr,
        app,
        stop: stop_tx,
        task,
        recorder,
    })
}

/// Most connections served at once; more are closed as they arrive (each holds a file descriptor:
/// without a cap, a flood of idle connections locks every new client out).
pub const MAX_CONNECTIONS: usize = 256;

/// The accept loop (axum::serve has no timeout for a request's header): each connection gets
/// `header_timeout` to send its request header, so connections that trickle bytes (slowloris)
/// are closed, and at most [`MAX_CONNECTIONS`] are open at once. WebSocket upgrades pass through.
async fn serve_connections(
    listener: TcpListener,
    router: Router,
    mut stop: watch::Receiver<bool>,
    header_timeout: Duration,
) -> Result<(), LiveError> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    use hyper_util::service::TowerToHyperService;
    let slots = Arc::new(tokio::sync::Semaphore::new(MAX_CONNECTIONS));
    loop {
        let accepted = tokio::select! {
            a = listener.accept() => a,
            () = stopped(&mut stop) => return Ok(()),
        };
        let tcp = match accepted {
            Ok((tcp, _)) => tcp,
            // Out of descriptors or a connection reset before accept: wait a little, go on.
            Err(_) => {
                tokio::time::sleep(Duration::from_millis(20)).await;
                continue;
            }
        };
        let Ok(slot) = slots.clone().try_acquire_owned() else {
            drop(tcp);
            continue;
        };
        // Small frames must leave at once: without TCP_NODELAY a frame can wait for the client's
        // delayed acknowledgement of the previous one (up to 40 ms).
        let _ = tcp.set_nodelay(true);
        let service = TowerToHyperService::new(router.clone());
        let mut stop = stop.clone();
        tokio::spawn(async move {
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(header_timeout);
            let conn = builder
                .serve_connection(TokioIo::new(tcp), service)
                .with_upgrades();
            let mut conn = std::pin::pin!(conn);
            tokio::select! {
                _ = conn.as_mut() => {}
                () = stopped(&mut stop) => {
                    conn.as_mut().graceful_shutdown();
                    let _ = conn.await;
                }
            }
            drop(slot);
        });
    }
}

/// Resolves once the stop flag is set (the flag's guard is not held across an await).
async fn stopped(stop: &mut watch::Receiver<bool>) {
    let _ = stop.wait_for(|s| *s).await;
}

fn asset(mime: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, mime)], body).into_response()
}

async fn stats_handler(State(app): State<Arc<App>>) -> Json<crate::hub::Stats> {
    let mut s = lock(&app.hub).stats;
    merge_send_stats(&mut s, &app.send);
    Json(s)
}

/// True when a WebSocket request may open: no `Origin` header (not a browser: a script, a test,
/// a bridge), or an `Origin` whose host and port equal the request's `Host`. A browser always
/// sends `Origin`, so a page served from another site (another port on this machine included)
/// cannot move the reference, start trials or read the COM stream.
pub fn same_origin(headers: &axum::http::HeaderMap) -> bool {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return true;
    };
    let (Ok(origin), Some(Ok(host))) = (
        origin.to_str(),
        headers.get(header::HOST).map(|h| h.to_str()),
    ) else {
        return false;
    };
    let authority = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"));
    authority.is_some_and(|a| a.trim_end_matches('/').eq_ignore_ascii_case(host.trim()))
}

async fn ws_handler(
    ws: WebSocketUpgrade,
    headers: axum::http::HeaderMap,
    State(app): State<Arc<App>>,
) -> Response {
    if !same_origin(&headers) {
        app.send.refused_origin.fetch_add(1, Ordering::Relaxed);
        return (
            axum::http::StatusCode::FORBIDDEN,
            "comzmp live: WebSocket refused: the page comes from another origin",
        )
            .into_response();
    }
    ws.max_message_size(MAX_CLIENT_MESSAGE)
        .max_frame_size(MAX_CLIENT_MESSAGE)
        .on_upgrade(move |socket| client(socket, app))
}

async fn client(socket: WebSocket, app: Arc<App>) {
    let (mut tx, mut rx) = socket.split();
    let mut frames = app.frames.clone();
    let (hello, region, mut region_version) = {
        let mut h = lock(&app.hub);
        h.stats.clients += 1;
        (h.hello_message(), h.region_message(), h.region_version())
    };
    let mut shutdown = app.shutdown.clone();
    let mut last_newest = 0u64;
    let sender = async {
        // Every send is bounded in time: a client that stops reading is dropped, never waited on.
        macro_rules! send_or_drop {
            ($m:expr) => {
                match timeout(SEND_TIMEOUT, tx.send($m)).await {
                    Ok(Ok(())) => {}
                    _ => return,
                }
            };
        }
        for m in [hello, region] {
            send_or_drop!(Message::Text(m.into()));
        }
        loop {
            tokio::select! {
                r = frames.changed() => if r.is_err() { return },
                _ = shutdown.wait_for(|s| *s) => return,
            }
            let f = frames.borrow_and_update().clone();
            if f.region_version > region_version {
                let (m, v) = {
                    let h = lock(&app.hub);
                    (h.region_message(), h.region_version())
                };
                region_version = v;
                send_or_drop!(Message::Text(m.into()));
            }
            let age = f.built.elapsed();
            if age > MAX_FRAME_AGE {
                app.send.skipped.fetch_add(1, Ordering::Relaxed);
                continue;
            }
            send_or_drop!(Message::Text(f.text.clone()));
            app.send.sent.fetch_add(1, Ordering::Relaxed);
            if f.newest_sample > last_newest {
                last_newest = f.newest_sample;
                if let Some(a) = f.newest_arrival {
                    app.send.latency.record(a.elapsed());
                }
            }
            app.send
                .max_age_us
                .fetch_max(age.as_micros() as u64, Ordering::Relaxed);
        }
    };
    let receiver = async {
        while let Some(got) = rx.next().await {
            let msg = match got {
                Ok(m) => m,
                Err(e) => {
                    // A message over the size limit or a protocol error is the client's fault:
                    // counted. A connection that just went away is not. Either way it cannot go
                    // on.
                    if is_client_fault(e) {
                        app.send.malformed.fetch_add(1, Ordering::Relaxed);
                    }
                    return;
                }
            };
            match msg {
                Message::Text(t) => match parse_command(t.as_str()) {
                    Ok(c) => {
                        lock(&app.hub).apply(c);
                    }
                    Err(_) => {
                        app.send.malformed.fetch_add(1, Ordering::Relaxed);
                    }
                },
                Message::Binary(_) => {
                    app.send.malformed.fetch_add(1, Ordering::Relaxed);
                }
                Message::Close(_) => return,
                Message::Ping(_) | Message::Pong(_) => {}
            }
        }
    };
    tokio::select! {
        _ = sender => {},
        _ = receiver => {},
    }
    lock(&app.hub).stats.clients -= 1;
}

/// Publish a frame when one is due (see [`Hub::frame_due`]), and start the region's
/// recomputation when it is due. Called by the source right after it took samples, so a frame
/// carries a sample that has just arrived, and by the ticker, so frames keep coming when no samples
/// do.
fn publish_if_due(app: &Arc<App>, h: &mut Hub, now: Instant) {
    if !h.frame_due(now, app.period) {
        return;
    }
    merge_send_stats(&mut h.stats, &app.send);
    let frame = h.frame(now);
    app.publish.send_replace(Arc::new(frame.into()));
    let region = h
        .region_controller()
        .filter(|(cl, _)| !app.region_busy.load(Ordering::Relaxed) && h.region_due(cl, now));
    if let Some((cl, src)) = region {
        app.region_busy.store(true, Ordering::Relaxed);
        let app = app.clone();
        tokio::task::spawn_blocking(move || {
            let r = region_drawing(&cl, app.view, 120, src);
            lock(&app.hub).set_region(&cl, r, Instant::now());
            app.region_busy.store(false, Ordering::Relaxed);
        });
    }
}

/// Whether a WebSocket receive error is the client's doing (too big, not the protocol, not UTF-8)
/// rather than the connection going away.
fn is_client_fault(e: axum::Error) -> bool {
    use tungstenite::Error as E;
    use tungstenite::error::ProtocolError as P;
    match e.into_inner().downcast_ref::<E>() {
        // A client that goes away without a closing handshake (a closed tab) is no fault.
        Some(E::Protocol(P::ResetWithoutClosingHandshake)) => false,
        Some(E::Capacity(_) | E::Protocol(_) | E::Utf8(_)) => true,
        _ => false,
    }
}

async fn run_ticker(app: Arc<App>) {
    let mut tick = interval(Duration::from_millis(1));
    tick.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut shutdown = app.shutdown.clone();
    loop {
        tokio::select! {
            _ = tick.tick() => {},
            _ = shutdown.wait_for(|s| *s) => return,
        }
        let mut h = lock(&app.hub);
        // Frames come from the source while samples flow; the ticker fills in when they stop.
        if h.idle_for(Instant::now()) > Duration::from_millis(1) {
            publish_if_due(&app, &mut h, Instant::now());
        }
    }
}
