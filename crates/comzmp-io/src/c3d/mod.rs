//! C3D files: reading every processor format (Intel, DEC, SGI/MIPS) with integer or float storage, and
//! writing Intel float files.
//!
//! # What is read
//! The header, the whole parameter section (groups, parameters with their types, dimensions and
//! descriptions), 3D points (scaled by `POINT:SCALE`, converted from `POINT:UNITS` to m; invalid points,
//! with a negative residual word, become NaN), residuals (m) and camera masks, analog channels scaled as
//! `(raw - OFFSET) * SCALE * GEN_SCALE` (signed or, with `ANALOG:FORMAT = UNSIGNED`, unsigned integers)
//! and converted to SI from `ANALOG:UNITS` where the unit is known (N, N mm, mm, mV, ...; the source
//! units are kept), rates, labels, descriptions and events (`EVENT` group). The force-plate descriptors
//! are in [`crate::forceplate`].
//!
//! # Why it is written here
//! The c3dio crate parses these files well, but it decodes unsigned analog data as signed, fails on
//! files that lack `POINT:UNITS` or `ANALOG:RATE`, keeps f32, and allocates what a header claims before
//! checking that the file holds it. This reader checks every size against the bytes actually present
//! before allocating (a header claiming 2^31 frames is refused, not allocated), never panics on
//! malformed input (fuzzed), and decodes about a gigabyte per second.
//!
//! ## Reference
//! The C3D file format user guide (c3d.org, Motion Lab Systems).

mod params;
mod read;
mod write;

pub use params::{ParamData, Parameter, Parameters};
pub use read::{read_c3d, read_c3d_into};
pub use write::{C3dWriter, WriteAnalog, WritePlate};

/// The number formats of C3D files (the processor that wrote them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian IEEE (code 84).
    Intel,
    /// Little-endian integers, VAX F floats (code 85).
    Dec,
    /// Big-endian IEEE (code 86).
    Mips,
}

impl Processor {
    /// The name used in `inspect`.
    pub fn label(self) -> &'static str {
        match self {
            Processor::Intel => "Intel (little-endian IEEE)",
            Processor::Dec => "DEC (VAX floats)",
            Processor::Mips => "SGI/MIPS (big-endian IEEE)",
        }
    }
    #[inline]
    pub(crate) fn u16(self, b: [u8; 2]) -> u16 {
        match self {
            Processor::Mips => u16::from_be_bytes(b),
            _ => u16::from_le_bytes(b),
        }
    }
    #[inline]
    pub(crate) fn i16(self, b: [u8; 2]) -> i16 {
        match self {
            Processor::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }
    #[inline]
    pub(crate) fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            // VAX F float: swap the 16-bit words; the exponent is biased by 2 more than IEEE's.
            Processor::Dec => f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0,
        }
    }
}

/// Errors reading or writing C3D files; each names the file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum C3dError {
    /// The file cannot be opened or read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The bytes are not a valid C3D file.
    #[error("{path}: not a readable C3D file: {problem}")]
    Malformed {
        /// The file.
        path: String,
        /// What is wrong, and what to do where something can be done.
        problem: String,
    },
}

/// One channel of analog data.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalogChannel {
    /// `ANALOG:LABELS` entry.
    pub label: String,
    /// `ANALOG:DESCRIPTIONS` entry.
    pub description: String,
    /// `ANALOG:UNITS` entry as written in the file.
    pub source_unit: String,
    /// The SI unit of [`Analog::values`] for this channel (the source unit when it is not known).
    pub si_unit: String,
    /// Factor from the file's (scaled) values to the stored SI values.
    pub si_factor: f64,
    /// True when the source unit was recognised.
    pub unit_known: bool,
}

/// Analog data: `samples x channels`, sample-major, in SI units where the unit is known.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Analog {
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Channels.
    pub channels: Vec<AnalogChannel>,
    /// Values: sample `i`, channel `c` at `i * channels.len() + c`.
    pub values: Vec<f64>,
    /// Analog samples per point frame.
    pub samples_per_frame: usize,
}

impl Analog {
    /// Number of samples.
    pub fn n_samples(&self) -> usize {
        if self.channels.is_empty() {
            0
        } else {
            self.values.len() / self.channels.len()
        }
    }
    /// The values of one channel (SI), copied out.
    pub fn channel(&self, c: usize) -> Vec<f64> {
        let n = self.channels.len();
        self.values
            .iter()
            .skip(c)
            .step_by(n.max(1))
            .copied()
            .collect()
    }
}

