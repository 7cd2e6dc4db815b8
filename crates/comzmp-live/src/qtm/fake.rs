//! A stand-in for QTM's real-time server, for the tests and the latency benchmark: it greets,
//! answers `Version`, `GetParameters` (the markers' and bodies' names given) and `StreamFrames`,
//! then sends its frames at their rate; it can send malformed frames among them and drop the
//! first connection part-way (a client must reconnect and get the rest).

use super::packet::{Frame, PacketType, encode_frame, packet};
use super::packet::{Framer, command};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// What the fake server sends.
#[derive(Debug, Clone)]
pub struct FakeQtm {
    /// Labels of the 3D markers.
    pub markers: Vec<String>,
    /// Names of the 6D bodies.
    pub bodies: Vec<String>,
    /// The frames, in order (their time stamps are sent as they are).
    pub frames: Vec<Frame>,
    /// Frames per second.
    pub rate_hz: f64,
    /// After this many frames, drop the first connection.
    pub drop_after: Option<usize>,
    /// Before every `n`th frame, a malformed data packet (a 3D count beyond its component).
    pub malformed_every: Option<usize>,
    /// The newest protocol version 1.x it accepts (`x`; 20 by default as QTM 2024's).
    pub newest_minor: u32,
}

impl FakeQtm {
    /// The parameters XML of its names.
    pub fn xml(&self) -> String {
        let mut x = String::from("<QTM_Parameters_Ver_1.20><The_3D>");
        for m in &self.markers {
            x += &format!("<Label><Name>{m}</Name></Label>");
        }
        x += "</The_3D><The_6D>";
        for b in &self.bodies {
            x += &format!("<Body><Name>{b}</Name></Body>");
        }
        x += "</The_6D></QTM_Parameters_Ver_1.20>";
        x
    }

    /// Listen on a free loopback port; serve connections until the task is dropped. Returns the
    /// address and the count of frames sent so far (shared by all connections).
    pub async fn serve(self) -> std::io::Result<(SocketAddr, Arc<AtomicUsize>)> {
        let listener = TcpListener::bind("127.0.0.1:0").await?;
        let addr = listener.local_addr()?;
        let sent = Arc::new(AtomicUsize::new(0));
        let me = Arc::new(self);
        let counter = sent.clone();
        tokio::spawn(async move {
            let mut connection = 0usize;
            while let Ok((tcp, _)) = listener.accept().await {
                connection += 1;
                let (me, counter) = (me.clone(), counter.clone());
                tokio::spawn(async move {
                    let _ = me.connection(tcp, connection == 1, &counter).await;
                });
            }
        });
        Ok((addr, sent))
    }

    async fn connection(
        &self,
        mut tcp: TcpStream,
        first: bool,
        sent: &AtomicUsize,
    ) -> std::io::Result<()> {
        tcp.set_nodelay(true)?;
        tcp.write_all(&command("QTM RT Interface connected"))
            .await?;
        let mut framer = Framer::default();
        let mut buf = vec![0u8; 4096];
        loop {
            let p = loop {
                if let Ok(Some(p)) = framer.next_packet() {
                    break p;
                }
                let n = tcp.read(&mut buf).await?;
                if n == 0 {
                    return Ok(());
                }
                framer.feed(&buf[..n]);
            };
            let text = p.text();
            if let Some(v) = text.strip_prefix("Version ") {
                let minor = v
                    .trim()
                    .strip_prefix("1.")
                    .and_then(|m| m.parse::<u32>().ok());
                match minor {
                    Some(m) if m <= self.newest_minor => {
                        tcp.write_all(&command(&format!("Version set to 1.{m}")))
                            .await?;
                    }
                    _ => {
                        tcp.write_all(&packet(PacketType::Error, b"Version NOT supported\0"))
                            .await?;
                    }
                }
            } else if text.starts_with("GetParameters") {
                tcp.write_all(&packet(
                    PacketType::Xml,
                    &[self.xml().as_bytes(), &[0]].concat(),
                ))
                .await?;
            } else if text.starts_with("StreamFrames") {
                break;
            } else {
                tcp.write_all(&packet(PacketType::Error, b"Parse error\0"))
                    .await?;
            }
        }
        let start = Instant::now();
        let from = sent.load(Ordering::SeqCst);
        for (k, f) in self.frames.iter().enumerate().skip(from) {
            let due = Duration::from_secs_f64((k - from) as f64 / self.rate_hz);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                tokio::time::sleep(wait).await;
            }
            if first && self.drop_after == Some(k) {
                return Ok(());
            }
            if self.malformed_every.is_some_and(|n| k % n == n - 1) {
                let mut bad = encode_frame(&Frame {
                    markers: Some(vec![[0.0; 3]]),
                    ..f.clone()
                });
                // The 3D count (after the 8-byte packet header, 16-byte frame header and 8-byte
                // component header) made far larger than the component.
                bad[32..36].copy_from_slice(&1_000_000u32.to_le_bytes());
                tcp.write_all(&bad).await?;
            }
            tcp.write_all(&encode_frame(f)).await?;
            sent.store(k + 1, Ordering::SeqCst);
        }
        tcp.write_all(&packet(PacketType::NoMoreData, &[])).await?;
        Ok(())
    }
}
