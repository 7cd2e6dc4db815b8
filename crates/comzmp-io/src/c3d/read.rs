//! Decoding a C3D file from bytes.

use super::params::{self, Parameters};
use super::{
    Analog, AnalogChannel, C3d, C3dError, Event, PointInfo, Points, Processor, analog_unit,
    length_unit,
};

/// Largest point (frame) rate taken from a file (Hz): motion capture runs at up to a few kHz; a
/// larger value is a damaged parameter (it once sized buffers by the exabyte).
pub const MAX_POINT_RATE_HZ: f64 = 1e5;
/// Largest analog rate taken from a file (Hz).
pub const MAX_ANALOG_RATE_HZ: f64 = 1e6;

/// A rate from the parameter section, or the fallback (with a warning) where the parameter is not a
/// finite rate in (0, `max`]; an error naming both when neither is.
fn checked_rate(
    path: &str,
    name: &str,
    given: Option<f64>,
    fallback: f64,
    fallback_name: &str,
    max: f64,
    warnings: &mut Vec<String>,
) -> Result<f64, C3dError> {
    let ok = |r: f64| r.is_finite() && r > 0.0 && r <= max;
    match given {
        Some(r) if ok(r) => Ok(r),
        Some(r) if ok(fallback) => {
            warnings.push(format!(
                "{name} = {r} is not a rate between 0 and {max} Hz; using {fallback_name}, {fallback} Hz"
            ));
            Ok(fallback)
        }
        None if ok(fallback) => Ok(fallback),
        _ => Err(malformed(
            path,
            format!(
                "{name} = {} and {fallback_name} = {fallback}: no rate between 0 and {max} Hz; fix {name} in the file",
                given.map_or("(missing)".to_string(), |r| r.to_string())
            ),
        )),
    }
}

fn malformed(path: &str, problem: impl Into<String>) -> C3dError {
    C3dError::Malformed {
        path: path.to_string(),
        problem: problem.into(),
    }
}

/// A count stored in a signed 16-bit parameter that may hold up to 65535 (negative values are the
/// upper half); counts stored as floats are capped at 2^31 so that no arithmetic on them overflows.
fn unsigned_count(v: i64) -> usize {
    if (-32768..0).contains(&v) {
        (v + 65536) as usize
    } else {
        v.clamp(0, 1 << 31) as usize
    }
}

/// Read a C3D file from its bytes; `path` names it in errors.
pub fn read_c3d(bytes: &[u8], path: &str) -> Result<C3d, C3dError> {
    read_reusing(bytes, path, None)
}

/// [`read_c3d`] into `out`, reusing the memory of its large buffers (the points' positions and
/// residuals, the analog values): reading trial after trial into one `C3d` allocates them once.
/// A fresh buffer for every trial can cost a page fault for every page of it, where the
/// allocator has returned the last one to the system (docs/performance.md: a 10 MB trial with
/// its plates' loads in 19.5 ms so, in 4 ms into kept buffers). `out` becomes what [`read_c3d`]
/// returns; on an error it is left as it was.
pub fn read_c3d_into(bytes: &[u8], path: &str, out: &mut C3d) -> Result<(), C3dError> {
    *out = read_reusing(bytes, path, Some(out))?;
    Ok(())
}

