//! Whole-body COM from markers: de Leva's (1996) segment parameters on the Plug-in Gait full-body
//! marker set.
//!
//! # Model
//! Fourteen segments, each a point mass on the line from its proximal to its distal end point, at the
//! fraction of that length de Leva gives from the proximal end; the whole-body COM is the
//! mass-weighted mean. Mass fractions sum to 1 (to within the table's rounding, renormalised here).
//!
//! | segment | end points (from Plug-in Gait markers) |
//! |---|---|
//! | head | centroid of LFHD, RFHD, LBHD, RBHD (the head band sits near the head's COM level) |
//! | trunk | C7 (cervicale) to the midpoint of the hip joint centres |
//! | upper arm | shoulder joint centre (SHO, 5 cm down) to elbow joint centre |
//! | forearm | elbow joint centre (ELB, 4 cm medial) to wrist joint centre (mid WRA, WRB) |
//! | hand | wrist joint centre to FIN |
//! | thigh | hip joint centre (Harrington et al. 2007 regression on ASIS/PSIS) to knee joint centre (KNE, 5.5 cm medial) |
//! | shank | knee joint centre to ankle joint centre (ANK, 4 cm medial) |
//! | foot | HEE to TOE |
//!
//! The trunk uses de Leva's cervicale-to-mid-hip definition: the suprasternale (CLAV) lies on the
//! skin in front of the thorax, and its line puts the trunk's COM about 6 cm, the body's 3 cm, too far
//! forward on a standing Plug-in Gait calibration trial (PiG_Calibration-FlatFoot-Hole). Along the
//! lateral axis the two agree.
//!
//! Medial offsets of the lateral knee, ankle and elbow markers stand in for the measured joint widths
//! Plug-in Gait uses; they move left and right joint centres by the same amount in opposite directions,
//! so they barely touch the lateral COM of a standing subject. Hand-written because no crate computes a
//! segmental COM from named markers.
//!
//! ## References
//! P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29 (1996)
//! 1223-1230, Table 4; M. E. Harrington et al., "Prediction of the hip joint centre in adults, children,
//! and patients with cerebral palsy based on magnetic resonance imaging", J. Biomech. 40 (2007) 595-602;
//! `../shared/notes/science.md` section 4.

/// Sex, for de Leva's sex-specific tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sex {
    /// Male table.
    Male,
    /// Female table.
    Female,
}

/// One segment's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentParams {
    /// Segment mass as a fraction of body mass.
    pub mass_fraction: f64,
    /// COM position as a fraction of the length from the proximal end point.
    pub com_from_proximal: f64,
}

const fn sp(mass_percent: f64, com_percent: f64) -> SegmentParams {
    SegmentParams {
        mass_fraction: mass_percent / 100.0,
        com_from_proximal: com_percent / 100.0,
    }
}

/// De Leva's Table 4 for one sex (joint-centre end points; the trunk from cervicale to mid-hip).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeLeva {
    /// Head and neck (the COM fraction is unused: the head is placed at its markers' centroid).
    pub head: SegmentParams,
    /// Trunk, cervicale (C7) to mid-hip.
    pub trunk: SegmentParams,
    /// Upper arm, shoulder to elbow joint centre.
    pub upper_arm: SegmentParams,
    /// Forearm, elbow to wrist joint centre.
    pub forearm: SegmentParams,
    /// Hand, wrist joint centre to the third metacarpal.
    pub hand: SegmentParams,
    /// Thigh, hip to knee joint centre.
    pub thigh: SegmentParams,
    /// Shank, knee joint centre to the lateral malleolus.
    pub shank: SegmentParams,
    /// Foot, heel to toe.
    pub foot: SegmentParams,
}

