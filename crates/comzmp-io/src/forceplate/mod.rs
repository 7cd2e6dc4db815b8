//! Force plates: from the analog channels of a C3D file to per-plate force, moment, centre of pressure
//! (COP) and free moment in the lab frame, and the net COP of a set of plates.
//!
//! # Equations
//! Plate frame (C3D/AMTI): axes from the corners, $X \parallel c_1 - c_2$, $Y \parallel c_1 - c_4$,
//! $Z = X \times Y$ (into the plate), `lab_from_plate` $R = [X\ Y\ Z]$, surface centre = corner mean.
//! - TYPE 2 (Fx Fy Fz Mx My Mz at the transducer origin O) and TYPE 4 (the same after `CAL_MATRIX`):
//!   with $r$ = `ORIGIN` (from O to the surface centre S, plate frame, $r_z \le 0$),
//!   $M_S = M_O + F \times r$, $\text{COP} = (-M_{S,y}/F_z,\ M_{S,x}/F_z, 0)$,
//!   free moment $T = M_S + F \times \text{COP}$ (its z component).
//!   Some vendors store $r$ with a positive z; as the reference readers do, the whole vector is then
//!   negated (this reproduces ezc3d on such files exactly).
//! - TYPE 3 (Kistler, 8 channels fx12 fx34 fy14 fy23 fz1..fz4, sensors at $(\pm a, \pm b)$, depth
//!   $a_{z0} < 0$): $F = (f_{x12} + f_{x34},\ f_{y14} + f_{y23},\ \sum f_z)$,
//!   $M_x = b (f_{z1} + f_{z2} - f_{z3} - f_{z4})$, $M_y = a (-f_{z1} + f_{z2} + f_{z3} - f_{z4})$,
//!   $M_z = b (f_{x34} - f_{x12}) + a (f_{y14} - f_{y23})$, then $M' = M + F \times (0, 0, a_{z0})$ and
//!   the COP as above. $a = |r_x|$, $b = |r_y|$, $a_{z0} = -|r_z|$: only the depth has a sign question,
//!   so a Kistler plate is never mirrored (a reader that flips the whole `ORIGIN` mirrors its COP).
//!   `FPCOPPOLY` corrections are applied where present, to the COP in the file's length unit.
//! - TYPE 1 (Fx Fy Fz COPx COPy Tz in the plate frame).
//!
//! The lab's vertical is read from the plate, not assumed: it is the lab axis closest to the plate's
//! normal $Z$ ([`PlateInfo::vertical_axis`]: z in most labs, y in the Y-up labs of some BTS and
//! OpenSim-oriented set-ups). "Vertical" below ($F_v$) means the force along that axis, and the COP
//! and net COP are reported in the lab frame, their coordinates across it being the useful ones
//! ([`horizontal_axes`]).
//!
//! The reported force is the ground reaction on the subject, lab frame, positive up when loaded
//! (plates cannot pull, so the sign of each plate's largest vertical load fixes its convention). The COP
//! is independent of that sign. Samples with $|F_v|$ below a threshold have NaN COP: an unloaded plate's
//! COP is noise divided by noise.
//!
//! Net COP of coplanar plates: $\sum_i F_{v,i}\, \text{COP}_i / \sum_i F_{v,i}$ over the loaded plates,
//! identical to the COP of the summed wrench; NaN where no plate is loaded. Plates that disagree on
//! the vertical are not coplanar: [`common_vertical_axis`] names them.
//!
//! ## Reference
//! C3D user guide, force platform section; Kistler 9281/9287 manual (force plate formulae);
//! Kaneta, Murai, Sugihara, section III (ZMP = net COP of the feet plates).

use crate::c3d::{C3d, Parameter};

mod net;
mod signals;
pub use net::*;
pub use signals::*;

