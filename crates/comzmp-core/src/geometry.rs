//! Plane geometry for the phase plane: polygons with a fast even-odd membership test, horizontal
//! scan lines, and clipping of polylines to a box.
//!
//! Points are `[x, xd]` pairs (m, m/s). The membership index bins the polygon's edges by their `xd`
//! extent, so a query touches only the few edges that cross its row. Hand-written because it is a few
//! dozen lines and the hot loop of `region --classify`; geometry crates answer a single query at
//! O(edges) cost.

/// A point of the phase plane, `[x (m), xd (m/s)]`.
pub type Point = [f64; 2];

/// An axis-aligned box of the phase plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseBox {
    /// Range of x (m), `x.0 < x.1`.
    pub x: (f64, f64),
    /// Range of xd (m/s), `xd.0 < xd.1`.
    pub xd: (f64, f64),
}

impl PhaseBox {
    /// True when the point lies in the closed box.
    pub fn contains(&self, p: Point) -> bool {
        p[0] >= self.x.0 && p[0] <= self.x.1 && p[1] >= self.xd.0 && p[1] <= self.xd.1
    }
    /// Area (m²/s).
    pub fn area(&self) -> f64 {
        (self.x.1 - self.x.0) * (self.xd.1 - self.xd.0)
    }
    /// The smallest box holding every finite point, grown by 5 % of its extent on each side (and
    /// by 1e-9 relative, so never empty); `None` without a finite point.
    pub fn around(points: impl IntoIterator<Item = Point>) -> Option<PhaseBox> {
        let mut it = points
            .into_iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite());
        let first = it.next()?;
        let (mut x0, mut x1, mut y0, mut y1) = (first[0], first[0], first[1], first[1]);
        for p in it {
            x0 = x0.min(p[0]);
            x1 = x1.max(p[0]);
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        let gx = 0.05 * (x1 - x0) + 1e-9 * (1.0 + x0.abs().max(x1.abs()));
        let gy = 0.05 * (y1 - y0) + 1e-9 * (1.0 + y0.abs().max(y1.abs()));
        Some(PhaseBox {
            x: (x0 - gx, x1 + gx),
            xd: (y0 - gy, y1 + gy),
        })
    }
    /// The smallest box holding both boxes.
    pub fn union(&self, other: &PhaseBox) -> PhaseBox {
        PhaseBox {
            x: (self.x.0.min(other.x.0), self.x.1.max(other.x.1)),
            xd: (self.xd.0.min(other.xd.0), self.xd.1.max(other.xd.1)),
        }
    }
}

/// A closed polygon with edges binned by row for fast even-odd tests.
#[derive(Debug, Clone)]
pub struct IndexedPolygon {
    vertices: Vec<Point>,
    y_min: f64,
    y_max: f64,
    bin_height: f64,
    /// Edge indices per bin, flattened: `bins[offsets[b]..offsets[b + 1]]`.
    offsets: Vec<u32>,
    bins: Vec<u32>,
}

