//! The summary of a stable region: as JSON (`comzmp region --json`: the controller, its poles, the
//! region's kind and share of the capture strip, the saddles' manifolds and the boundary and strip
//! edges as polylines, in SI; written by serde, fields in key order as it has always been written;
//! numbers that are not finite are `null`), and as the text `comzmp region` prints
//! ([`summary_text`]).

use comzmp_core::ClosedLoop;
use comzmp_core::geometry::{PhaseBox, Point};
use comzmp_core::region::{AreaShare, RegionKind, StableRegion};
use serde::Serialize;
use std::fmt::Write as _;

/// The phase-plane box of the summary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoxJson {
    /// Position range (m).
    pub x_m: [f64; 2],
    /// Velocity range (m/s).
    pub xd_m_s: [f64; 2],
}

/// A pole factor q of the poles `-omega q`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoleParts {
    /// Imaginary part.
    pub im: f64,
    /// Real part.
    pub re: f64,
}

/// Polylines along one support edge.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EdgePolylines {
    /// The edge (`min` or `max`).
    pub edge: &'static str,
    /// The polylines, each a list of (x m, xd m/s).
    pub polylines: Vec<Vec<Point>>,
}

/// A saddle's stable manifold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ManifoldJson {
    /// The support edge of the saddle.
    pub edge: &'static str,
    /// The saddle (m, m/s).
    pub saddle: Point,
    /// The tangency point (m, m/s).
    pub tangency_point: Point,
    /// The manifold was traced to the far radius.
    pub traced_to_far_radius: bool,
}

/// `comzmp region --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionSummary {
    /// The region's boundary in the box, per edge.
    pub boundary: Vec<EdgePolylines>,
    /// The box.
    #[serde(rename = "box")]
    pub phase_box: BoxJson,
    /// k1 - omega k2.
    pub c: f64,
    /// Of complex poles.
    pub damping_ratio: Option<f64>,
    /// Position gain.
    pub k1: f64,
    /// Velocity gain (s).
    pub k2: f64,
    /// The region's kind.
    pub kind: &'static str,
    /// The saddles' manifolds.
    pub manifolds: Vec<ManifoldJson>,
    /// Of complex poles (rad/s).
    pub natural_frequency_rad_s: Option<f64>,
    /// omega (1/s).
    pub omega: f64,
    /// First pole factor.
    pub q1: PoleParts,
    /// Second pole factor.
    pub q2: PoleParts,
    /// Why the region is degenerate, if it is.
    pub reason: Option<String>,
    /// The reference (m).
    pub reference_m: f64,
    /// The stable area in the box (m^2/s).
    pub stable_area: f64,
    /// The capture strip's area in the box (m^2/s).
    pub strip_area: f64,
    /// The capture strip's edges in the box, per edge.
    pub strip_edges: Vec<EdgePolylines>,
    /// The stable share of the strip.
    pub strip_share: f64,
    /// Upper support limit (m).
    pub zmp_max_m: f64,
    /// Lower support limit (m).
    pub zmp_min_m: f64,
}

impl RegionSummary {
    /// The summary of `region` of `cl` in `bx`, with its area `share`.
    pub fn new(cl: &ClosedLoop, region: &StableRegion, bx: &PhaseBox, share: &AreaShare) -> Self {
        let g = cl.gains();
        let q = cl.poles();
        let nf = cl.natural_frequency_and_damping();
        let polylines = |runs: Vec<(comzmp_core::region::Edge, Vec<Vec<Point>>)>| {
            runs.into_iter()
                .map(|(e, polylines)| EdgePolylines {
                    edge: e.label(),
                    polylines,
                })
                .collect()
        };
        RegionSummary {
            boundary: polylines(region.boundary_in(bx)),
            phase_box: BoxJson {
                x_m: [bx.x.0, bx.x.1],
                xd_m_s: [bx.xd.0, bx.xd.1],
            },
            c: g.k1 - cl.omega() * g.k2,
            damping_ratio: nf.map(|v| v.1),
            k1: g.k1,
            k2: g.k2,
            kind: region.kind().label(),
            manifolds: region
                .manifolds()
                .iter()
                .map(|m| ManifoldJson {
                    edge: m.edge.label(),
                    saddle: m.saddle,
                    tangency_point: m.tangency,
                    traced_to_far_radius: m.reached_far,
                })
                .collect(),
            natural_frequency_rad_s: nf.map(|v| v.0),
            omega: cl.omega(),
            q1: PoleParts {
                im: q.q1.im,
                re: q.q1.re,
            },
            q2: PoleParts {
                im: q.q2.im,
                re: q.q2.re,
            },
            reason: match region.kind() {
                RegionKind::Degenerate { reason } => Some(reason.clone()),
                _ => None,
            },
            reference_m: cl.reference(),
            stable_area: share.stable_area,
            strip_area: share.strip_area,
            strip_edges: polylines(region.strip_edges(bx)),
            strip_share: share.strip_share,
            zmp_max_m: cl.support().zmp_max(),
            zmp_min_m: cl.support().zmp_min(),
        }
    }

    /// The summary as pretty-printed JSON.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// The summary as aligned text lines: the kind (with the reason of a degenerate one), gains,
/// poles, natural frequency and damping, the box, the strip share, and each saddle with its
/// tangency point.
pub fn summary_text(
    cl: &ClosedLoop,
    region: &StableRegion,
    bx: &PhaseBox,
    share: &AreaShare,
) -> String {
    let mut out = String::new();
    let (g, q) = (cl.gains(), cl.poles());
    let qs = if q.is_complex() {
        format!("{:.4} ± {:.4}i", q.q1.re, q.q1.im.abs())
    } else {
        format!("{:.4}, {:.4}", q.q1.re, q.q2.re)
    };
    let _ = writeln!(out, "kind          {}", region.kind().label());
    if let RegionKind::Degenerate { reason } = region.kind() {
        let _ = writeln!(out, "reason        {reason}");
    }
    let _ = writeln!(out, "k1, k2        {:.6}, {:.6} s", g.k1, g.k2);
    let _ = writeln!(out, "q1, q2        {qs}  (poles -ω q)");
    if let Some((wn, z)) = cl.natural_frequency_and_damping() {
        let _ = writeln!(out, "ωn, ζ         {wn:.4} rad/s, {z:.4}");
    }
    let _ = writeln!(
        out,
        "box           x {:.4}..{:.4} m, ẋ {:.4}..{:.4} m/s",
        bx.x.0, bx.x.1, bx.xd.0, bx.xd.1
    );
    let _ = writeln!(
        out,
        "strip share   {:.2} % (stable {:.5} of strip {:.5} m²/s)",
        100.0 * share.strip_share,
        share.stable_area,
        share.strip_area
    );
    for m in region.manifolds() {
        let _ = writeln!(
            out,
            "saddle {:<3}    ({:.4} m, 0), tangency point ({:.4} m, {:.4} m/s)",
            m.edge.label(),
            m.saddle[0],
            m.tangency[0],
            m.tangency[1]
        );
    }
    out
}