impl DeLeva {
    /// The table for `sex`.
    pub const fn for_sex(sex: Sex) -> Self {
        match sex {
            Sex::Male => DeLeva {
                head: sp(6.94, 59.76),
                trunk: sp(43.46, 51.38),
                upper_arm: sp(2.71, 57.72),
                forearm: sp(1.62, 45.74),
                hand: sp(0.61, 79.00),
                thigh: sp(14.16, 40.95),
                shank: sp(4.33, 43.95),
                foot: sp(1.37, 44.15),
            },
            Sex::Female => DeLeva {
                head: sp(6.68, 58.94),
                trunk: sp(42.57, 49.64),
                upper_arm: sp(2.55, 57.54),
                forearm: sp(1.38, 45.59),
                hand: sp(0.56, 74.74),
                thigh: sp(14.78, 36.12),
                shank: sp(4.81, 44.16),
                foot: sp(1.29, 40.14),
            },
        }
    }

    /// Sum of the mass fractions of all fourteen segments.
    pub fn total_mass_fraction(&self) -> f64 {
        self.head.mass_fraction
            + self.trunk.mass_fraction
            + 2.0
                * (self.upper_arm.mass_fraction
                    + self.forearm.mass_fraction
                    + self.hand.mass_fraction
                    + self.thigh.mass_fraction
                    + self.shank.mass_fraction
                    + self.foot.mass_fraction)
    }
}

/// The Plug-in Gait markers the model needs, in the order of [`PIG_MARKERS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum PigMarker {
    Lfhd,
    Rfhd,
    Lbhd,
    Rbhd,
    C7,
    Lsho,
    Rsho,
    Lelb,
    Relb,
    Lwra,
    Lwrb,
    Rwra,
    Rwrb,
    Lfin,
    Rfin,
    Lasi,
    Rasi,
    Lpsi,
    Rpsi,
    Lkne,
    Rkne,
    Lank,
    Rank,
    Lhee,
    Rhee,
    Ltoe,
    Rtoe,
}

/// Labels of the markers, indexed by [`PigMarker`] as `usize`.
pub const PIG_MARKERS: [&str; 27] = [
    "LFHD", "RFHD", "LBHD", "RBHD", "C7", "LSHO", "RSHO", "LELB", "RELB", "LWRA", "LWRB", "RWRA",
    "RWRB", "LFIN", "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LKNE", "RKNE", "LANK", "RANK", "LHEE",
    "RHEE", "LTOE", "RTOE",
];

/// Medial offset of the lateral knee marker to the knee joint centre (m).
pub const KNEE_OFFSET_M: f64 = 0.055;
/// Medial offset of the lateral malleolus marker to the ankle joint centre (m).
pub const ANKLE_OFFSET_M: f64 = 0.04;
/// Medial offset of the lateral elbow marker to the elbow joint centre (m).
pub const ELBOW_OFFSET_M: f64 = 0.04;
/// Drop from the shoulder marker to the shoulder joint centre (m).
pub const SHOULDER_DROP_M: f64 = 0.05;

type V3 = [f64; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: V3) -> V3 {
    let n = dot(a, a).sqrt();
    scale(a, 1.0 / n)
}
fn mid(a: V3, b: V3) -> V3 {
    scale(add(a, b), 0.5)
}
fn along(p: V3, d: V3, f: f64) -> V3 {
    add(p, scale(sub(d, p), f))
}

