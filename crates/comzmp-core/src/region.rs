//! The exact stable region (region of attraction of the reference) of the saturated controller.
//!
//! # Construction
//! With capture point $\xi = x + \dot x/\omega$, every mode gives $\dot\xi = \omega(\xi - x_Z)$, so no
//! admissible ZMP stops $\xi$ once it leaves the *capture strip* $x_{Z\min} < \xi < x_{Z\max}$: the region
//! lies inside the strip. For $k_1 > 1$ the points $(x_{Z\max}, 0)$ and $(x_{Z\min}, 0)$ are saddles of
//! the saturated modes. The switching line $\tilde x_Z = z$ meets the edge $\xi = z$ at the tangency point
//! (with $c = k_1 - \omega k_2 = (1 - q_1)(1 - q_2)$, in coordinates relative to the reference)
//! $$P_z = \left(\frac{z (1 - \omega k_2)}{c},\ \frac{\omega z (k_1 - 1)}{c}\right).$$
//! The saturated half of the edge (from $P_z$ through the saddle to infinity) is invariant and belongs to
//! the saddle's stable manifold, which continues from $P_z$ as $\Gamma_z$, the orbit through $P_z$
//! traced backward in time starting in S2. For $k_2 \ge 0$ a Lyapunov function rules out limit cycles,
//! so **the region = the component of the strip containing the reference, minus both stable
//! manifolds**.
//!
//! Each manifold is traced with the exact flows ([`crate::sim::Stepper`], backward time) until it is
//! far outside the domain of interest, then closed into a polygon: with a loop outside the strip when
//! its two ends lie in different arms of the strip, with the chord when both ends lie in the same arm
//! (U-shapes of lightly damped S2). A state is stable when it lies in the strip and on the reference's
//! side of both polygons. Classification is exact up to the polyline sampling of the traced orbits
//! (spacing below 1 % of the local radius) inside the domain given at construction.
//!
//! Special cases: $c = 0$ ($q_1 = 1$ or $q_2 = 1$): the switching lines are parallel to the strip edges
//! and the region is the whole strip. $k_1 < 1$ (reference a saddle), $k_1 = 1$, $k_2 < 0$ (reference
//! repels), $k_2 = 0$ (no asymptotic convergence), or a reference outside the support: the region has an
//! empty interior ([`RegionKind::Degenerate`]).
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, section II and Fig. 2 (the blue stable regions); T. Sugihara, "Standing
//! stabilizability and stepping maneuver in planar bipedalism based on the best COM-ZMP regulator",
//! ICRA 2009.

use crate::geometry::{IndexedPolygon, PhaseBox, Point, clip_polyline};
use crate::model::{ClosedLoop, Mode, State};
use crate::sim::Stepper;

/// Errors of region construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegionError {
    /// The exact region is derived for the paper's model with $\bar a = 0$.
    #[error(
        "the stable region is computed for accel_offset = 0 (paper eq. 3); got {accel_offset_m_s2} m/s^2: set it to 0"
    )]
    AccelOffset {
        /// The offset given.
        accel_offset_m_s2: f64,
    },
    /// The domain box must be finite with positive extent.
    #[error(
        "domain box x = {x:?}, xd = {xd:?} is empty or not finite: give min < max for both ranges"
    )]
    BadDomain {
        /// x range.
        x: (f64, f64),
        /// xd range.
        xd: (f64, f64),
    },
}

/// What the stable region looks like.
#[derive(Debug, Clone, PartialEq)]
pub enum RegionKind {
    /// The whole capture strip is stable (c = 0, or both tangency points beyond the domain).
    FullStrip,
    /// The strip cut by the saddles' stable manifolds (the general case).
    Bounded,
    /// No state outside a set of zero area converges; the reason says why.
    Degenerate {
        /// Why, in words.
        reason: String,
    },
}