/// [`read_c3d`], its large buffers taken from `reuse` (once the file has passed every check).
fn read_reusing(bytes: &[u8], path: &str, reuse: Option<&mut C3d>) -> Result<C3d, C3dError> {
    if bytes.len() < 512 {
        return Err(malformed(
            path,
            format!(
                "only {} bytes; a C3D file has a 512-byte header at least",
                bytes.len()
            ),
        ));
    }
    if bytes[1] != 0x50 {
        return Err(malformed(
            path,
            format!(
                "byte 2 of the header is 0x{:02x}, not the C3D key 0x50; is this a C3D file?",
                bytes[1]
            ),
        ));
    }
    let param_block = bytes[0] as usize;
    if param_block == 0 {
        return Err(malformed(path, "the header points to parameter block 0"));
    }
    let param_off = (param_block - 1) * 512;
    let Some(phead) = bytes.get(param_off..param_off + 4) else {
        return Err(malformed(
            path,
            format!("the parameter section (block {param_block}) lies beyond the end of the file"),
        ));
    };
    let processor = match phead[3] {
        84 => Processor::Intel,
        85 => Processor::Dec,
        86 => Processor::Mips,
        other => {
            return Err(malformed(
                path,
                format!(
                    "unknown processor code {other} in the parameter header (84 Intel, 85 DEC, 86 MIPS)"
                ),
            ));
        }
    };
    let w = |i: usize| processor.u16([bytes[2 * i], bytes[2 * i + 1]]);
    let header_points = w(1) as usize;
    let header_analog_total = w(2) as usize;
    let first_frame = w(3) as u32;
    let last_frame = w(4) as u32;
    let header_scale = processor.f32([bytes[12], bytes[13], bytes[14], bytes[15]]) as f64;
    let header_data_start = w(8) as usize;
    let header_spf = w(9) as usize;
    let header_rate = processor.f32([bytes[20], bytes[21], bytes[22], bytes[23]]) as f64;

    // The walk ends at the declared parameter blocks (byte 3 of the section's header): a
    // next-pointer stored wrongly (byte-swapped on some big-endian writers) must not lead it into
    // the data. No count declared (0): the rest of the file.
    let declared = phead[2] as usize;
    let param_end = if declared > 0 {
        (param_off + declared * 512).min(bytes.len())
    } else {
        bytes.len()
    };
    let (parameters, mut warnings) = params::parse(
        &bytes[param_off + 4..param_end.max(param_off + 4)],
        processor,
    )
    .map_err(|p| malformed(path, p))?;
    let prm = &parameters;

    // Points.
    let n_points = prm
        .int("POINT", "USED")
        .map(unsigned_count)
        .unwrap_or(header_points);
    if n_points != header_points {
        warnings.push(format!(
            "POINT:USED = {n_points} but the header says {header_points} points; using POINT:USED"
        ));
    }
    // The sign of the scale says the storage (negative: floats); a scale that is not a finite
    // number says nothing, so the header's (if finite) decides, with a warning.
    let scale = match prm.float("POINT", "SCALE") {
        Some(v) if v.is_finite() => v,
        Some(v) if header_scale.is_finite() => {
            warnings.push(format!(
                "POINT:SCALE = {v} is not a number; using the header's scale, {header_scale} ({} storage)",
                if header_scale < 0.0 { "float" } else { "integer" }
            ));
            header_scale
        }
        None if header_scale.is_finite() => header_scale,
        v => {
            return Err(malformed(
                path,
                format!(
                    "POINT:SCALE = {} and the header's scale = {header_scale}: neither is a number, so the storage (integer or float) is unknown; fix POINT:SCALE in the file",
                    v.map_or("(missing)".to_string(), |v| v.to_string())
                ),
            ));
        }
    };
    let float_storage = scale < 0.0;
    let scale_abs = if scale == 0.0 { 1.0 } else { scale.abs() };
    let point_rate = checked_rate(
        path,
        "POINT:RATE",
        prm.float("POINT", "RATE"),
        header_rate,
        "the header's frame rate",
        MAX_POINT_RATE_HZ,
        &mut warnings,
    )?;
    let mut n_frames = if last_frame >= first_frame && first_frame > 0 {
        (last_frame - first_frame + 1) as usize
    } else {
        0
    };
    if let Some(f) = prm.get("POINT", "FRAMES") {
        let v = match &f.data {
            params::ParamData::Int(v) => v.first().map(|&x| unsigned_count(x as i64)),
            _ => f
                .floats()
                .and_then(|v| v.first().map(|x| x.clamp(0.0, 2f64.powi(31)) as usize)),
        };
        if let Some(v) = v {
            if v > n_frames {
                n_frames = v;
            }
        }
    }
    let unit_text = prm.string("POINT", "UNITS").unwrap_or_default();
    let to_m = match length_unit(&unit_text) {
        Some(f) => f,
        None => {
            if n_points > 0 {
                warnings.push(format!(
                    "POINT:UNITS is {unit_text:?}, not a known length unit; assuming mm"
                ));
            }
            1e-3
        }
    };

    // Analogs.
    let used = prm.int("ANALOG", "USED").map(unsigned_count);
    let (n_channels, spf) = match used {
        Some(u) if u > 0 && header_analog_total % u == 0 => (u, header_analog_total / u),
        _ if header_spf > 0 => (header_analog_total / header_spf, header_spf),
        _ => (0, 0),
    };
    if let Some(u) = used {
        if u != n_channels && header_analog_total > 0 {
            warnings.push(format!(
                "ANALOG:USED = {u} does not divide the header's {header_analog_total} analog values per frame; using {n_channels} channels"
            ));
        }
    }
    let analog_rate = if n_channels > 0 {
        checked_rate(
            path,
            "ANALOG:RATE",
            prm.float("ANALOG", "RATE"),
            point_rate * spf as f64,
            "the frame rate times the analog samples per frame",
            MAX_ANALOG_RATE_HZ,
            &mut warnings,
        )?
    } else {
        prm.float("ANALOG", "RATE")
            .filter(|r| r.is_finite() && *r > 0.0 && *r <= MAX_ANALOG_RATE_HZ)
            .unwrap_or(point_rate * spf as f64)
    };

    let data_block = if header_data_start > 0 {
        header_data_start
    } else {
        prm.int("POINT", "DATA_START")
            .map(unsigned_count)
            .unwrap_or(0)
    };
    if data_block == 0 && (n_points > 0 || n_channels > 0) && n_frames > 0 {
        return Err(malformed(path, "the header gives no data start block"));
    }
    let data_off = data_block.saturating_sub(1) * 512;
    let value_bytes = if float_storage { 4 } else { 2 };
    let per_frame = (n_points * 4 + n_channels * spf)
        .checked_mul(value_bytes)
        .ok_or_else(|| malformed(path, "frame size overflows"))?;
    let needed = n_frames
        .checked_mul(per_frame)
        .and_then(|b| b.checked_add(data_off))
        .ok_or_else(|| malformed(path, "data size overflows"))?;
    if per_frame > 0 && needed > bytes.len() {
        let fit = bytes.len().saturating_sub(data_off) / per_frame;
        return Err(malformed(
            path,
            format!(
                "truncated: the header promises {n_frames} frames of {per_frame} bytes from byte {data_off}, but only {fit} fit in the file's {} bytes",
                bytes.len()
            ),
        ));
    }
    let data = &bytes[data_off.min(bytes.len())..needed.min(bytes.len())];

    // Analog scaling.
    let gen_scale = prm.float("ANALOG", "GEN_SCALE").unwrap_or(1.0);
    let scales = prm.floats("ANALOG", "SCALE").unwrap_or_default();
    let offsets = prm.ints("ANALOG", "OFFSET").unwrap_or_default();
    let unsigned = prm
        .string("ANALOG", "FORMAT")
        .is_some_and(|f| f.trim().eq_ignore_ascii_case("UNSIGNED"));
    // Each list's strings moved into the channels (and the points) in order, not copied, only
    // as many as there are channels (points).
    let list = |group, name, n| prm.strings_continued_at_most(group, name, n).into_iter();
    let mut labels = list("ANALOG", "LABELS", n_channels);
    let mut descs = list("ANALOG", "DESCRIPTIONS", n_channels);
    let mut units = list("ANALOG", "UNITS", n_channels);
    let mut channels = Vec::with_capacity(n_channels);
    let mut factor = Vec::with_capacity(n_channels);
    let mut offset = Vec::with_capacity(n_channels);
    for c in 0..n_channels {
        let source_unit = units.next().unwrap_or_default();
        let (si_factor, si_unit, known) = match analog_unit(&source_unit) {
            Some((f, u)) => (f, u.to_string(), true),
            None => (1.0, source_unit.clone(), false),
        };
        let s = scales.get(c).copied().unwrap_or(1.0);
        factor.push(s * gen_scale * si_factor);
        let mut o = offsets.get(c).copied().unwrap_or(0) as f64;
        if unsigned && o < 0.0 {
            o += 65536.0;
        }
        offset.push(o);
        channels.push(AnalogChannel {
            label: labels.next().unwrap_or_else(|| format!("Channel{}", c + 1)),
            description: descs.next().unwrap_or_default(),
            source_unit,
            si_unit,
            si_factor,
            unit_known: known,
        });
    }

    // Decode and scale the frames in one pass over the bytes (no intermediate copy: fresh pages
    // cost more than the arithmetic), with a decoder chosen once per file (no branch per value).
    // UNSIGNED integer analog samples decode as signed: 2^16 is added to negative ones.
    let wrap = if unsigned && !float_storage {
        65536.0
    } else {
        0.0
    };
    let frames = FrameLayout {
        per_frame,
        n_points,
        n_channels,
        pscale: if float_storage {
            to_m
        } else {
            scale_abs * to_m
        },
        rscale: scale_abs * to_m,
        wrap,
    };
    // Each value is pushed once into a buffer of its final size: zero-filling them first (a
    // memset of reused heap memory) cost a third of reading a 10 MB trial.
    let (n_point_values, n_analog_values) = (n_frames * n_points, n_frames * spf * n_channels);
    let (positions, residuals, values) = match reuse {
        Some(c) => (
            crate::emptied(&mut c.points.positions_m, n_point_values),
            crate::emptied(&mut c.points.residuals_m, n_point_values),
            crate::emptied(&mut c.analog.values, n_analog_values),
        ),
        None => (
            Vec::with_capacity(n_point_values),
            Vec::with_capacity(n_point_values),
            Vec::with_capacity(n_analog_values),
        ),
    };
    let mut out = Decoded {
        positions,
        residuals,
        values,
        offset: &offset,
        factor: &factor,
    };
    Decode {
        frames: &frames,
        data,
        out: &mut out,
        float_storage,
        processor,
    }
    .run(true);

    let mut plabels = list("POINT", "LABELS", n_points);
    let mut pdescs = list("POINT", "DESCRIPTIONS", n_points);
    let info = (0..n_points)
        .map(|p| PointInfo {
            label: plabels.next().unwrap_or_else(|| format!("Point{}", p + 1)),
            description: pdescs.next().unwrap_or_default(),
        })
        .collect();

    let events = read_events(prm);
    Ok(C3d {
        processor,
        float_storage,
        first_frame,
        parameters,
        points: Points {
            rate_hz: point_rate,
            info,
            positions_m: out.positions,
            residuals_m: out.residuals,
            source_unit: unit_text,
            to_m,
        },
        analog: Analog {
            rate_hz: analog_rate,
            channels,
            values: out.values,
            samples_per_frame: spf,
        },
        events,
        warnings,
    })
}

