//! The line protocol for streamed samples: one sample per line (one UDP datagram may hold several
//! lines), fields separated by commas or white space:
//!
//! ```text
//! t_s, x_m [, z_m [, zmp_m [, fz_n [, fx_n]]]]
//! ```
//!
//! `t_s` the sender's time stamp (s, increasing), `x_m` the lateral COM (m, the lab's lateral axis),
//! `z_m` the COM height (m), `zmp_m` the lateral ZMP or net COP of the feet (m), `fz_n` the vertical
//! force of the feet (N), `fx_n` the feet's lateral ground reaction on the subject (N, along the
//! lateral axis; what `--record` needs for an offline identification). Blank lines and lines starting with `#` are ignored. A line that does not
//! parse, carries a non-finite or implausible value, or does not advance the time is dropped and
//! counted in [`LineStats`]; the stream goes on. A time stamp more than [`RESTART_BACK_S`] behind the last
//! starts a new stream (the sender restarted its clock).

/// One streamed sample (SI, lab frame along the lateral axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveSample {
    /// Sender's time stamp (s).
    pub t_s: f64,
    /// Lateral COM (m).
    pub x_m: f64,
    /// COM height (m), if sent.
    pub z_m: Option<f64>,
    /// Lateral ZMP (m), if sent.
    pub zmp_m: Option<f64>,
    /// Vertical force of the feet (N), if sent.
    pub fz_n: Option<f64>,
    /// The feet's lateral ground reaction on the subject (N, along the lateral axis), if sent: the
    /// offline pipeline takes the plant's acceleration from it (`--record`).
    pub fx_n: Option<f64>,
}

/// Why a line was dropped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LineError {
    /// Not numbers, or a wrong count of fields.
    #[error("not a sample line: {0}")]
    Malformed(String),
    /// NaN or infinite.
    #[error("non-finite value in field {field}")]
    NonFinite {
        /// 1-based field.
        field: usize,
    },
    /// Outside plausible bounds.
    #[error("{what} = {value} is out of range")]
    OutOfRange {
        /// Which value.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// The time stamp does not advance.
    #[error("time {t_s} s does not advance past {last_s} s")]
    OutOfOrder {
        /// This line's time.
        t_s: f64,
        /// The last accepted time.
        last_s: f64,
    },
}

/// Counters of accepted and dropped lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LineStats {
    /// Accepted samples.
    pub accepted: u64,
    /// Lines that did not parse.
    pub malformed: u64,
    /// Lines with a non-finite value.
    pub non_finite: u64,
    /// Lines with an implausible value.
    pub out_of_range: u64,
    /// Lines whose time did not advance.
    pub out_of_order: u64,
    /// Accepted lines whose time went back by over [`RESTART_BACK_S`]: the sender restarted.
    pub restarts: u64,
}

/// A time stamp this far (s) behind the last one starts a new stream (the sender restarted); a
/// smaller step back is an out-of-order line.
pub const RESTART_BACK_S: f64 = 1.0;

/// Parse one line (`Ok(None)` for a blank or comment line).
pub fn parse_line(line: &str) -> Result<Option<LiveSample>, LineError> {
    let l = line.trim();
    if l.is_empty() || l.starts_with('#') {
        return Ok(None);
    }
    let fields: Vec<&str> = l
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|f| !f.is_empty())
        .collect();
    if !(2..=6).contains(&fields.len()) {
        return Err(LineError::Malformed(format!(
            "{} fields (want t_s, x_m [, z_m [, zmp_m [, fz_n [, fx_n]]]])",
            fields.len()
        )));
    }
    let mut v = [0.0f64; 6];
    for (k, f) in fields.iter().enumerate() {
        v[k] = f
            .parse::<f64>()
            .map_err(|_| LineError::Malformed(format!("field {} is not a number", k + 1)))?;
        if !v[k].is_finite() {
            return Err(LineError::NonFinite { field: k + 1 });
        }
    }
    let get = |k: usize| (k < fields.len()).then_some(v[k]);
    let s = LiveSample {
        t_s: v[0],
        x_m: v[1],
        z_m: get(2),
        zmp_m: get(3),
        fz_n: get(4),
        fx_n: get(5),
    };
    let check = |what: &'static str, value: f64, lo: f64, hi: f64| {
        if (lo..=hi).contains(&value) {
            Ok(())
        } else {
            Err(LineError::OutOfRange { what, value })
        }
    };
    check("x_m", s.x_m, -10.0, 10.0)?;
    if let Some(z) = s.z_m {
        check("z_m", z, 0.05, 5.0)?;
    }
    if let Some(z) = s.zmp_m {
        check("zmp_m", z, -10.0, 10.0)?;
    }
    if let Some(f) = s.fz_n {
        check("fz_n", f, -100.0, 1.0e5)?;
    }
    if let Some(f) = s.fx_n {
        check("fx_n", f, -1.0e4, 1.0e4)?;
    }
    Ok(Some(s))
}

