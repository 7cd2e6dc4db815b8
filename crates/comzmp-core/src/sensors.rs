//! Sensors of a simulated lab: the COM as a motion-capture point, two foot force plates and the assist
//! (ladder) plate, with physically consistent raw channels.
//!
//! # Lab and plates
//! The lab is Z-up; the subject sways along the lateral axis (lab X or Y, configurable), the
//! antero-posterior axis is the other horizontal one. Each plate is an AMTI-style TYPE 2 plate: plate
//! frame x along the lab's lateral axis, y opposite the AP axis, z down; its six channels are the
//! force and moment at the transducer origin O, `ORIGIN` $r$ (from O to the surface centre S, plate
//! frame, $r_z < 0$). A reaction force $F$ at the COP $p$ (relative to S, plate frame) gives
//! $M_S = p \times F$ and $M_O = M_S - F \times r$; the channels store the reaction (a standing subject
//! reads $F_z < 0$ in the z-down plate frame).
//!
//! # Loads (noise-free)
//! - Feet: vertical $F_z = m(g + \ddot z)$; lateral $F_{lat} = m\ddot x - F_{assist} - F_{push}$ (the
//!   push is not measured); the ZMP $x_Z$ splits the load between the feet: between the foot centres
//!   $p_1 < p_2$ the shares are $(p_2 - x_Z)/(p_2 - p_1)$ and $(x_Z - p_1)/(p_2 - p_1)$ with each COP
//!   at its foot centre; outside them one foot carries everything with its COP at $x_Z$. The net COP of
//!   the feet is therefore exactly $x_Z$.
//! - Assist plate: the ladder (its own weight on the plate) passes the lateral assist force to the
//!   floor, applied at the plate centre.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section III (motion capture, force plates, the ladder plate).

use crate::model::GRAVITY_M_S2;

/// Where the plates are (lab frame, m) and what they carry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateLayout {
    /// Lateral positions of the two foot centres (lower side first), m: where each foot's COP sits
    /// while both feet carry load.
    pub foot_centres_m: [f64; 2],
    /// Lateral positions of the plate centres: lower foot, upper foot, assist (m).
    pub plate_centres_m: [f64; 3],
    /// Half size of each plate along the lateral and AP axes (m).
    pub plate_half_m: [f64; 2],
    /// Depth of the transducer below the surface (m, positive).
    pub origin_depth_m: f64,
    /// Weight of the ladder on the assist plate (N).
    pub ladder_weight_n: f64,
}

impl Default for PlateLayout {
    fn default() -> Self {
        Self {
            foot_centres_m: [-0.12, 0.12],
            plate_centres_m: [-0.25, 0.25, 0.85],
            plate_half_m: [0.24, 0.3],
            origin_depth_m: 0.04,
            ladder_weight_n: 150.0,
        }
    }
}

impl PlateLayout {
    /// The layout with the assist plate on the given side (+1 upper, -1 lower) at the same distance.
    pub fn with_assist_on(mut self, side: f64) -> Self {
        self.plate_centres_m[2] = side.signum() * self.plate_centres_m[2].abs();
        self
    }

    /// The layout moved by `offset_m` along the lateral axis (feet, plates and assist together).
    pub fn shifted(mut self, offset_m: f64) -> Self {
        for c in self
            .foot_centres_m
            .iter_mut()
            .chain(&mut self.plate_centres_m)
        {
            *c += offset_m;
        }
        self
    }
}

/// The lab's lateral axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LateralAxis {
    /// Lab X is lateral, Y is antero-posterior.
    #[default]
    X,
    /// Lab Y is lateral, X is antero-posterior.
    Y,
}

impl LateralAxis {
    /// Lab coordinates of a point given lateral, AP and vertical coordinates.
    pub fn lab(self, lateral: f64, ap: f64, vertical: f64) -> [f64; 3] {
        match self {
            LateralAxis::X => [lateral, ap, vertical],
            LateralAxis::Y => [ap, lateral, vertical],
        }
    }
}

/// One plate's geometry in the lab.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateGeometry {
    /// Corners (lab, m) in the C3D order.
    pub corners_m: [[f64; 3]; 4],
    /// `ORIGIN` (plate frame, m).
    pub origin_m: [f64; 3],
    /// Centre along the lateral axis (m).
    pub centre_lateral_m: f64,
}