/// Errors describing a force platform.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlateError {
    /// The file has no FORCE_PLATFORM group or no plates.
    #[error("{path}: the file describes no force platforms (FORCE_PLATFORM:USED is 0 or missing)")]
    NoPlates {
        /// File.
        path: String,
    },
    /// A plate number outside 1..=USED.
    #[error(
        "{path}: there is no force platform {number}; the file has {used} (numbers 1 to {used})"
    )]
    NoSuchPlate {
        /// File.
        path: String,
        /// Number asked for.
        number: usize,
        /// Plates in the file.
        used: usize,
    },
    /// A plate's parameters are incomplete or of an unsupported type.
    #[error("{path}: force platform {number}: {problem}")]
    Bad {
        /// File.
        path: String,
        /// Plate number (1-based).
        number: usize,
        /// What is wrong.
        problem: String,
    },
}

/// The description of one force plate, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateInfo {
    /// Plate number (1-based).
    pub number: usize,
    /// `FORCE_PLATFORM:TYPE`.
    pub kind: i64,
    /// Corners (m, lab frame).
    pub corners_m: [[f64; 3]; 4],
    /// `ORIGIN` as stored (m, plate frame).
    pub origin_stored_m: [f64; 3],
    /// The origin used in the equations (m, plate frame).
    pub origin_used_m: [f64; 3],
    /// Analog channels (0-based indices).
    pub channels: Vec<usize>,
    /// `CAL_MATRIX` (row-major) for TYPE 4.
    pub cal_matrix: Option<[[f64; 6]; 6]>,
    /// `FPCOPPOLY` coefficients (TYPE 3), if present.
    pub cop_poly: Option<[f64; 12]>,
    /// `lab_from_plate` rotation, columns = plate axes in the lab.
    pub lab_from_plate: [[f64; 3]; 3],
    /// Surface centre (m, lab): the mean of the corners.
    pub centre_m: [f64; 3],
    /// The lab axis (0 = x, 1 = y, 2 = z) closest to the plate's normal: the lab's vertical as the
    /// plate sees it (z in most labs, y in Y-up labs). Loads, COP validity and the free moment are
    /// taken along it, the COP and net COP across it.
    pub vertical_axis: usize,
    /// Notes on how the plate was interpreted (e.g. a flipped ORIGIN).
    pub notes: Vec<String>,
}

/// Per-sample outputs of one plate (analog rate), lab frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlateSignals {
    /// Ground reaction force on the subject (N, lab frame).
    pub force_n: Vec<[f64; 3]>,
    /// Moment of the reaction about the surface centre (N m, lab frame).
    pub moment_n_m: Vec<[f64; 3]>,
    /// COP (m, lab frame); NaN where the plate is unloaded.
    pub cop_m: Vec<[f64; 3]>,
    /// Free moment about the vertical at the COP (N m); NaN where unloaded.
    pub free_moment_n_m: Vec<f64>,
    /// $F_v (p - c)$ in the lab frame (N m): the vertical load times the COP's offset from the
    /// surface centre, linear in the wrench and so defined (and continuous) at any load (horizontal
    /// plates; no COP polynomial correction). Its vertical component is zero for a level plate.
    pub load_moment_n_m: Vec<[f64; 3]>,
    /// Surface centre (m, lab frame).
    pub centre_m: [f64; 3],
    /// The lab's vertical axis for this plate ([`PlateInfo::vertical_axis`]).
    pub vertical_axis: usize,
    /// +1 when the file stores the reaction, -1 when it stores the action on the plate.
    pub sign: f64,
    /// What became of the `FORCE_PLATFORM:ZERO` baseline.
    pub baseline: Baseline,
}

impl PlateSignals {
    /// The vertical reaction at sample `i` (N, positive up when loaded).
    pub fn vertical_n(&self, i: usize) -> f64 {
        self.force_n[i][self.vertical_axis]
    }
}