/// Hip joint centres (left, right) by Harrington et al. (2007) from the pelvis markers (m, lab frame),
/// with the pelvis axes (right, forward, up).
pub fn hip_joint_centres(m: &[V3; 27]) -> (V3, V3, [V3; 3]) {
    use PigMarker as P;
    let (lasi, rasi) = (m[P::Lasi as usize], m[P::Rasi as usize]);
    let mid_asis = mid(lasi, rasi);
    let mid_psis = mid(m[P::Lpsi as usize], m[P::Rpsi as usize]);
    let right = unit(sub(rasi, lasi));
    let fwd_raw = sub(mid_asis, mid_psis);
    let fwd = unit(sub(fwd_raw, scale(right, dot(fwd_raw, right))));
    let up = cross(right, fwd);
    // Harrington et al. (2007), in mm: posterior 0.24 PD + 9.9, inferior 0.30 PW + 10.9,
    // lateral 0.33 PW + 7.3, with PW the ASIS distance and PD the ASIS-PSIS midpoint distance.
    let pw = dot(sub(rasi, lasi), sub(rasi, lasi)).sqrt() * 1e3;
    let pd = dot(fwd_raw, fwd_raw).sqrt() * 1e3;
    let back = (0.24 * pd + 9.9) * 1e-3;
    let down = (0.30 * pw + 10.9) * 1e-3;
    let side = (0.33 * pw + 7.3) * 1e-3;
    let base = sub(sub(mid_asis, scale(fwd, back)), scale(up, down));
    (
        sub(base, scale(right, side)),
        add(base, scale(right, side)),
        [right, fwd, up],
    )
}