impl PlateLayout {
    /// The geometry of plate `k` (0: lower foot, 1: upper foot, 2: assist).
    pub fn geometry(&self, k: usize, axis: LateralAxis) -> PlateGeometry {
        let c = self.plate_centres_m[k.min(2)];
        let [a, b] = self.plate_half_m;
        // Plate x = lateral, plate y = -AP, plate z = down: corners (+x+y, -x+y, -x-y, +x-y).
        let corners_m = [
            axis.lab(c + a, -b, 0.0),
            axis.lab(c - a, -b, 0.0),
            axis.lab(c - a, b, 0.0),
            axis.lab(c + a, b, 0.0),
        ];
        PlateGeometry {
            corners_m,
            origin_m: [0.0, 0.0, -self.origin_depth_m],
            centre_lateral_m: c,
        }
    }
}

/// The six channels of a TYPE 2 plate (plate frame, transducer origin): N and N m.
pub type Channels = [f64; 6];

/// Channels for a reaction `f_lab` (lateral, AP, vertical components) applied at lateral offset
/// `cop_lateral` from the plate centre (AP offset 0), no free moment.
pub fn plate_channels(
    f_lateral: f64,
    f_ap: f64,
    f_vertical: f64,
    cop_lateral: f64,
    origin: [f64; 3],
) -> Channels {
    // Plate frame: x = lateral, y = -AP, z = -vertical.
    let f = [f_lateral, -f_ap, -f_vertical];
    let p = [cop_lateral, 0.0, 0.0];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let ms = cross(p, f);
    let fr = cross(f, origin);
    [
        f[0],
        f[1],
        f[2],
        ms[0] - fr[0],
        ms[1] - fr[1],
        ms[2] - fr[2],
    ]
}

/// Noise-free channels of the three plates at one sample.
///
/// `xdd`, `zdd`: COM accelerations; `zmp`: the ZMP (lab lateral, m); `assist_n`, `push_n`: lateral
/// forces on the subject.
#[allow(clippy::too_many_arguments)]
pub fn sample_channels(
    layout: &PlateLayout,
    mass_kg: f64,
    xdd: f64,
    zdd: f64,
    zmp: f64,
    assist_n: f64,
    push_n: f64,
) -> [Channels; 3] {
    let fz = mass_kg * (GRAVITY_M_S2 + zdd);
    let f_lat = mass_kg * xdd - assist_n - push_n;
    let [foot1, foot2] = feet_channels(layout, f_lat, fz, zmp);
    // The ladder: the plate's reaction balances the subject's push on it and its weight.
    let o = [0.0, 0.0, -layout.origin_depth_m];
    let ladder = plate_channels(assist_n, 0.0, layout.ladder_weight_n, 0.0, o);
    [foot1, foot2, ladder]
}

/// Noise-free channels of the two foot plates carrying the feet's ground reaction: `f_lateral`
/// and `f_vertical` (N, on the subject) with the net COP at `zmp` (lab lateral, m), the load
/// split between the feet as the module docs say.
pub fn feet_channels(
    layout: &PlateLayout,
    f_lateral: f64,
    f_vertical: f64,
    zmp: f64,
) -> [Channels; 2] {
    let [p1, p2] = layout.foot_centres_m;
    let (w1, c1, c2) = if zmp <= p1 {
        (1.0, zmp, p2)
    } else if zmp >= p2 {
        (0.0, p1, zmp)
    } else {
        ((p2 - zmp) / (p2 - p1), p1, p2)
    };
    let w2 = 1.0 - w1;
    let o = [0.0, 0.0, -layout.origin_depth_m];
    let [q1, q2, _] = layout.plate_centres_m;
    let foot1 = plate_channels(w1 * f_lateral, 0.0, w1 * f_vertical, c1 - q1, o);
    let foot2 = plate_channels(w2 * f_lateral, 0.0, w2 * f_vertical, c2 - q2, o);
    [foot1, foot2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn net_cop_of_the_feet_is_the_zmp() {
        let l = PlateLayout::default();
        for zmp in [-0.3, -0.25, -0.1, 0.0, 0.07, 0.25, 0.31] {
            let ch = sample_channels(&l, 70.0, 0.3, 0.0, zmp, 0.0, 0.0);
            // COP of each plate from its channels (reader's equations): M_S = M_O + F x r.
            let mut num = 0.0;
            let mut den = 0.0;
            for (k, c) in ch.iter().take(2).enumerate() {
                let g = l.geometry(k, LateralAxis::X);
                let r = g.origin_m;
                let my_s = c[4] + (c[2] * r[0] - c[0] * r[2]);
                if c[2].abs() > 1e-9 {
                    let cop = g.centre_lateral_m + (-my_s / c[2]);
                    num += c[2] * cop;
                    den += c[2];
                }
            }
            assert!((num / den - zmp).abs() < 1e-12, "zmp {zmp}: {}", num / den);
            let fz: f64 = ch.iter().take(2).map(|c| -c[2]).sum();
            assert!((fz - 70.0 * GRAVITY_M_S2).abs() < 1e-9);
        }
    }
}
