//! The packets of the QTM real-time protocol (Qualisys Track Manager's RT server, version 1.x,
//! little-endian port): framing, commands, and the data frame's 3D, 6D and force components.
//!
//! Every packet starts with its size in bytes (the 8-byte header included) and its type, both
//! `u32`. A data packet holds a timestamp (`i64`, microseconds), the frame number and the number of
//! components (`u32`), then each component as its size (its 8-byte header included), its type and
//! its body. Written by hand from the protocol's documentation: no Rust crate speaks it, and the
//! parser must count and skip what a real stream can carry (a truncated component, a count that
//! does not fit its component) instead of failing on it.

/// Largest packet accepted (bytes): far above any frame of markers and plates, below what a
/// corrupt size field would have the reader allocate.
pub const MAX_PACKET_BYTES: usize = 16 << 20;

/// A packet's type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketType {
    /// An error message from the server.
    Error,
    /// A command or its reply (text).
    Command,
    /// Parameters (XML text).
    Xml,
    /// A data frame.
    Data,
    /// No frame is available (QTM is not capturing or previewing).
    NoMoreData,
    /// An event (one byte).
    Event,
    /// Any other (C3D or QTM file, discovery): skipped.
    Other(u32),
}

impl PacketType {
    /// The type of the number on the wire.
    pub fn of(v: u32) -> Self {
        match v {
            0 => PacketType::Error,
            1 => PacketType::Command,
            2 => PacketType::Xml,
            3 => PacketType::Data,
            4 => PacketType::NoMoreData,
            6 => PacketType::Event,
            other => PacketType::Other(other),
        }
    }
    /// The number on the wire.
    pub fn code(self) -> u32 {
        match self {
            PacketType::Error => 0,
            PacketType::Command => 1,
            PacketType::Xml => 2,
            PacketType::Data => 3,
            PacketType::NoMoreData => 4,
            PacketType::Event => 6,
            PacketType::Other(v) => v,
        }
    }
}

/// Why bytes are no packet or no frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PacketError {
    /// A size field below the header or above [`MAX_PACKET_BYTES`]: the stream's framing is lost
    /// (the connection must be opened again).
    #[error("packet size {0} is outside 8 to {MAX_PACKET_BYTES} bytes: the stream is corrupt")]
    BadSize(u64),
    /// A data frame or one of its components is shorter than its fields say.
    #[error("data frame: {0}")]
    Malformed(String),
}

/// A packet cut out of the stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Packet {
    /// Its type.
    pub kind: PacketType,
    /// The bytes after the header.
    pub body: Vec<u8>,
}

impl Packet {
    /// The body as text, without its terminating NUL (commands, errors, XML).
    pub fn text(&self) -> String {
        let end = self
            .body
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(self.body.len());
        String::from_utf8_lossy(&self.body[..end]).into_owned()
    }
}

/// The bytes of a command packet (`text` and its NUL).
pub fn command(text: &str) -> Vec<u8> {
    packet(PacketType::Command, &[text.as_bytes(), &[0]].concat())
}

/// The bytes of a packet of type `kind` with `body`.
pub fn packet(kind: PacketType, body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(body.len() + 8);
    // Bodies are far below 4 GiB (MAX_PACKET_BYTES); a larger one would be a caller's bug.
    let size = u32::try_from(body.len() + 8).unwrap_or(u32::MAX);
    out.extend_from_slice(&size.to_le_bytes());
    out.extend_from_slice(&kind.code().to_le_bytes());
    out.extend_from_slice(body);
    out
}

/// Cuts packets out of a byte stream as it arrives.
#[derive(Debug, Default)]
pub struct Framer {
    buf: Vec<u8>,
}

impl Framer {
    /// Append received bytes.
    pub fn feed(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }
    /// The next whole packet, `Ok(None)` until one has arrived, or the framing error.
    pub fn next_packet(&mut self) -> Result<Option<Packet>, PacketError> {
        if self.buf.len() < 8 {
            return Ok(None);
        }
        let size = u32_at(&self.buf, 0) as usize;
        if !(8..=MAX_PACKET_BYTES).contains(&size) {
            return Err(PacketError::BadSize(size as u64));
        }
        if self.buf.len() < size {
            return Ok(None);
        }
        let kind = PacketType::of(u32_at(&self.buf, 4));
        let body = self.buf[8..size].to_vec();
        self.buf.drain(..size);
        Ok(Some(Packet { kind, body }))
    }
}