/// Whole-body COM (m, lab frame) of one frame from the markers in [`PIG_MARKERS`] order. NaN if a
/// marker is NaN.
pub fn pig_com(m: &[V3; 27], table: &DeLeva) -> V3 {
    use PigMarker as P;
    let g = |k: P| m[k as usize];
    let (hjc_l, hjc_r, [right, _, up]) = hip_joint_centres(m);
    let head = scale(
        add(add(g(P::Lfhd), g(P::Rfhd)), add(g(P::Lbhd), g(P::Rbhd))),
        0.25,
    );
    let trunk = along(g(P::C7), mid(hjc_l, hjc_r), table.trunk.com_from_proximal);
    let mut acc = scale(head, table.head.mass_fraction);
    acc = add(acc, scale(trunk, table.trunk.mass_fraction));
    // Each side: medial is +right for the left limbs, -right for the right limbs.
    let sides = [
        (
            1.0,
            hjc_l,
            P::Lsho,
            P::Lelb,
            P::Lwra,
            P::Lwrb,
            P::Lfin,
            P::Lkne,
            P::Lank,
            P::Lhee,
            P::Ltoe,
        ),
        (
            -1.0,
            hjc_r,
            P::Rsho,
            P::Relb,
            P::Rwra,
            P::Rwrb,
            P::Rfin,
            P::Rkne,
            P::Rank,
            P::Rhee,
            P::Rtoe,
        ),
    ];
    for (medial_sign, hjc, sho, elb, wra, wrb, fin, kne, ank, hee, toe) in sides {
        let medial = scale(right, medial_sign);
        let sjc = sub(g(sho), scale(up, SHOULDER_DROP_M));
        let ejc = add(g(elb), scale(medial, ELBOW_OFFSET_M));
        let wjc = mid(g(wra), g(wrb));
        let kjc = add(g(kne), scale(medial, KNEE_OFFSET_M));
        let ajc = add(g(ank), scale(medial, ANKLE_OFFSET_M));
        let parts = [
            (sjc, ejc, table.upper_arm),
            (ejc, wjc, table.forearm),
            (wjc, g(fin), table.hand),
            (hjc, kjc, table.thigh),
            (kjc, ajc, table.shank),
            (g(hee), g(toe), table.foot),
        ];
        for (p, d, s) in parts {
            acc = add(
                acc,
                scale(along(p, d, s.com_from_proximal), s.mass_fraction),
            );
        }
    }
    scale(acc, 1.0 / table.total_mass_fraction())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    /// A symmetric standing figure (x right, y forward, z up, metres).
    fn figure() -> [V3; 27] {
        let mut m = [[0.0; 3]; 27];
        let mut set = |k: PigMarker, x: f64, y: f64, z: f64| m[k as usize] = [x, y, z];
        use PigMarker as P;
        for (
            s,
            [
                fhd,
                bhd,
                sho,
                elb,
                wra,
                wrb,
                fin,
                asi,
                psi,
                kne,
                ank,
                hee,
                toe,
            ],
        ) in [
            (
                -1.0,
                [
                    P::Lfhd,
                    P::Lbhd,
                    P::Lsho,
                    P::Lelb,
                    P::Lwra,
                    P::Lwrb,
                    P::Lfin,
                    P::Lasi,
                    P::Lpsi,
                    P::Lkne,
                    P::Lank,
                    P::Lhee,
                    P::Ltoe,
                ],
            ),
            (
                1.0,
                [
                    P::Rfhd,
                    P::Rbhd,
                    P::Rsho,
                    P::Relb,
                    P::Rwra,
                    P::Rwrb,
                    P::Rfin,
                    P::Rasi,
                    P::Rpsi,
                    P::Rkne,
                    P::Rank,
                    P::Rhee,
                    P::Rtoe,
                ],
            ),
        ] {
            set(fhd, s * 0.06, 0.08, 1.65);
            set(bhd, s * 0.06, -0.08, 1.67);
            set(sho, s * 0.19, 0.0, 1.45);
            set(elb, s * 0.24, -0.02, 1.15);
            set(wra, s * 0.22, 0.02, 0.9);
            set(wrb, s * 0.20, -0.02, 0.9);
            set(fin, s * 0.21, 0.0, 0.8);
            set(asi, s * 0.12, 0.08, 1.0);
            set(psi, s * 0.05, -0.1, 1.05);
            set(kne, s * 0.15, 0.02, 0.5);
            set(ank, s * 0.13, -0.03, 0.08);
            set(hee, s * 0.1, -0.06, 0.03);
            set(toe, s * 0.1, 0.15, 0.02);
        }
        set(P::C7, 0.0, -0.09, 1.5);
        m
    }

    #[test]
    fn tables_sum_to_the_whole_body() {
        for s in [Sex::Male, Sex::Female] {
            assert_abs_diff_eq!(
                DeLeva::for_sex(s).total_mass_fraction(),
                1.0,
                epsilon = 2e-4
            );
        }
    }

    #[test]
    fn a_symmetric_figure_has_its_com_on_the_midline_at_a_plausible_height() {
        let c = pig_com(&figure(), &DeLeva::for_sex(Sex::Male));
        assert_abs_diff_eq!(c[0], 0.0, epsilon = 1e-12);
        assert!((0.85..1.05).contains(&c[2]), "height {}", c[2]);
    }

    #[test]
    fn the_com_moves_with_a_rigid_translation() {
        let t = [0.3, -0.2, 0.1];
        let base = figure();
        let moved = base.map(|p| add(p, t));
        for s in [Sex::Male, Sex::Female] {
            let tab = DeLeva::for_sex(s);
            let (a, b) = (pig_com(&base, &tab), pig_com(&moved, &tab));
            for k in 0..3 {
                assert_abs_diff_eq!(b[k] - a[k], t[k], epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn hip_joint_centres_sit_below_and_inside_the_asis() {
        let m = figure();
        let (l, r, _) = hip_joint_centres(&m);
        // PW = 0.24 m: inferior 0.30*240+10.9 = 82.9 mm, lateral 0.33*240+7.3 = 86.5 mm.
        assert_abs_diff_eq!(l[0], -0.0865, epsilon = 1e-9);
        assert_abs_diff_eq!(r[0], 0.0865, epsilon = 1e-9);
        assert!(l[2] < 1.0 && r[2] < 1.0);
    }

    #[test]
    fn leaning_the_whole_body_sideways_moves_the_com_by_the_mass_weighted_shift() {
        // Shift only the head markers 10 cm right: the COM moves by the head's mass share.
        let mut m = figure();
        use PigMarker as P;
        for k in [P::Lfhd, P::Rfhd, P::Lbhd, P::Rbhd] {
            m[k as usize][0] += 0.1;
        }
        let tab = DeLeva::for_sex(Sex::Female);
        let c = pig_com(&m, &tab);
        assert_abs_diff_eq!(
            c[0],
            0.1 * tab.head.mass_fraction / tab.total_mass_fraction(),
            epsilon = 1e-12
        );
    }
}
