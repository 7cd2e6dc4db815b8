//! Causal processing for the live path: what the subject sees must not wait for the future, so the
//! offline zero-phase filter is replaced by a one-pass Butterworth low-pass of the same design
//! ([`comzmp_core::signal::butter_lowpass`]), run sample by sample in transposed direct form II and
//! started in its steady state at the first sample (as `lfilter` with `lfilter_zi`); velocity and
//! acceleration by backward differences of the filtered position; the controller estimate by the
//! recursive estimator. The one-pass filter delays the signal by its group delay (about 0.1 s for
//! the paper's 2nd order at 2 Hz; more cutoff, less delay, more noise).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section IV (realtime presentation); `../shared/notes/science.md`
//! section 4 (the filter).

use crate::line::LiveSample;
use comzmp_core::identify::{IdSample, RecursiveEstimate, RecursiveEstimator};
use comzmp_core::model::GRAVITY_M_S2;
use comzmp_core::signal::{Filter, FilterError, butter_lowpass};

/// A Butterworth low-pass run one sample at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamFilter {
    filter: Filter,
    zi: Vec<f64>,
    state: Option<Vec<f64>>,
}

impl StreamFilter {
    /// A low-pass of `order` with the design cutoff `cutoff_hz` at `rate_hz`.
    pub fn new(order: usize, cutoff_hz: f64, rate_hz: f64) -> Result<Self, FilterError> {
        let filter = butter_lowpass(order, cutoff_hz, rate_hz)?;
        let zi = filter.lfilter_zi();
        Ok(Self {
            filter,
            zi,
            state: None,
        })
    }

    /// Filter one sample (the first one sets the steady state).
    pub fn push(&mut self, x: f64) -> f64 {
        let (b, a) = (&self.filter.b, &self.filter.a);
        let z = self
            .state
            .get_or_insert_with(|| self.zi.iter().map(|v| v * x).collect());
        let y = b[0] * x + z.first().copied().unwrap_or(0.0);
        let n = z.len();
        for k in 0..n {
            let next = if k + 1 < n { z[k + 1] } else { 0.0 };
            z[k] = b[k + 1] * x - a[k + 1] * y + next;
        }
        y
    }
}

/// The live state after one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveState {
    /// Time (s).
    pub t_s: f64,
    /// Filtered lateral COM (m).
    pub x_m: f64,
    /// Its velocity (m/s), backward difference.
    pub xd_m_s: f64,
    /// Filtered ZMP (m), NaN when not streamed.
    pub zmp_m: f64,
    /// Filtered COM height (m), NaN when not streamed.
    pub z_m: f64,
    /// The controller estimate so far.
    pub estimate: RecursiveEstimate,
}

/// Filters, differences and the recursive estimator, sample by sample.
#[derive(Debug, Clone)]
pub struct LivePipeline {
    x: StreamFilter,
    zmp: StreamFilter,
    z: StreamFilter,
    mass_kg: f64,
    last: [Option<Filtered>; 2],
    estimator: RecursiveEstimator,
}

impl LivePipeline {
    /// A pipeline for samples at about `rate_hz` with the filter `order`/`cutoff_hz` and the
    /// subject's mass (for $F_z/(m z)$).
    pub fn new(
        rate_hz: f64,
        order: usize,
        cutoff_hz: f64,
        mass_kg: f64,
    ) -> Result<Self, FilterError> {
        Ok(Self {
            x: StreamFilter::new(order, cutoff_hz, rate_hz)?,
            zmp: StreamFilter::new(order, cutoff_hz, rate_hz)?,
            z: StreamFilter::new(order, cutoff_hz, rate_hz)?,
            mass_kg,
            last: [None, None],
            estimator: RecursiveEstimator::default(),
        })
    }

    /// Start the controller estimate afresh.
    pub fn reset_estimate(&mut self) {
        self.estimator = RecursiveEstimator::default();
    }

