//! The net COP of several plates: of their summed wrench ([`net_cop_wrench`], and its component
//! along one axis, [`net_cop_along`], what the pipeline's ZMP is), and the load-weighted mean of
//! their own COPs ([`net_cop`]).

use super::*;

/// Samples a block of the net COP sums: on the stack (sums for a whole trial would be a buffer
/// of fresh pages, whose faults cost more than the sums).
const NET_BLOCK: usize = 256;

/// Component `axis` of [`net_cop_wrench`] of the plates (m, lab frame), to the bit, from their
/// loads along it ([`plate_loads_along`]); NaN throughout when the plates disagree on the
/// vertical or on the axis.
pub fn net_cop_along(plates: &[&PlateAxisLoads], min_total_fz_n: f64) -> Vec<f64> {
    let mut out = Vec::new();
    net_cop_along_into(plates, min_total_fz_n, &mut out);
    out
}

/// [`net_cop_along`] into `out` (its contents replaced, its memory reused).
pub fn net_cop_along_into(plates: &[&PlateAxisLoads], min_total_fz_n: f64, out: &mut Vec<f64>) {
    let n = plates.iter().map(|p| p.samples.len()).min().unwrap_or(0);
    out.clear();
    out.reserve_exact(n);
    let numbered = plates
        .iter()
        .enumerate()
        .map(|(k, p)| (k + 1, p.vertical_axis));
    let axis = plates.first().map_or(0, |p| p.axis);
    if super::common_vertical_axis(numbered).is_err() || plates.iter().any(|p| p.axis != axis) {
        out.resize(n, f64::NAN);
        return;
    }
    // The sums of `net_cop_wrench`, in its order, for the one component: a plate at a time
    // over a block of samples (a pass without a bounds check), each sample's terms in plate
    // order.
    let mut sums = [(0.0, 0.0); NET_BLOCK];
    for start in (0..n).step_by(NET_BLOCK) {
        let len = NET_BLOCK.min(n - start);
        for (k, p) in plates.iter().enumerate() {
            let c = p.centre_m[axis];
            let sums = sums[..len].iter_mut().zip(&p.samples[start..start + len]);
            if k == 0 {
                // The first plate's terms added to zero as written (net_cop_wrench_sums).
                for ((s, sw), q) in sums {
                    *s = 0.0 + (q.vertical_n * c + q.load_moment_along_n_m);
                    *sw = 0.0 + q.vertical_n;
                }
                continue;
            }
            for ((s, sw), q) in sums {
                *s += q.vertical_n * c + q.load_moment_along_n_m;
                *sw += q.vertical_n;
            }
        }
        out.extend(sums[..len].iter().map(|&(s, sw)| {
            if sw >= min_total_fz_n && sw.is_finite() {
                s / sw
            } else {
                f64::NAN
            }
        }));
    }
}

/// Net COP (m, lab frame) of several coplanar plates from their summed wrench:
/// $\sum F_{v,i} (c_i + (p_i - c_i)) / \sum F_{v,i}$ with $F_{v,i} (p_i - c_i)$ from the moments
/// ([`PlateSignals::load_moment_n_m`]), $F_v$ along the plates' vertical axis (its component of the
/// result is the floor's height). It is the load-weighted mean of the plate COPs, but it stays
/// continuous as a foot unloads (a plate carrying a few newtons still counts, with its small weight,
/// where [`net_cop`] drops it and jumps); NaN where the plates together carry under
/// `min_total_fz_n`, and throughout when the plates disagree on the vertical
/// ([`common_vertical_axis`] says which).
pub fn net_cop_wrench<P: PlateWrench>(plates: &[&P], min_total_fz_n: f64) -> Vec<[f64; 3]> {
    let mut out = Vec::new();
    net_cop_wrench_into(plates, min_total_fz_n, &mut out);
    out
}

/// [`net_cop_wrench`] into `out` (its contents replaced, its memory reused).
pub fn net_cop_wrench_into<P: PlateWrench>(
    plates: &[&P],
    min_total_fz_n: f64,
    out: &mut Vec<[f64; 3]>,
) {
    crate::wide::widest(NetCopWrench {
        plates,
        min_total_fz_n,
        out,
    })
}

/// [`net_cop_wrench_into`]'s pass as a [`crate::wide::Kernel`].
pub(super) struct NetCopWrench<'a, 'p, P> {
    pub(super) plates: &'a [&'p P],
    pub(super) min_total_fz_n: f64,
    pub(super) out: &'a mut Vec<[f64; 3]>,
}