/// One 3D point (marker or model output).
#[derive(Debug, Clone, PartialEq)]
pub struct PointInfo {
    /// `POINT:LABELS` entry.
    pub label: String,
    /// `POINT:DESCRIPTIONS` entry.
    pub description: String,
}

/// 3D point data, frame-major, in m, lab frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Points {
    /// Frame rate (Hz).
    pub rate_hz: f64,
    /// Point names.
    pub info: Vec<PointInfo>,
    /// Positions (m, lab frame): frame `f`, point `p` at `f * info.len() + p`; NaN where invalid.
    pub positions_m: Vec<[f64; 3]>,
    /// Residuals (m), negative where the point is invalid.
    pub residuals_m: Vec<f64>,
    /// `POINT:UNITS` as written.
    pub source_unit: String,
    /// Factor from the file's position unit to m.
    pub to_m: f64,
}

impl Points {
    /// Number of frames.
    pub fn n_frames(&self) -> usize {
        if self.info.is_empty() {
            0
        } else {
            self.positions_m.len() / self.info.len()
        }
    }
    /// Index of a point by label (exact, then case-insensitive, then ignoring a `Subject:` prefix).
    pub fn find(&self, label: &str) -> Option<usize> {
        let strip = |s: &str| s.rsplit(':').next().unwrap_or(s).trim().to_string();
        self.info
            .iter()
            .position(|p| p.label == label)
            .or_else(|| {
                self.info
                    .iter()
                    .position(|p| p.label.eq_ignore_ascii_case(label))
            })
            .or_else(|| {
                self.info
                    .iter()
                    .position(|p| strip(&p.label).eq_ignore_ascii_case(&strip(label)))
            })
    }
    /// The trajectory of one point (m).
    pub fn trajectory(&self, p: usize) -> Vec<[f64; 3]> {
        let n = self.info.len();
        self.positions_m
            .iter()
            .skip(p)
            .step_by(n.max(1))
            .copied()
            .collect()
    }
}

/// One event of the `EVENT` group.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// `EVENT:LABELS`.
    pub label: String,
    /// `EVENT:CONTEXTS` (e.g. Left, Right, General).
    pub context: String,
    /// Time (s) from `EVENT:TIMES` (minutes * 60 + seconds).
    pub time_s: f64,
}

/// A C3D file read into memory, in SI units.
#[derive(Debug, Clone)]
pub struct C3d {
    /// The number format of the file.
    pub processor: Processor,
    /// True when points and analogs are stored as floats.
    pub float_storage: bool,
    /// First frame number (1-based) from the header.
    pub first_frame: u32,
    /// Every parameter of the file.
    pub parameters: Parameters,
    /// 3D points.
    pub points: Points,
    /// Analog channels.
    pub analog: Analog,
    /// Events.
    pub events: Vec<Event>,
    /// Things a user should know that did not stop the reading.
    pub warnings: Vec<String>,
}

/// Factor to m and the canonical name of a length unit, if known.
pub fn length_unit(u: &str) -> Option<f64> {
    match u.trim().to_ascii_lowercase().as_str() {
        "mm" | "millimeter" | "millimeters" | "millimetre" => Some(1e-3),
        "cm" => Some(1e-2),
        "m" | "meter" | "meters" | "metre" => Some(1.0),
        "in" | "inch" => Some(0.0254),
        _ => None,
    }
}

