//! Pole factors written as text: `"0.2,0.6"`, `"0.76+0.67i,0.76-0.67i"` or the pair shorthand
//! `"0.76+-0.67i"` (also `±`), the notation of the command line and of parameter files.

use super::{ModelError, PoleFactors};
use num_complex::Complex64;
use std::str::FromStr;

const POLES_EXPECTED: &str = "two pole factors separated by a comma, such as 0.2,0.6 or 0.76+0.67i,0.76-0.67i, or 0.76+-0.67i";

fn unparsable(text: &str, expected: &'static str) -> ModelError {
    ModelError::Unparsable {
        text: text.to_string(),
        expected,
    }
}

/// One real or complex number: "0.5", "-0.2", "0.76+0.67i", "0.76-0.67i", "0.67i" (or `j`).
fn parse_complex(t: &str) -> Result<Complex64, ModelError> {
    let t = t.trim().replace(' ', "");
    let bad = || unparsable(&t, "a real or complex number such as 0.5 or 0.76+0.67i");
    let Some(body) = t.strip_suffix('i').or_else(|| t.strip_suffix('j')) else {
        return Ok(Complex64::new(t.parse().map_err(|_| bad())?, 0.0));
    };
    // Split at the last sign that is not at the start and not part of an exponent.
    let bytes = body.as_bytes();
    let split = (1..bytes.len())
        .rev()
        .find(|&k| matches!(bytes[k], b'+' | b'-') && !matches!(bytes[k - 1], b'e' | b'E'));
    let (re, im) = match split {
        Some(k) => (&body[..k], &body[k..]),
        None => ("0", body),
    };
    let im = match im {
        "+" | "" => "1",
        "-" => "-1",
        s => s,
    };
    let re: f64 = re.parse().map_err(|_| bad())?;
    let im: f64 = im.parse().map_err(|_| bad())?;
    Ok(Complex64::new(re, im))
}

impl FromStr for PoleFactors {
    type Err = ModelError;

    /// Two real or complex factors separated by a comma, or a conjugate pair as `re+-im i`; they
    /// must be real or conjugate ([`PoleFactors::new`]).
    ///
    /// ```
    /// use comzmp_core::model::PoleFactors;
    /// let q: PoleFactors = "0.76+-0.67i".parse().unwrap();
    /// assert!(q.is_complex() && (q.q2.im + 0.67).abs() < 1e-12);
    /// ```
    fn from_str(s: &str) -> Result<Self, ModelError> {
        let s = s.trim();
        for sep in ["+-", "±"] {
            if let Some((re, im)) = s.split_once(sep) {
                let re: f64 = re
                    .trim()
                    .parse()
                    .map_err(|_| unparsable(s, POLES_EXPECTED))?;
                let im: f64 = im
                    .trim()
                    .trim_end_matches(['i', 'j'])
                    .parse()
                    .map_err(|_| unparsable(s, POLES_EXPECTED))?;
                return PoleFactors::new(Complex64::new(re, im), Complex64::new(re, -im));
            }
        }
        match s.split(',').collect::<Vec<_>>()[..] {
            [a, b] => PoleFactors::new(parse_complex(a)?, parse_complex(b)?),
            _ => Err(unparsable(s, POLES_EXPECTED)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn every_written_form_of_pole_factors_parses_and_bad_ones_are_refused() {
        let p: PoleFactors = "0.2,0.6".parse().unwrap();
        assert!(!p.is_complex());
        assert_relative_eq!(p.q1.re, 0.2);
        assert_relative_eq!(p.q2.re, 0.6);
        let p: PoleFactors = "0.76+0.67i,0.76-0.67i".parse().unwrap();
        assert!((p.q1.im - 0.67).abs() < 1e-12);
        let p: PoleFactors = "0.76+-0.67i".parse().unwrap();
        assert!((p.q2.im + 0.67).abs() < 1e-12);
        let p: PoleFactors = "0.5±0.25j".parse().unwrap();
        assert!((p.q1.im - 0.25).abs() < 1e-12);
        let p: PoleFactors = "1e-1,2E+0".parse().unwrap();
        assert_relative_eq!(p.q1.re, 0.1);
        assert_relative_eq!(p.q2.re, 2.0);
        let p: PoleFactors = "0.5i,-0.5i".parse().unwrap();
        assert_relative_eq!(p.q1.re, 0.0);
        assert_relative_eq!(p.q1.im, 0.5);
        assert!(matches!(
            "0.7+0.6i,0.7+0.6i".parse::<PoleFactors>(),
            Err(ModelError::NotConjugate { .. })
        ));
        for bad in ["abc", "0.2", "0.2,0.3,0.4", "x+-0.2i", "0.2,y"] {
            let e = bad.parse::<PoleFactors>().unwrap_err();
            assert!(matches!(e, ModelError::Unparsable { .. }), "{bad}: {e}");
        }
    }
}