/// One marker or body position (mm, QTM's lab frame); NaN where QTM has none this frame.
pub type Position = [f32; 3];

/// One force sample of a plate: force (N), moment (N m), application point (mm), in the frame QTM
/// is set to send (its force data's coordinate system: local to the plate, or the lab's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSample {
    /// Force.
    pub force_n: [f32; 3],
    /// Moment.
    pub moment_n_m: [f32; 3],
    /// Application point (the centre of pressure).
    pub point_mm: [f32; 3],
}

/// A plate's force samples in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateForces {
    /// QTM's force plate id (1-based).
    pub id: u32,
    /// Its samples since the last frame (one with the `ForceSingle` component).
    pub samples: Vec<ForceSample>,
}

/// A data frame: the components comzmp reads (3D markers, 6D bodies, forces); others are skipped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// QTM's timestamp (µs).
    pub timestamp_us: i64,
    /// Frame number.
    pub frame: u32,
    /// Labelled markers in the order of the parameters' labels (3D, with or without residuals).
    pub markers: Option<Vec<Position>>,
    /// Rigid bodies' positions in the order of the parameters' bodies (6D or 6D Euler, with or
    /// without residuals).
    pub bodies: Option<Vec<Position>>,
    /// Force plates (Force or ForceSingle).
    pub plates: Option<Vec<PlateForces>>,
    /// Components of other types, skipped.
    pub skipped: u32,
}

/// Component types on the wire.
mod component {
    pub const THREE_D: u32 = 1;
    pub const FORCE: u32 = 4;
    pub const SIX_D: u32 = 5;
    pub const SIX_D_EULER: u32 = 6;
    pub const THREE_D_RES: u32 = 9;
    pub const SIX_D_RES: u32 = 11;
    pub const SIX_D_EULER_RES: u32 = 12;
    pub const FORCE_SINGLE: u32 = 15;
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// A bounds-checked little-endian reader over a component's body.
struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
    what: &'static str,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], PacketError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(PacketError::Malformed(format!(
                "{} component ends after {} bytes, {} more needed",
                self.what,
                self.b.len(),
                self.at + n - self.b.len()
            )));
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, PacketError> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn f32s<const N: usize>(&mut self) -> Result<[f32; N], PacketError> {
        let s = self.take(4 * N)?;
        Ok(std::array::from_fn(|k| {
            f32::from_le_bytes([s[4 * k], s[4 * k + 1], s[4 * k + 2], s[4 * k + 3]])
        }))
    }
    /// A count of items of `item` bytes each that must fit in what is left.
    fn count(&mut self, item: usize) -> Result<usize, PacketError> {
        let n = self.u32()? as usize;
        let left = self.b.len() - self.at;
        if n.checked_mul(item).is_none_or(|need| need > left) {
            return Err(PacketError::Malformed(format!(
                "{} component counts {n} items of {item} bytes in {left} bytes",
                self.what
            )));
        }
        Ok(n)
    }
}

/// Parse a data packet's body.
pub fn parse_frame(body: &[u8]) -> Result<Frame, PacketError> {
    if body.len() < 16 {
        return Err(PacketError::Malformed(format!(
            "{} bytes, under the 16 of its header",
            body.len()
        )));
    }
    let mut ts = [0u8; 8];
    ts.copy_from_slice(&body[..8]);
    let mut f = Frame {
        timestamp_us: i64::from_le_bytes(ts),
        frame: u32_at(body, 8),
        ..Frame::default()
    };
    let n = u32_at(body, 12);
    let mut at = 16usize;
    for k in 0..n {
        if body.len() - at < 8 {
            return Err(PacketError::Malformed(format!(
                "component {} of {n} is missing",
                k + 1
            )));
        }
        let size = u32_at(body, at) as usize;
        let kind = u32_at(body, at + 4);
        if size < 8 || size > body.len() - at {
            return Err(PacketError::Malformed(format!(
                "component {} of {n} says {size} bytes, {} are left",
                k + 1,
                body.len() - at
            )));
        }
        let comp = &body[at + 8..at + size];
        at += size;
        match kind {
            component::THREE_D | component::THREE_D_RES => {
                let res = usize::from(kind == component::THREE_D_RES);
                f.markers = Some(positions(comp, "3D", 12 + 4 * res, 4)?);
            }
            component::SIX_D | component::SIX_D_RES => {
                let res = usize::from(kind == component::SIX_D_RES);
                f.bodies = Some(positions(comp, "6D", 48 + 4 * res, 4)?);
            }
            component::SIX_D_EULER | component::SIX_D_EULER_RES => {
                let res = usize::from(kind == component::SIX_D_EULER_RES);
                f.bodies = Some(positions(comp, "6D Euler", 24 + 4 * res, 4)?);
            }
            component::FORCE => f.plates = Some(forces(comp, false)?),
            component::FORCE_SINGLE => f.plates = Some(forces(comp, true)?),
            _ => f.skipped += 1,
        }
    }
    Ok(f)
}