/// SI factor and SI unit of an analog unit string, if known.
pub fn analog_unit(u: &str) -> Option<(f64, &'static str)> {
    // The unit without its separators, in ASCII lower case, on the stack (it is looked up for
    // every channel of every file read): none known is longer than 16 bytes.
    let mut buf = [0u8; 16];
    let mut len = 0;
    for c in u.trim().chars() {
        if matches!(c, ' ' | '.' | '*' | '·') {
            continue;
        }
        let end = len + c.len_utf8();
        c.to_ascii_lowercase().encode_utf8(buf.get_mut(len..end)?);
        len = end;
    }
    let t = std::str::from_utf8(&buf[..len]).ok()?;
    Some(match t {
        // "Nt" is the unit string of older Vicon and Motion Analysis files.
        "n" | "nt" | "newton" | "newtons" => (1.0, "N"),
        "kn" => (1e3, "N"),
        "nm" => (1.0, "N m"),
        "nmm" => (1e-3, "N m"),
        "ncm" => (1e-2, "N m"),
        "mm" => (1e-3, "m"),
        "m" => (1.0, "m"),
        "cm" => (1e-2, "m"),
        "v" => (1.0, "V"),
        "mv" => (1e-3, "V"),
        "uv" | "µv" => (1e-6, "V"),
        "deg" => (std::f64::consts::PI / 180.0, "rad"),
        "rad" => (1.0, "rad"),
        "m/s" => (1.0, "m/s"),
        "m/s^2" | "m/s2" => (1.0, "m/s^2"),
        "g" => (9.80665, "m/s^2"),
        _ => return None,
    })
}

