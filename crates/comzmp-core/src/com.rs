//! COM estimation without markers: the zero-point-to-zero-point double integration of the horizontal
//! ground reaction (Zatsiorsky and King 1998), for quiet standing.
//!
//! # Method
//! Horizontally $m\ddot x = F_x$. Where $F_x = 0$ the COM has no horizontal acceleration and, for
//! quasi-static sway, lies above the COP: $x = x_{COP}$ at every zero of $F_x$. Between two consecutive
//! zeros $t_a < t_b$ the COM is $x(t) = x_{COP}(t_a) + v_a (t - t_a) + \iint F_x/m$, with $v_a$ chosen so
//! that $x(t_b) = x_{COP}(t_b)$. Before the first and after the last zero the nearest segment's
//! motion is continued. The force should be low-passed first (zeros of noise are not zeros of the
//! force); [`com_from_force`] takes it as given.
//!
//! The method assumes quasi-static sway and fails on falls and large motions, where $F_x$ keeps its sign
//! for long: it is refused when two zeros are further apart than `max_gap_s`.
//!
//! ## Reference
//! V. M. Zatsiorsky, D. L. King, "An algorithm for determining gravity line location from posturographic
//! recordings", J. Biomech. 31 (1998) 161-164; `../shared/notes/science.md` section 4.

/// Errors of COM estimation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComError {
    /// The inputs differ in length or are too short.
    #[error("force ({force}) and COP ({cop}) samples differ or are fewer than 3")]
    Lengths {
        /// Force samples.
        force: usize,
        /// COP samples.
        cop: usize,
    },
    /// Too few zeros of the horizontal force, or too far apart: not quiet standing.
    #[error(
        "the horizontal force has {zeros} zero crossings and keeps its sign for {longest_s:.2} s: force integration assumes quiet standing (zeros at least every {max_gap_s} s); use a COM point or segments for this trial"
    )]
    NotQuietStanding {
        /// Zero crossings found.
        zeros: usize,
        /// Longest interval without one (s).
        longest_s: f64,
        /// The limit (s).
        max_gap_s: f64,
    },
}

/// The COM along one horizontal axis (m) from the horizontal force `fx_n` (N, on the subject) and the
/// COP `cop_m` (m), both sampled every `dt_s`.
pub fn com_from_force(
    fx_n: &[f64],
    cop_m: &[f64],
    mass_kg: f64,
    dt_s: f64,
    max_gap_s: f64,
) -> Result<Vec<f64>, ComError> {
    let n = fx_n.len();
    if n != cop_m.len() || n < 3 {
        return Err(ComError::Lengths {
            force: n,
            cop: cop_m.len(),
        });
    }
    // Zeros: the sample nearest each sign change.
    let mut zeros = Vec::new();
    for i in 0..n - 1 {
        if fx_n[i] == 0.0 || (fx_n[i] > 0.0) != (fx_n[i + 1] > 0.0) {
            let near = if fx_n[i].abs() <= fx_n[i + 1].abs() {
                i
            } else {
                i + 1
            };
            if zeros.last() != Some(&near) {
                zeros.push(near);
            }
        }
    }
    let longest = zeros
        .windows(2)
        .map(|w| w[1] - w[0])
        .chain([
            zeros.first().copied().unwrap_or(n),
            n - 1 - zeros.last().copied().unwrap_or(0),
        ])
        .max()
        .unwrap_or(n) as f64
        * dt_s;
    if zeros.len() < 2 || longest > max_gap_s {
        return Err(ComError::NotQuietStanding {
            zeros: zeros.len(),
            longest_s: longest,
            max_gap_s,
        });
    }
    // Double integral of a = F/m from sample 0 (trapezoid), as position with zero start and velocity.
    let a: Vec<f64> = fx_n.iter().map(|f| f / mass_kg).collect();
    let mut v = vec![0.0; n];
    let mut p = vec![0.0; n];
    for i in 1..n {
        v[i] = v[i - 1] + 0.5 * dt_s * (a[i - 1] + a[i]);
        p[i] = p[i - 1] + 0.5 * dt_s * (v[i - 1] + v[i]);
    }
    // On each segment x(t) = p(t) + alpha + beta t, fitted to the COP at both zeros.
    let mut x = vec![0.0; n];
    let fit = |ia: usize, ib: usize| -> (f64, f64) {
        let (ta, tb) = (ia as f64 * dt_s, ib as f64 * dt_s);
        let beta = ((cop_m[ib] - p[ib]) - (cop_m[ia] - p[ia])) / (tb - ta);
        let alpha = cop_m[ia] - p[ia] - beta * ta;
        (alpha, beta)
    };
    for (k, w) in zeros.windows(2).enumerate() {
        let (ia, ib) = (w[0], w[1]);
        let (alpha, beta) = fit(ia, ib);
        let lo = if k == 0 { 0 } else { ia };
        let hi = if k + 2 == zeros.len() { n - 1 } else { ib };
        for i in lo..=hi {
            x[i] = p[i] + alpha + beta * i as f64 * dt_s;
        }
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_sinusoidal_sway_of_an_inverted_pendulum() {
        // COM x = A sin(2 pi f t); COP from the pendulum: cop = x - xdd/w^2; F = m xdd.
        let (m, w2, dt) = (70.0, 9.8, 0.01);
        let n = 3000;
        let (amp, f) = (0.01, 0.3);
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let om = 2.0 * std::f64::consts::PI * f;
        let x: Vec<f64> = t
            .iter()
            .map(|t| amp * (om * t).sin() + 0.002 * (2.3 * t).sin())
            .collect();
        let xdd: Vec<f64> = t
            .iter()
            .map(|t| -amp * om * om * (om * t).sin() - 0.002 * 2.3 * 2.3 * (2.3 * t).sin())
            .collect();
        let cop: Vec<f64> = x.iter().zip(&xdd).map(|(x, a)| x - a / w2).collect();
        let fx: Vec<f64> = xdd.iter().map(|a| m * a).collect();
        let est = com_from_force(&fx, &cop, m, dt, 3.0).unwrap();
        let rms = (x
            .iter()
            .zip(&est)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / n as f64)
            .sqrt();
        assert!(rms < 2e-4, "rms {rms}");
        let range = |v: &[f64]| {
            v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        assert!(range(&est) < range(&cop));
    }

    #[test]
    fn a_fall_is_refused() {
        let fx = vec![30.0; 500];
        let cop = vec![0.0; 500];
        let e = com_from_force(&fx, &cop, 70.0, 0.01, 2.0).unwrap_err();
        assert!(e.to_string().contains("quiet standing"), "{e}");
    }
}
