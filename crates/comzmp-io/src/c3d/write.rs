//! Writing C3D files: Intel processor, float storage, points in mm, analog channels unscaled
//! (`SCALE = 1`, `OFFSET = 0`, `GEN_SCALE = 1`) in the units the caller names, force platforms and
//! events. Read back by this crate's reader and by ezc3d (a cross-check script in `scripts/`).

use super::{C3d, C3dError, Event};
use crate::forceplate::{PlateError, plate_count, plate_info};

/// One analog channel to write.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteAnalog {
    /// Label.
    pub label: String,
    /// Description.
    pub description: String,
    /// Unit written to `ANALOG:UNITS` (the values are in this unit).
    pub unit: String,
    /// One value per analog sample.
    pub values: Vec<f64>,
}

/// One force platform to write.
#[derive(Debug, Clone, PartialEq)]
pub struct WritePlate {
    /// `FORCE_PLATFORM:TYPE` (1 to 4).
    pub kind: u8,
    /// Corners in the lab (m), in the C3D order (+x+y, -x+y, -x-y, +x-y of the plate).
    pub corners_m: [[f64; 3]; 4],
    /// `ORIGIN` (m), plate frame.
    pub origin_m: [f64; 3],
    /// Analog channels (1-based), 6 for types 1, 2 and 4, 8 for type 3.
    pub channels: Vec<usize>,
    /// `CAL_MATRIX` (6x6, row-major) for type 4.
    pub cal_matrix: Option<[[f64; 6]; 6]>,
    /// `FPCOPPOLY` (Kistler COP correction, 12 coefficients) for type 3.
    pub cop_poly: Option<[f64; 12]>,
}

/// A C3D file to write.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct C3dWriter {
    /// Point frame rate (Hz).
    pub point_rate_hz: f64,
    /// Point labels and descriptions.
    pub points: Vec<(String, String)>,
    /// Positions (m, lab), frame-major; NaN marks an invalid sample.
    pub positions_m: Vec<[f64; 3]>,
    /// Number of frames (needed when there are no points).
    pub n_frames: usize,
    /// Analog samples per point frame (analog rate / point rate, an integer).
    pub analog_per_frame: usize,
    /// Analog channels.
    pub analog: Vec<WriteAnalog>,
    /// Force platforms.
    pub plates: Vec<WritePlate>,
    /// Events.
    pub events: Vec<Event>,
    /// Free text for the `MANUFACTURER:SOFTWARE` parameter.
    pub software: String,
    /// `FORCE_PLATFORM:ZERO` (first and last baseline frames; `[0, 0]` or last < first: none).
    pub zero_frames: [i64; 2],
    /// Number of the first frame (1 for a new recording; a converted file keeps its own, so that
    /// its times and events stay where they were).
    pub first_frame: u32,
}

enum Val {
    Chars(Vec<u8>, Vec<usize>),
    Ints(Vec<i16>, Vec<usize>),
    Floats(Vec<f32>, Vec<usize>),
}

struct Params {
    groups: Vec<(String, String)>,
    params: Vec<(usize, String, Val)>,
}

impl Params {
    fn group(&mut self, name: &str, desc: &str) -> usize {
        if let Some(i) = self.groups.iter().position(|g| g.0 == name) {
            return i + 1;
        }
        self.groups.push((name.to_string(), desc.to_string()));
        self.groups.len()
    }
    fn ints(&mut self, g: &str, name: &str, v: Vec<i64>, dims: Vec<usize>) {
        let id = self.group(g, "");
        // Counts above 32767 are stored as their 16-bit pattern (readers take them as unsigned).
        let v = v
            .into_iter()
            .map(|x| x.clamp(-32768, 65535) as u16 as i16)
            .collect();
        self.params.push((id, name.to_string(), Val::Ints(v, dims)));
    }
    fn int(&mut self, g: &str, name: &str, v: i64) {
        self.ints(g, name, vec![v], vec![]);
    }
    fn floats(&mut self, g: &str, name: &str, v: Vec<f64>, dims: Vec<usize>) {
        let id = self.group(g, "");
        let v = v.into_iter().map(|x| x as f32).collect();
        self.params
            .push((id, name.to_string(), Val::Floats(v, dims)));
    }
    fn float(&mut self, g: &str, name: &str, v: f64) {
        self.floats(g, name, vec![v], vec![]);
    }
    fn string(&mut self, g: &str, name: &str, s: &str) {
        let id = self.group(g, "");
        let b = s.as_bytes().iter().take(255).copied().collect::<Vec<u8>>();
        let n = b.len();
        self.params
            .push((id, name.to_string(), Val::Chars(b, vec![n])));
    }
    /// A list of strings as `NAME`, `NAME2`, ... of at most 255 entries each.
    fn strings(&mut self, g: &str, name: &str, list: &[String]) {
        let id = self.group(g, "");
        let chunks: Vec<&[String]> = if list.is_empty() {
            vec![&[]]
        } else {
            list.chunks(255).collect()
        };
        for (k, chunk) in chunks.into_iter().enumerate() {
            let len = chunk
                .iter()
                .map(|s| s.len().min(255))
                .max()
                .unwrap_or(0)
                .max(1);
            let mut b = Vec::with_capacity(len * chunk.len());
            for s in chunk {
                let mut t: Vec<u8> = s.as_bytes().iter().take(len).copied().collect();
                t.resize(len, b' ');
                b.extend(t);
            }
            let pname = if k == 0 {
                name.to_string()
            } else {
                format!("{name}{}", k + 1)
            };
            self.params
                .push((id, pname, Val::Chars(b, vec![len, chunk.len()])));
        }
    }

    fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let name_bytes = |n: &str| -> Vec<u8> { n.as_bytes().iter().take(127).copied().collect() };
        for (i, (name, desc)) in self.groups.iter().enumerate() {
            let nb = name_bytes(name);
            let d: Vec<u8> = desc.as_bytes().iter().take(255).copied().collect();
            out.push(nb.len() as u8);
            out.push((-(i as i64 + 1)) as i8 as u8);
            out.extend(&nb);
            let next = 2 + 1 + d.len();
            out.extend((next as u16).to_le_bytes());
            out.push(d.len() as u8);
            out.extend(&d);
        }
        let n = self.params.len();
        for (k, (gid, name, val)) in self.params.iter().enumerate() {
            let nb = name_bytes(name);
            let mut body = Vec::new();
            let (ty, dims, data): (i8, &Vec<usize>, Vec<u8>) = match val {
                Val::Chars(b, d) => (-1, d, b.clone()),
                Val::Ints(v, d) => (2, d, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
                Val::Floats(v, d) => (4, d, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
            };
            body.push(ty as u8);
            body.push(dims.len() as u8);
            for &d in dims {
                body.push(d.min(255) as u8);
            }
            body.extend(data);
            body.push(0); // no description
            out.push(nb.len() as u8);
            out.push(*gid as u8);
            out.extend(&nb);
            let next = if k + 1 == n { 0 } else { 2 + body.len() };
            out.extend((next as u16).to_le_bytes());
            out.extend(body);
        }
        out
    }
}

impl C3dWriter {
    /// Everything a read file holds, to write again: points, analog channels in their source units,
    /// force platforms (corners, stored ORIGIN, channels, CAL_MATRIX, ZERO) and events.
    pub fn from_c3d(c: &C3d, name: &str) -> Result<Self, PlateError> {
        let mut plates = Vec::new();
        for k in 1..=plate_count(c) {
            let info = plate_info(c, k, name)?;
            plates.push(WritePlate {
                kind: info.kind as u8,
                corners_m: info.corners_m,
                origin_m: info.origin_stored_m,
                channels: info.channels.iter().map(|c| c + 1).collect(),
                cal_matrix: info.cal_matrix,
                cop_poly: info.cop_poly,
            });
        }
        let analog = c
            .analog
            .channels
            .iter()
            .enumerate()
            .map(|(k, ch)| WriteAnalog {
                label: ch.label.clone(),
                description: ch.description.clone(),
                unit: ch.source_unit.clone(),
                values: c
                    .analog
                    .channel(k)
                    .iter()
                    .map(|v| v / ch.si_factor)
                    .collect(),
            })
            .collect();
        let z = c
            .parameters
            .ints("FORCE_PLATFORM", "ZERO")
            .unwrap_or_default();
        Ok(C3dWriter {
            point_rate_hz: c.points.rate_hz,
            points: c
                .points
                .info
                .iter()
                .map(|p| (p.label.clone(), p.description.clone()))
                .collect(),
            positions_m: c.points.positions_m.clone(),
            n_frames: c
                .points
                .n_frames()
                .max(c.analog.n_samples() / c.analog.samples_per_frame.max(1)),
            analog_per_frame: c.analog.samples_per_frame,
            analog,
            plates,
            events: c.events.clone(),
            software: String::new(),
            zero_frames: [
                z.first().copied().unwrap_or(0),
                z.get(1).copied().unwrap_or(0),
            ],
            first_frame: c.first_frame.max(1),
        })
    }