impl C3d {
    /// Read a file.
    pub fn from_path(path: &std::path::Path) -> Result<Self, C3dError> {
        let bytes = crate::read_input(path).map_err(|source| C3dError::Io {
            path: path.display().to_string(),
            source,
        })?;
        read_c3d(&bytes, &path.display().to_string())
    }
    /// Duration (s) of the point data.
    pub fn duration_s(&self) -> f64 {
        if self.points.rate_hz > 0.0 {
            self.points.n_frames() as f64 / self.points.rate_hz
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forceplate::{PlateOptions, plate_count, plate_info, plate_signals};

    fn sample() -> C3dWriter {
        let frames = 4;
        let spf = 5;
        let mut positions = Vec::new();
        for f in 0..frames {
            positions.push([0.1 + 0.01 * f as f64, -0.2, 1.0]);
            positions.push(if f == 2 {
                [f64::NAN; 3]
            } else {
                [0.3, 0.4, 0.5]
            });
        }
        let n = frames * spf;
        let mk = |label: &str, unit: &str, v: f64| WriteAnalog {
            label: label.into(),
            description: String::new(),
            unit: unit.into(),
            values: (0..n).map(|i| v + i as f64).collect(),
        };
        C3dWriter {
            point_rate_hz: 100.0,
            points: vec![
                ("CentreOfMass".into(), "COM".into()),
                ("LHEE".into(), String::new()),
            ],
            positions_m: positions,
            n_frames: frames,
            analog_per_frame: spf,
            analog: vec![
                mk("Fx1", "N", 1.0),
                mk("Fy1", "N", 2.0),
                mk("Fz1", "N", -700.0),
                mk("Mx1", "Nmm", 3000.0),
                mk("My1", "Nmm", -4000.0),
                mk("Mz1", "Nmm", 10.0),
            ],
            plates: vec![WritePlate {
                kind: 2,
                corners_m: [
                    [0.5, 0.6, 0.0],
                    [0.0, 0.6, 0.0],
                    [0.0, 0.0, 0.0],
                    [0.5, 0.0, 0.0],
                ],
                origin_m: [0.0, 0.0, -0.04],
                channels: vec![1, 2, 3, 4, 5, 6],
                cal_matrix: None,
                cop_poly: None,
            }],
            events: vec![Event {
                label: "Release".into(),
                context: "General".into(),
                time_s: 0.02,
            }],
            software: String::new(),
            zero_frames: [0, 0],
            first_frame: 1,
        }
    }

    #[test]
    fn written_files_read_back_identically() {
        let w = sample();
        let bytes = w.to_bytes().unwrap();
        assert_eq!(bytes.len() % 512, 0);
        let c = read_c3d(&bytes, "roundtrip.c3d").unwrap();
        assert_eq!(c.processor, Processor::Intel);
        assert!(c.float_storage);
        assert_eq!(c.points.n_frames(), 4);
        assert_eq!(c.points.info[0].label, "CentreOfMass");
        assert_eq!(c.points.find("centreofmass"), Some(0));
        for (a, b) in c.points.positions_m.iter().zip(&w.positions_m) {
            for k in 0..3 {
                assert_eq!(a[k].is_nan(), b[k].is_nan());
                if b[k].is_finite() {
                    assert!((a[k] - b[k]).abs() < 1e-7, "{a:?} {b:?}");
                }
            }
        }
        assert!((c.analog.rate_hz - 500.0).abs() < 1e-9);
        assert_eq!(c.analog.n_samples(), 20);
        // Moments were written in N mm and read back in N m.
        assert_eq!(c.analog.channels[3].si_unit, "N m");
        assert!((c.analog.channel(3)[0] - 3.0).abs() < 1e-9);
        assert_eq!(c.events.len(), 1);
        assert!((c.events[0].time_s - 0.02).abs() < 1e-7);
        assert_eq!(plate_count(&c), 1);
        let info = plate_info(&c, 1, "roundtrip.c3d").unwrap();
        assert!((info.centre_m[0] - 0.25).abs() < 1e-7);
        let s = plate_signals(&c, &info, &PlateOptions::default());
        // Fz = -700 N at sample 0 in the plate frame (z down) is a 700 N upward reaction.
        assert!((s.force_n[0][2] - 700.0).abs() < 1e-3, "{:?}", s.force_n[0]);
    }

    #[test]
    fn loads_along_an_axis_are_the_components_of_the_loads_to_the_bit() {
        use crate::forceplate::{net_cop_along, net_cop_wrench, plate_loads, plate_loads_along};
        // As written, and with every channel negated: both signs (one of them flipped after the
        // pass).
        let mut signs = Vec::new();
        for negate in [false, true] {
            let mut w = sample();
            if negate {
                for a in &mut w.analog {
                    a.values.iter_mut().for_each(|v| *v = -*v);
                }
            }
            let c = read_c3d(&w.to_bytes().unwrap(), "along.c3d").unwrap();
            let info = plate_info(&c, 1, "along.c3d").unwrap();
            let opts = PlateOptions::default();
            let loads = plate_loads(&c, &info, &opts);
            let net = net_cop_wrench(&[&loads], opts.min_fz_n);
            for axis in 0..3 {
                let along = plate_loads_along(&c, &info, &opts, axis);
                assert_eq!(along.sign.to_bits(), loads.sign.to_bits());
                assert_eq!(along.samples.len(), loads.force_n.len());
                for (q, (f, m)) in along
                    .samples
                    .iter()
                    .zip(loads.force_n.iter().zip(&loads.load_moment_n_m))
                {
                    assert_eq!(q.vertical_n.to_bits(), f[info.vertical_axis].to_bits());
                    assert_eq!(q.force_along_n.to_bits(), f[axis].to_bits());
                    assert_eq!(q.load_moment_along_n_m.to_bits(), m[axis].to_bits());
                }
                let got = net_cop_along(&[&along], opts.min_fz_n);
                for (g, n) in got.iter().zip(&net) {
                    assert_eq!(g.to_bits(), n[axis].to_bits(), "axis {axis}");
                }
            }
            signs.push(loads.sign);
        }
        assert_eq!(signs[0].to_bits(), (-signs[1]).to_bits());
    }

    #[test]
    fn a_zero_baseline_taken_under_load_is_skipped_and_an_offset_is_removed() {
        use crate::forceplate::{Baseline, ZeroPolicy};
        let read = |w: &C3dWriter, zero: ZeroPolicy| {
            let c = read_c3d(&w.to_bytes().unwrap(), "zero.c3d").unwrap();
            let info = plate_info(&c, 1, "zero.c3d").unwrap();
            plate_signals(
                &c,
                &info,
                &PlateOptions {
                    min_fz_n: 20.0,
                    zero,
                },
            )
        };
        // The subject stands on the plate from frame 1 (700 N and more) and ZERO = [1, 2].
        let mut w = sample();
        w.zero_frames = [1, 2];
        let s = read(&w, ZeroPolicy::Auto);
        assert!(
            matches!(s.baseline, Baseline::SkippedLoaded { window_fz_n } if (window_fz_n - 695.5).abs() < 1e-6),
            "{:?}",
            s.baseline
        );
        assert!((s.force_n[0][2] - 700.0).abs() < 1e-6, "{:?}", s.force_n[0]);
        assert!(s.cop_m[0][0].is_finite());
        // As specified, the subject is subtracted: the plate reads about 0 N, never loaded.
        let s = read(&w, ZeroPolicy::AsSpecified);
        assert_eq!(s.baseline, Baseline::Subtracted);
        assert!(s.force_n[0][2].abs() < 10.0, "{:?}", s.force_n[0]);
        // An amplifier offset of -30 N in an unloaded window is still removed.
        let n = w.analog[2].values.len();
        w.analog[2].values = (0..n).map(|i| if i < 10 { 30.0 } else { -670.0 }).collect();
        let s = read(&w, ZeroPolicy::Auto);
        assert_eq!(s.baseline, Baseline::Subtracted);
        assert!(
            (s.force_n[n - 1][2] - 700.0).abs() < 1e-6,
            "{:?}",
            s.force_n[n - 1]
        );
        assert!((read(&w, ZeroPolicy::Never).force_n[n - 1][2] - 670.0).abs() < 1e-6);
    }

    #[test]
    fn a_written_file_keeps_its_first_frame_and_nt_is_newton() {
        let mut w = sample();
        w.first_frame = 16;
        let c = read_c3d(&w.to_bytes().unwrap(), "ff.c3d").unwrap();
        assert_eq!(c.first_frame, 16);
        let again = C3dWriter::from_c3d(&c, "ff").unwrap();
        let c2 = read_c3d(&again.to_bytes().unwrap(), "ff.c3d").unwrap();
        assert_eq!(c2.first_frame, 16);
        assert_eq!(analog_unit("Nt"), Some((1.0, "N")));
    }

    #[test]
    fn analog_units_with_separators_and_cases() {
        for (u, want) in [
            (" N.m ", Some((1.0, "N m"))),
            ("N*mm", Some((1e-3, "N m"))),
            ("n·cm", Some((1e-2, "N m"))),
            ("NEWTONS", Some((1.0, "N"))),
            ("kN", Some((1e3, "N"))),
            ("µV", Some((1e-6, "V"))),
            ("M/S^2", Some((1.0, "m/s^2"))),
            ("d.u.", None),
            ("", None),
            ("newtons newtons newtons", None),
        ] {
            assert_eq!(analog_unit(u), want, "{u:?}");
        }
    }

    proptest::proptest! {
        #[test]
        fn analog_units_are_found_as_by_their_text_without_separators_in_lower_case(
            u in "[ .*·µ/^2NnMmKkCcVvGgTtEeWwSsOoRrAaDdUu]{0,24}"
        ) {
            // The definition: the string's separators dropped, ASCII lower case, then the
            // table (the function looks it up without allocating).
            let t: String = u
                .trim()
                .chars()
                .filter(|c| !matches!(c, ' ' | '.' | '*' | '·'))
                .collect::<String>()
                .to_ascii_lowercase();
            let known = ["n", "nt", "newton", "newtons", "kn", "nm", "nmm", "ncm", "mm", "m",
                "cm", "v", "mv", "uv", "µv", "deg", "rad", "m/s", "m/s^2", "m/s2", "g"];
            proptest::prop_assert_eq!(analog_unit(&u).is_some(), known.contains(&t.as_str()));
            if let Some(k) = known.iter().find(|k| **k == t) {
                proptest::prop_assert_eq!(analog_unit(&u), analog_unit(k));
            }
        }
    }

    #[test]
    fn the_parameter_walk_ends_at_the_declared_blocks() {
        let w = sample();
        let mut bytes = w.to_bytes().unwrap();
        let good = read_c3d(&bytes, "walk.c3d").unwrap();
        // The last record's next-pointer (0) made to point past the parameter blocks, into the
        // data, as a byte-swapped pointer does.
        let mut p = 512 + 4;
        let last = loop {
            let len = (bytes[p] as i8).unsigned_abs() as usize;
            let off_at = p + 2 + len;
            let next = u16::from_le_bytes([bytes[off_at], bytes[off_at + 1]]) as usize;
            if next == 0 {
                break off_at;
            }
            p = off_at + next;
        };
        // Just past the declared blocks, a record whose data would run past the end of the file.
        let end = 512 + bytes[512 + 2] as usize * 512;
        let junk: [u8; 13] = [5, 1, b'J', b'U', b'N', b'K', b'S', 0, 0, 4, 2, 255, 255];
        bytes[end + 4..end + 4 + junk.len()].copy_from_slice(&junk);
        let next = (end + 4 - last) as u16;
        bytes[last..last + 2].copy_from_slice(&next.to_le_bytes());
        let c = read_c3d(&bytes, "walk.c3d").unwrap();
        assert_eq!(c.points.info.len(), good.points.info.len());
        assert_eq!(c.parameters, good.parameters);
    }

    #[test]
    fn a_point_scale_that_is_not_a_number_falls_back_to_the_header_with_a_warning() {
        let mut bytes = sample().to_bytes().unwrap();
        // POINT:SCALE, a scalar float: name, next-pointer (2 bytes), type 4, no dimensions, value.
        let at = (512..bytes.len() - 16)
            .find(|&i| &bytes[i..i + 5] == b"SCALE" && bytes[i + 7] == 4 && bytes[i + 8] == 0)
            .expect("POINT:SCALE")
            + 9;
        let stored = f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        assert!(stored < 0.0, "float storage: {stored}");
        bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let c = read_c3d(&bytes, "scale.c3d").unwrap();
        assert!(c.float_storage);
        assert!(
            c.warnings.iter().any(|w| w.contains("POINT:SCALE")),
            "{:?}",
            c.warnings
        );
        // Both the parameter and the header damaged: the storage is unknown, a clear error.
        bytes[12..16].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = read_c3d(&bytes, "scale.c3d").unwrap_err().to_string();
        assert!(e.contains("POINT:SCALE") && e.contains("scale.c3d"), "{e}");
    }

    #[test]
    fn a_damaged_point_rate_falls_back_to_the_header_or_is_refused() {
        // Both the header and POINT:RATE damaged: a clear error, no allocation by the rate.
        for rate in [f64::INFINITY, 1e30, 1e9, 1e6] {
            let mut w = sample();
            w.point_rate_hz = rate;
            let bytes = w.to_bytes().unwrap();
            let e = read_c3d(&bytes, "rate.c3d").unwrap_err().to_string();
            assert!(
                e.contains("rate.c3d") && e.contains("POINT:RATE"),
                "{rate}: {e}"
            );
        }
        // POINT:RATE alone damaged (the header says 100 Hz): the header's rate, with a warning.
        let mut bytes = sample().to_bytes().unwrap();
        let hundred = 100.0f32.to_le_bytes();
        let at = (512..bytes.len() - 4)
            .find(|&i| bytes[i..i + 4] == hundred)
            .expect("POINT:RATE in the parameters");
        bytes[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
        let c = read_c3d(&bytes, "rate.c3d").unwrap();
        assert!((c.points.rate_hz - 100.0).abs() < 1e-9);
        assert!(
            c.warnings.iter().any(|w| w.contains("POINT:RATE")),
            "{:?}",
            c.warnings
        );
    }

    #[test]
    fn a_failed_read_into_leaves_the_trial_it_had() {
        let bytes = sample().to_bytes().unwrap();
        let mut kept = read_c3d(&bytes, "a.c3d").unwrap();
        let before = format!("{kept:?}");
        let cut = &bytes[..bytes.len() - 512];
        assert!(read_c3d_into(cut, "cut.c3d", &mut kept).is_err());
        assert!(read_c3d_into(&bytes[..100], "tiny.c3d", &mut kept).is_err());
        assert_eq!(format!("{kept:?}"), before);
        // A good read replaces it all, in the memory it had.
        let capacity = kept.analog.values.capacity();
        read_c3d_into(&bytes, "a.c3d", &mut kept).unwrap();
        assert_eq!(format!("{kept:?}"), before);
        assert_eq!(kept.analog.values.capacity(), capacity);
    }

    #[test]
    fn refuses_truncated_and_oversized_headers() {
        let bytes = sample().to_bytes().unwrap();
        let cut = &bytes[..bytes.len() - 512];
        let e = read_c3d(cut, "cut.c3d").unwrap_err().to_string();
        assert!(e.contains("cut.c3d") && e.contains("truncated"), "{e}");
        let mut huge = bytes.clone();
        // Claim 65535 frames in the header and in POINT:FRAMES' place is not needed: the header wins.
        huge[8..10].copy_from_slice(&65535u16.to_le_bytes());
        let e = read_c3d(&huge, "huge.c3d").unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
        assert!(read_c3d(&bytes[..100], "tiny.c3d").is_err());
        let mut notc3d = bytes.clone();
        notc3d[1] = 0;
        assert!(
            read_c3d(&notc3d, "x.c3d")
                .unwrap_err()
                .to_string()
                .contains("0x50")
        );
    }
}
