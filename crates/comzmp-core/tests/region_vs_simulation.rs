//! Property test: the exact stable region agrees with brute-force simulation (exact stepper,
//! certified outcomes, time-out for states on a stable manifold).

use comzmp_core::geometry::PhaseBox;
use comzmp_core::model::{ClosedLoop, Gains, PoleFactors};
use comzmp_core::region::{StableRegion, default_box};
use comzmp_core::sim::{ConvergenceCertificate, Outcome, Stepper, certify_with, default_timeout_s};
use proptest::prelude::*;

const GRID: usize = 50;

/// Outcome of comparing one parameter set on a grid of states.
#[derive(Debug, Default, Clone, Copy)]
struct Tally {
    states: usize,
    disagreements: usize,
    /// Disagreements with no change of membership within one grid cell (8 neighbours one cell away).
    far_from_boundary: usize,
    undecided: usize,
    converged: usize,
    /// States inside the capture strip that still fell (the cut made by the manifolds).
    fell_in_strip: usize,
}

/// Compare on the default box scaled about its centre by `zoom` (>= 1 reaches farther tangency
/// points and more of the boundary).
fn compare(cl: &ClosedLoop, zoom: f64) -> Tally {
    let d = default_box(cl);
    let (cx, hx) = (0.5 * (d.x.0 + d.x.1), 0.5 * zoom * (d.x.1 - d.x.0));
    let hy = 0.5 * zoom * (d.xd.1 - d.xd.0);
    let bx = PhaseBox {
        x: (cx - hx, cx + hx),
        xd: (-hy, hy),
    };
    let region = StableRegion::new(cl, bx).expect("region");
    let stepper = Stepper::new(cl);
    let cert = ConvergenceCertificate::new(cl);
    let timeout = default_timeout_s(cl);
    let dx = (bx.x.1 - bx.x.0) / GRID as f64;
    let dy = (bx.xd.1 - bx.xd.0) / GRID as f64;
    // Stratified random states: one uniformly drawn state in every grid cell (a fixed-seed LCG keeps
    // the test reproducible).
    let mut seed = 0x9E37_79B9_7F4A_7C15u64 ^ cl.omega().to_bits();
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut t = Tally::default();
    for i in 0..GRID as isize {
        for j in 0..GRID as isize {
            let p = [
                bx.x.0 + (i as f64 + uniform()) * dx,
                bx.xd.0 + (j as f64 + uniform()) * dy,
            ];
            let member = region.contains(p);
            let outcome = certify_with(
                &stepper,
                cert.as_ref(),
                comzmp_core::State::new(p[0], p[1]),
                timeout,
            );
            let agrees = match outcome {
                Outcome::Converged { .. } => member,
                Outcome::Fell { .. } => !member,
                Outcome::Undecided => false,
            };
            match outcome {
                Outcome::Undecided => t.undecided += 1,
                Outcome::Converged { .. } => t.converged += 1,
                Outcome::Fell { .. } if region.in_strip(p) => t.fell_in_strip += 1,
                Outcome::Fell { .. } => {}
            }
            t.states += 1;
            if !agrees {
                t.disagreements += 1;
                let mut boundary_near = false;
                for di in -1..=1 {
                    for dj in -1..=1 {
                        let q = [p[0] + di as f64 * dx, p[1] + dj as f64 * dy];
                        if region.contains(q) != member {
                            boundary_near = true;
                        }
                    }
                }
                if !boundary_near {
                    t.far_from_boundary += 1;
                    eprintln!("far disagreement at {p:?}: member {member}, {outcome:?}, {cl:?}");
                }
            }
        }
    }
    t
}

fn closed_loop(omega: f64, zmin: f64, zmax: f64, q: PoleFactors, ref_frac: f64) -> ClosedLoop {
    let g = q.to_gains(omega);
    let reference = zmin + ref_frac * (zmax - zmin);
    ClosedLoop::from_parts(omega, zmin, zmax, g, reference).expect("valid loop")
}