impl IndexedPolygon {
    /// Index a closed polygon (the last vertex joins the first). Needs at least three vertices.
    pub fn new(vertices: Vec<Point>) -> Self {
        let n = vertices.len();
        let (mut y_min, mut y_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in &vertices {
            y_min = y_min.min(p[1]);
            y_max = y_max.max(p[1]);
        }
        let nbins = (n.max(16) * 2).min(1 << 16);
        let span = (y_max - y_min).max(f64::MIN_POSITIVE);
        let bin_height = span / nbins as f64;
        let bin_of = |y: f64| -> usize {
            (((y - y_min) / bin_height).floor().max(0.0) as usize).min(nbins - 1)
        };
        let mut counts = vec![0u32; nbins + 1];
        for i in 0..n {
            let (a, b) = (vertices[i], vertices[(i + 1) % n]);
            let (lo, hi) = (bin_of(a[1].min(b[1])), bin_of(a[1].max(b[1])));
            for c in &mut counts[lo..=hi] {
                *c += 1;
            }
        }
        let mut offsets = Vec::with_capacity(nbins + 1);
        let mut acc = 0u32;
        for c in counts.iter().take(nbins) {
            offsets.push(acc);
            acc += c;
        }
        offsets.push(acc);
        let mut fill = offsets.clone();
        let mut bins = vec![0u32; acc as usize];
        for i in 0..n {
            let (a, b) = (vertices[i], vertices[(i + 1) % n]);
            let (lo, hi) = (bin_of(a[1].min(b[1])), bin_of(a[1].max(b[1])));
            for f in &mut fill[lo..=hi] {
                bins[*f as usize] = i as u32;
                *f += 1;
            }
        }
        Self {
            vertices,
            y_min,
            y_max,
            bin_height,
            offsets,
            bins,
        }
    }

    /// The vertices.
    pub fn vertices(&self) -> &[Point] {
        &self.vertices
    }

    /// Even-odd membership (points exactly on an edge may go either way).
    #[inline]
    pub fn contains(&self, p: Point) -> bool {
        let (px, py) = (p[0], p[1]);
        if !(py >= self.y_min && py <= self.y_max) {
            return false;
        }
        let nbins = self.offsets.len() - 1;
        let b = (((py - self.y_min) / self.bin_height) as usize).min(nbins - 1);
        let n = self.vertices.len();
        let mut inside = false;
        for &e in &self.bins[self.offsets[b] as usize..self.offsets[b + 1] as usize] {
            let i = e as usize;
            let a = self.vertices[i];
            let c = self.vertices[(i + 1) % n];
            if (a[1] > py) != (c[1] > py) {
                let xi = a[0] + (py - a[1]) / (c[1] - a[1]) * (c[0] - a[0]);
                if px < xi {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// The x coordinates where the row `xd = y` crosses the polygon's edges, sorted.
    pub fn row_crossings(&self, y: f64, out: &mut Vec<f64>) {
        if !(y >= self.y_min && y <= self.y_max) {
            return;
        }
        let nbins = self.offsets.len() - 1;
        let b = (((y - self.y_min) / self.bin_height) as usize).min(nbins - 1);
        let n = self.vertices.len();
        for &e in &self.bins[self.offsets[b] as usize..self.offsets[b + 1] as usize] {
            let i = e as usize;
            let a = self.vertices[i];
            let c = self.vertices[(i + 1) % n];
            if (a[1] > y) != (c[1] > y) {
                out.push(a[0] + (y - a[1]) / (c[1] - a[1]) * (c[0] - a[0]));
            }
        }
    }
}

/// Clip a polyline to a box: the runs of it inside the box, with the crossing points added.
pub fn clip_polyline(points: &[Point], bx: &PhaseBox) -> Vec<Vec<Point>> {
    let mut runs: Vec<Vec<Point>> = Vec::new();
    let mut current: Vec<Point> = Vec::new();
    for w in points.windows(2) {
        match clip_segment(w[0], w[1], bx) {
            Some((a, b)) => {
                let joins = current
                    .last()
                    .is_some_and(|l| (l[0] - a[0]).abs() <= 0.0 && (l[1] - a[1]).abs() <= 0.0);
                if !joins {
                    if current.len() > 1 {
                        runs.push(std::mem::take(&mut current));
                    }
                    current.clear();
                    current.push(a);
                }
                current.push(b);
            }
            None => {
                if current.len() > 1 {
                    runs.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        runs.push(current);
    }
    runs
}

/// Liang-Barsky clipping of one segment.
fn clip_segment(a: Point, b: Point, bx: &PhaseBox) -> Option<(Point, Point)> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-dx, a[0] - bx.x.0),
        (dx, bx.x.1 - a[0]),
        (-dy, a[1] - bx.xd.0),
        (dy, bx.xd.1 - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| -> Point {
        if t <= 0.0 {
            a
        } else if t >= 1.0 {
            b
        } else {
            [a[0] + t * dx, a[1] + t * dy]
        }
    };
    Some((at(t0), at(t1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_box_around_points_skips_non_finite_ones_and_grows_by_five_percent() {
        assert!(PhaseBox::around([[f64::NAN, 0.0]]).is_none());
        let b = PhaseBox::around([[0.0, -1.0], [f64::INFINITY, 5.0], [1.0, 1.0]]).unwrap();
        assert!(
            (b.x.0 + 0.05).abs() < 1e-8 && (b.x.1 - 1.05).abs() < 1e-8,
            "{b:?}"
        );
        assert!(
            (b.xd.0 + 1.1).abs() < 1e-8 && (b.xd.1 - 1.1).abs() < 1e-8,
            "{b:?}"
        );
        let one = PhaseBox::around([[2.0, 2.0]]).unwrap();
        assert!(one.x.0 < one.x.1 && one.xd.0 < one.xd.1);
        let u = b.union(&one);
        assert!(u.contains([2.0, 2.0]) && u.contains([0.0, -1.0]));
    }

    #[test]
    fn square_membership_and_crossings() {
        let sq = IndexedPolygon::new(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert!(sq.contains([0.5, 0.5]));
        assert!(!sq.contains([1.5, 0.5]));
        assert!(!sq.contains([0.5, -0.1]));
        let mut c = Vec::new();
        sq.row_crossings(0.3, &mut c);
        c.sort_by(f64::total_cmp);
        assert_eq!(c.len(), 2);
        assert!((c[0] - 0.0).abs() < 1e-15 && (c[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn concave_polygon_matches_brute_force() {
        // A comb: many edges per row.
        let mut v = vec![[0.0, 0.0]];
        for i in 0..20 {
            let x = i as f64 * 0.1;
            v.push([x + 0.05, 1.0]);
            v.push([x + 0.1, 0.0]);
        }
        v.push([2.0, -1.0]);
        v.push([0.0, -1.0]);
        let p = IndexedPolygon::new(v.clone());
        let brute = |q: Point| {
            let mut inside = false;
            for i in 0..v.len() {
                let (a, c) = (v[i], v[(i + 1) % v.len()]);
                if (a[1] > q[1]) != (c[1] > q[1]) {
                    let xi = a[0] + (q[1] - a[1]) / (c[1] - a[1]) * (c[0] - a[0]);
                    if q[0] < xi {
                        inside = !inside;
                    }
                }
            }
            inside
        };
        for i in 0..200 {
            for j in 0..200 {
                let q = [-0.1 + i as f64 * 0.0111, -1.2 + j as f64 * 0.0123];
                assert_eq!(p.contains(q), brute(q), "at {q:?}");
            }
        }
    }

    #[test]
    fn clipping_keeps_inside_runs() {
        let bx = PhaseBox {
            x: (0.0, 1.0),
            xd: (0.0, 1.0),
        };
        let runs = clip_polyline(
            &[[-1.0, 0.5], [0.5, 0.5], [2.0, 0.5], [2.0, 0.2], [0.5, 0.2]],
            &bx,
        );
        assert_eq!(runs.len(), 2);
        assert_eq!(runs[0], vec![[0.0, 0.5], [0.5, 0.5], [1.0, 0.5]]);
        assert_eq!(runs[1], vec![[1.0, 0.2], [0.5, 0.2]]);
    }
}