impl RegionKind {
    /// `"full-strip"`, `"bounded"` or `"degenerate"`.
    pub fn label(&self) -> &'static str {
        match self {
            RegionKind::FullStrip => "full-strip",
            RegionKind::Bounded => "bounded",
            RegionKind::Degenerate { .. } => "degenerate",
        }
    }
}

/// Which support edge a saddle sits on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edge {
    /// The upper edge `zmp_max` (saddle of S1).
    Max,
    /// The lower edge `zmp_min` (saddle of S3).
    Min,
}

impl Edge {
    /// `"max"` or `"min"`.
    pub fn label(self) -> &'static str {
        match self {
            Edge::Max => "max",
            Edge::Min => "min",
        }
    }
}

/// How a traced manifold was closed into a polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Closure {
    /// Its ends lie in different arms of the strip: closed by a loop outside the strip.
    FarLoop,
    /// Both ends lie in the same arm (a U-shape, lightly damped S2): closed by the chord.
    Chord,
}

/// The stable manifold of one saddle, as traced.
#[derive(Debug, Clone)]
pub struct Manifold {
    /// The support edge of the saddle.
    pub edge: Edge,
    /// The saddle $(z, 0)$.
    pub saddle: Point,
    /// The tangency point $P_z$.
    pub tangency: Point,
    /// The curve: far end of the invariant half-edge, the saddle, $P_z$, then $\Gamma_z$ backward.
    pub curve: Vec<Point>,
    /// True when the backward trace reached the far radius (false: stopped by the time limit).
    pub reached_far: bool,
    /// How the curve was closed into a polygon.
    pub closure: Closure,
    polygon: IndexedPolygon,
    reference_inside: bool,
}

impl Manifold {
    /// The closed polygon used for classification (curve plus closure far outside the domain).
    pub fn polygon(&self) -> &[Point] {
        self.polygon.vertices()
    }
}

/// Area figures of the region inside a box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaShare {
    /// Area of the stable region inside the box (m²/s).
    pub stable_area: f64,
    /// Area of the capture strip inside the box (m²/s).
    pub strip_area: f64,
    /// `stable_area / strip_area` (0 when the strip misses the box).
    pub strip_share: f64,
}

/// The exact stable region of a closed loop, valid inside a domain box.
#[derive(Debug, Clone)]
pub struct StableRegion {
    cl: ClosedLoop,
    kind: RegionKind,
    domain: PhaseBox,
    manifolds: Vec<Manifold>,
}

/// The default domain around a closed loop: x within 3 half-widths of the support centre, xd within
/// $\pm 4 \omega h$ (h the half-width), which contains the whole strip for that x range.
pub fn default_box(cl: &ClosedLoop) -> PhaseBox {
    let sup = cl.support();
    let mid = 0.5 * (sup.zmp_min() + sup.zmp_max());
    let h = 0.5 * (sup.zmp_max() - sup.zmp_min());
    let v = 4.0 * cl.omega() * h;
    PhaseBox {
        x: (mid - 3.0 * h, mid + 3.0 * h),
        xd: (-v, v),
    }
}