fn read_events(prm: &Parameters) -> Vec<Event> {
    let times = prm.floats("EVENT", "TIMES").unwrap_or_default();
    // EVENT:USED may claim more events than EVENT:TIMES holds: never more than it holds.
    let n = prm
        .int("EVENT", "USED")
        .map(unsigned_count)
        .unwrap_or(0)
        .min(times.len() / 2);
    let labels = prm.strings("EVENT", "LABELS").unwrap_or_default();
    let contexts = prm.strings("EVENT", "CONTEXTS").unwrap_or_default();
    (0..n)
        .filter_map(|i| {
            let (m, s) = (times.get(2 * i)?, times.get(2 * i + 1)?);
            Some(Event {
                label: labels.get(i).cloned().unwrap_or_default(),
                context: contexts.get(i).cloned().unwrap_or_default(),
                time_s: m * 60.0 + s,
            })
        })
        .collect()
}

/// [`FrameLayout`]'s decoding of `data` into `out`, by the file's number format.
struct Decode<'a, 'o> {
    frames: &'a FrameLayout,
    data: &'a [u8],
    out: &'a mut Decoded<'o>,
    float_storage: bool,
    processor: Processor,
}

impl Decode<'_, '_> {
    /// Decode, compiled for the processor's widest vector instructions ([`crate::wide`]) where
    /// `widest`, for the baseline where not (the tests compare the two). Each number format is
    /// a kernel of its own: in one kernel for all five, the compiler stopped inlining the loops
    /// of some (the Intel floats' analog loop stayed out of line, with the baseline's
    /// instructions).
    fn run(self, widest: bool) {
        // A kernel for each format: `number` and `word` are distinct closures, each decode
        // compiled with its own.
        fn floats(d: Decode<'_, '_>, widest: bool, number: impl Fn(&[u8]) -> f32) {
            go(
                Floats {
                    frames: d.frames,
                    data: d.data,
                    out: d.out,
                    number,
                },
                widest,
            )
        }
        fn integers(d: Decode<'_, '_>, widest: bool, word: impl Fn(&[u8]) -> i16) {
            go(
                Integers {
                    frames: d.frames,
                    data: d.data,
                    out: d.out,
                    word,
                },
                widest,
            )
        }
        fn go<K: crate::wide::Kernel>(kernel: K, widest: bool) -> K::Output {
            if widest {
                crate::wide::widest(kernel)
            } else {
                kernel.run()
            }
        }
        match (self.float_storage, self.processor) {
            (true, Processor::Intel) => floats(self, widest, |c| {
                f32::from_le_bytes([c[0], c[1], c[2], c[3]])
            }),
            (true, Processor::Mips) => floats(self, widest, |c| {
                f32::from_be_bytes([c[0], c[1], c[2], c[3]])
            }),
            // VAX F float: swap the 16-bit words; the exponent is biased by 2 more than IEEE's.
            (true, Processor::Dec) => floats(self, widest, |c| {
                f32::from_le_bytes([c[2], c[3], c[0], c[1]]) / 4.0
            }),
            (false, Processor::Mips) => {
                integers(self, widest, |c| i16::from_be_bytes([c[0], c[1]]))
            }
            (false, _) => integers(self, widest, |c| i16::from_le_bytes([c[0], c[1]])),
        }
    }
}