impl<P: PlateWrench> crate::wide::Kernel for NetCopWrench<'_, '_, P> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        net_cop_wrench_sums(self.plates, self.min_total_fz_n, self.out)
    }
}

#[inline(always)]
fn net_cop_wrench_sums<P: PlateWrench>(
    plates: &[&P],
    min_total_fz_n: f64,
    out: &mut Vec<[f64; 3]>,
) {
    let n = plates.iter().map(|p| p.samples()).min().unwrap_or(0);
    out.clear();
    out.reserve_exact(n);
    let numbered = plates
        .iter()
        .enumerate()
        .map(|(k, p)| (k + 1, p.vertical_axis()));
    if super::common_vertical_axis(numbered).is_err() {
        out.resize(n, [f64::NAN; 3]);
        return;
    }
    // A plate at a time over a block of samples, each sample's terms in plate order from zero
    // ([`net_cop_along`] makes the same sums for its component). The first plate's terms
    // replace the last block's sums, added to zero as written (`0.0 + t` is `t` but for the sign
    // of zero, the same sums to the bit): zeroing the block for each one was a sixth of the pass.
    let mut sums = [([0.0; 3], 0.0); NET_BLOCK];
    for start in (0..n).step_by(NET_BLOCK) {
        let len = NET_BLOCK.min(n - start);
        for (k, p) in plates.iter().enumerate() {
            let (c, (force, load)) = (p.centre_m(), p.loads());
            // The vertical axis as the compiler can see it is one of three (no check a sample).
            let v = p.vertical_axis().min(2);
            let rows = force[start..start + len]
                .iter()
                .zip(&load[start..start + len]);
            let sums = sums[..len].iter_mut().zip(rows);
            if k == 0 {
                for ((s, sw), (f, lm)) in sums {
                    let fv = f[v];
                    for j in 0..3 {
                        s[j] = 0.0 + (fv * c[j] + lm[j]);
                    }
                    *sw = 0.0 + fv;
                }
                continue;
            }
            for ((s, sw), (f, lm)) in sums {
                let fv = f[v];
                for j in 0..3 {
                    s[j] += fv * c[j] + lm[j];
                }
                *sw += fv;
            }
        }
        out.extend(sums[..len].iter().map(|&(s, sw)| {
            if sw >= min_total_fz_n && sw.is_finite() {
                [s[0] / sw, s[1] / sw, s[2] / sw]
            } else {
                [f64::NAN; 3]
            }
        }));
    }
}

/// Per sample `i < n`, the sum of the plates' `term(p, i) = (weight, weighted point)` over the sum
/// of their weights (plates whose term is `None` left out), where `keep(total weight)` holds; NaN
/// elsewhere, and throughout when the plates disagree on the vertical.
fn weighted_mean<P: PlateWrench>(
    plates: &[&P],
    n: usize,
    term: impl Fn(&P, usize) -> Option<(f64, [f64; 3])>,
    keep: impl Fn(f64) -> bool,
) -> Vec<[f64; 3]> {
    let numbered = plates
        .iter()
        .enumerate()
        .map(|(k, p)| (k + 1, p.vertical_axis()));
    if super::common_vertical_axis(numbered).is_err() {
        return vec![[f64::NAN; 3]; n];
    }
    (0..n)
        .map(|i| {
            let (mut s, mut sw) = ([0.0; 3], 0.0);
            for (w, wp) in plates.iter().filter_map(|p| term(p, i)) {
                for j in 0..3 {
                    s[j] += wp[j];
                }
                sw += w;
            }
            if keep(sw) {
                [s[0] / sw, s[1] / sw, s[2] / sw]
            } else {
                [f64::NAN; 3]
            }
        })
        .collect()
}