/// What the net COP of several plates and a plate's forces need, per sample (analog rate, lab
/// frame): the part of [`PlateSignals`] that [`plate_loads`] computes without the plate's own
/// COP, moment and free moment (the same values to the bit).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlateLoads {
    /// Ground reaction force on the subject (N, lab frame).
    pub force_n: Vec<[f64; 3]>,
    /// $F_v (p - c)$ in the lab frame (N m), as [`PlateSignals::load_moment_n_m`].
    pub load_moment_n_m: Vec<[f64; 3]>,
    /// Surface centre (m, lab frame).
    pub centre_m: [f64; 3],
    /// The lab's vertical axis for this plate ([`PlateInfo::vertical_axis`]).
    pub vertical_axis: usize,
    /// +1 when the file stores the reaction, -1 when it stores the action on the plate.
    pub sign: f64,
    /// What became of the `FORCE_PLATFORM:ZERO` baseline.
    pub baseline: Baseline,
}

impl PlateLoads {
    /// The vertical reaction at sample `i` (N, positive up when loaded).
    pub fn vertical_n(&self, i: usize) -> f64 {
        self.force_n[i][self.vertical_axis]
    }
}

/// A plate's load series, as [`net_cop_wrench`] reads them ([`PlateSignals`] and [`PlateLoads`]).
pub trait PlateWrench {
    /// Samples.
    fn samples(&self) -> usize;
    /// The lab's vertical axis for this plate.
    fn vertical_axis(&self) -> usize;
    /// Surface centre (m, lab frame).
    fn centre_m(&self) -> [f64; 3];
    /// The vertical reaction at sample `i` (N).
    fn vertical_at(&self, i: usize) -> f64;
    /// $F_v (p - c)$ at sample `i` (N m, lab frame).
    fn load_moment_at(&self, i: usize) -> [f64; 3];
    /// Every sample's reaction (N) and $F_v (p - c)$ (N m), lab frame: what
    /// [`PlateWrench::vertical_at`] and [`PlateWrench::load_moment_at`] read, as slices.
    fn loads(&self) -> (&[[f64; 3]], &[[f64; 3]]);
}

macro_rules! plate_wrench_of {
    ($t:ty) => {
        impl PlateWrench for $t {
            fn samples(&self) -> usize {
                self.force_n.len()
            }
            fn vertical_axis(&self) -> usize {
                self.vertical_axis
            }
            fn centre_m(&self) -> [f64; 3] {
                self.centre_m
            }
            fn vertical_at(&self, i: usize) -> f64 {
                self.force_n[i][self.vertical_axis]
            }
            fn load_moment_at(&self, i: usize) -> [f64; 3] {
                self.load_moment_n_m[i]
            }
            fn loads(&self) -> (&[[f64; 3]], &[[f64; 3]]) {
                (&self.force_n, &self.load_moment_n_m)
            }
        }
    };
}
plate_wrench_of!(PlateSignals);
plate_wrench_of!(PlateLoads);

/// The two lab axes across vertical axis `vertical`, in lab order (`[0, 1]` for a Z-up lab, `[0, 2]`
/// for a Y-up one).
pub fn horizontal_axes(vertical: usize) -> [usize; 2] {
    match vertical {
        0 => [1, 2],
        1 => [0, 2],
        _ => [0, 1],
    }
}

/// The vertical axis that plates given as `(plate number, vertical axis)` share (z when there are
/// none), or an error naming two that disagree: a lab's plates lie in one floor, and COPs of
/// different planes cannot be combined. The one check of it: the net COPs, `process` and the
/// recordings of `cop` call it.
pub fn common_vertical_axis(
    plates: impl IntoIterator<Item = (usize, usize)>,
) -> Result<usize, String> {
    let mut plates = plates.into_iter();
    let Some((first, vertical)) = plates.next() else {
        return Ok(2);
    };
    match plates.find(|(_, v)| *v != vertical) {
        Some((k, v)) => Err(format!(
            "plates {first} and {k} lie in different planes (normals along lab {} and {}): their COPs cannot be combined; check FORCE_PLATFORM:CORNERS, or choose plates of one floor",
            AXIS_NAMES[vertical], AXIS_NAMES[v]
        )),
        None => Ok(vertical),
    }
}