/// [`FrameLayout::decode_floats`] as a kernel, `number` a stored value.
struct Floats<'a, 'o, F> {
    frames: &'a FrameLayout,
    data: &'a [u8],
    out: &'a mut Decoded<'o>,
    number: F,
}

impl<F: Fn(&[u8]) -> f32> crate::wide::Kernel for Floats<'_, '_, F> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        self.frames.decode_floats(self.data, self.out, self.number)
    }
}

/// [`FrameLayout::decode_integers`] as a kernel, `word` a stored value.
struct Integers<'a, 'o, W> {
    frames: &'a FrameLayout,
    data: &'a [u8],
    out: &'a mut Decoded<'o>,
    word: W,
}

impl<W: Fn(&[u8]) -> i16> crate::wide::Kernel for Integers<'_, '_, W> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        self.frames.decode_integers(self.data, self.out, self.word)
    }
}

/// The layout of a frame of the data section and the scales of its values.
struct FrameLayout {
    per_frame: usize,
    n_points: usize,
    n_channels: usize,
    pscale: f64,
    rscale: f64,
    wrap: f64,
}

/// Where decoded frames go (with capacity for every frame), and the analog channels' offsets and
/// factors.
struct Decoded<'a> {
    positions: Vec<[f64; 3]>,
    residuals: Vec<f64>,
    values: Vec<f64>,
    offset: &'a [f64],
    factor: &'a [f64],
}