    /// Take one sample; it feeds the estimator only when `estimate` is set (the valid part of a
    /// trial). The state shown is the newest, with the velocity by a backward difference; the
    /// estimator gets the sample before, with central differences (no half-sample lag between the
    /// acceleration and $x - x_Z$).
    pub fn push(&mut self, s: &LiveSample, estimate: bool) -> LiveState {
        let x = self.x.push(s.x_m);
        let zmp = s.zmp_m.map_or(f64::NAN, |v| self.zmp.push(v));
        let z = s.z_m.map_or(f64::NAN, |v| self.z.push(v));
        let now = Filtered {
            t_s: s.t_s,
            x_m: x,
            zmp_m: zmp,
            z_m: z,
            fz_n: s.fz_n.unwrap_or(f64::NAN),
        };
        let xd = match self.last {
            [Some(a), _] if s.t_s > a.t_s => (x - a.x_m) / (s.t_s - a.t_s),
            _ => 0.0,
        };
        if let [Some(b), Some(a)] = self.last
            && estimate
            && b.zmp_m.is_finite()
            && s.t_s > b.t_s
            && b.t_s > a.t_s
        {
            let v1 = (b.x_m - a.x_m) / (b.t_s - a.t_s);
            let v2 = (x - b.x_m) / (s.t_s - b.t_s);
            let xd_c = (x - a.x_m) / (s.t_s - a.t_s);
            let xdd_c = 2.0 * (v2 - v1) / (s.t_s - a.t_s);
            let phys = if b.fz_n.is_finite() && b.z_m.is_finite() {
                b.fz_n / (self.mass_kg * b.z_m)
            } else {
                GRAVITY_M_S2 / b.z_m
            };
            self.estimator.update(&IdSample::new(
                b.x_m, xd_c, xdd_c, b.zmp_m, b.z_m, 0.0, phys,
            ));
        }
        self.last = [Some(now), self.last[0]];
        LiveState {
            t_s: s.t_s,
            x_m: x,
            xd_m_s: xd,
            zmp_m: zmp,
            z_m: z,
            estimate: self.estimator.estimate(),
        }
    }
}

/// A filtered sample kept for the central differences.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Filtered {
    t_s: f64,
    x_m: f64,
    zmp_m: f64,
    z_m: f64,
    fz_n: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_filter_equals_lfilter_with_steady_state_start() {
        let f = butter_lowpass(2, 2.0, 200.0).unwrap();
        let x: Vec<f64> = (0..400)
            .map(|i| 0.1 + 0.05 * (i as f64 * 0.03).sin() + 0.01 * (i as f64 * 0.7).cos())
            .collect();
        let zi: Vec<f64> = f.lfilter_zi().iter().map(|v| v * x[0]).collect();
        let batch = f.lfilter(&x, &zi);
        let mut s = StreamFilter::new(2, 2.0, 200.0).unwrap();
        for (a, b) in x.iter().map(|v| s.push(*v)).zip(&batch) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn a_constant_stays_constant_and_a_ramp_is_delayed() {
        let mut s = StreamFilter::new(2, 2.0, 200.0).unwrap();
        for _ in 0..50 {
            assert!((s.push(0.3) - 0.3).abs() < 1e-12);
        }
        // A 2nd-order 2 Hz Butterworth delays a slow ramp by its group delay at 0 Hz:
        // sqrt(2) / (2 pi f_c) = 0.1125 s.
        let mut r = StreamFilter::new(2, 2.0, 1000.0).unwrap();
        let mut y = 0.0;
        for i in 0..5000 {
            y = r.push(i as f64 / 1000.0);
        }
        let delay = 4.999 - y;
        assert!((delay - 0.1125).abs() < 0.002, "delay {delay}");
    }

    #[test]
    fn the_pipeline_tracks_a_sine_and_reports_velocity() {
        let mut p = LivePipeline::new(200.0, 2, 8.0, 70.0).unwrap();
        let mut last = None;
        for i in 0..2000 {
            let t = i as f64 / 200.0;
            let s = LiveSample {
                t_s: t,
                x_m: 0.05 * (2.0 * std::f64::consts::PI * 0.2 * t).sin(),
                z_m: Some(1.0),
                zmp_m: Some(0.0),
                fz_n: Some(686.0),
                fx_n: None,
            };
            last = Some((t, p.push(&s, true)));
        }
        let (t, st) = last.unwrap();
        let w = 2.0 * std::f64::consts::PI * 0.2;
        // The filter delays by its group delay sqrt(2) / (2 pi f_c); the backward difference by
        // half a sample more.
        let tau = 2.0f64.sqrt() / (2.0 * std::f64::consts::PI * 8.0);
        assert!(
            (st.x_m - 0.05 * (w * (t - tau)).sin()).abs() < 2e-4,
            "{}",
            st.x_m
        );
        let v = 0.05 * w * (w * (t - tau - 0.0025)).cos();
        assert!((st.xd_m_s - v).abs() < 2e-3, "{} vs {v}", st.xd_m_s);
        assert_eq!(st.estimate.samples, 1998);
    }
}
