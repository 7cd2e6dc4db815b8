//! Small dense least squares by the normal equations with partial-pivot Gaussian elimination.
//!
//! Every regression of the identification has at most three unknowns once per-trial intercepts are
//! eliminated by the within-trial transformation (Frisch-Waugh-Lovell), and its sums are accumulated
//! in one pass over weighted samples; a linear-algebra crate would add a dependency for a 3x3 solve.
//! Regressors should be centred by the caller where their means are large (the within transformation
//! does that).

// Dense matrix code indexes rows and columns by number.
#![allow(clippy::needless_range_loop)]

/// Normal equations of a weighted least-squares problem with `K` unknowns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normal<const K: usize> {
    /// $X^T W X$.
    pub xtx: [[f64; K]; K],
    /// $X^T W y$.
    pub xty: [f64; K],
    /// $\sum w$.
    pub weight: f64,
}

impl<const K: usize> Default for Normal<K> {
    fn default() -> Self {
        Self {
            xtx: [[0.0; K]; K],
            xty: [0.0; K],
            weight: 0.0,
        }
    }
}

impl<const K: usize> Normal<K> {
    /// Add one row `x` with target `y` and weight `w`.
    pub fn add(&mut self, x: [f64; K], y: f64, w: f64) {
        for a in 0..K {
            let wx = w * x[a];
            for b in 0..K {
                self.xtx[a][b] += wx * x[b];
            }
            self.xty[a] += wx * y;
        }
        self.weight += w;
    }

    /// The solution, or `None` when the system is singular (relative pivot below 1e-12).
    pub fn solve(&self) -> Option<[f64; K]> {
        let mut a = self.xtx;
        let mut b = self.xty;
        let scale = (0..K).map(|i| a[i][i].abs()).fold(0.0f64, f64::max);
        if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
            return None;
        }
        for col in 0..K {
            let piv = (col..K).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
            if a[piv][col].abs() <= 1e-12 * scale {
                return None;
            }
            a.swap(col, piv);
            b.swap(col, piv);
            for row in col + 1..K {
                let f = a[row][col] / a[col][col];
                for k in col..K {
                    a[row][k] -= f * a[col][k];
                }
                b[row] -= f * b[col];
            }
        }
        let mut x = [0.0; K];
        for row in (0..K).rev() {
            let mut s = b[row];
            for k in row + 1..K {
                s -= a[row][k] * x[k];
            }
            x[row] = s / a[row][row];
        }
        x.iter().all(|v| v.is_finite()).then_some(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The solution satisfies the normal equations: $X^T W (y - X\beta) = 0$.
        #[test]
        fn solutions_satisfy_the_normal_equations(
            rows in proptest::collection::vec(
                (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, 0.1f64..2.0), 8..60)
        ) {
            let mut n = Normal::<3>::default();
            for &(a, b, c, y, w) in &rows {
                n.add([a, b, c], y, w);
            }
            if let Some(beta) = n.solve() {
                for k in 0..3 {
                    let g: f64 = rows
                        .iter()
                        .map(|&(a, b, c, y, w)| {
                            let x = [a, b, c];
                            w * x[k] * (y - (beta[0] * a + beta[1] * b + beta[2] * c))
                        })
                        .sum();
                    prop_assert!(g.abs() < 1e-9 * (1.0 + n.xty.iter().map(|v| v.abs()).sum::<f64>()), "gradient {g}");
                }
            }
        }
    }

    #[test]
    fn exact_data_gives_the_exact_answer_and_singular_is_none() {
        let mut n = Normal::<2>::default();
        for i in 0..10 {
            let x = i as f64;
            n.add([1.0, x], 3.0 - 2.0 * x, 1.0);
        }
        let b = n.solve().unwrap();
        assert!((b[0] - 3.0).abs() < 1e-12 && (b[1] + 2.0).abs() < 1e-12);
        let mut s = Normal::<2>::default();
        for _ in 0..5 {
            s.add([1.0, 2.0], 1.0, 1.0);
        }
        assert_eq!(s.solve(), None);
    }
}
