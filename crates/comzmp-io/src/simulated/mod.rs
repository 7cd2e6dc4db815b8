//! Simulated trials as lab files: the truth of [`comzmp_core::protocol`] through the sensors of
//! [`comzmp_core::sensors`] into a C3D file (a `CentreOfMass` point; two foot plates and the assist
//! plate as TYPE 2 channels in N and N mm), with measurement noise.
//!
//! [`session`] writes a whole simulated session (trials, manifest, [`truth`]).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III (the measurement set-up).

pub mod session;
pub mod truth;

use crate::c3d::{C3dWriter, Event, WriteAnalog, WritePlate};
use crate::session::DEFAULT_VALID_START_EVENT;
use comzmp_core::protocol::{Subject, TrialTruth};
use comzmp_core::sensors::{LateralAxis, PlateLayout, sample_channels};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Errors making a trial's file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulatedError {
    /// The truth has no plan.
    #[error("the simulated trial has no plan")]
    NoPlan,
    /// Rates that do not divide.
    #[error(
        "the analog rate {analog_hz} Hz must be a whole multiple of the point rate {point_hz} Hz"
    )]
    Rates {
        /// Analog rate.
        analog_hz: f64,
        /// Point rate.
        point_hz: f64,
    },
    /// A noise level that is not a number.
    #[error("noise level {sd} is not a number")]
    Noise {
        /// The level.
        sd: f64,
    },
}

/// The measurement side of a simulated lab.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabSensors {
    /// Motion-capture rate (Hz).
    pub point_rate_hz: f64,
    /// Force-plate rate (Hz), a whole multiple of the point rate.
    pub analog_rate_hz: f64,
    /// SD of the COM position noise, each coordinate (m).
    pub com_noise_m: f64,
    /// SD of the force noise, each force channel (N); moments get it times 5 cm.
    pub force_noise_n: f64,
    /// The lab's lateral axis.
    pub axis: LateralAxis,
}

impl Default for LabSensors {
    fn default() -> Self {
        Self {
            point_rate_hz: 200.0,
            analog_rate_hz: 1000.0,
            com_noise_m: 0.001,
            force_noise_n: 2.0,
            axis: LateralAxis::X,
        }
    }
}

/// The C3D file of one simulated trial: the COM point (with noise) at the point rate and the three
/// plates' raw channels (with noise) at the analog rate.
pub fn trial_writer(
    truth: &TrialTruth,
    subject: &Subject,
    sensors: &LabSensors,
    layout: &PlateLayout,
    rng: &mut ChaCha8Rng,
) -> Result<C3dWriter, SimulatedError> {
    let plan = truth.plan.ok_or(SimulatedError::NoPlan)?;
    let layout = layout.with_assist_on(plan.side);
    let spf = (sensors.analog_rate_hz / sensors.point_rate_hz).round() as usize;
    if spf == 0 || ((spf as f64) * sensors.point_rate_hz - sensors.analog_rate_hz).abs() > 1e-6 {
        return Err(SimulatedError::Rates {
            analog_hz: sensors.analog_rate_hz,
            point_hz: sensors.point_rate_hz,
        });
    }
    let frames = (truth.len() - 1) / spf + 1;
    let n = (frames - 1) * spf + 1;
    let noise = |sd: f64| Normal::new(0.0, sd.max(0.0)).map_err(|_| SimulatedError::Noise { sd });
    let com_noise = noise(sensors.com_noise_m)?;
    let force_noise = noise(sensors.force_noise_n)?;
    // Moments get the noise of the force acting 5 cm off the transducer.
    let moment_noise = noise(sensors.force_noise_n * 0.05)?;
    let mut channels: Vec<Vec<f64>> = (0..18).map(|_| Vec::with_capacity(frames * spf)).collect();
    for i in 0..frames * spf {
        // The last frame's extra analog samples repeat the final state.
        let k = i.min(n - 1);
        let ch = sample_channels(
            &layout,
            subject.mass_kg,
            truth.xdd_m_s2[k],
            truth.zdd_m_s2[k],
            truth.zmp_m[k],
            truth.assist_n[k],
            truth.push_n[k],
        );
        for (p, c) in ch.iter().enumerate() {
            for j in 0..6 {
                let noisy = if j < 3 {
                    c[j] + force_noise.sample(rng)
                } else {
                    c[j] + moment_noise.sample(rng)
                };
                // Moments are written in N mm, as lab systems do.
                channels[6 * p + j].push(if j < 3 { noisy } else { noisy * 1e3 });
            }
        }
    }
    let positions: Vec<[f64; 3]> = (0..frames)
        .map(|f| {
            let k = f * spf;
            let p = sensors.axis.lab(truth.x_m[k], 0.0, truth.z_m[k]);
            [
                p[0] + com_noise.sample(rng),
                p[1] + com_noise.sample(rng),
                p[2] + com_noise.sample(rng),
            ]
        })
        .collect();
    let (analog, plates) = type2_plates(
        &layout,
        sensors.axis,
        &[
            "right foot plate",
            "left foot plate",
            "assist (ladder) plate",
        ],
        channels,
    );
    Ok(C3dWriter {
        point_rate_hz: sensors.point_rate_hz,
        points: vec![("CentreOfMass".into(), "whole-body centre of mass".into())],
        positions_m: positions,
        n_frames: frames,
        analog_per_frame: spf,
        analog,
        plates,
        // The valid start as an experimenter would mark it: (a)/(c) trials have no assist-plate
        // signal to find it from.
        events: vec![Event {
            label: DEFAULT_VALID_START_EVENT.into(),
            context: "General".into(),
            time_s: truth.release_s,
        }],
        software: format!("comzmp {} simulate", env!("CARGO_PKG_VERSION")),
        zero_frames: [0, 0],
        first_frame: 1,
    })
}

/// TYPE 2 force platforms at `layout`'s places (platform `k` at [`PlateLayout::geometry`]`(k)`)
/// with their channels: `channels[6 k + j]` is platform `k`'s Fx, Fy, Fz (N), Mx, My, Mz (N mm)
/// for `j` = 0 to 5, written as the analog channels `Fx1` ... `Mz{n}` described by
/// `descriptions[k]`; the platforms are as many as the descriptions.
pub fn type2_plates(
    layout: &PlateLayout,
    axis: LateralAxis,
    descriptions: &[&str],
    channels: Vec<Vec<f64>>,
) -> (Vec<WriteAnalog>, Vec<WritePlate>) {
    let names = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];
    let analog = channels
        .into_iter()
        .enumerate()
        .map(|(c, values)| WriteAnalog {
            label: format!("{}{}", names[c % 6], c / 6 + 1),
            description: descriptions.get(c / 6).copied().unwrap_or_default().into(),
            unit: if c % 6 < 3 { "N".into() } else { "Nmm".into() },
            values,
        })
        .collect();
    let plates = (0..descriptions.len())
        .map(|k| {
            let g = layout.geometry(k, axis);
            WritePlate {
                kind: 2,
                corners_m: g.corners_m,
                origin_m: g.origin_m,
                channels: (6 * k + 1..=6 * k + 6).collect(),
                cal_matrix: None,
                cop_poly: None,
            }
        })
        .collect();
    (analog, plates)
}