impl StableRegion {
    /// Build the region, exact inside `domain` (states outside it may be misclassified).
    pub fn new(cl: &ClosedLoop, domain: PhaseBox) -> Result<Self, RegionError> {
        if cl.accel_offset != 0.0 {
            return Err(RegionError::AccelOffset {
                accel_offset_m_s2: cl.accel_offset,
            });
        }
        if !(domain.x.0.is_finite()
            && domain.x.1.is_finite()
            && domain.xd.0.is_finite()
            && domain.xd.1.is_finite()
            && domain.x.0 < domain.x.1
            && domain.xd.0 < domain.xd.1)
        {
            return Err(RegionError::BadDomain {
                x: domain.x,
                xd: domain.xd,
            });
        }
        let mut region = Self {
            cl: *cl,
            kind: RegionKind::FullStrip,
            domain,
            manifolds: Vec::new(),
        };
        if let Some(reason) = degenerate_reason(cl) {
            region.kind = RegionKind::Degenerate { reason };
            return Ok(region);
        }
        let w = cl.omega();
        let g = cl.gains();
        let c = g.k1 - w * g.k2;
        if c.abs() <= 1e-12 * g.k1.abs().max(w * g.k2.abs()) {
            return Ok(region);
        }
        let r_domain = region.radius(domain.x.0, domain.xd.0).max(
            region
                .radius(domain.x.1, domain.xd.1)
                .max(region.radius(domain.x.0, domain.xd.1))
                .max(region.radius(domain.x.1, domain.xd.0)),
        );
        let sup = cl.support();
        let far = 4.0 * r_domain + 10.0 * (sup.zmp_max() - sup.zmp_min());
        for edge in [Edge::Max, Edge::Min] {
            if let Some(m) = region.trace_manifold(edge, c, far) {
                region.manifolds.push(m);
            }
        }
        if !region.manifolds.is_empty() {
            region.kind = RegionKind::Bounded;
        }
        Ok(region)
    }

    /// Build with the [`default_box`] domain.
    pub fn with_default_box(cl: &ClosedLoop) -> Result<Self, RegionError> {
        Self::new(cl, default_box(cl))
    }

    /// Normalised distance from the reference: `max(|x - dx|, |xd| / omega)` (m).
    fn radius(&self, x: f64, xd: f64) -> f64 {
        (x - self.cl.reference())
            .abs()
            .max(xd.abs() / self.cl.omega())
    }

    fn trace_manifold(&self, edge: Edge, c: f64, far: f64) -> Option<Manifold> {
        let cl = &self.cl;
        let w = cl.omega();
        let g = cl.gains();
        let dx = cl.reference();
        let z_lab = match edge {
            Edge::Max => cl.support().zmp_max(),
            Edge::Min => cl.support().zmp_min(),
        };
        let z = z_lab - dx;
        let tangency = [dx + z * (1.0 - w * g.k2) / c, w * z * (g.k1 - 1.0) / c];
        if self.radius(tangency[0], tangency[1]) > far {
            // The whole edge inside the domain is the manifold: the strip edge itself.
            return None;
        }
        let saddle = [z_lab, 0.0];
        let dir = (saddle[0] - tangency[0]).signum();
        let x_far = saddle[0] + dir * (far + z.abs());
        let edge_far = [x_far, w * (z_lab - x_far)];
        let mut curve = vec![edge_far, saddle, tangency];

        // Trace Gamma_z backward in time, starting explicitly in S2 (P_z lies on the switching line).
        let stepper = Stepper::new(cl);
        let p = cl.poles();
        let fastest = w * 1.0f64.max(p.q1.norm()).max(p.q2.norm());
        let dt = 0.02 / fastest;
        let d2 = cl.mode_dynamics(Mode::S2);
        let slow_growth = (0.5 * d2.a1).max(1e-3 * w);
        let t_max = 80.0 / slow_growth + 80.0 / w;
        let mut state = State::new(tangency[0], tangency[1]);
        let mut mode = Mode::S2;
        let mut t = 0.0;
        let mut reached_far = false;
        while t < t_max {
            let (s, m) = stepper.advance(state, mode, -dt, &mut |_| {});
            state = s;
            mode = m;
            t += dt;
            curve.push([state.x, state.xd]);
            if self.radius(state.x, state.xd) > far {
                reached_far = true;
                break;
            }
        }
        let last = *curve.last()?;
        // Which arm of the strip a far point lies in: the sign of eta = x - xd/omega (from dx).
        let arm = |p: Point| (p[0] - dx) - p[1] / w > 0.0;
        let mut polygon = curve.clone();
        let closure = if arm(last) != arm(edge_far) {
            // Close with a loop outside the strip, on its +xi side.
            let off = 3.0 * far;
            polygon.push([last[0] + off, last[1] + w * off]);
            polygon.push([edge_far[0] + off, edge_far[1] + w * off]);
            Closure::FarLoop
        } else {
            // The polygon's last edge, back to the first vertex, is the chord.
            Closure::Chord
        };
        let polygon = IndexedPolygon::new(polygon);
        let reference_inside = polygon.contains([dx, 0.0]);
        Some(Manifold {
            edge,
            saddle,
            tangency,
            curve,
            reached_far,
            closure,
            polygon,
            reference_inside,
        })
    }