impl FrameLayout {
    /// [`FrameLayout::decode`] of float storage, `number` a stored value; the residual word
    /// tested as a float, its byte that of its integer part.
    #[inline(always)]
    fn decode_floats(&self, data: &[u8], out: &mut Decoded<'_>, number: impl Fn(&[u8]) -> f32) {
        self.decode::<4, false>(
            data,
            out,
            |c| f64::from(number(c)),
            |c| {
                let r = number(c);
                (r < 0.0, (r as i32) & 0xff)
            },
        )
    }

    /// [`FrameLayout::decode`] of integer storage, `word` a stored value; the residual word
    /// read as the integer it is (no conversion through a float), UNSIGNED analog samples
    /// wrapped where `wrap` says.
    #[inline(always)]
    fn decode_integers(&self, data: &[u8], out: &mut Decoded<'_>, word: impl Fn(&[u8]) -> i16) {
        let value = |c: &[u8]| f64::from(word(c));
        let residual = |c: &[u8]| {
            let w = word(c);
            (w < 0, i32::from(w) & 0xff)
        };
        if self.wrap != 0.0 {
            self.decode::<2, true>(data, out, value, residual)
        } else {
            self.decode::<2, false>(data, out, value, residual)
        }
    }

    /// Decode every frame of `data` with `number` (one stored value of `VB` bytes, exactly as
    /// f64) and `residual_word` (a point's fourth value: whether it marks the point invalid, and
    /// the residual's byte): points scaled to m (NaN where invalid), analog samples as
    /// `(raw - offset) * factor`, with `wrap` added to negative raw values where `WRAP` (UNSIGNED
    /// integers). The points, and the analog samples of float storage, go through blocks on the
    /// stack ([`PointBlock`], [`AnalogBlock`]) copied onto the outputs when full; integer
    /// samples go straight onto theirs, a frame at a time.
    #[inline(always)]
    fn decode<const VB: usize, const WRAP: bool>(
        &self,
        data: &[u8],
        out: &mut Decoded<'_>,
        number: impl Fn(&[u8]) -> f64,
        residual_word: impl Fn(&[u8]) -> (bool, i32),
    ) {
        if self.per_frame == 0 || data.is_empty() {
            return;
        }
        let (np, nc) = (self.n_points, self.n_channels);
        // The analog samples of a frame, and their channels' offsets and factors in that order.
        let frame_values = (self.per_frame / VB).saturating_sub(4 * np);
        let samples = frame_values.checked_div(nc).unwrap_or(0);
        let (offset, factor) = (
            out.offset[..nc].repeat(samples),
            out.factor[..nc].repeat(samples),
        );
        let mut block = PointBlock {
            xyz: [[0.0; 3]; POINT_BLOCK + 1],
            residuals: [0.0; POINT_BLOCK],
            n: 0,
        };
        let mut analog = AnalogBlock {
            values: [0.0; ANALOG_BLOCK],
            n: 0,
        };
        for frame in data.chunks_exact(self.per_frame) {
            let (pts, ana) = frame.split_at(np * 4 * VB);
            let ana = &ana[..frame_values * VB];
            for part in pts.chunks(4 * VB * POINT_BLOCK) {
                let m = part.len() / (4 * VB);
                if block.n + m > POINT_BLOCK {
                    block.flush(out);
                }
                let n = block.n;
                let xyz = &mut block.xyz.as_flattened_mut()[3 * n..3 * (n + m) + 1];
                let residuals = &mut block.residuals[n..n + m];
                for ((q, r), i) in part.chunks_exact(4 * VB).zip(residuals).zip(0..) {
                    // All four words, the fourth written where the next point's x goes: a
                    // point converts and scales at once.
                    let v = [
                        number(q) * self.pscale,
                        number(&q[VB..]) * self.pscale,
                        number(&q[2 * VB..]) * self.pscale,
                        number(&q[3 * VB..]) * self.pscale,
                    ];
                    // The residual word: whether the point is invalid, the residual's byte.
                    let (invalid, byte) = residual_word(&q[3 * VB..]);
                    xyz[3 * i..3 * i + 4].copy_from_slice(&if invalid { [f64::NAN; 4] } else { v });
                    *r = if invalid {
                        -1.0
                    } else {
                        f64::from(byte) * self.rscale
                    };
                }
                block.n += m;
            }
            // A frame's samples in one loop, the factors tiled to the frame's length (a loop a
            // sample paid its setup for every few values).
            let value = |(v, (o, f)): (&[u8], (&f64, &f64))| {
                let x = number(v);
                let x = if WRAP && x < 0.0 { x + self.wrap } else { x };
                (x - o) * f
            };
            if VB == 2 {
                // Integers straight onto the output: the compiler inlines this loop and works
                // on four values at once.
                let values = ana.chunks_exact(VB).zip(offset.iter().zip(&factor));
                out.values.extend(values.map(value));
                continue;
            }
            // Floats into the block on the stack, then copied: their loop onto the output the
            // compiler kept out of line, with the baseline's instructions (Eb015pr's read took
            // a quarter more instructions so).
            let parts = ana.chunks(VB * ANALOG_BLOCK);
            for (part, (offset, factor)) in
                parts.zip(offset.chunks(ANALOG_BLOCK).zip(factor.chunks(ANALOG_BLOCK)))
            {
                if analog.n + offset.len() > ANALOG_BLOCK {
                    analog.flush(&mut out.values);
                }
                let at = &mut analog.values[analog.n..analog.n + offset.len()];
                let values = part.chunks_exact(VB).zip(offset.iter().zip(factor));
                for (y, v) in at.iter_mut().zip(values) {
                    *y = value(v);
                }
                analog.n += offset.len();
            }
        }
        analog.flush(&mut out.values);
        block.flush(out);
    }
}