/// Positions of a 3D or 6D component: a count, `extra` bytes (the 2D drop and out-of-sync
/// rates), then items of `item` bytes whose first 12 are the position.
fn positions(
    comp: &[u8],
    what: &'static str,
    item: usize,
    extra: usize,
) -> Result<Vec<Position>, PacketError> {
    let mut c = Cursor {
        b: comp,
        at: 0,
        what,
    };
    let n = c.u32()? as usize;
    c.take(extra)?;
    let left = comp.len() - c.at;
    if n.checked_mul(item).is_none_or(|need| need > left) {
        return Err(PacketError::Malformed(format!(
            "{what} component counts {n} items of {item} bytes in {left} bytes"
        )));
    }
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push(c.f32s::<3>()?);
        c.take(item - 12)?;
    }
    Ok(out)
}

/// The plates of a Force (`single`: ForceSingle) component.
fn forces(comp: &[u8], single: bool) -> Result<Vec<PlateForces>, PacketError> {
    let what = if single { "ForceSingle" } else { "Force" };
    let mut c = Cursor {
        b: comp,
        at: 0,
        what,
    };
    let n = c.count(if single { 40 } else { 12 })?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let id = c.u32()?;
        let m = if single {
            1
        } else {
            let m = c.count(36)?;
            // The force number (of the first sample) is not needed.
            c.u32()?;
            m
        };
        let mut samples = Vec::with_capacity(m);
        for _ in 0..m {
            let [fx, fy, fz, mx, my, mz, px, py, pz] = c.f32s::<9>()?;
            samples.push(ForceSample {
                force_n: [fx, fy, fz],
                moment_n_m: [mx, my, mz],
                point_mm: [px, py, pz],
            });
        }
        out.push(PlateForces { id, samples });
    }
    Ok(out)
}