    /// The closed loop.
    pub fn closed_loop(&self) -> &ClosedLoop {
        &self.cl
    }
    /// The kind of region.
    pub fn kind(&self) -> &RegionKind {
        &self.kind
    }
    /// The domain in which classification is exact.
    pub fn domain(&self) -> &PhaseBox {
        &self.domain
    }
    /// The traced stable manifolds (none for full-strip and degenerate regions).
    pub fn manifolds(&self) -> &[Manifold] {
        &self.manifolds
    }

    /// True when the capture point lies strictly inside the strip.
    #[inline]
    pub fn in_strip(&self, p: Point) -> bool {
        let xi = p[0] + p[1] / self.cl.omega();
        let sup = self.cl.support();
        sup.zmp_min() < xi && xi < sup.zmp_max()
    }

    /// Membership: true when the state `[x, xd]` converges to the reference.
    ///
    /// ```
    /// use comzmp_core::model::{ClosedLoop, PoleFactors};
    /// use comzmp_core::region::StableRegion;
    /// let w = 9.8f64.sqrt();
    /// let cl = ClosedLoop::from_parts(w, -0.1, 0.1, PoleFactors::real(0.2, 0.6).to_gains(w), 0.0)?;
    /// let region = StableRegion::with_default_box(&cl)?;
    /// assert!(region.contains([0.05, 0.0]));
    /// assert!(!region.contains([0.05, 0.5])); // capture point beyond the support: a fall
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn contains(&self, p: Point) -> bool {
        if let RegionKind::Degenerate { .. } = self.kind {
            return false;
        }
        if !self.in_strip(p) {
            return false;
        }
        self.manifolds
            .iter()
            .all(|m| m.polygon.contains(p) == m.reference_inside)
    }

    /// Membership of a [`State`].
    pub fn contains_state(&self, s: State) -> bool {
        self.contains([s.x, s.xd])
    }

    /// The x intervals of the row `xd = y` inside `x_range` that are stable, appended to `out` in
    /// increasing order (exact up to the polyline sampling of the manifolds).
    pub fn row_intervals(&self, y: f64, x_range: (f64, f64), out: &mut Vec<(f64, f64)>) {
        if let RegionKind::Degenerate { .. } = self.kind {
            return;
        }
        let w = self.cl.omega();
        let sup = self.cl.support();
        // The strip's part of the row, then cut by the manifolds' crossings.
        let lo = x_range.0.max(sup.zmp_min() - y / w);
        let hi = x_range.1.min(sup.zmp_max() - y / w);
        if lo >= hi {
            return;
        }
        let mut cuts = vec![lo, hi];
        for m in &self.manifolds {
            m.polygon.row_crossings(y, &mut cuts);
        }
        cuts.retain(|&x| x >= lo && x <= hi);
        cuts.sort_by(f64::total_cmp);
        for pair in cuts.windows(2) {
            if pair[1] > pair[0] && self.contains([0.5 * (pair[0] + pair[1]), y]) {
                match out.last_mut() {
                    Some(last) if last.1 >= pair[0] => last.1 = pair[1],
                    _ => out.push((pair[0], pair[1])),
                }
            }
        }
    }