/// Net COP (m, lab frame) of several plates: weighted by the vertical load over the plates whose
/// COP is defined; NaN throughout when the plates disagree on the vertical.
pub fn net_cop(plates: &[&PlateSignals]) -> Vec<[f64; 3]> {
    let n = plates.iter().map(|p| p.cop_m.len()).min().unwrap_or(0);
    weighted_mean(
        plates,
        n,
        |p, i| {
            let c = p.cop_m[i];
            let w = p.vertical_n(i);
            c.iter()
                .all(|v| v.is_finite())
                .then(|| (w, c.map(|v| w * v)))
        },
        |sw| sw != 0.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// A value for the sums: mostly ordinary, some zeros of either sign, some not finite.
    fn value(rng: &mut impl rand::Rng, scale: f64) -> f64 {
        match rng.random_range(0..20) {
            0 => 0.0,
            1 => -0.0,
            2 => f64::NAN,
            3 => f64::INFINITY,
            _ => rng.random_range(-scale..scale),
        }
    }

    /// Zero of either sign half the time, else [`value`].
    fn signed_zero_or(rng: &mut impl rand::Rng, scale: f64) -> f64 {
        match rng.random_range(0..4) {
            0 => -0.0,
            1 => 0.0,
            _ => value(rng, scale),
        }
    }

    #[test]
    fn the_net_cops_are_their_sums_from_zero_in_plate_order_to_the_bit() {
        // One to four plates over lengths around the block (samples of every block, the last
        // one short), each sample's sum from zero in plate order then divided, as defined:
        // every value to the bit, the sign of zero included (a block must not keep the last
        // block's sums), NaN where it is NaN (its sign and payload are the compiler's: an
        // addition of two NaNs may take either's, in the code before this test as well).
        let bits = |v: f64| {
            if v.is_nan() {
                f64::NAN.to_bits()
            } else {
                v.to_bits()
            }
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        for n in [
            0,
            1,
            7,
            NET_BLOCK - 1,
            NET_BLOCK,
            NET_BLOCK + 1,
            3 * NET_BLOCK + 5,
        ] {
            for n_plates in 1..=4 {
                let v = rng.random_range(0..3);
                let plates: Vec<PlateLoads> = (0..n_plates)
                    .map(|_| {
                        let vertical =
                            |rng: &mut rand_chacha::ChaCha8Rng| match rng.random_range(0..4) {
                                0 => -0.0,
                                1 => value(rng, 400.0),
                                _ => rng.random_range(0.0..400.0),
                            };
                        let force_n = (0..n)
                            .map(|_| {
                                let mut f = [0.0; 3].map(|_| value(&mut rng, 40.0));
                                f[v] = vertical(&mut rng);
                                f
                            })
                            .collect();
                        PlateLoads {
                            force_n,
                            // Zeros of either sign often enough that a sum of them meets a
                            // load that keeps it.
                            load_moment_n_m: (0..n)
                                .map(|_| [0.0; 3].map(|_| signed_zero_or(&mut rng, 80.0)))
                                .collect(),
                            centre_m: [0.0; 3].map(|_| signed_zero_or(&mut rng, 1.0)),
                            vertical_axis: v,
                            sign: 1.0,
                            baseline: Baseline::None,
                        }
                    })
                    .collect();
                let min_fz_n = rng.random_range(0.0..100.0);
                let refs: Vec<&PlateLoads> = plates.iter().collect();
                let got = net_cop_wrench(&refs, min_fz_n);
                let along: Vec<PlateAxisLoads> = (0..3)
                    .flat_map(|axis| {
                        plates.iter().map(move |p| PlateAxisLoads {
                            samples: (0..n)
                                .map(|i| AxisLoad {
                                    vertical_n: p.force_n[i][v],
                                    force_along_n: p.force_n[i][axis],
                                    load_moment_along_n_m: p.load_moment_n_m[i][axis],
                                })
                                .collect(),
                            axis,
                            centre_m: p.centre_m,
                            vertical_axis: v,
                            sign: 1.0,
                            baseline: Baseline::None,
                        })
                    })
                    .collect();
                assert_eq!(got.len(), n);
                for (i, got) in got.iter().enumerate() {
                    let (mut s, mut sw) = ([0.0f64; 3], 0.0f64);
                    for p in &plates {
                        let fv = p.force_n[i][v];
                        for (s, (c, lm)) in s
                            .iter_mut()
                            .zip(p.centre_m.iter().zip(p.load_moment_n_m[i]))
                        {
                            *s += fv * c + lm;
                        }
                        sw += fv;
                    }
                    let kept = sw >= min_fz_n && sw.is_finite();
                    let want = s.map(|s| if kept { s / sw } else { f64::NAN });
                    assert_eq!(
                        got.map(bits),
                        want.map(bits),
                        "n {n}, {n_plates} plates, sample {i}"
                    );
                }
                for axis in 0..3 {
                    let refs: Vec<&PlateAxisLoads> = along[axis * n_plates..(axis + 1) * n_plates]
                        .iter()
                        .collect();
                    let got_along = net_cop_along(&refs, min_fz_n);
                    let want: Vec<u64> = got.iter().map(|c| bits(c[axis])).collect();
                    let got_along: Vec<u64> = got_along.iter().map(|&c| bits(c)).collect();
                    assert_eq!(got_along, want, "n {n}, {n_plates} plates, axis {axis}");
                }
            }
        }
    }
}