/// The bytes of a data packet for `frame` (3D, 6D and Force components where present): what the
/// fake server of the tests and the benchmark sends.
pub fn encode_frame(frame: &Frame) -> Vec<u8> {
    let mut body = Vec::new();
    body.extend_from_slice(&frame.timestamp_us.to_le_bytes());
    body.extend_from_slice(&frame.frame.to_le_bytes());
    let mut comps: Vec<(u32, Vec<u8>)> = Vec::new();
    let f32s = |out: &mut Vec<u8>, v: &[f32]| {
        for x in v {
            out.extend_from_slice(&x.to_le_bytes());
        }
    };
    let len32 = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    if let Some(m) = &frame.markers {
        let mut c = len32(m.len()).to_le_bytes().to_vec();
        c.extend_from_slice(&[0; 4]);
        for p in m {
            f32s(&mut c, p);
        }
        comps.push((component::THREE_D, c));
    }
    if let Some(b) = &frame.bodies {
        let mut c = len32(b.len()).to_le_bytes().to_vec();
        c.extend_from_slice(&[0; 4]);
        for p in b {
            f32s(&mut c, p);
            f32s(&mut c, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        }
        comps.push((component::SIX_D, c));
    }
    if let Some(plates) = &frame.plates {
        let mut c = len32(plates.len()).to_le_bytes().to_vec();
        for p in plates {
            c.extend_from_slice(&p.id.to_le_bytes());
            c.extend_from_slice(&len32(p.samples.len()).to_le_bytes());
            c.extend_from_slice(&frame.frame.to_le_bytes());
            for s in &p.samples {
                f32s(&mut c, &s.force_n);
                f32s(&mut c, &s.moment_n_m);
                f32s(&mut c, &s.point_mm);
            }
        }
        comps.push((component::FORCE, c));
    }
    body.extend_from_slice(&len32(comps.len()).to_le_bytes());
    for (kind, c) in comps {
        body.extend_from_slice(&len32(c.len() + 8).to_le_bytes());
        body.extend_from_slice(&kind.to_le_bytes());
        body.extend_from_slice(&c);
    }
    packet(PacketType::Data, &body)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample_frame() -> Frame {
        Frame {
            timestamp_us: 1_234_567,
            frame: 42,
            markers: Some(vec![[1.0, 2.0, 3.0], [f32::NAN, f32::NAN, f32::NAN]]),
            bodies: Some(vec![[10.0, -20.0, 900.0]]),
            plates: Some(vec![
                PlateForces {
                    id: 1,
                    samples: vec![
                        ForceSample {
                            force_n: [1.0, 2.0, -300.0],
                            moment_n_m: [0.1, 0.2, 0.3],
                            point_mm: [100.0, 50.0, 0.0],
                        };
                        10
                    ],
                },
                PlateForces {
                    id: 2,
                    samples: vec![],
                },
            ]),
            skipped: 0,
        }
    }

    #[test]
    fn a_frame_survives_its_encoding_and_the_framer_cuts_packets_at_any_split() {
        let f = sample_frame();
        let mut bytes = command("Version 1.20");
        bytes.extend(encode_frame(&f));
        bytes.extend(packet(PacketType::Event, &[3]));
        for split in [1, 7, 8, 9, 30, bytes.len() - 1] {
            let mut fr = Framer::default();
            let mut got = Vec::new();
            for chunk in bytes.chunks(split) {
                fr.feed(chunk);
                while let Some(p) = fr.next_packet().unwrap() {
                    got.push(p);
                }
            }
            assert_eq!(got.len(), 3, "split {split}");
            assert_eq!(got[0].kind, PacketType::Command);
            assert_eq!(got[0].text(), "Version 1.20");
            assert_eq!(got[1].kind, PacketType::Data);
            let back = parse_frame(&got[1].body).unwrap();
            assert_eq!(back.timestamp_us, f.timestamp_us);
            assert_eq!(back.frame, 42);
            assert_eq!(back.bodies, f.bodies);
            assert_eq!(back.plates, f.plates);
            let m = back.markers.unwrap();
            // Bit-exact through the wire (f32 in, f32 out).
            assert_eq!(m[0].map(f32::to_bits), [1.0f32, 2.0, 3.0].map(f32::to_bits));
            assert!(m[1].iter().all(|v| v.is_nan()));
            assert_eq!(got[2].kind, PacketType::Event);
            assert_eq!(got[2].body, vec![3]);
        }
    }

    #[test]
    fn bad_sizes_and_short_components_are_errors() {
        let mut fr = Framer::default();
        fr.feed(&[4, 0, 0, 0, 3, 0, 0, 0]);
        assert_eq!(fr.next_packet(), Err(PacketError::BadSize(4)));
        let mut fr = Framer::default();
        fr.feed(&u32::MAX.to_le_bytes());
        fr.feed(&[3, 0, 0, 0]);
        assert!(matches!(fr.next_packet(), Err(PacketError::BadSize(_))));
        let bytes = encode_frame(&sample_frame());
        let body = &bytes[8..];
        // Every truncation of a frame is an error, never a panic or a shorter frame.
        for cut in 0..body.len() {
            assert!(parse_frame(&body[..cut]).is_err(), "cut at {cut}");
        }
        // A marker count beyond the component.
        let mut b = body.to_vec();
        let first = 16 + 8;
        b[first..first + 4].copy_from_slice(&1_000_000u32.to_le_bytes());
        assert!(
            parse_frame(&b)
                .unwrap_err()
                .to_string()
                .contains("3D component counts 1000000")
        );
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic_the_parser_or_the_framer(
            bytes in prop::collection::vec(any::<u8>(), 0..400),
        ) {
            let _ = parse_frame(&bytes);
            let mut fr = Framer::default();
            fr.feed(&bytes);
            for _ in 0..10 {
                match fr.next_packet() {
                    Ok(Some(p)) => { let _ = parse_frame(&p.body); }
                    _ => break,
                }
            }
        }

        #[test]
        fn corrupting_one_byte_of_a_frame_never_panics(at in 0usize..400, v in any::<u8>()) {
            let mut b = encode_frame(&sample_frame())[8..].to_vec();
            let at = at % b.len();
            b[at] = v;
            let _ = parse_frame(&b);
        }
    }
}