/// Analog values decoded at a time on the stack, then copied onto the output at once (2 KB,
/// which stays in the first-level cache with the frame being decoded).
const ANALOG_BLOCK: usize = 256;

/// Decoded analog values waiting to be copied onto the output.
struct AnalogBlock {
    values: [f64; ANALOG_BLOCK],
    n: usize,
}

impl AnalogBlock {
    /// Copy the values onto `out` and empty the block.
    #[inline(always)]
    fn flush(&mut self, out: &mut Vec<f64>) {
        out.extend_from_slice(&self.values[..self.n]);
        self.n = 0;
    }
}

/// Points decoded at a time on the stack, then copied onto the outputs at once (4 KB with their
/// residuals).
const POINT_BLOCK: usize = 128;

/// Decoded points waiting to be copied onto the outputs: `n` points' coordinates, the spare
/// point after the last for its fourth word (written with the three coordinates).
struct PointBlock {
    xyz: [[f64; 3]; POINT_BLOCK + 1],
    residuals: [f64; POINT_BLOCK],
    n: usize,
}

impl PointBlock {
    /// Copy the points onto `out`'s and empty the block.
    #[inline(always)]
    fn flush(&mut self, out: &mut Decoded<'_>) {
        out.positions.extend_from_slice(&self.xyz[..self.n]);
        out.residuals.extend_from_slice(&self.residuals[..self.n]);
        self.n = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_widest_instructions_decode_the_same_values() {
        // Random frames (every bit pattern: NaNs, infinities, invalid points) in every number
        // format, decoded with the processor's widest instructions and as compiled for the
        // baseline.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for (float_storage, processor) in [
            (true, Processor::Intel),
            (true, Processor::Mips),
            (true, Processor::Dec),
            (false, Processor::Intel),
            (false, Processor::Mips),
        ] {
            for wrap in [0.0, 65536.0] {
                let (n_points, n_channels, spf, n_frames) = (7, 11, 3, 50);
                let vb = if float_storage { 4 } else { 2 };
                let per_frame = (4 * n_points + spf * n_channels) * vb;
                let data: Vec<u8> = (0..per_frame * n_frames).map(|_| rng.random()).collect();
                let offset: Vec<f64> = (0..n_channels)
                    .map(|_| rng.random_range(-9.0..9.0))
                    .collect();
                let factor: Vec<f64> = (0..n_channels)
                    .map(|_| rng.random_range(-2.0..2.0))
                    .collect();
                let frames = FrameLayout {
                    per_frame,
                    n_points,
                    n_channels,
                    pscale: 1e-3,
                    rscale: 1e-3,
                    wrap,
                };
                let decode = |wide: bool| {
                    let mut out = Decoded {
                        positions: Vec::new(),
                        residuals: Vec::new(),
                        values: Vec::new(),
                        offset: &offset,
                        factor: &factor,
                    };
                    let kernel = Decode {
                        frames: &frames,
                        data: &data,
                        out: &mut out,
                        float_storage,
                        processor,
                    };
                    kernel.run(wide);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    (
                        out.positions
                            .iter()
                            .flatten()
                            .map(|x| x.to_bits())
                            .collect::<Vec<_>>(),
                        bits(&out.residuals),
                        bits(&out.values),
                    )
                };
                let (wide, narrow) = (decode(true), decode(false));
                assert_eq!(wide.2.len(), n_frames * spf * n_channels);
                assert_eq!(
                    wide, narrow,
                    "{processor:?} float {float_storage} wrap {wrap}"
                );
            }
        }
    }