/// A parser that keeps the last time and the counters.
#[derive(Debug, Clone, Default)]
pub struct LineReader {
    last_s: Option<f64>,
    /// The counters.
    pub stats: LineStats,
}

impl LineReader {
    /// Take a datagram (one or more lines); returns the accepted samples in order.
    pub fn feed(&mut self, text: &str) -> Vec<LiveSample> {
        let mut out = Vec::new();
        for line in text.lines() {
            match parse_line(line) {
                Ok(None) => {}
                Ok(Some(s)) => {
                    if let Some(last) = self.last_s {
                        if s.t_s < last - RESTART_BACK_S {
                            // The sender's clock started again: a new stream.
                            self.stats.restarts += 1;
                        } else if s.t_s <= last {
                            self.stats.out_of_order += 1;
                            continue;
                        }
                    }
                    self.last_s = Some(s.t_s);
                    self.stats.accepted += 1;
                    out.push(s);
                }
                Err(LineError::Malformed(_)) => self.stats.malformed += 1,
                Err(LineError::NonFinite { .. }) => self.stats.non_finite += 1,
                Err(LineError::OutOfRange { .. }) => self.stats.out_of_range += 1,
                Err(LineError::OutOfOrder { .. }) => self.stats.out_of_order += 1,
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn good_lines_parse_and_bad_ones_are_counted() {
        let mut r = LineReader::default();
        let got = r.feed(
            "# header\n0.000,0.01\n0.005 0.011 0.95 0.02 686\n\n0.010,abc\n0.004,0.0\n0.015,NaN\n0.02,99\n0.025,0.01,0.9,0.0,700,1,2\n0.03,0.012,0.95,0.01,690,-3.5\n",
        );
        assert_eq!(got.len(), 3);
        assert_eq!(got[1].fz_n, Some(686.0));
        assert_eq!(got[1].fx_n, None);
        assert_eq!(got[2].z_m, Some(0.95));
        assert_eq!(got[2].fx_n, Some(-3.5));
        assert_eq!(
            r.stats,
            LineStats {
                accepted: 3,
                malformed: 2,
                non_finite: 1,
                out_of_range: 1,
                out_of_order: 1,
                restarts: 0,
            }
        );
        // The sender restarts its clock: accepted as a new stream, counted.
        let again = r.feed("0.0,0.01\n0.005,0.01\n");
        assert_eq!(again.len(), 0, "0.0 is within 1 s of 0.03: out of order");
        let later = r.feed("5.0,0.01\n3.0,0.01\n3.005,0.01\n");
        assert_eq!(later.len(), 3);
        assert_eq!(r.stats.restarts, 1);
        assert_eq!(r.stats.out_of_order, 3);
    }

    proptest! {
        /// Any bytes: never a panic, and every non-blank line is either accepted or counted.
        #[test]
        fn arbitrary_input_never_panics_and_is_accounted(s in "[ -~\n]{0,400}") {
            let mut r = LineReader::default();
            let got = r.feed(&s);
            let st = r.stats;
            let counted = st.accepted + st.malformed + st.non_finite + st.out_of_range + st.out_of_order;
            let lines = s.lines().filter(|l| { let t = l.trim(); !t.is_empty() && !t.starts_with('#') }).count();
            prop_assert_eq!(got.len() as u64, st.accepted);
            prop_assert_eq!(counted, lines as u64);
        }
    }
}