/// Lab axis names by index.
pub const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        a
    }
}
fn rotate(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    // r[i][j]: row i, column j; columns are the plate axes.
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

/// Number of plates in a file: `FORCE_PLATFORM:USED`, but never more than `FORCE_PLATFORM:TYPE`
/// describes.
pub fn plate_count(c3d: &C3d) -> usize {
    let used = c3d
        .parameters
        .int("FORCE_PLATFORM", "USED")
        .map(|v| v.clamp(0, 1 << 16) as usize)
        .unwrap_or(0);
    let typed = c3d
        .parameters
        .get("FORCE_PLATFORM", "TYPE")
        .and_then(Parameter::n_numbers)
        .unwrap_or(0);
    used.min(typed)
}

/// Describe plate `number` (1-based).
pub fn plate_info(c3d: &C3d, number: usize, path: &str) -> Result<PlateInfo, PlateError> {
    let used = plate_count(c3d);
    if used == 0 {
        return Err(PlateError::NoPlates { path: path.into() });
    }
    if number == 0 || number > used {
        return Err(PlateError::NoSuchPlate {
            path: path.into(),
            number,
            used,
        });
    }
    let bad = |problem: String| PlateError::Bad {
        path: path.into(),
        number,
        problem,
    };
    let idx = number - 1;
    let prm = &c3d.parameters;
    let kind = prm
        .get("FORCE_PLATFORM", "TYPE")
        .and_then(|p| p.int_at(idx))
        .ok_or_else(|| bad("FORCE_PLATFORM:TYPE has no entry for it".into()))?;
    let nch = match kind {
        1 | 2 | 4 => 6,
        3 => 8,
        other => {
            return Err(bad(format!(
                "TYPE {other} is not supported (types 1, 2, 3 and 4 are)"
            )));
        }
    };
    let to_m = c3d.points.to_m;
    let corners = prm
        .get("FORCE_PLATFORM", "CORNERS")
        .filter(|p| p.n_numbers().is_some_and(|n| n >= 12 * (idx + 1)))
        .ok_or_else(|| bad("FORCE_PLATFORM:CORNERS is missing or too short".into()))?;
    let mut corners_m = [[0.0; 3]; 4];
    for (k, c) in corners_m.iter_mut().enumerate() {
        for (j, v) in c.iter_mut().enumerate() {
            *v = corners.float_at(idx * 12 + k * 3 + j).unwrap_or(f64::NAN) * to_m;
        }
    }
    let origin = prm
        .get("FORCE_PLATFORM", "ORIGIN")
        .filter(|p| p.n_numbers().is_some_and(|n| n >= 3 * (idx + 1)))
        .ok_or_else(|| bad("FORCE_PLATFORM:ORIGIN is missing or too short".into()))?;
    let origin_stored_m: [f64; 3] =
        std::array::from_fn(|j| origin.float_at(3 * idx + j).unwrap_or(f64::NAN) * to_m);
    let chan_param = prm
        .get("FORCE_PLATFORM", "CHANNEL")
        .ok_or_else(|| bad("FORCE_PLATFORM:CHANNEL is missing".into()))?;
    let stride = chan_param.dims.first().copied().unwrap_or(nch).max(1);
    let mut channels = Vec::with_capacity(nch);
    for k in 0..nch {
        let c = chan_param
            .int_at(idx * stride + k)
            .filter(|_| k < stride)
            .ok_or_else(|| {
                bad(format!(
                    "FORCE_PLATFORM:CHANNEL lacks channel {} of {nch}",
                    k + 1
                ))
            })?;
        if c < 1 || c as usize > c3d.analog.channels.len() {
            return Err(bad(format!(
                "channel {} refers to analog channel {c}, but the file has {}",
                k + 1,
                c3d.analog.channels.len()
            )));
        }
        channels.push(c as usize - 1);
    }
    let mut notes = Vec::new();
    let origin_used_m = match kind {
        1 => [0.0, 0.0, origin_stored_m[2]],
        3 => {
            if origin_stored_m[2] > 0.0 {
                notes.push("ORIGIN z stored positive: the Kistler depth az0 is taken as -|z| (a and b kept)".into());
            }
            [
                origin_stored_m[0].abs(),
                origin_stored_m[1].abs(),
                -origin_stored_m[2].abs(),
            ]
        }
        _ => {
            if origin_stored_m[2] > 0.0 {
                notes.push(
                    "ORIGIN z stored positive (a common vendor habit): the vector is negated"
                        .into(),
                );
                [
                    -origin_stored_m[0],
                    -origin_stored_m[1],
                    -origin_stored_m[2],
                ]
            } else {
                origin_stored_m
            }
        }
    };
    let cal_matrix = if kind == 4 {
        let p = prm.get("FORCE_PLATFORM", "CAL_MATRIX").ok_or_else(|| {
            bad("TYPE 4 needs FORCE_PLATFORM:CAL_MATRIX, which is missing".into())
        })?;
        let skip = p.dims.iter().take(2).product::<usize>();
        if skip != 36 || p.n_numbers().unwrap_or(0) < 36 * (idx + 1) {
            return Err(bad(format!(
                "CAL_MATRIX has dimensions {:?}; TYPE 4 needs 6 x 6 per plate",
                p.dims
            )));
        }
        let mut m = [[0.0; 6]; 6];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                // Stored with the first index fastest: element (i, j) at j * 6 + i.
                *x = p.float_at(36 * idx + j * 6 + i).unwrap_or(f64::NAN);
            }
        }
        Some(m)
    } else {
        None
    };
    let cop_poly = if kind == 3 {
        prm.get("FORCE_PLATFORM", "FPCOPPOLY")
            .filter(|p| p.n_numbers().is_some_and(|n| n >= 12 * (idx + 1)))
            .map(|p| std::array::from_fn(|k| p.float_at(12 * idx + k).unwrap_or(f64::NAN)))
    } else {
        None
    };
    let x = sub(corners_m[0], corners_m[1]);
    let y0 = sub(corners_m[0], corners_m[3]);
    let z = cross(x, y0);
    let y = cross(z, x);
    let (x, y, z) = (unit(x), unit(y), unit(z));
    let lab_from_plate = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]];
    if !z.iter().all(|v| v.is_finite()) || z.iter().all(|v| *v == 0.0) {
        return Err(bad(
            "FORCE_PLATFORM:CORNERS do not span a plane (repeated or collinear corners)".into(),
        ));
    }
    let vertical_axis = (0..3)
        .max_by(|&i, &j| z[i].abs().total_cmp(&z[j].abs()))
        .unwrap_or(2);
    let mut centre_m = [0.0; 3];
    for c in &corners_m {
        for j in 0..3 {
            centre_m[j] += 0.25 * c[j];
        }
    }
    Ok(PlateInfo {
        number,
        kind,
        corners_m,
        origin_stored_m,
        origin_used_m,
        channels,
        cal_matrix,
        cop_poly,
        lab_from_plate,
        centre_m,
        vertical_axis,
        notes,
    })
}

/// SI factor for a plate moment channel: its own unit when known, else N times the point unit.
fn moment_factor(c3d: &C3d, ch: usize) -> f64 {
    let c = &c3d.analog.channels[ch];
    if c.unit_known && c.si_unit == "N m" {
        1.0
    } else {
        // Not a known moment unit: assume N x (point unit), as the reference readers do.
        c3d.points.to_m / c.si_factor
    }
}