    /// Stable area, strip area and their ratio inside a box, by exact scan lines (`rows` of them,
    /// midpoint rule in xd; exact in x up to the polyline sampling).
    pub fn area_share(&self, bx: &PhaseBox, rows: usize) -> AreaShare {
        let rows = rows.max(1);
        let dy = (bx.xd.1 - bx.xd.0) / rows as f64;
        let w = self.cl.omega();
        let sup = self.cl.support();
        let mut stable = 0.0;
        let mut strip = 0.0;
        let mut intervals = Vec::new();
        for i in 0..rows {
            let y = bx.xd.0 + (i as f64 + 0.5) * dy;
            let lo = bx.x.0.max(sup.zmp_min() - y / w);
            let hi = bx.x.1.min(sup.zmp_max() - y / w);
            strip += (hi - lo).max(0.0);
            intervals.clear();
            self.row_intervals(y, bx.x, &mut intervals);
            stable += intervals.iter().map(|(a, b)| b - a).sum::<f64>();
        }
        let strip_area = strip * dy;
        let stable_area = stable * dy;
        AreaShare {
            stable_area,
            strip_area,
            strip_share: if strip_area > 0.0 {
                stable_area / strip_area
            } else {
                0.0
            },
        }
    }

    /// The boundary of the region inside a box: each manifold's curve clipped to the box, with the edge
    /// it belongs to. (The strip edges bound the region too; see [`Self::strip_edges`].)
    pub fn boundary_in(&self, bx: &PhaseBox) -> Vec<(Edge, Vec<Vec<Point>>)> {
        self.manifolds
            .iter()
            .map(|m| (m.edge, clip_polyline(&m.curve, bx)))
            .collect()
    }

    /// The two strip edges $\xi = z_{\min}$, $\xi = z_{\max}$ clipped to a box.
    pub fn strip_edges(&self, bx: &PhaseBox) -> Vec<(Edge, Vec<Vec<Point>>)> {
        let w = self.cl.omega();
        let sup = self.cl.support();
        [(Edge::Max, sup.zmp_max()), (Edge::Min, sup.zmp_min())]
            .into_iter()
            .map(|(e, z)| {
                let line = [[bx.x.0, w * (z - bx.x.0)], [bx.x.1, w * (z - bx.x.1)]];
                (e, clip_polyline(&line, bx))
            })
            .collect()
    }
}