    #[test]
    fn frames_larger_than_the_blocks_decode_value_by_value() {
        // More points and more analog values a frame than a block holds, a frame count that
        // leaves the blocks part full: every value as the format's definition gives it, one
        // at a time.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (n_points, n_channels, spf, n_frames) = (POINT_BLOCK + 45, 70, 5, 7);
        for float_storage in [false, true] {
            for wrap in [0.0, 65536.0] {
                let vb = if float_storage { 4 } else { 2 };
                let per_frame = (4 * n_points + spf * n_channels) * vb;
                let data: Vec<u8> = (0..per_frame * n_frames).map(|_| rng.random()).collect();
                let offset: Vec<f64> = (0..n_channels)
                    .map(|_| rng.random_range(-9.0..9.0))
                    .collect();
                let factor: Vec<f64> = (0..n_channels)
                    .map(|_| rng.random_range(-2.0..2.0))
                    .collect();
                let (pscale, rscale) = (0.1, 0.01);
                let frames = FrameLayout {
                    per_frame,
                    n_points,
                    n_channels,
                    pscale,
                    rscale,
                    wrap: if float_storage { 0.0 } else { wrap },
                };
                let mut out = Decoded {
                    positions: Vec::new(),
                    residuals: Vec::new(),
                    values: Vec::new(),
                    offset: &offset,
                    factor: &factor,
                };
                Decode {
                    frames: &frames,
                    data: &data,
                    out: &mut out,
                    float_storage,
                    processor: Processor::Intel,
                }
                .run(true);
                // The k-th stored number of a frame, and whether it is negative.
                let number = |frame: &[u8], k: usize| -> f64 {
                    let b = &frame[k * vb..];
                    if float_storage {
                        f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    } else {
                        f64::from(i16::from_le_bytes([b[0], b[1]]))
                    }
                };
                let same =
                    |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
                assert_eq!(out.positions.len(), n_frames * n_points);
                assert_eq!(out.values.len(), n_frames * spf * n_channels);
                for (f, frame) in data.chunks_exact(per_frame).enumerate() {
                    for p in 0..n_points {
                        let r = number(frame, 4 * p + 3);
                        // Negative marks the point invalid; the residual is the low byte.
                        let (invalid, byte) = (r < 0.0, (r as i32) & 0xff);
                        let at = f * n_points + p;
                        for (axis, got) in out.positions[at].iter().enumerate() {
                            let want = if invalid {
                                f64::NAN
                            } else {
                                number(frame, 4 * p + axis) * pscale
                            };
                            assert!(same(*got, want), "frame {f} point {p} axis {axis}");
                        }
                        let want = if invalid {
                            -1.0
                        } else {
                            f64::from(byte) * rscale
                        };
                        assert!(same(out.residuals[at], want), "frame {f} point {p}");
                    }
                    for sample in 0..spf {
                        for c in 0..n_channels {
                            let mut x = number(frame, 4 * n_points + sample * n_channels + c);
                            if !float_storage && x < 0.0 {
                                x += wrap;
                            }
                            let want = (x - offset[c]) * factor[c];
                            let got = out.values[(f * spf + sample) * n_channels + c];
                            assert!(same(got, want), "frame {f} sample {sample} channel {c}");
                        }
                    }
                }
            }
        }
    }
}