    /// Frames to write.
    fn frames(&self) -> usize {
        if self.points.is_empty() {
            self.n_frames
        } else {
            self.positions_m.len() / self.points.len()
        }
    }

    /// Encode the file.
    pub fn to_bytes(&self) -> Result<Vec<u8>, C3dError> {
        let bad = |p: String| C3dError::Malformed {
            path: "<output>".into(),
            problem: p,
        };
        let frames = self.frames();
        if !self.points.is_empty() && self.positions_m.len() != frames * self.points.len() {
            return Err(bad("positions are not a whole number of frames".into()));
        }
        let spf = if self.analog.is_empty() {
            0
        } else {
            self.analog_per_frame.max(1)
        };
        for a in &self.analog {
            if a.values.len() != frames * spf {
                return Err(bad(format!(
                    "analog channel {} has {} samples; {frames} frames x {spf} need {}",
                    a.label,
                    a.values.len(),
                    frames * spf
                )));
            }
        }
        if self.point_rate_hz.is_nan() || self.point_rate_hz <= 0.0 {
            return Err(bad("the point rate must be positive".into()));
        }
        let n_points = self.points.len();
        let n_ch = self.analog.len();
        let mut p = Params {
            groups: Vec::new(),
            params: Vec::new(),
        };
        p.group("POINT", "3-D point parameters");
        p.group("ANALOG", "Analog data parameters");
        p.group("FORCE_PLATFORM", "Force platform parameters");
        p.group("TRIAL", "Trial information");
        p.group("EVENT", "Events");
        p.group("MANUFACTURER", "Software that wrote the file");
        p.int("POINT", "USED", n_points as i64);
        p.float("POINT", "SCALE", -0.01);
        p.float("POINT", "RATE", self.point_rate_hz);
        if frames > 65535 {
            p.float("POINT", "FRAMES", frames as f64);
        } else {
            p.int("POINT", "FRAMES", frames as i64);
        }
        p.string("POINT", "UNITS", "mm");
        let labels: Vec<String> = self.points.iter().map(|x| x.0.clone()).collect();
        let descs: Vec<String> = self.points.iter().map(|x| x.1.clone()).collect();
        p.strings("POINT", "LABELS", &labels);
        p.strings("POINT", "DESCRIPTIONS", &descs);
        p.int("ANALOG", "USED", n_ch as i64);
        let al: Vec<String> = self.analog.iter().map(|a| a.label.clone()).collect();
        let ad: Vec<String> = self.analog.iter().map(|a| a.description.clone()).collect();
        let au: Vec<String> = self.analog.iter().map(|a| a.unit.clone()).collect();
        p.strings("ANALOG", "LABELS", &al);
        p.strings("ANALOG", "DESCRIPTIONS", &ad);
        p.strings("ANALOG", "UNITS", &au);
        p.floats("ANALOG", "SCALE", vec![1.0; n_ch], vec![n_ch]);
        p.ints("ANALOG", "OFFSET", vec![0; n_ch], vec![n_ch]);
        p.float("ANALOG", "GEN_SCALE", 1.0);
        p.float("ANALOG", "RATE", self.point_rate_hz * spf as f64);
        p.string("ANALOG", "FORMAT", "SIGNED");
        p.int("ANALOG", "BITS", 16);
        let np = self.plates.len();
        p.int("FORCE_PLATFORM", "USED", np as i64);
        p.ints(
            "FORCE_PLATFORM",
            "TYPE",
            self.plates.iter().map(|x| x.kind as i64).collect(),
            vec![np],
        );
        p.ints("FORCE_PLATFORM", "ZERO", self.zero_frames.to_vec(), vec![2]);
        let mut corners = Vec::new();
        let mut origin = Vec::new();
        let max_ch = self
            .plates
            .iter()
            .map(|x| x.channels.len())
            .max()
            .unwrap_or(6);
        let mut chans = Vec::new();
        for pl in &self.plates {
            for c in &pl.corners_m {
                corners.extend(c.iter().map(|v| v * 1e3));
            }
            origin.extend(pl.origin_m.iter().map(|v| v * 1e3));
            for k in 0..max_ch {
                chans.push(pl.channels.get(k).copied().unwrap_or(0) as i64);
            }
        }
        p.floats("FORCE_PLATFORM", "CORNERS", corners, vec![3, 4, np]);
        p.floats("FORCE_PLATFORM", "ORIGIN", origin, vec![3, np]);
        p.ints("FORCE_PLATFORM", "CHANNEL", chans, vec![max_ch, np]);
        if self.plates.iter().any(|x| x.cal_matrix.is_some()) {
            let mut cal = Vec::new();
            for pl in &self.plates {
                let m = pl.cal_matrix.unwrap_or_else(|| {
                    let mut id = [[0.0; 6]; 6];
                    for (i, row) in id.iter_mut().enumerate() {
                        row[i] = 1.0;
                    }
                    id
                });
                // Column-major: the first index varies fastest.
                for j in 0..6 {
                    for row in &m {
                        cal.push(row[j]);
                    }
                }
            }
            p.floats("FORCE_PLATFORM", "CAL_MATRIX", cal, vec![6, 6, np]);
        }
        if self.plates.iter().any(|x| x.cop_poly.is_some()) {
            let poly: Vec<f64> = self
                .plates
                .iter()
                .flat_map(|pl| pl.cop_poly.unwrap_or([0.0; 12]))
                .collect();
            p.floats("FORCE_PLATFORM", "FPCOPPOLY", poly, vec![12, np]);
        }
        let first = i64::from(self.first_frame.max(1));
        p.ints(
            "TRIAL",
            "ACTUAL_START_FIELD",
            vec![first & 0xffff, first >> 16],
            vec![2],
        );
        let end = first + frames as i64 - 1;
        p.ints(
            "TRIAL",
            "ACTUAL_END_FIELD",
            vec![end & 0xffff, end >> 16],
            vec![2],
        );
        let ne = self.events.len();
        p.int("EVENT", "USED", ne as i64);
        let el: Vec<String> = self.events.iter().map(|e| e.label.clone()).collect();
        let ec: Vec<String> = self.events.iter().map(|e| e.context.clone()).collect();
        p.strings("EVENT", "LABELS", &el);
        p.strings("EVENT", "CONTEXTS", &ec);
        let mut times = Vec::new();
        for e in &self.events {
            let m = (e.time_s / 60.0).floor();
            times.push(m);
            times.push(e.time_s - 60.0 * m);
        }
        p.floats("EVENT", "TIMES", times, vec![2, ne]);
        let sw = if self.software.is_empty() {
            format!("comzmp {}", env!("CARGO_PKG_VERSION"))
        } else {
            self.software.clone()
        };
        p.string("MANUFACTURER", "SOFTWARE", &sw);

        // DATA_START depends on the size of the parameter section, which holds it: encode once with
        // a provisional value, then again with the final one (same size).
        p.int("POINT", "DATA_START", 0);
        let mut enc = p.encode();
        let pblocks = (4 + enc.len()).div_ceil(512);
        let data_start = 2 + pblocks;
        if let Some(last) = p.params.iter_mut().rev().find(|x| x.1 == "DATA_START") {
            last.2 = Val::Ints(vec![data_start as i16], vec![]);
        }
        enc = p.encode();

        let mut out = vec![0u8; 512];
        out[0] = 2;
        out[1] = 0x50;
        let put16 =
            |o: &mut Vec<u8>, at: usize, v: u16| o[at..at + 2].copy_from_slice(&v.to_le_bytes());
        put16(&mut out, 2, n_points as u16);
        put16(&mut out, 4, (n_ch * spf) as u16);
        put16(&mut out, 6, first.min(65535) as u16);
        put16(&mut out, 8, end.clamp(0, 65535) as u16);
        put16(&mut out, 10, 10);
        out[12..16].copy_from_slice(&(-0.01f32).to_le_bytes());
        put16(&mut out, 16, data_start as u16);
        put16(&mut out, 18, spf as u16);
        out[20..24].copy_from_slice(&(self.point_rate_hz as f32).to_le_bytes());
        // Parameter section.
        let mut ps = vec![0x01, 0x50, pblocks as u8, 84];
        ps.extend(enc);
        ps.resize(pblocks * 512, 0);
        out.extend(ps);
        // Data.
        out.reserve(frames * (n_points * 16 + n_ch * spf * 4));
        for f in 0..frames {
            for k in 0..n_points {
                let q = self.positions_m[f * n_points + k];
                if q.iter().all(|v| v.is_finite()) {
                    for v in q {
                        out.extend(((v * 1e3) as f32).to_le_bytes());
                    }
                    out.extend(0.0f32.to_le_bytes());
                } else {
                    for _ in 0..3 {
                        out.extend(0.0f32.to_le_bytes());
                    }
                    out.extend((-1.0f32).to_le_bytes());
                }
            }
            for s in 0..spf {
                for a in &self.analog {
                    out.extend((a.values[f * spf + s] as f32).to_le_bytes());
                }
            }
        }
        let padded = out.len().div_ceil(512) * 512;
        out.resize(padded, 0);
        Ok(out)
    }
}