/// Why the reference has no region of positive area, if it has none.
pub fn degenerate_reason(cl: &ClosedLoop) -> Option<String> {
    let g = cl.gains();
    let sup = cl.support();
    if !sup.contains_strictly(cl.reference()) {
        return Some(format!(
            "the reference {} m lies outside the support ({} m, {} m): no equilibrium in the linear mode",
            cl.reference(),
            sup.zmp_min(),
            sup.zmp_max()
        ));
    }
    if g.k1 < 1.0 {
        return Some("k1 < 1: the reference is a saddle of the linear mode".into());
    }
    if g.k1 <= 1.0 {
        return Some(
            "k1 = 1: the linear mode has a line of equilibria, no asymptotic convergence".into(),
        );
    }
    if g.k2 < 0.0 {
        return Some("k2 < 0: the reference repels (negative damping)".into());
    }
    if g.k2 <= 0.0 {
        return Some("k2 = 0: the linear mode is undamped, no asymptotic convergence".into());
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Gains, PoleFactors};
    use approx::assert_relative_eq;

    fn fig2(q1: f64, q2: f64) -> ClosedLoop {
        let w = 9.8f64.sqrt();
        ClosedLoop::from_parts(w, -0.1, 0.1, PoleFactors::real(q1, q2).to_gains(w), 0.0).unwrap()
    }

    fn science_box() -> PhaseBox {
        PhaseBox {
            x: (-0.3, 0.3),
            xd: (-1.2, 1.2),
        }
    }

    #[test]
    fn fig2_strip_shares_match_science_notes() {
        // science.md: 76 %, 100 %, 92 % in the box x +-0.3 m, xd +-1.2 m.
        for ((q1, q2), expect) in [((0.2, 0.6), 0.76), ((0.5, 1.0), 1.0), ((0.2, 2.0), 0.92)] {
            let cl = fig2(q1, q2);
            let r = StableRegion::new(&cl, science_box()).unwrap();
            let share = r.area_share(&science_box(), 2000).strip_share;
            assert_relative_eq!(share, expect, epsilon = 0.006);
        }
    }

    #[test]
    fn tangency_point_lies_on_edge_and_switching_line() {
        let cl = fig2(0.2, 0.6);
        let r = StableRegion::with_default_box(&cl).unwrap();
        assert_eq!(r.kind(), &RegionKind::Bounded);
        let w = cl.omega();
        for m in r.manifolds() {
            let p = m.tangency;
            let z = match m.edge {
                Edge::Max => 0.1,
                Edge::Min => -0.1,
            };
            assert_relative_eq!(p[0] + p[1] / w, z, epsilon = 1e-12);
            assert_relative_eq!(
                cl.controller.command(State::new(p[0], p[1])),
                z,
                epsilon = 1e-12
            );
        }
    }

    #[test]
    fn both_closures_occur() {
        // Fig. 2A: the manifolds cross the strip from arm to arm.
        let r = StableRegion::with_default_box(&fig2(0.2, 0.6)).unwrap();
        assert!(
            r.manifolds()
                .iter()
                .all(|m| m.closure == Closure::FarLoop && m.reached_far)
        );
        // Lightly damped S2 (damping ratio about 0.06): a U-shaped manifold closed by the chord.
        let cl = ClosedLoop::from_parts(
            3.0,
            -0.1,
            0.12,
            PoleFactors::complex(0.05, 0.82).to_gains(3.0),
            0.0,
        )
        .unwrap();
        let r = StableRegion::with_default_box(&cl).unwrap();
        assert!(
            r.manifolds().iter().any(|m| m.closure == Closure::Chord),
            "{:?}",
            r.manifolds().iter().map(|m| m.closure).collect::<Vec<_>>()
        );
    }

    #[test]
    fn degenerate_cases() {
        let w = 3.0;
        for g in [
            Gains { k1: 0.8, k2: 0.5 },
            Gains { k1: 1.0, k2: 0.5 },
            Gains { k1: 2.0, k2: -0.1 },
            Gains { k1: 2.0, k2: 0.0 },
        ] {
            let cl = ClosedLoop::from_parts(w, -0.1, 0.1, g, 0.0).unwrap();
            let r = StableRegion::with_default_box(&cl).unwrap();
            assert_eq!(r.kind().label(), "degenerate");
            assert!(!r.contains([0.0, 0.0]));
        }
        let cl = ClosedLoop::from_parts(w, -0.1, 0.1, Gains { k1: 2.0, k2: 0.5 }, 0.2).unwrap();
        assert_eq!(
            StableRegion::with_default_box(&cl).unwrap().kind().label(),
            "degenerate"
        );
    }

    #[test]
    fn region_moves_with_the_reference() {
        // Shifting the reference and the support together shifts the region.
        let w = 9.8f64.sqrt();
        let g = PoleFactors::real(0.2, 0.6).to_gains(w);
        let a = ClosedLoop::from_parts(w, -0.1, 0.1, g, 0.0).unwrap();
        let b = ClosedLoop::from_parts(w, 0.4, 0.6, g, 0.5).unwrap();
        let ra = StableRegion::with_default_box(&a).unwrap();
        let rb = StableRegion::with_default_box(&b).unwrap();
        for i in 0..100 {
            for j in 0..100 {
                let p = [
                    -0.3 + 0.006 * i as f64 + 0.0003,
                    -1.2 + 0.024 * j as f64 + 0.0011,
                ];
                assert_eq!(ra.contains(p), rb.contains([p[0] + 0.5, p[1]]), "at {p:?}");
            }
        }
    }
}