/// Pole factors of every family the acceptance names.
fn poles() -> impl Strategy<Value = PoleFactors> {
    prop_oneof![
        // real distinct
        (0.05f64..3.0, 0.05f64..3.0).prop_map(|(a, b)| PoleFactors::real(a, b)),
        // repeated
        (0.1f64..2.5).prop_map(|a| PoleFactors::real(a, a)),
        // complex, damping down to about 0.03 (U-shapes below about 0.2)
        (0.04f64..1.5, 0.05f64..2.0).prop_map(|(re, im)| PoleFactors::complex(re, im)),
        // c near 0: one factor near 1
        (0.05f64..3.0, -0.02f64..0.02).prop_map(|(a, e)| PoleFactors::real(a, 1.0 + e)),
        // unstable gains: k1 < 1 (a negative factor) or k2 < 0 (negative real parts)
        (-1.0f64..-0.05, 0.1f64..2.0).prop_map(|(a, b)| PoleFactors::real(a, b)),
        (-1.0f64..-0.1, 0.1f64..1.0).prop_map(|(re, im)| PoleFactors::complex(re, im)),
    ]
}

fn check(cases: &[ClosedLoop], zoom: f64) {
    let mut total = Tally::default();
    for cl in cases {
        let t = compare(cl, zoom);
        total.states += t.states;
        total.disagreements += t.disagreements;
        total.far_from_boundary += t.far_from_boundary;
        total.undecided += t.undecided;
        total.converged += t.converged;
        total.fell_in_strip += t.fell_in_strip;
    }
    let agree = 1.0 - total.disagreements as f64 / total.states as f64;
    eprintln!("{total:?}: agreement {:.4} %", 100.0 * agree);
    assert!(agree >= 0.995, "agreement {agree} below 99.5 %: {total:?}");
    assert_eq!(total.far_from_boundary, 0, "{total:?}");
}

#[test]
fn figure_2_and_tables_agree_with_simulation() {
    let w = 9.8f64.sqrt();
    let mut cases = vec![
        closed_loop(w, -0.1, 0.1, PoleFactors::real(0.2, 0.6), 0.5),
        closed_loop(w, -0.1, 0.1, PoleFactors::real(0.5, 1.0), 0.5),
        closed_loop(w, -0.1, 0.1, PoleFactors::real(0.2, 2.0), 0.5),
    ];
    for (omega, zmin, zmax, k1, k2) in [
        (2.27, -0.22, 0.21, 2.03, 0.67),
        (2.74, -0.20, 0.18, 1.94, 0.45),
    ] {
        cases
            .push(ClosedLoop::from_parts(omega, zmin, zmax, Gains { k1, k2 }, 0.0).expect("valid"));
    }
    check(&cases, 1.0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]
    #[test]
    fn membership_agrees_with_brute_force(
        omega in 1.5f64..4.5,
        zmin in -0.25f64..-0.03,
        zmax in 0.03f64..0.25,
        q in poles(),
        ref_frac in 0.15f64..0.85,
        zoom in 1.0f64..4.0,
    ) {
        let cl = closed_loop(omega, zmin, zmax, q, ref_frac);
        check(&[cl], zoom);
    }
}

#[test]
fn lightly_damped_u_shapes_agree() {
    // Damping ratio 0.06 to 0.2: the manifolds wind through both switching lines; the first two
    // have a U-shaped manifold (both ends in one arm of the strip, closed by the chord).
    let cases: Vec<ClosedLoop> = [
        (0.05, 0.82, 0.1 / 0.22),
        (0.05, 0.42, 0.15 / 0.22),
        (0.1, 1.0, 0.45),
        (0.15, 1.5, 0.45),
        (0.12, 0.6, 0.45),
    ]
    .into_iter()
    .map(|(re, im, r)| closed_loop(3.0, -0.1, 0.12, PoleFactors::complex(re, im), r))
    .collect();
    let chords = cases
        .iter()
        .filter(|cl| {
            StableRegion::with_default_box(cl)
                .expect("region")
                .manifolds()
                .iter()
                .any(|m| m.closure == comzmp_core::region::Closure::Chord)
        })
        .count();
    assert!(
        chords >= 2,
        "expected U-shaped manifolds in the first two cases"
    );
    check(&cases, 1.0);
}

#[test]
fn science_box_is_a_subset_of_default_domain() {
    let w = 9.8f64.sqrt();
    let cl = closed_loop(w, -0.1, 0.1, PoleFactors::real(0.2, 0.6), 0.5);
    let b = default_box(&cl);
    let s = PhaseBox {
        x: (-0.3, 0.3),
        xd: (-1.2, 1.2),
    };
    assert!(b.x.0 <= s.x.0 && b.x.1 >= s.x.1 && b.xd.0 <= s.xd.0 && b.xd.1 >= s.xd.1);
}
